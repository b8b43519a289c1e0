"""Which logged rows become animation frames, and when each one plays.

A run is logged at 1 kHz by default; an animation needs 30-60 frames per second of playback.
Frames are the logged rows nearest to a uniform grid of ``speed / fps`` seconds of simulated
time (plus the last row), and each plays at its exact simulated time divided by ``speed``: at
speed 1 the animation runs in real time, at 0.5 twice as slow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ConfigError, ViewerError

__all__ = ["Timeline", "make_timeline"]


@dataclass(frozen=True)
class Timeline:
    """Animation frames of a run.

    Attributes:
        rows: Index of each frame's logged row, strictly increasing.
        times: Playback time of each frame [s], starting at 0.
        fps: Frame rate asked for [1/s]; Meshcat keyframe numbers are ``times * fps``.
        speed: Simulated seconds per playback second.
    """

    rows: NDArray[np.int64]
    times: NDArray[np.float64]
    fps: float
    speed: float

    @property
    def duration(self) -> float:
        """Playback length [s]."""
        return float(self.times[-1])

    def __len__(self) -> int:
        return len(self.rows)


def make_timeline(t: ArrayLike, speed: float = 1.0, fps: float = 30.0) -> Timeline:
    """Subsample logged times ``t`` to about ``fps`` frames per playback second.

    Args:
        t: Logged simulated times [s], increasing.
        speed: Playback speed factor (> 0): 1 real time, 2 twice as fast.
        fps: Frames per playback second (> 0).

    Raises:
        ConfigError: ``speed`` or ``fps`` is not a positive finite number.
        ViewerError: ``t`` is empty.
    """
    for name, value in (("speed", speed), ("fps", fps)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigError(f"{name} must be a number > 0, got {value!r}")
    times = np.asarray(t, dtype=float)
    if times.size == 0:
        raise ViewerError("the run has no logged rows: nothing to animate")
    rows = np.array([0])
    if times.size > 1:
        step = speed / fps
        grid = times[0] + step * np.arange(math.floor((times[-1] - times[0]) / step + 1e-9) + 1)
        right = np.clip(np.searchsorted(times, grid), 1, times.size - 1)
        left = right - 1
        closer_left = np.abs(times[left] - grid) <= np.abs(times[right] - grid)
        rows = np.unique(np.append(np.where(closer_left, left, right), times.size - 1))
    return Timeline(
        rows=rows.astype(np.int64),
        times=(times[rows] - times[0]) / speed,
        fps=float(fps),
        speed=float(speed),
    )
