"""The closed loop with the serial path's timing, in simulated time (no ROS, no processes).

What differs between the in-process sim backend and `gripper up` on the virtual device is the
link: a sample reaches the controller some milliseconds after it was taken, a few are lost,
and a reader thread that fell behind delivers several at once; the controller node steps on
each arrival with the wall-clock time since its last step, and its command reaches the board
a little later, where it is held until the next one or the command timeout. This model has
all of that, seeded, so a failure replays exactly.
"""
from __future__ import annotations

import collections
import random
from dataclasses import dataclass

from gripper_control.controller import GripperController, StepResult
from support.closed_loop import ClosedLoop

COMMAND_TIMEOUT_S = 0.2


@dataclass(frozen=True)
class LinkTiming:
    """Latency and loss of the serial path (defaults: what the pty, the driver's reader
    thread and one DDS hop give on a loaded 2-core machine)."""

    sample_latency_s: tuple[float, float] = (0.001, 0.008)
    loss: float = 0.02
    burst_probability: float = 0.05          # the reader is late: this sample and the next
    burst_delay_s: tuple[float, float] = (0.005, 0.03)
    command_latency_s: tuple[float, float] = (0.0005, 0.003)


class SerialPathLoop:
    """Simulator + controller with :class:`LinkTiming` between them (see module docstring)."""

    def __init__(self, simulator, controller: GripperController | None = None, *,
                 timing: LinkTiming | None = None, seed: int = 0,
                 sample_rate_hz: float = 500.0) -> None:
        self.loop = ClosedLoop(simulator, controller, sample_rate_hz=sample_rate_hz,
                               record=False)
        self.sim = simulator
        self.controller = self.loop.controller
        self.timing = timing or LinkTiming()
        self.rng = random.Random(seed)
        self.period_s = self.loop.period_s
        self._arrivals: collections.deque = collections.deque()
        self._commands: collections.deque = collections.deque()
        self._last_arrival_s = 0.0
        self._last_step_s: float | None = None
        self._voltage_v = 0.0
        self._commanded_s = 0.0
        self.last: StepResult | None = None

    def true_force_n(self) -> float:
        """The mean of the two fingers' true holding forces (the device's truth)."""
        return float(self.sim.truth.force_n[:, 2].mean())

    def run(self, seconds: float, on_sample=None) -> None:
        """Advance ``seconds`` of simulated time; ``on_sample(loop)`` after each period."""
        timing, rng = self.timing, self.rng
        for _ in range(int(round(seconds / self.period_s))):
            now_s = self.sim.time_s
            measurement = self.loop.measure()
            if rng.random() >= timing.loss:
                arrival_s = now_s + rng.uniform(*timing.sample_latency_s)
                if rng.random() < timing.burst_probability:
                    arrival_s += rng.uniform(*timing.burst_delay_s)
                arrival_s = max(arrival_s, self._last_arrival_s)   # the pty keeps order
                self._last_arrival_s = arrival_s
                self._arrivals.append((arrival_s, measurement))
            end_s = now_s + self.period_s
            while self._arrivals and self._arrivals[0][0] <= end_s:
                arrival_s, sample = self._arrivals.popleft()
                dt_s = 0.0 if self._last_step_s is None else arrival_s - self._last_step_s
                self._last_step_s = arrival_s
                self.last = self.controller.step(sample, dt_s)
                voltage = max(-24.0, min(24.0, self.last.voltage_v))
                self._commands.append((arrival_s + rng.uniform(*timing.command_latency_s),
                                       voltage))
            while self._commands and self._commands[0][0] <= end_s:
                self._commanded_s, self._voltage_v = self._commands.popleft()
            applied = self._voltage_v if now_s - self._commanded_s < COMMAND_TIMEOUT_S else 0.0
            self.sim.advance(applied, self.period_s)
            if on_sample is not None:
                on_sample(self)
