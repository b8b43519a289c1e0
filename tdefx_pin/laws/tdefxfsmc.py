"""Compiled TDEFxFSMC law over one packed state array (the simulator's fast path).

The reference is :meth:`tdefx_pin.controllers.TDEFxFSMC.compute`; :func:`law` is the same
arithmetic, joint by joint, in the same order, so the two agree to rounding (numpy's SIMD
``pow`` and BLAS against libm and loops; see ``tests/test_fast.py``). Like ``compute``, it
sees only what a controller may see: the measurement block ``meas`` = [ε, ε̇, q̈ over the last
period, its own u(t − z), q̈_d], each n long.

Everything the law keeps (gains, ᾱ, the three SOE operators of :mod:`._soe`, scratch
vectors) lives in one float64 array laid out by :func:`pack`; one array argument is what
makes a numba call from Python cheap (each array argument costs ~0.1 µs to unbox).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from ..engine.jit import kernel
from ..engine.soe import advance
from ..engine.soe import pack as pack_operator

__all__ = ["GUARD_STEPS", "law", "pack"]

# Header slots of the packed state.
N, GUARD_STEPS = 0, 1
KAPPA1, KAPPA2, VARSIGMA1, VARSIGMA2, LAMBDA1, LAMBDA2 = 2, 3, 4, 5, 6, 7
MU1, MU2, K1, K2, KBAR1, KBAR2, FLOOR = 8, 9, 10, 11, 12, 13, 14
OP_D_GAMMA, OP_D_GAMMA_M1, OP_D_M_GAMMA = 15, 16, 17  # offsets of the packed operators
CEILING = 18  # cap on |sig^p| and |ε|^{ς2−1} (TDEFxFSMC's SIG_CEILING)
HEADER = 20  # then ᾱ (n), scratch (10 n), the three operators

_PARAM_SLOTS = {
    "kappa1": KAPPA1, "kappa2": KAPPA2, "varsigma1": VARSIGMA1, "varsigma2": VARSIGMA2,
    "lambda1": LAMBDA1, "lambda2": LAMBDA2, "mu1": MU1, "mu2": MU2, "k1": K1, "k2": K2,
    "kbar1": KBAR1, "kbar2": KBAR2, "error_floor": FLOOR,
}  # fmt: skip

# Scratch vectors, offsets in units of n after HEADER + n.
_E, _SIG_E, _D_GAMMA, _INTEGRAL_E, _SIG_S, _REACH = 0, 1, 3, 4, 6, 8


def pack(
    params: Mapping[str, float],
    alpha: NDArray[np.float64],
    operators: Sequence[tuple[NDArray[np.float64], NDArray[np.float64], float]],
    ceiling: float,
) -> NDArray[np.float64]:
    """Lay out the law's state in one array, operators at a fresh lower terminal.

    Args:
        params: The controller's parameters (at least the keys of ``_PARAM_SLOTS``).
        alpha: ᾱ per joint (n).
        operators: ``(c, d, h^-a)`` of D^γ (on n values), D^{γ−1} and D^{−γ} (on 2n).
        ceiling: Cap on |sig^p(x)| and on |ε|^{ς2−1}.
    """
    n = len(alpha)
    head = np.zeros(HEADER + 11 * n)
    head[N], head[CEILING] = n, ceiling
    for key, slot in _PARAM_SLOTS.items():
        head[slot] = float(params[key])
    head[HEADER : HEADER + n] = alpha
    parts, offset = [head], len(head)
    for slot, (c, decay, scale), m in zip(
        (OP_D_GAMMA, OP_D_GAMMA_M1, OP_D_M_GAMMA), operators, (n, 2 * n, 2 * n), strict=True
    ):
        head[slot] = offset
        parts.append(pack_operator(c, decay, scale, m))
        offset += len(parts[-1])
    return np.concatenate(parts)


@kernel
def _cap(v: float, ceiling: float) -> float:
    """``np.minimum(v, ceiling)`` (NaN stays NaN)."""
    return ceiling if v > ceiling else v


@kernel
def _sig(x: float, p: float, ceiling: float) -> float:
    """sig^p(x) = |x|^p sign(x), capped, as ``np.minimum(np.abs(x) ** p, c) * np.sign(x)``."""
    return _cap(abs(x) ** p, ceiling) * np.sign(x)


@kernel
def law(buf: NDArray[np.float64], meas: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """One step of (2.5), (2.9)–(2.11), (2.14).

    Args:
        buf: The packed state (advanced in place).
        meas: [ε, ε̇, q̈(t − z), u(t − z), q̈_d] (5 n).
        out: Written: [u, Ψ̂, S] (3 n).
    """
    n = int(buf[N])
    eps, deps, ddq, u_prev, ddq_ref = 0, n, 2 * n, 3 * n, 4 * n  # offsets in meas
    u, psi_hat, s = 0, n, 2 * n  # offsets in out
    alpha = HEADER
    o = HEADER + n  # scratch
    e, sig_e, d_gamma = o + _E * n, o + _SIG_E * n, o + _D_GAMMA * n
    integral_e, sig_s, reach = o + _INTEGRAL_E * n, o + _SIG_S * n, o + _REACH * n
    kappa1, kappa2 = buf[KAPPA1], buf[KAPPA2]
    varsigma1, varsigma2 = buf[VARSIGMA1], buf[VARSIGMA2]
    k1, k2, floor, cap = buf[K1], buf[K2], buf[FLOOR], buf[CEILING]

    for i in range(n):  # e = ε̇ + κ1 sig^ς1(ε) + κ2 sig^ς2(ε); sig_e = [sig^λ1(e), sig^λ2(e)]
        x = meas[eps + i]
        ei = meas[deps + i] + kappa1 * _sig(x, varsigma1, cap) + kappa2 * _sig(x, varsigma2, cap)
        buf[e + i] = ei
        buf[sig_e + i] = _sig(ei, buf[LAMBDA1], cap)
        buf[sig_e + n + i] = _sig(ei, buf[LAMBDA2], cap)
    advance(buf, int(buf[OP_D_GAMMA_M1]), buf, sig_e, buf, integral_e)  # D^{γ−1}[sig^λ(e)]
    advance(buf, int(buf[OP_D_GAMMA]), buf, e, buf, d_gamma)  # D^γ e
    for i in range(n):  # (2.5)
        si = buf[d_gamma + i] + k1 * buf[integral_e + i] + k2 * buf[integral_e + n + i]
        out[s + i] = si
        buf[sig_s + i] = _sig(si, buf[MU1], cap)
        buf[sig_s + n + i] = _sig(si, buf[MU2], cap)
    advance(buf, int(buf[OP_D_M_GAMMA]), buf, sig_s, buf, reach)  # D^{−γ}[sig^μ(S)]

    guarded = False
    for i in range(n):
        a = buf[alpha + i]
        ph = meas[ddq + i] - meas[u_prev + i] / a  # (2.14)
        out[psi_hat + i] = ph
        abs_eps = abs(meas[eps + i])
        guarded = guarded or abs_eps < floor
        abs_eps_g = max(abs_eps, floor)
        de = meas[deps + i]
        u_n = -a * (
            -meas[ddq_ref + i]
            + kappa1 * varsigma1 * abs_eps_g ** (varsigma1 - 1.0) * de
            + kappa2 * varsigma2 * _cap(abs_eps ** (varsigma2 - 1.0), cap) * de
            + k1 * buf[sig_e + i]
            + k2 * buf[sig_e + n + i]
        )  # (2.10)
        u_e = -a * (ph + buf[KBAR1] * buf[reach + i] + buf[KBAR2] * buf[reach + n + i])  # (2.11)
        out[u + i] = u_n + u_e  # (2.9)
    if guarded:
        buf[GUARD_STEPS] += 1.0
