"""TDEFxFSMC law kernel: the paper's (2.5), (2.9)–(2.11), (2.14), written once.

The equations are in :class:`tdefx_pin.controllers.TDEFxFSMC`'s docstring (theory §3). The
kernel sees only what a controller may see: the measurement block ``meas`` = [ε, ε̇, q̈ over
the last period, its own u(t − z), q̈_d], each n long.

Everything the law keeps (gains, ᾱ, the three fractional operators D^γ, D^{γ−1}, D^{−γ},
scratch vectors) lives in one float64 array laid out by :func:`pack`; one array argument is
what makes a numba call from Python cheap (each array argument costs ~0.1 µs to unbox).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..engine.jit import kernel
from ..parameters import Value
from . import TORQUE
from ._math import (
    CEILING,
    cap,
    joint_vectors,
    layout,
    operator_step,
    pack_operator,
    power,
    power_less_one,
    power_pair,
    scalar,
    sig_pair,
    sign,
    tde_estimate,
)

__all__ = ["GUARD_STEPS", "KIND", "PROVIDES_PSI_HAT", "PROVIDES_S", "diagnostics", "law", "pack"]

NAME = "tdefxfsmc"
KIND = TORQUE
PROVIDES_PSI_HAT = True
PROVIDES_S = True

# Header slots of the packed state.
N, GUARD_STEPS = 0, 1
KAPPA1, KAPPA2, VARSIGMA1, VARSIGMA2, LAMBDA1, LAMBDA2 = 2, 3, 4, 5, 6, 7
MU1, MU2, K1, K2, KBAR1, KBAR2, FLOOR = 8, 9, 10, 11, 12, 13, 14
OP_D_GAMMA, OP_D_GAMMA_M1, OP_D_M_GAMMA = 15, 16, 17  # offsets of the packed operators
HEADER = 20  # then ᾱ (n), scratch (_SCRATCH n), the three operators

_PARAM_SLOTS = {
    "kappa1": KAPPA1, "kappa2": KAPPA2, "varsigma1": VARSIGMA1, "varsigma2": VARSIGMA2,
    "lambda1": LAMBDA1, "lambda2": LAMBDA2, "mu1": MU1, "mu2": MU2, "k1": K1, "k2": K2,
    "kbar1": KBAR1, "kbar2": KBAR2, "error_floor": FLOOR,
}  # fmt: skip

# Scratch vectors, offsets in units of n after HEADER + n.
_E, _SIG_E, _D_GAMMA, _INTEGRAL_E, _SIG_S, _REACH, _SLOPE = 0, 1, 3, 4, 6, 8, 10
_SCRATCH = 12


def pack(
    params: Mapping[str, Value], n: int, dt: float, horizon: int, method: str = "soe"
) -> NDArray[np.float64]:
    """Gains, ᾱ and three fresh operators (lower terminal at the first step) in one array.

    Args:
        params: The controller's parameters (the keys of ``_PARAM_SLOTS``, ``alpha``, ``gamma``).
        n: Joints.
        dt: Control period h [s].
        horizon: Steps of the run (the operators are accurate over it).
        method: ``"soe"`` operators (default) or ``"exact"`` full-memory GL sums.

    Raises:
        ParameterError: If ``alpha`` has a number of values other than 1 or n.
    """
    g = scalar(params, "gamma", NAME)
    ops = [pack_operator(g, dt, n, horizon, method),  # D^γ e
           pack_operator(g - 1.0, dt, 2 * n, horizon, method),  # D^{γ−1}[sig^λ(e)]
           pack_operator(-g, dt, 2 * n, horizon, method)]  # D^{−γ}[sig^μ(S)]  # fmt: skip
    scalars = {slot: scalar(params, key, NAME) for key, slot in _PARAM_SLOTS.items()}
    alpha = joint_vectors(params, ["alpha"], n, NAME)
    buf, offsets = layout(n, HEADER, scalars, alpha, _SCRATCH, ops)
    buf[OP_D_GAMMA], buf[OP_D_GAMMA_M1], buf[OP_D_M_GAMMA] = offsets
    return buf


@kernel
def law(buf: NDArray[np.float64], meas: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """One step of (2.5), (2.9)–(2.11), (2.14).

    Args:
        buf: The packed state (advanced in place).
        meas: [ε, ε̇, q̈(t − z), u(t − z), q̈_d] (5 n).
        out: Written: [u, Ψ̂, S] (3 n).
    """
    n = int(buf[N])
    eps, deps, ddq_ref = 0, n, 4 * n  # offsets in meas (q̈(t − z), u(t − z): tde_estimate)
    u, psi_hat, s = 0, n, 2 * n  # offsets in out
    alpha = HEADER
    o = HEADER + n  # scratch
    e, sig_e, d_gamma = o + _E * n, o + _SIG_E * n, o + _D_GAMMA * n
    integral_e, sig_s, reach = o + _INTEGRAL_E * n, o + _SIG_S * n, o + _REACH * n
    slope = o + _SLOPE * n  # |ε|_g^(ς1−1), min(|ε|^(ς2−1), CEILING): ε's slopes in (2.10)
    kappa1, kappa2 = buf[KAPPA1], buf[KAPPA2]
    varsigma1, varsigma2 = buf[VARSIGMA1], buf[VARSIGMA2]
    k1, k2, floor = buf[K1], buf[K2], buf[FLOOR]

    guarded = False
    for i in range(n):  # e = ε̇ + κ1 sig^ς1(ε) + κ2 sig^ς2(ε); sig_e = [sig^λ1(e), sig^λ2(e)]
        x = meas[eps + i]
        ax = abs(x)
        m1, m2 = power_pair(ax, varsigma1, varsigma2)  # |ε|^ς1, |ε|^ς2
        sgn = sign(x)
        ei = meas[deps + i] + kappa1 * (m1 * sgn) + kappa2 * (m2 * sgn)
        buf[e + i] = ei
        buf[sig_e + i], buf[sig_e + n + i] = sig_pair(ei, buf[LAMBDA1], buf[LAMBDA2])
        guarded = guarded or ax < floor  # |ε| below the floor: ς1's slope at the floor
        if ax >= floor:
            buf[slope + i] = power_less_one(ax, m1, varsigma1)
        else:
            buf[slope + i] = power(floor if floor > ax else ax, varsigma1 - 1.0)  # max(ax, floor)
        buf[slope + n + i] = cap(power_less_one(ax, m2, varsigma2), CEILING)
    operator_step(buf, int(buf[OP_D_GAMMA_M1]), buf, sig_e, buf, integral_e)  # D^{γ−1}[sig^λ(e)]
    operator_step(buf, int(buf[OP_D_GAMMA]), buf, e, buf, d_gamma)  # D^γ e
    for i in range(n):  # (2.5)
        si = buf[d_gamma + i] + k1 * buf[integral_e + i] + k2 * buf[integral_e + n + i]
        out[s + i] = si
        buf[sig_s + i], buf[sig_s + n + i] = sig_pair(si, buf[MU1], buf[MU2])
    operator_step(buf, int(buf[OP_D_M_GAMMA]), buf, sig_s, buf, reach)  # D^{−γ}[sig^μ(S)]

    for i in range(n):
        a = buf[alpha + i]
        ph = tde_estimate(meas, n, i, a)  # (2.14)
        out[psi_hat + i] = ph
        de = meas[deps + i]
        u_n = -a * (
            -meas[ddq_ref + i]
            + kappa1 * varsigma1 * buf[slope + i] * de
            + kappa2 * varsigma2 * buf[slope + n + i] * de
            + k1 * buf[sig_e + i]
            + k2 * buf[sig_e + n + i]
        )  # (2.10)
        u_e = -a * (ph + buf[KBAR1] * buf[reach + i] + buf[KBAR2] * buf[reach + n + i])  # (2.11)
        out[u + i] = u_n + u_e  # (2.9)
    if guarded:
        buf[GUARD_STEPS] += 1.0


def diagnostics(buf: NDArray[np.float64]) -> dict[str, Any]:
    """``guard_activations``: steps in which the |ε| floor acted on at least one joint."""
    return {"guard_activations": int(buf[GUARD_STEPS])}
