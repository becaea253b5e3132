"""The first-order low-pass the controller's force filters and averages share, on sample time.

``y_k = y_{k-1} + a (x_k - y_{k-1})`` with ``a = dt / (tau + dt)`` (the backward-Euler step of
``tau y' + y = x``): exact for a constant input, stable for any ``dt``; ``dt = 0`` (no new
sample) leaves y unchanged. ROS-free, numpy arrays or floats alike.
"""
from __future__ import annotations


def low_pass_weight(dt_s: float, time_constant_s: float) -> float:
    """The weight a = dt / (tau + dt) of a new sample after ``dt_s`` of sample time."""
    return dt_s / (time_constant_s + dt_s) if dt_s > 0.0 else 0.0


def low_pass(previous, sample, dt_s: float, time_constant_s: float, min_weight: float = 0.0):
    """One step from ``previous`` towards ``sample`` (``previous`` None: start at the sample).
    ``min_weight`` raises the weight, e.g. to 1/n for a running mean over the first n samples
    of an average whose time constant is not yet covered."""
    if previous is None:
        return sample
    weight = max(low_pass_weight(dt_s, time_constant_s), min_weight) if dt_s > 0.0 else 0.0
    return previous + weight * (sample - previous)
