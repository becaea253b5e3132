"""The minimum-time rest-to-rest move of eq. 3.17, computed apart from gripper_control.

x'' = -c2 x' + c1 u, |u| <= U, from rest to rest: +U for t1, then -U until the speed is zero
exactly at the target (SPEC §4). The tests and benchmarks judge the positioner against it.
"""
from __future__ import annotations

import math

from scipy.optimize import brentq


def rest_to_rest(c1: float, c2: float, u_max: float, distance_m: float) -> tuple[float, float]:
    """(T*, switching distance) of the minimum-time rest-to-rest move over ``distance_m``.

    Under +U from rest: v = V (1 - exp(-c2 t)), V = c1 U / c2. Under -U from v1: v reaches 0
    after t2 = ln(1 + v1 / V) / c2, covering v1 / c2 - V t2 (integrate v = -V + (v1 + V)
    exp(-c2 t)). t1 is where the two distances add up to the move.
    """
    speed = c1 * u_max / c2

    def accelerated(t1):
        v1 = speed * (1.0 - math.exp(-c2 * t1))
        return v1, speed * t1 - v1 / c2

    def braking(v1):
        t2 = math.log(1.0 + v1 / speed) / c2
        return t2, v1 / c2 - speed * t2

    def gap(t1):
        v1, x1 = accelerated(t1)
        return x1 + braking(v1)[1] - distance_m

    t1 = brentq(gap, 0.0, 10.0 + distance_m / speed, xtol=1e-12)
    v1, _ = accelerated(t1)
    t2, x2 = braking(v1)
    return t1 + t2, x2
