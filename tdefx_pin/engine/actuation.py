"""The drives as kernels: saturation and actuator faults (engine contract).

Lead's interim version; the sensing engineer's module replaces it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .jit import kernel

_N, _LIMITED, _FAULT_JOINT, _FAULT_LOSS, _FAULT_TIME = 0, 1, 2, 3, 4
_HEAD = 8  # then limit (n), saturated steps (n), peak |u_cmd| (n)
_TIME_TOL = 1e-9


def pack_actuators(
    n: int, limit: NDArray[np.float64] | None, fault_joint: int, fault_loss: float,
    fault_time: float,
) -> NDArray[np.float64]:  # fmt: skip
    """The actuator block; ``fault_joint`` < 0 for no fault, ``limit`` None for no limit."""
    ab = np.zeros(_HEAD + 3 * n)
    ab[_N], ab[_LIMITED] = n, 0.0 if limit is None else 1.0
    ab[_FAULT_JOINT], ab[_FAULT_LOSS], ab[_FAULT_TIME] = fault_joint, fault_loss, fault_time
    if limit is not None:
        ab[_HEAD : _HEAD + n] = limit
    return ab


@kernel
def effectiveness(ab: NDArray[np.float64], t: float, i: int) -> float:
    """B(t)_ii: the fraction of joint i's reported torque that acts at ``t``."""
    if i == int(ab[_FAULT_JOINT]) and t >= ab[_FAULT_TIME] - _TIME_TOL:
        return 1.0 - ab[_FAULT_LOSS]
    return 1.0


@kernel
def actuate(
    ab: NDArray[np.float64], t: float, u_cmd: NDArray[np.float64], u_rep: NDArray[np.float64],
    u_app: NDArray[np.float64],
) -> None:  # fmt: skip
    """Reported = clip(commanded, ±limit); applied = B(t) reported; count and track peaks."""
    n = int(ab[_N])
    limit, count, peak = _HEAD, _HEAD + n, _HEAD + 2 * n
    for i in range(n):
        u = u_cmd[i]
        ab[peak + i] = max(ab[peak + i], abs(u))
        if ab[_LIMITED] != 0.0:
            lim = ab[limit + i]
            r = min(max(u, -lim), lim)
            if r != u:
                ab[count + i] += 1.0
            u = r
        u_rep[i] = u
        u_app[i] = u * effectiveness(ab, t, i)


def diagnostics(ab: NDArray[np.float64]) -> dict[str, Any]:
    """Per joint: steps the limit clipped the command, peak |u_cmd|, the limit (or None)."""
    n = int(ab[_N])
    limited = ab[_LIMITED] != 0.0
    return {
        "saturated_steps": [int(x) for x in ab[_HEAD + n : _HEAD + 2 * n]],
        "max_abs_torque_commanded": [float(x) for x in ab[_HEAD + 2 * n : _HEAD + 3 * n]],
        "torque_limit": [float(x) for x in ab[_HEAD : _HEAD + n]] if limited else None,
    }
