"""Compiled logging of one row: Ψ truth from RNEA, the ABA/RNEA residual, ρ(I − M⁻¹ᾱ).

References: :meth:`tdefx_pin.plant.Plant.lumped_truth` and
:func:`tdefx_pin.arm_defaults.tde_condition` (numpy ``eigvalsh``). The Pinocchio calls (RNEA,
``computeMinverse``) are made by :mod:`._loop`; ρ is computed at every step by
:func:`._score.score` (with :func:`tde_condition`), and a logged row copies it. The symmetric
eigenvalues are computed here by cyclic Jacobi rotations (LAPACK from numba would need
scipy), which agree with LAPACK to ~1e-15 relative for these small, well-conditioned matrices.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from . import workspace as ws
from .jit import kernel
from .rk4 import uncertainty

__all__ = ["LOG_COLUMNS", "SCALAR_COLUMNS", "jacobi_eigenvalues", "log_row", "tde_condition"]

#: Column blocks of the fast loop's log, in order (vector blocks are n wide; the scalar
#: columns 1 wide). The simulator's logs are views of these blocks.
LOG_COLUMNS = (
    "t", "q", "q_ref", "dq", "dq_ref", "ddq", "ddq_meas", "u", "psi", "psi_hat", "s", "error",
    "tde_condition", "rnea_residual",
)  # fmt: skip
SCALAR_COLUMNS = ("t", "tde_condition", "rnea_residual")


@kernel
def jacobi_eigenvalues(a: NDArray[np.float64]) -> None:
    """Diagonalise the symmetric ``a`` in place: its eigenvalues end on the diagonal."""
    n = a.shape[0]
    for _ in range(100):
        off, total = 0.0, 0.0
        for p in range(n):
            total += a[p, p] * a[p, p]
            for r in range(p + 1, n):
                off += a[p, r] * a[p, r]
        if off <= 1e-32 * (total + 2.0 * off):
            return
        for p in range(n - 1):
            for r in range(p + 1, n):
                apr = a[p, r]
                if apr == 0.0:
                    continue
                theta = (a[r, r] - a[p, p]) / (2.0 * apr)
                if abs(theta) > 1e150:
                    t = 0.5 / theta
                else:
                    t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                    if theta < 0.0:
                        t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                a[p, p] -= t * apr
                a[r, r] += t * apr
                a[p, r] = 0.0
                a[r, p] = 0.0
                for k in range(n):
                    if k != p and k != r:
                        akp, akr = a[k, p], a[k, r]
                        a[k, p] = a[p, k] = c * akp - s * akr
                        a[k, r] = a[r, k] = s * akp + c * akr


@kernel
def tde_condition(minv: NDArray[np.float64], w: NDArray[np.float64], alpha: int) -> float:
    """ρ(I − ᾱ^½ M⁻¹ ᾱ^½) from the upper triangle of ``minv`` (overwritten); ᾱ at ``w[alpha:]``."""
    n = minv.shape[0]
    for i in range(n):
        for j in range(i, n):
            b = (1.0 if i == j else 0.0) - math.sqrt(w[alpha + i]) * minv[i, j] * math.sqrt(
                w[alpha + j]
            )
            minv[i, j] = b
            minv[j, i] = b
    jacobi_eigenvalues(minv)
    rho = 0.0
    for i in range(n):
        rho = max(rho, abs(minv[i, i]))
    return rho


@kernel
def log_row(
    w: NDArray[np.float64],
    log: NDArray[np.float64],
    r: int,
    k: int,
    tau_rnea: NDArray[np.float64],
) -> None:
    """Write log row ``r`` for control step ``k`` (columns: :data:`LOG_COLUMNS`).

    ``tau_rnea`` = RNEA(q, q̇, a1) with the step's true acceleration a1 at the step's start
    state; ρ(I − M⁻¹ᾱ) is the step's, left in ``w[COND]`` by ``_score.score``.
    """
    n = int(w[ws.N])
    q, v, a, u, alpha = (
        ws.at(w, ws.Q),
        ws.at(w, ws.V),
        ws.at(w, ws.A1),
        ws.at(w, ws.U),
        ws.at(w, ws.ALPHA),
    )
    q_d, dq_d = ws.ref_at(w, k, ws.REF_Q), ws.ref_at(w, k, ws.REF_DQ)
    ddq_meas, psi_hat, s, eps = (
        ws.at(w, ws.MDDQ),
        ws.at(w, ws.PSIH),
        ws.at(w, ws.S),
        ws.at(w, ws.ERR),
    )
    active = w[ws.ACTIVE] != 0.0
    log[r, 0] = k * w[ws.H]
    residual = 0.0
    for i in range(n):
        tau = tau_rnea[i] + uncertainty(w, w[q + i], w[v + i], i) if active else tau_rnea[i]
        residual = max(residual, abs(tau - w[u + i]))
        psi = -(tau - w[alpha + i] * w[a + i]) / w[alpha + i]  # −ᾱ⁻¹ [RNEA + f̃ + d̃ − ᾱ q̈]
        cols = (w[q + i], w[q_d + i], w[v + i], w[dq_d + i], w[a + i], w[ddq_meas + i],
                w[u + i], psi, w[psi_hat + i], w[s + i], w[eps + i])  # fmt: skip
        for b in range(11):  # LOG_COLUMNS[1:12]
            log[r, 1 + b * n + i] = cols[b]
    log[r, 1 + 11 * n] = w[ws.COND]
    log[r, 2 + 11 * n] = residual
