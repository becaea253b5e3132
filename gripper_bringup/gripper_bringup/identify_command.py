"""``gripper identify``: run the controller's identification, print it, keep it in a file.

Calls ``identify`` (the excitation starts at once, or is refused with the reason), waits for
the result on ``identified_plant`` (gripper_control.identification_endpoint), prints each
constant with its standard deviation next to the description's, the sweep's frequency response
(report Fig. 1) and the potentiometer's line checked at the end stops (eq. 5.47), and with
``--out`` writes a params file for the next start (``gripper up --params FILE``, or
``--ros-args --params-file FILE``): this unit's c1 and c2 for the controller and, when both
stops were read, the checked line for every node (the driver converts the counts with it).
"""
from __future__ import annotations

import math
import pathlib
import sys

from gripper_common.stamps import header_stamp_s
from gripper_control.identification_endpoint import RESULT_QOS
from gripper_msgs.msg import IdentifiedPlant

EXIT_REFUSED = 1


def identify(client, wait_s: float) -> IdentifiedPlant | str:
    """The result of one identification, or the refusal's text."""
    asked_s = client.node.get_clock().now().nanoseconds * 1e-9
    ok, text = client.trigger('identify')
    if not ok:
        return text
    print(text, flush=True)
    # transient local: a result published before this subscription still arrives
    results = client.collect(IdentifiedPlant, 'identified_plant', RESULT_QOS, wait_s,
                             enough=lambda box: any(header_stamp_s(m) > asked_s for m in box))
    mine = [m for m in results if header_stamp_s(m) > asked_s]
    return mine[-1] if mine else f'no result on identified_plant within {wait_s:g} s'


def _constants(result: IdentifiedPlant) -> list[str]:
    def row(name, value, stddev, unit, nominal=None, scale=1.0, digits=4):
        text = f'  {name:9s} {value * scale:.{digits}g} +/- {stddev * scale:.2g} {unit}'
        if nominal is not None and math.isfinite(value):
            text += f'   (description {nominal * scale:.{digits}g}, {value / nominal - 1:+.1%})'
        return text
    return [row('c1', result.c1, result.c1_stddev, 'mm/(V s^2)', result.nominal_c1, 1e3),
            row('c2', result.c2, result.c2_stddev, '1/s', result.nominal_c2),
            row('friction', result.friction_voltage, result.friction_voltage_stddev, 'V'),
            row('backlash', result.backlash, result.backlash_stddev, 'um', scale=1e6,
                digits=3)]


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


def describe(result: IdentifiedPlant) -> str:
    head = (f'{result.message} ({result.samples} samples, residual '
            f'{result.residual_rms * 1e6:.0f} um rms)')
    return '\n'.join([head, *_constants(result), *_sweep(result), *_potentiometer(result),
                      f'  applied: {"yes" if result.applied else "no"}'])


def params_yaml(result: IdentifiedPlant) -> str:
    """The params file: c1, c2 for the controller; the checked line for every node."""
    text = ('# This unit\'s plant, identified by `gripper identify` (gripper_control.'
            'identification).\n'
            f'# friction {result.friction_voltage:.4f} V, backlash '
            f'{result.backlash * 1e6:.1f} um (reported, not used by the controller)\n')
    if result.potentiometer_checked:
        # c1 was fitted on openings read through this line: the two go together
        text += ('# the potentiometer line through both end stops (eq. 5.47)\n'
                 '/**:\n'
                 '  ros__parameters:\n'
                 f'    potentiometer.metres_per_count: {result.metres_per_count:.9e}\n'
                 f'    potentiometer.offset_m: {result.potentiometer_offset:.9e}\n')
    return text + ('/**/gripper_controller:\n'
                   '  ros__parameters:\n'
                   f'    plant.c1_m_per_v_s2: {result.c1:.6e}\n'
                   f'    plant.c2_per_s: {result.c2:.6f}\n')


def run_identify(client, out: str | None, wait_s: float) -> int:
    result = identify(client, wait_s)
    if isinstance(result, str):
        print(result if result.startswith('refused') else f'refused: {result}',
              file=sys.stderr)
        return EXIT_REFUSED
    print(describe(result))
    if not result.success:
        return EXIT_REFUSED
    if out:
        path = pathlib.Path(out)
        path.write_text(params_yaml(result))
        print(f'params written to {path} (gripper up --params {path})')
    return 0

