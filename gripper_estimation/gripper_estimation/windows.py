"""A running window: sum and mean of the last N samples in O(1) per sample (ROS-free)."""

from __future__ import annotations

from collections import deque

import numpy as np


class RunningWindow:
    """Sum and mean of the last ``length`` samples, each a vector of ``width`` values.

    The running sum is re-added from the stored samples every ``resum_every`` appends, so
    rounding cannot accumulate over a long run.
    """

    def __init__(self, length: int, width: int, resum_every: int = 1000) -> None:
        if length < 1 or width < 1 or resum_every < 1:
            raise ValueError(
                f'length={length}, width={width} and resum_every={resum_every} must be >= 1'
            )
        self.length = length
        self.width = width
        self._samples: deque[np.ndarray] = deque(maxlen=length)
        self._sum = np.zeros(width)
        self._resum_every = resum_every
        self._appends = 0

    def __len__(self) -> int:
        """How many samples the window holds now (at most ``length``)."""
        return len(self._samples)

    def append(self, sample: np.ndarray) -> None:
        """Add a sample (shape (width,)); the oldest one leaves once the window is full."""
        if len(self._samples) == self.length:
            self._sum -= self._samples[0]
        self._samples.append(sample)
        self._sum += sample
        self._appends += 1
        if self._appends >= self._resum_every:
            self._sum = np.sum(self._samples, axis=0)
            self._appends = 0

    @property
    def sum(self) -> np.ndarray:
        """Sum of the samples in the window (a copy)."""
        return self._sum.copy()

    def mean(self) -> np.ndarray:
        """Mean of the samples in the window; NaN while it is empty."""
        if not self._samples:
            return np.full(self.width, np.nan)
        return self._sum / len(self._samples)

    def reset(self) -> None:
        """Forget every sample."""
        self._samples.clear()
        self._sum = np.zeros(self.width)
        self._appends = 0
