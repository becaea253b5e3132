"""``gripper identify``: run the controller's identification, print it, keep it in a file.

Calls ``identify`` (the excitation starts at once, or is refused with the reason), waits for
the result on ``identified_plant`` (gripper_control.identification_endpoint), prints each
constant with its standard deviation next to the description's, the sweep's frequency response
(report Fig. 1) and the potentiometer's line checked at the end stops (eq. 5.47), and with
``--out`` writes a params file for the next start (``gripper up --params FILE``, or
``--ros-args --params-file FILE``): this unit's c1 and c2 for the controller and, when both
stops were read, the checked line for every node (the driver converts the counts with it).

With ``--blocked`` it calls ``identify_blocked`` instead (the fingers hold a rigid object) and
prints the blocked force per volt (eq. 2.15 at s = 0) beside the description's; the params file
then holds it (``plant.blocked_force_n_per_v``) and whatever the free identification gave, since
each result on ``identified_plant`` carries the other kind's last one.

Ctrl-C (or SIGTERM) while it waits calls ``stop``: the fingers stop where they are and nothing
is fitted or written.
"""
from __future__ import annotations

import math
import pathlib
import sys

import yaml

from gripper_common.stamps import header_stamp_s
from gripper_control.identification_endpoint import RESULT_QOS
from gripper_msgs.msg import IdentifiedPlant

EXIT_REFUSED = 1
# friction and backlash: the report's model (eq. 3.17, SPEC §3) has neither, no nominal value
NOT_DESCRIBED = '(the description has none: eq. 3.17 is linear)'


def identify(client, wait_s: float, blocked: bool = False) -> IdentifiedPlant | str:
    """The result of one identification (``blocked``: identify_blocked), or why there is none
    (a refusal, no result in ``wait_s``, or an interrupt: then ``stop`` is called, since the
    request may have been taken even if its reply was not read)."""
    asked_s = client.node.get_clock().now().nanoseconds * 1e-9

    def ours(message: IdentifiedPlant) -> bool:
        return header_stamp_s(message) > asked_s and message.blocked == blocked

    try:
        ok, text = client.trigger('identify_blocked' if blocked else 'identify')
        if not ok:
            return text if text.startswith('refused') else f'refused: {text}'
        print(text, flush=True)
        # transient local: a result published before this subscription still arrives
        results = client.collect(IdentifiedPlant, 'identified_plant', RESULT_QOS, wait_s,
                                 enough=lambda box: any(ours(m) for m in box))
    except KeyboardInterrupt:
        stopped, reply = client.trigger('stop')
        if stopped:
            return f'interrupted: {reply}; nothing fitted'
        return f'interrupted, but stop was refused ({reply}): the excitation may still run'
    mine = [m for m in results if ours(m)]
    return mine[-1] if mine else f'no result on identified_plant within {wait_s:g} s'


def _row(name, value, stddev, unit, nominal=None, scale=1.0, digits=4) -> str:
    """One constant: value +/- standard deviation, beside the description's."""
    text = f'  {name:9s} {value * scale:.{digits}g} +/- {stddev * scale:.2g} {unit}'
    if nominal is not None and math.isfinite(value):
        text += f'   (description {nominal * scale:.{digits}g}, {value / nominal - 1:+.1%})'
    return text


def _constants(result: IdentifiedPlant) -> list[str]:
    return [_row('c1', result.c1, result.c1_stddev, 'mm/(V s^2)', result.nominal_c1, 1e3),
            _row('c2', result.c2, result.c2_stddev, '1/s', result.nominal_c2),
            _row('friction', result.friction_voltage, result.friction_voltage_stddev,
                 f'V   {NOT_DESCRIBED}'),
            _row('backlash', result.backlash, result.backlash_stddev, f'um   {NOT_DESCRIBED}',
                 scale=1e6, digits=3)]


def _sweep(result: IdentifiedPlant) -> list[str]:
    """The Fig. 1 table: opening per volt at each sweep frequency, measured and modelled."""
    if not result.sweep_frequency:
        return []
    lines = ['  sweep (opening per volt at the fundamental; gain mm/V, phase deg):',
             f'  {"f Hz":>6s} {"measured":>17s} {"identified model":>17s} {"description":>17s}']
    for f, *pairs in zip(result.sweep_frequency, result.sweep_gain, result.sweep_phase,
                         result.sweep_model_gain, result.sweep_model_phase,
                         result.sweep_nominal_gain, result.sweep_nominal_phase, strict=False):
        cells = [f'{pairs[i] * 1e3:8.4f} {pairs[i + 1]:7.1f}' for i in (0, 2, 4)]
        lines.append(f'  {f:6.2f} ' + ' '.join(f'{c:>17s}' for c in cells))
    return lines


def _potentiometer(result: IdentifiedPlant) -> list[str]:
    """The line of eq. 5.47 through the two stops, beside the description's."""
    lines = [f'  potentiometer: {result.potentiometer_message}']
    if not result.potentiometer_checked:
        return lines
    return lines + [
        f'    stops at {result.closed_stop_counts:.2f} +/- '
        f'{result.closed_stop_counts_stddev:.2f} and {result.open_stop_counts:.2f} +/- '
        f'{result.open_stop_counts_stddev:.2f} counts',
        f'    line: {result.metres_per_count * 1e6:.4f} +/- '
        f'{result.metres_per_count_stddev * 1e6:.2g} um/count, offset '
        f'{result.potentiometer_offset * 1e3:.4f} +/- '
        f'{result.potentiometer_offset_stddev * 1e3:.2g} mm   (description '
        f'{result.nominal_metres_per_count * 1e6:.4f} um/count, '
        f'{result.nominal_potentiometer_offset * 1e3:.4f} mm)']


def _blocked(result: IdentifiedPlant) -> list[str]:
    """The blocked force per volt from the ramp on a held object."""
    if not math.isfinite(result.blocked_force_per_volt):
        return [f'  blocked force per volt: {result.blocked_message}']
    return [f'  blocked force per volt ({result.blocked_samples} ramp samples, residual '
            f'{result.blocked_residual_rms:.2f} N rms):',
            _row('G_b', result.blocked_force_per_volt, result.blocked_force_per_volt_stddev,
                 'N/V', result.nominal_blocked_force_per_volt),
            _row('intercept', result.blocked_friction_voltage,
                 result.blocked_friction_voltage_stddev, 'V (friction plus the ramp\'s creep)'),
            f'  applied: {"yes" if result.blocked_applied else "no"}']


def describe(result: IdentifiedPlant) -> str:
    if result.blocked:
        free = ([] if not math.isfinite(result.c1) else
                ['  carried from the last free identification:', *_constants(result)])
        return '\n'.join([result.message, *_blocked(result), *free])
    head = (f'{result.message} ({result.samples} samples, residual '
            f'{result.residual_rms * 1e6:.0f} um rms)')
    return '\n'.join([head, *_constants(result), *_sweep(result), *_potentiometer(result),
                      f'  applied: {"yes" if result.applied else "no"}'])


ALL_NODES, CONTROLLER = '/**', '/**/gripper_controller'


def identified_parameters(result: IdentifiedPlant) -> dict[str, dict[str, float]]:
    """What the result gives, per node pattern: c1, c2 and the blocked force per volt for the
    controller (those identified), and with c1 the potentiometer line it is per metre of for
    every node (the checked one, or the one the suite read with: the two go together)."""
    controller: dict[str, float] = {}
    every: dict[str, float] = {}
    if math.isfinite(result.c1) and math.isfinite(result.c2):
        controller.update({'plant.c1_m_per_v_s2': float(result.c1),
                           'plant.c2_per_s': float(result.c2)})
        # c1 is per metre of the checked line, or else of the line the suite read with (the
        # "nominal" one): written either way, so no older line in the file is paired with it
        checked = result.potentiometer_checked
        every.update({'potentiometer.metres_per_count': float(
            result.metres_per_count if checked else result.nominal_metres_per_count),
            'potentiometer.offset_m': float(
                result.potentiometer_offset if checked else result.nominal_potentiometer_offset)})
    if math.isfinite(result.blocked_force_per_volt):
        controller['plant.blocked_force_n_per_v'] = float(result.blocked_force_per_volt)
    return {pattern: values for pattern, values in ((ALL_NODES, every),
                                                    (CONTROLLER, controller)) if values}


def params_yaml(result: IdentifiedPlant, existing: str = '') -> str:
    """The params file: :func:`identified_parameters` over those of ``existing`` (an earlier
    file's text: a blocked identification keeps the free one's c1 and c2, and the other way
    round)."""
    merged = yaml.safe_load(existing) or {}
    if not isinstance(merged, dict):
        raise ValueError('the existing params file holds no mapping of node patterns')
    for pattern, values in identified_parameters(result).items():
        section = merged.get(pattern) or {}       # an empty section loads as None
        if not isinstance(section, dict):
            raise ValueError(f'its {pattern} section is no mapping')
        parameters = section.get('ros__parameters') or {}
        if not isinstance(parameters, dict):
            raise ValueError(f'its {pattern} section holds no ros__parameters mapping')
        parameters.update(values)
        merged[pattern] = {**section, 'ros__parameters': parameters}
    head = ("# This unit's plant, identified by `gripper identify` (gripper_control."
            'identification, gripper_control.blocked_gain).\n')
    if math.isfinite(result.c1):
        head += (f'# friction {result.friction_voltage:.4f} V, backlash '
                 f'{result.backlash * 1e6:.1f} um (reported, not used by the controller)\n')
    return head + yaml.safe_dump(merged, sort_keys=False)


def run_identify(client, out: str | None, wait_s: float, blocked: bool = False) -> int:
    result = identify(client, wait_s, blocked)
    if isinstance(result, str):
        print(result, file=sys.stderr)
        return EXIT_REFUSED
    print(describe(result))
    if not result.success:
        return EXIT_REFUSED
    if out:
        path = pathlib.Path(out)
        try:
            text = params_yaml(result, path.read_text() if path.exists() else '')
        except (ValueError, yaml.YAMLError) as error:
            print(f'not written: {path} is no params file to add to ({error})',
                  file=sys.stderr)
            return EXIT_REFUSED
        path.write_text(text)
        print(f'params written to {path} (gripper up --params {path})')
    return 0

