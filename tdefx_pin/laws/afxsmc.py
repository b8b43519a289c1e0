"""AFxSMC law kernel: the RECONSTRUCTION of ref. [41]'s family, the acceleration command.

The equations are in :class:`tdefx_pin.controllers.AFxSMC`'s docstring::

    s     = ε̇ + K1 sig^a1(ε) + K2 β(ε)                      (β: C¹ patch of sig^a2)
    a_cmd = q̈_d − K1 a1 |ε|^(a1−1) ε̇ − K2 β′(ε) ε̇ − K3 sig^b1(s) − K4 sig^b2(s) − ρ̂ sat(s/φ)
    ρ̂̇    = η |s| − σ η ρ̂,  ρ̂ ≥ 0                           (explicit Euler, after use)

``KIND = ACCELERATION``: u = M₀(q) a_cmd + C₀(q, q̇) q̇ + g₀(q) by the nominal model's RNEA.

Buffer: ``[n, a1, a2, ε_s, b1, b2, h, l1, l2, 0, K1, K2, K3, K4, η, σ, φ, ρ̂₀ (n each), ρ̂ (n)]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..engine.jit import kernel
from ..parameters import Value
from . import ACCELERATION
from ._math import (
    adapt,
    c1_patch,
    joint_vectors,
    layout,
    patch_coefficients,
    power,
    sat,
    scalar,
    sig,
)

__all__ = ["KIND", "PROVIDES_PSI_HAT", "PROVIDES_S", "diagnostics", "law", "pack"]

NAME = "afxsmc"
KIND = ACCELERATION
PROVIDES_PSI_HAT = False
PROVIDES_S = True

A1, A2, EPS_S, B1, B2, DT, L1, L2 = 1, 2, 3, 4, 5, 6, 7, 8
HEADER = 10
GAINS = ("k1", "k2", "k3", "k4", "eta", "sigma", "phi", "rho0")
_K1, _K2, _K3, _K4, _ETA, _SIGMA, _PHI, _RHO0, RHO = range(9)  # vector rows after HEADER


def pack(params: Mapping[str, Value], n: int, dt: float, horizon: int) -> NDArray[np.float64]:
    """Exponents, the patch's l1 and l2, h, the per-joint gains and ρ̂ = ρ̂₀.

    Raises:
        ParameterError: If a gain has a number of values other than 1 or n.
    """
    a2, width = scalar(params, "a2", NAME), scalar(params, "eps_s", NAME)
    l1, l2 = patch_coefficients(a2, width)
    a1, b1, b2 = (scalar(params, key, NAME) for key in ("a1", "b1", "b2"))
    scalars = {A1: a1, A2: a2, EPS_S: width, B1: b1, B2: b2, DT: dt, L1: l1, L2: l2}
    vectors = joint_vectors(params, GAINS, n, NAME)
    buf = layout(n, HEADER, scalars, [*vectors, vectors[_RHO0]], 0)[0]
    return buf


@kernel
def law(buf: NDArray[np.float64], meas: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """One step of the law; ρ̂ is advanced by one period after use.

    Args:
        buf: The packed gains and ρ̂ (advanced in place).
        meas: [ε, ε̇, q̈(t − z), u(t − z), q̈_d] (5 n).
        out: Written: [a_cmd, 0, s] (3 n).
    """
    n = int(buf[0])
    a1, a2, width, l1, l2 = buf[A1], buf[A2], buf[EPS_S], buf[L1], buf[L2]
    for i in range(n):
        k1, k2 = buf[HEADER + _K1 * n + i], buf[HEADER + _K2 * n + i]
        r = HEADER + RHO * n + i
        e, de = meas[i], meas[n + i]
        beta, dbeta = c1_patch(e, a2, width, l1, l2)
        s = de + k1 * sig(e, a1) + k2 * beta
        out[i] = (
            meas[4 * n + i]
            - k1 * a1 * power(abs(e), a1 - 1.0) * de
            - k2 * dbeta * de
            - buf[HEADER + _K3 * n + i] * sig(s, buf[B1])
            - buf[HEADER + _K4 * n + i] * sig(s, buf[B2])
            - buf[r] * sat(s / buf[HEADER + _PHI * n + i])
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
