"""What the controller may see, as a kernel: measurement of the true state (engine contract).

Lead's interim version (defaults + noise + low-pass); the sensing engineer's module replaces it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .jit import kernel

# sensor block slots
_N, _H, _FD, _BETA, _FILTERED, _STARTED = 0, 1, 2, 3, 4, 5
_HEAD = 8  # then dq_prev (n), ddq_lp (n), u_prev (n), wrap (n)


def pack_sensor(
    n: int, h: float, acceleration: str, accel_filter_hz: float, sensor_delay: int,
    tde_delay: int, encoder_counts: float, wrap: NDArray[np.float64],
) -> NDArray[np.float64]:  # fmt: skip
    """The sensor block, fresh (nothing measured yet)."""
    sb = np.zeros(_HEAD + 4 * n)
    sb[_N], sb[_H] = n, h
    sb[_FD] = 1.0 if acceleration == "fd" else 0.0
    sb[_BETA] = 1.0 - math.exp(-2.0 * math.pi * accel_filter_hz * h)
    sb[_FILTERED] = 1.0 if accel_filter_hz > 0 else 0.0
    sb[_HEAD + 3 * n : _HEAD + 4 * n] = wrap
    return sb


@kernel
def sense(
    sb: NDArray[np.float64], k: int, theta: NDArray[np.float64], v: NDArray[np.float64],
    a_prev: NDArray[np.float64], u_prev: NDArray[np.float64], theta_ref: NDArray[np.float64],
    dq_ref: NDArray[np.float64], ddq_ref: NDArray[np.float64], noise_q: NDArray[np.float64],
    noise_dq: NDArray[np.float64], out: NDArray[np.float64],
) -> None:  # fmt: skip
    """The measurement of step ``k``: out = [ε, ε̇, q̈, u(t − h), q̈_d, θ_meas, q̇_meas]."""
    n = int(sb[_N])
    dq_prev, lp, wrap = _HEAD, _HEAD + n, _HEAD + 3 * n
    for i in range(n):
        th = theta[i] + noise_q[i]
        dq = v[i] + noise_dq[i]
        if k == 0:
            ddq = 0.0
        else:
            ddq = (dq - sb[dq_prev + i]) / sb[_H] if sb[_FD] != 0.0 else a_prev[i]
            if sb[_FILTERED] != 0.0:
                if k == 1:
                    sb[lp + i] = ddq
                else:
                    sb[lp + i] = sb[lp + i] + sb[_BETA] * (ddq - sb[lp + i])
                ddq = sb[lp + i]
        sb[dq_prev + i] = dq
        e = th - theta_ref[i]
        if sb[wrap + i] != 0.0:
            e = math.atan2(math.sin(e), math.cos(e))
        out[i] = e
        out[n + i] = dq - dq_ref[i]
        out[2 * n + i] = ddq
        out[3 * n + i] = u_prev[i]
        out[4 * n + i] = ddq_ref[i]
        out[5 * n + i] = th
        out[6 * n + i] = dq
