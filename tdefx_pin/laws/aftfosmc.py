"""AFtFoSMC law kernel: the RECONSTRUCTION of ref. [42]'s family, the acceleration command.

The equations are in :class:`tdefx_pin.controllers.AFtFoSMC`'s docstring::

    s     = ε̇ + K1 ε + K2 D^(ν−1)[sig^γ(ε)]
    a_cmd = q̈_d − K1 ε̇ − K2 D^ν[sig^γ(ε)] − K3 s − (ρ̂ + K4) sat(s/φ)
    ρ̂̇    = η |s| − σ η ρ̂,  ρ̂ ≥ 0                           (explicit Euler, after use)

D^(ν−1) and D^ν are online GL operators started at t = 0 (SOE, :mod:`tdefx_pin.engine.soe`,
or the full-memory sum). ``KIND = ACCELERATION``: u = M₀(q) a_cmd + C₀(q, q̇) q̇ + g₀(q) by
the nominal model's RNEA.

Buffer: ``[n, γ, h, offset of D^(ν−1), offset of D^ν, 0 .. , K1, K2, K3, K4, η, σ, φ, ρ̂₀,
ρ̂, sig^γ(ε), D^(ν−1)[..], D^ν[..] (n each), the two operators]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..engine.jit import kernel
from ..parameters import Value
from . import ACCELERATION
from ._math import adapt, joint_vectors, layout, operator_step, pack_operator, sat, scalar, sig

__all__ = ["KIND", "PROVIDES_PSI_HAT", "PROVIDES_S", "diagnostics", "law", "pack"]

NAME = "aftfosmc"
KIND = ACCELERATION
PROVIDES_PSI_HAT = False
PROVIDES_S = True

POWER, DT, OP_INTEGRAL, OP_DERIVATIVE = 1, 2, 3, 4
HEADER = 6
GAINS = ("k1", "k2", "k3", "k4", "eta", "sigma", "phi", "rho0")
_K1, _K2, _K3, _K4, _ETA, _SIGMA, _PHI, _RHO0, RHO, _X, _INTEGRAL, _DERIVATIVE = range(12)


def pack(
    params: Mapping[str, Value], n: int, dt: float, horizon: int, method: str = "soe"
) -> NDArray[np.float64]:
    """γ, h, the per-joint gains, ρ̂ = ρ̂₀ and two fresh operators D^(ν−1), D^ν.

    Args:
        params: The controller's parameters.
        n: Joints.
        dt: Control period h [s].
        horizon: Steps of the run (the operators are accurate over it).
        method: ``"soe"`` operators (default) or ``"exact"`` full-memory GL sums.

    Raises:
        ParameterError: If a gain has a number of values other than 1 or n.
    """
    nu = scalar(params, "fo_order", NAME)
    ops = [
        pack_operator(nu - 1.0, dt, n, horizon, method),
        pack_operator(nu, dt, n, horizon, method),
    ]
    vectors = joint_vectors(params, GAINS, n, NAME)
    scalars = {POWER: scalar(params, "power", NAME), DT: dt}
    buf, offsets = layout(n, HEADER, scalars, [*vectors, vectors[_RHO0]], 3, ops)
    buf[OP_INTEGRAL], buf[OP_DERIVATIVE] = offsets
    return buf


@kernel
def law(buf: NDArray[np.float64], meas: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """One step of the law; ρ̂ is advanced by one period after use.

    Args:
        buf: The packed gains, ρ̂ and operator states (advanced in place).
        meas: [ε, ε̇, q̈(t − z), u(t − z), q̈_d] (5 n).
        out: Written: [a_cmd, 0, s] (3 n).
    """
    n = int(buf[0])
    x, integral, derivative = HEADER + _X * n, HEADER + _INTEGRAL * n, HEADER + _DERIVATIVE * n
    for i in range(n):
        buf[x + i] = sig(meas[i], buf[POWER])
    operator_step(buf, int(buf[OP_INTEGRAL]), buf, x, buf, integral)
    operator_step(buf, int(buf[OP_DERIVATIVE]), buf, x, buf, derivative)
    for i in range(n):
        k1, r = buf[HEADER + _K1 * n + i], HEADER + RHO * n + i
        k2 = buf[HEADER + _K2 * n + i]
        e, de = meas[i], meas[n + i]
        s = de + k1 * e + k2 * buf[integral + i]
        out[i] = (
            meas[4 * n + i]
            - k1 * de
            - k2 * buf[derivative + i]
            - buf[HEADER + _K3 * n + i] * s
            - (buf[r] + buf[HEADER + _K4 * n + i]) * sat(s / buf[HEADER + _PHI * n + i])
        )
        buf[r] = adapt(buf[r], s, buf[HEADER + _ETA * n + i], buf[HEADER + _SIGMA * n + i],
                       buf[DT])  # fmt: skip
        out[n + i] = 0.0
        out[2 * n + i] = s


def diagnostics(buf: NDArray[np.float64]) -> dict[str, Any]:
    """``adaptive_gain_final``: ρ̂ per joint."""
    n = int(buf[0])
    return {
        "adaptive_gain_final": [float(x) for x in buf[HEADER + RHO * n : HEADER + (RHO + 1) * n]]
    }
