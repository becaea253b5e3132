"""Fault injection: what broken sensors do to a RawSample, settable while the simulator runs.

ROS-free. :class:`Faults` says which faults are active; :class:`FaultInjector` applies them to
each sample the simulator produces (it remembers the values that stuck channels froze at):

- strain gauge open (a broken gauge or lead unbalances its bridge fully): the channel reads
  the A/D's full-scale code (``BridgeParams.code_limits``' maximum), i.e. saturated;
- strain gauge stuck: the channel repeats the code it had when the fault began;
- potentiometer stuck: the counts freeze at their value when the fault began;
- potentiometer jumping (a wiper lifting off the track): with ``potentiometer_jump_probability``
  per sample the counts jump by +/- ``potentiometer_jump_counts`` for that sample;
- noisy bursts: extra white noise, ``burst_strain_noise`` RMS strain on every gauge and
  ``burst_potentiometer_noise_counts`` on the potentiometer, while set (the sensor model adds it).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from gripper_description.description import GAUGE_COUNT, GripperDescription
from gripper_driver.calibration import RawSample


@dataclass(frozen=True)
class Faults:
    """The active faults; channels are 0-7 for gauges 1-8. ``Faults()`` is a healthy gripper."""

    strain_open: frozenset[int] = frozenset()
    strain_stuck: frozenset[int] = frozenset()
    potentiometer_stuck: bool = False
    potentiometer_jump_probability: float = 0.0
    potentiometer_jump_counts: int = 100
    burst_strain_noise: float = 0.0
    burst_potentiometer_noise_counts: float = 0.0

    def __post_init__(self) -> None:
        for name in ('strain_open', 'strain_stuck'):
            channels = frozenset(int(c) for c in getattr(self, name))
            bad = sorted(c for c in channels if not 0 <= c < GAUGE_COUNT)
            if bad:
                raise ValueError(f'{name}: channels {bad} are outside 0..{GAUGE_COUNT - 1}')
            object.__setattr__(self, name, channels)
        if not 0.0 <= self.potentiometer_jump_probability <= 1.0:
            raise ValueError('potentiometer_jump_probability must be in [0, 1], got '
                             f'{self.potentiometer_jump_probability}')
        for name in ('burst_strain_noise', 'burst_potentiometer_noise_counts'):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)}')

    @property
    def any(self) -> bool:
        return self != Faults()


class FaultInjector:
    """Applies :class:`Faults` to RawSamples, remembering the values stuck channels froze at."""

    def __init__(self, description: GripperDescription, rng: np.random.Generator) -> None:
        self.counts_max = description.potentiometer.counts_max
        self.code_max = description.bridge.code_limits()[1]
        self.rng = rng
        self.faults = Faults()
        self._stuck_codes: dict[int, int] = {}
        self._stuck_counts: int | None = None

    def set(self, faults: Faults) -> None:
        """Activate ``faults`` (replacing the previous ones); stuck values freeze at next sample."""
        self.faults = faults
        self._active = faults.any
        self._stuck_codes = {c: v for c, v in self._stuck_codes.items() if c in faults.strain_stuck}
        if not faults.potentiometer_stuck:
            self._stuck_counts = None

    def apply(self, raw: RawSample) -> RawSample:
        """The sample as the faulty converters would read it."""
        f = self.faults
        if not self._active:
            return raw
        codes = np.array(raw.strain_codes, dtype=np.int64)
        for channel in f.strain_stuck:
            codes[channel] = self._stuck_codes.setdefault(channel, int(codes[channel]))
        for channel in f.strain_open:
            codes[channel] = self.code_max
        counts = raw.potentiometer_counts
        if f.potentiometer_stuck:
            if self._stuck_counts is None:
                self._stuck_counts = counts
            counts = self._stuck_counts
        elif f.potentiometer_jump_probability > 0.0 \
                and self.rng.random() < f.potentiometer_jump_probability:
            jump = f.potentiometer_jump_counts * (1 if self.rng.random() < 0.5 else -1)
            counts = min(max(counts + jump, 0), self.counts_max)
        return dataclasses.replace(raw, potentiometer_counts=int(counts), strain_codes=codes)
