"""Current (torque) loop: the applied torque is a first-order lag of the drive's setpoint.

Continuous definition, per joint with bandwidth f_c > 0 [Hz]: τ̇_a = ω (τ_c − τ_a), ω = 2π f_c.
Integrated exactly over each control period h for a setpoint held over it, the discrete
state-space form (one joint) is::

    a = exp(−ω h)
    x_k = y_{k−1}                                  (state: the last applied torque)
    y_k = a x_k + (1 − a) u_k                      (output: the torque applied over period k)
    y_0 = u_0                                      (the drive starts at its first setpoint)
    f_c = 0: y_k = u_k (that joint has an ideal current loop)

y_k is the torque the drive applies over period k (the plant holds it over the period): the
lag's state at t_k after it has integrated the setpoint u_k over one period (a drive's current
loop; the controller is told the setpoint, not y_k). Its step response is y_k = u (1 − a^k)
from y_0 = 0 towards a setpoint u; f_c → ∞ gives a → 0, the ideal drive. libfranka's command
low-pass (``lowpass_filter.h``) has the same recursion with gain g = h/(h + 1/(2π f)) instead
of 1 − a (equal at f_c = ln(1 + 2π f h)/(2π h): 77.596 Hz for its 100 Hz at 1 ms, the panda
profile's value), but acts before the rate limit and reports its output.

Block layout (:func:`pack`)::

    [N, STARTED, 0, 0 | a per joint (n) | y_{k−1} (n)]
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...exceptions import ConfigError
from ..jit import kernel

__all__ = ["pack", "step"]

N, STARTED = 0, 1
HEADER = 4


def pack(bandwidth: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """A fresh current loop of per-joint bandwidths [Hz] (0: ideal), control period h [s].

    Raises:
        ConfigError: A bandwidth that is negative or not finite.
    """
    f = np.asarray(bandwidth, dtype=float)
    if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ConfigError(f"current_bandwidth must be values >= 0 [Hz], got {bandwidth!r}")
    n = len(f)
    b = np.zeros(HEADER + 2 * n)
    b[N] = n
    b[HEADER : HEADER + n] = np.where(f > 0, np.exp(-2.0 * math.pi * f * h), 0.0)
    return b


@kernel
def step(b: NDArray[np.float64], u: NDArray[np.float64], y: NDArray[np.float64]) -> None:
    """Write into ``y`` the torque applied over this period for the setpoint ``u`` [N·m]."""
    n = int(b[N])
    factor, last = HEADER, HEADER + n
    started = b[STARTED] != 0.0
    for i in range(n):
        a = b[factor + i]
        if started and a != 0.0:
            y[i] = a * b[last + i] + (1.0 - a) * u[i]
        else:
            y[i] = u[i]
        b[last + i] = y[i]
    b[STARTED] = 1.0
