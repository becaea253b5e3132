"""``gripper identify``: run the controller's identification, print it, keep it in a file.

Calls ``identify`` (the excitation starts at once, or is refused with the reason), waits for
the result on ``identified_plant`` (gripper_control.identification_endpoint), prints each
constant with its standard deviation next to the description's, and with ``--out`` writes a
params file that gives the controller this unit's c1 and c2 at its next start
(``gripper up --params FILE``, or ``--ros-args --params-file FILE``).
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


def describe(result: IdentifiedPlant) -> str:
    def row(name, value, stddev, unit, nominal=None, scale=1.0, digits=4):
        text = f'  {name:9s} {value * scale:.{digits}g} +/- {stddev * scale:.2g} {unit}'
        if nominal is not None and math.isfinite(value):
            text += f'   (description {nominal * scale:.{digits}g}, {value / nominal - 1:+.1%})'
        return text
    lines = [f'{result.message} ({result.samples} samples, residual '
             f'{result.residual_rms * 1e6:.0f} um rms)',
             row('c1', result.c1, result.c1_stddev, 'mm/(V s^2)', result.nominal_c1, 1e3),
             row('c2', result.c2, result.c2_stddev, '1/s', result.nominal_c2),
             row('friction', result.friction_voltage, result.friction_voltage_stddev, 'V'),
             row('backlash', result.backlash, result.backlash_stddev, 'um', scale=1e6,
                 digits=3),
             f'  applied: {"yes" if result.applied else "no"}']
    return '\n'.join(lines)


def params_yaml(result: IdentifiedPlant) -> str:
    return ('# This unit\'s plant, identified by `gripper identify` (gripper_control.'
            'identification).\n'
            f'# friction {result.friction_voltage:.4f} V, backlash '
            f'{result.backlash * 1e6:.1f} um (reported, not used by the controller)\n'
            '/**/gripper_controller:\n'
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

