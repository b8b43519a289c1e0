"""Torque-rate limit: the command moves by at most R·h per control period.

State-space definition (one joint; per joint with its own R_i ≥ 0; h the control period)::

    x_k = y_{k−1}                                      (state: the last limited command)
    y_k = x_k + clip(u_k − x_k, −R h, +R h)            (output), y_0 = u_0
    R = 0: y_k = u_k (that joint is not limited)

So |y_k − y_{k−1}| ≤ R h for every k ≥ 1, and y follows a constant command u after
⌈|u − y|/(R h)⌉ periods. The first command passes unchanged (the drive holds it from the
start, as libfranka's ``limitRate`` starts from the last command sent). This is libfranka's
``kMaxTorqueRate`` limit (1000 N m/s, ``franka::limitRate``) as a per-period bound.

Block layout (:func:`pack`)::

    [N, STARTED, 0, 0 | R h per joint (n; 0: not limited) | y_{k−1} (n)]
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...exceptions import ConfigError
from ..jit import kernel
from ..scalar import clamp

__all__ = ["pack", "step"]

N, STARTED = 0, 1
HEADER = 4


def pack(rate: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """A fresh limiter of per-joint rates ``rate`` [N·m/s] (0: not limited), control period h [s].

    Raises:
        ConfigError: A rate that is negative or not finite.
    """
    r = np.asarray(rate, dtype=float)
    if r.ndim != 1 or not np.all(np.isfinite(r)) or np.any(r < 0):
        raise ConfigError(f"torque_rate_limit must be values >= 0 [N m/s], got {rate!r}")
    n = len(r)
    b = np.zeros(HEADER + 2 * n)
    b[N] = n
    b[HEADER : HEADER + n] = r * h  # 0: not limited
    return b


@kernel
def step(b: NDArray[np.float64], u: NDArray[np.float64], y: NDArray[np.float64]) -> None:
    """Write into ``y`` the rate-limited command of this period for the command ``u`` [N·m]."""
    n = int(b[N])
    bound, last = HEADER, HEADER + n
    started = b[STARTED] != 0.0
    for i in range(n):
        d = b[bound + i]
        if started and d > 0.0:
            x = b[last + i]
            y[i] = x + clamp(u[i] - x, -d, d)
        else:
            y[i] = u[i]
        b[last + i] = y[i]
    b[STARTED] = 1.0
