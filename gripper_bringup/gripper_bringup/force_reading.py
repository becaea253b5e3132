"""The ``holding force`` line of ``gripper status``: the estimator's reading, with its 2 sigma.

With the fingers free the line shows each finger's normal force F_z from the estimator (its
gauges tared and their drift tracked, gripper_estimation.tare), averaged over the estimates
``status`` collected (about a second), and whether it lies within the estimator's own 2 sigma
of one reading of zero (the mean's own sigma is smaller, so a correct zero passes nearly always
and a finger beyond it is off by about 2 sigma or more); if not, it says why and what to do.
In contact it shows the estimator's holding force (eq. 4.45, the mean F_z of the fingers in
contact) with its 2 sigma, and the controller's for comparison. The controller's own reading
(GripperState.holding_force) is shown alone only when no estimate arrives.
"""
from __future__ import annotations

import math

SIGMAS = 2.0     # the width of the interval a free finger must read zero in


def _target_text(state, before: str, after: str = '') -> str:
    """``before`` + "target X N" + ``after`` for a state with a force target, else empty."""
    return (f'{before}target {state.target_force:.2f} N{after}'
            if math.isfinite(state.target_force) else '')


def _controller_part(state) -> str:
    """The controller's reading, to compare (empty without a state)."""
    if state is None:
        return ''
    return f'; controller reads {state.holding_force:.2f} N{_target_text(state, ", ")}'


def holding_force_line(contacts: list, state, tare_state: str | None) -> str:
    """``contacts``: the ContactEstimates collected, oldest first (empty: none arrived),
    ``state``: the latest GripperState (or None), ``tare_state``: the estimator's diagnostics
    value (or None)."""
    controller = _controller_part(state)
    contact = contacts[-1] if contacts else None
    if contact is None:
        if state is None:
            return 'holding force: unknown (no estimate on contact, no controller state)'
        return (f'holding force: {state.holding_force:.2f} N{_target_text(state, " (", ")")} '
                "(the controller's; no estimate on contact)")
    if not contact.valid:
        return (f'holding force: no valid estimate ({contact.invalid_reason})'
                f'{controller}')
    fingers = list(contact.fingers)
    if any(finger.in_contact for finger in fingers):
        return (f'holding force: {contact.holding_force:.2f} +/- '
                f'{SIGMAS * contact.holding_force_stddev:.2f} N ({SIGMAS:g} sigma, estimator)'
                f'{controller}')
    free = [message for message in contacts if message.valid and
            not any(finger.in_contact for finger in message.fingers)]
    readings = [(i + 1, sum(m.fingers[i].force.z for m in free) / len(free),
                 SIGMAS * sum(m.fingers[i].force_stddev.z for m in free) / len(free))
                for i in range(len(fingers))]
    listed = ', '.join(f'f{i} {force:+.2f} +/- {interval:.2f} N' for i, force, interval
                       in readings)
    off = [(i, force, interval) for i, force, interval in readings if abs(force) > interval]
    tare = f'; {tare_state}' if tare_state else ''
    if not off:
        return (f'holding force: none, fingers free ({listed}: zero within {SIGMAS:g} sigma'
                f'{tare}){controller}')
    named = ', '.join(f'f{i}' for i, _, _ in off)
    return (f'holding force: none by the estimator, but {named} read beyond '
            f'{SIGMAS:g} sigma of zero with no contact ({listed}{tare}): a gauge zero is off '
            f'or something touches the finger; with the fingers free, `gripper tare` zeroes '
            f'them{controller}')
