"""Compiled scoring of one control step: the twin of :func:`tdefx_pin.metrics.score_step`.

The fast loop calls :func:`score` at every control step, once RK4's first stage has given the
step's true acceleration: it adds ε, Ψ = q̈ − ᾱ⁻¹u (the exact truth identity; ideal drives, so
the known torque is the applied one), Ψ̂ and ρ(I − ᾱ^½M⁻¹ᾱ^½) to the accumulator whose layout
:mod:`tdefx_pin.metrics` defines, and leaves ρ in the workspace for a logged row.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .. import metrics as m
from . import _workspace as ws
from ._truth import tde_condition

__all__ = ["score"]


@njit(cache=True, inline="always")
def _add(acc: NDArray[np.float64], n: int, r: int, i: int, x: float) -> None:
    acc[m.A_HEADER + r * n + i] += x


@njit(cache=True, inline="always")
def _peak(acc: NDArray[np.float64], n: int, r: int, i: int, x: float) -> None:
    j = m.A_HEADER + r * n + i
    acc[j] = max(acc[j], x)


@njit(cache=True)
def score(
    w: NDArray[np.float64], acc: NDArray[np.float64], k: int, minv: NDArray[np.float64]
) -> None:
    """Add control step ``k`` to ``acc``; ``minv`` = M(q_k)⁻¹ (upper triangle; overwritten)."""
    n = int(w[ws.N])
    cond = tde_condition(minv, w, ws.at(w, ws.ALPHA))
    w[ws.COND] = cond
    t = k * w[ws.H]
    late = t >= acc[m.A_TRANSIENT]
    tol = acc[m.A_TOLERANCE]
    acc[m.A_STEPS] += 1.0
    acc[m.A_LAST_T] = t
    acc[m.A_COND] = max(acc[m.A_COND], cond)
    acc[m.A_PSI_HAT] += 1.0
    if late:
        acc[m.A_LATE] += 1.0
    if k > 0:
        acc[m.A_TDE] += 1.0
        if late:
            acc[m.A_TDE_LATE] += 1.0
    err, a1, u = ws.at(w, ws.ERR), ws.at(w, ws.A1), ws.at(w, ws.U)
    psih, alpha = ws.at(w, ws.PSIH), ws.at(w, ws.ALPHA)
    for i in range(n):
        e = w[err + i]
        e2, ae = e * e, abs(e)
        _add(acc, n, m.R_ESS, i, e2)
        _peak(acc, n, m.R_EMAX, i, ae)
        if ae > tol:
            acc[m.A_HEADER + m.R_LAST_OUT * n + i] = k
        if late:
            _add(acc, n, m.R_ESS_LATE, i, e2)
            _peak(acc, n, m.R_EMAX_LATE, i, ae)
        if k == 0:
            continue
        psi = w[a1 + i] - w[u + i] / w[alpha + i]
        d = psi - w[psih + i]
        d2, p2, ad = d * d, psi * psi, abs(d)
        _add(acc, n, m.R_DSS, i, d2)
        _add(acc, n, m.R_PSS, i, p2)
        _peak(acc, n, m.R_DMAX, i, ad)
        if late:
            _add(acc, n, m.R_DSS_LATE, i, d2)
            _add(acc, n, m.R_PSS_LATE, i, p2)
            _peak(acc, n, m.R_DMAX_LATE, i, ad)
