"""Compiled logging of one row: Ψ truth from RNEA, the ABA/RNEA residual, ρ(I − M⁻¹ᾱ).

Ψ is the quantity the law estimates, on the sensors' side: the link's (by RNEA) unless an
elastic joint's sensors read its motor (``measure_side = motor``: by the motor equation,
:func:`psi_acceleration`).

Oracles: ``tests/oracle_loop.py`` (the literal Ψ truth) and
:func:`tdefx_pin.arm_defaults.tde_condition` (numpy ``eigvalsh``). The Pinocchio calls (RNEA,
``computeMinverse``) are made by :mod:`.runner`; ρ is computed by :func:`.score.score` (with
:func:`tde_condition`) where a step could raise the run's maximum and always on a logged row,
which copies it. The symmetric
eigenvalues are computed here by cyclic Jacobi rotations (LAPACK from numba would need
scipy), which agree with LAPACK to ~1e-15 relative for these small, well-conditioned matrices.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .._mass import symmetric, tde_condition_of
from . import workspace as ws
from .drive import elastic
from .friction import logged_torque
from .jit import WITH, kernel
from .rk4 import uncertainty

__all__ = [
    "ELASTIC_COLUMNS",
    "LOG_COLUMNS",
    "jacobi_eigenvalues",
    "log_row",
    "log_width",
    "motor_sensed",
    "psi_acceleration",
    "tde_condition",
]

#: The logged arrays, in column order, with their width: "q" = nq, "n" = nv, "1" = scalar.
LOG_COLUMNS: tuple[tuple[str, str], ...] = (
    ("t", "1"), ("q", "q"), ("q_ref", "q"), ("dq", "n"), ("dq_ref", "n"), ("ddq", "n"),
    ("ddq_meas", "n"), ("u", "n"), ("psi", "n"), ("psi_hat", "n"), ("s", "n"), ("error", "n"),
    ("tde_condition", "1"), ("rnea_residual", "1"), ("u_cmd", "n"), ("u_reported", "n"),
    ("q_meas", "q"), ("dq_meas", "n"), ("tau_friction", "n"),
    ("q_motor", "n"), ("dq_motor", "n"), ("tau_spring", "n"),
)  # fmt: skip
#: The columns only a run with elastic joints fills (the others drop them: engine/runner.py).
ELASTIC_COLUMNS = ("q_motor", "dq_motor", "tau_spring")


def log_width(n: int, nq: int, elastic: bool = False) -> int:
    """Values per log row (the motor columns, last, only with elastic joints)."""
    return sum({"1": 1, "n": n, "q": nq}[w] for key, w in LOG_COLUMNS
               if elastic or key not in ELASTIC_COLUMNS)  # fmt: skip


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


def _tde_condition_vectorised(
    minv: NDArray[np.float64], w: NDArray[np.float64], alpha: int
) -> float:
    """:func:`tde_condition` with LAPACK's ``eigvalsh``: its body where kernels run as Python.

    The same ρ of the same symmetric matrix (Jacobi and LAPACK agree to ~1e-15 relative), by
    the one numpy form :func:`tdefx_pin._mass.tde_condition_of`; cyclic Jacobi rotations
    written as Python loops would cost more than the rest of a step.
    """
    n = minv.shape[0]
    alphas = np.asarray(w[alpha : alpha + n])  # the loop may pass a memoryview
    return tde_condition_of(symmetric(np.asarray(minv)), alphas)


@kernel(plain=_tde_condition_vectorised)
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
        x = abs(minv[i, i])
        rho = x if x > rho else rho  # max(rho, x)
    return rho


@kernel
def motor_sensed(w: NDArray[np.float64], i: int, with_elastic: bool | None = WITH) -> bool:
    """True if joint ``i``'s sensors read its motor: an elastic joint, ``measure_side = motor``."""
    e0 = int(w[ws.ELASTIC])
    if with_elastic is not None and e0 != 0:
        n = int(w[ws.N])
        return w[e0 + elastic.MOTOR_SIDE] != 0.0 and w[e0 + elastic.row(n, elastic.ON) + i] != 0.0
    return False


@kernel
def psi_acceleration(w: NDArray[np.float64], i: int, with_elastic: bool | None = WITH) -> float:
    """Joint ``i``'s acceleration [rad/s², m/s²] in the Ψ the law estimates, at the step's start.

    The sensors' side (theory §2, elastic joints): θ̈_i = (u_applied − τ_s)/B (``MA1``) where
    :func:`motor_sensed`, else the link's q̈_i (``A1``): the one rule of which side's
    acceleration the scored Ψ = a − ᾱ⁻¹ u_reported uses (:func:`tdefx_pin.engine.score.score`).
    The logged ``psi`` (:func:`log_row`) is the same truth on the same side written by the
    equations of motion (RNEA on the link; :func:`_motor_psi` on a motor-sensed joint), equal
    to it up to rounding, an independent check of it.
    """
    if with_elastic is not None and motor_sensed(w, i, with_elastic):  # pruned without
        n = int(w[ws.N])
        return w[int(w[ws.ELASTIC]) + elastic.row(n, elastic.MA1) + i]
    return w[ws.at(w, ws.A1) + i]


@kernel
def _motor_psi(w: NDArray[np.float64], e0: int, i: int) -> float:
    """Ψ_i [rad/s²] of a motor-sensed elastic joint, by the motor equation B θ̈ + τ_s = u_applied.

    −ᾱ⁻¹ [B θ̈ + τ_s + (u_reported − u_applied) − ᾱ θ̈], θ̈ and τ_s at the step's start: by
    that equation the identity θ̈ − ᾱ⁻¹ u_reported, the scored Ψ with
    :func:`psi_acceleration`'s θ̈, equal to it up to rounding (not bit for bit: the log
    writes the lumped form, as RNEA's on the link side).
    """
    n = int(w[ws.N])
    alpha = w[ws.at(w, ws.ALPHA) + i]
    acc = w[e0 + elastic.row(n, elastic.MA1) + i]
    lumped = (w[e0 + elastic.row(n, elastic.B) + i] * acc + w[e0 + elastic.row(n, elastic.TS1) + i]
              + w[ws.at(w, ws.UREP) + i] - w[ws.at(w, ws.UAPP) + i])  # fmt: skip
    return -(lumped - alpha * acc) / alpha


@kernel
def _config_entries(w: NDArray[np.float64], log: NDArray[np.float64], r: int, col: int,
                    theta: int) -> None:  # fmt: skip
    """Write the configuration of joint coordinates ``w[theta:]`` at ``log[r, col:]``."""
    n = int(w[ws.N])
    kind, jq = ws.at(w, ws.JKIND), ws.at(w, ws.JQ)
    for i in range(n):
        j = col + int(w[jq + i])
        if w[kind + i] == ws.LINE:
            log[r, j] = w[theta + i]
        else:
            log[r, j] = math.cos(w[theta + i])
            log[r, j + 1] = math.sin(w[theta + i])


@kernel
def log_row(
    w: NDArray[np.float64],
    log: NDArray[np.float64],
    r: int,
    k: int,
    tau_rnea: NDArray[np.float64],
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
) -> None:
    """Write log row ``r`` for control step ``k`` (columns: :data:`LOG_COLUMNS`).

    ``tau_rnea`` = RNEA(q, q̇, a1) of the model in force, with the step's true acceleration a1
    at the step's start state. The truth
    Ψ = −ᾱ⁻¹ [RNEA + f̃ + d̃ + τ_f + (u_reported − u_applied) − ᾱ q̈] (an actuator fault's lost
    torque is part of the lumped term, theory §4; τ_f the joint friction of the step's start,
    logged as ``tau_friction``) and the residual max |RNEA + f̃ + d̃ + τ_f − u_applied|;
    ρ(I − M⁻¹ᾱ) is the step's, left in ``w[COND]`` by :func:`tdefx_pin.engine.score.score`.
    On a joint whose sensors read the motor (:func:`motor_sensed`) the logged Ψ is the one the
    law estimates, θ̈ − ᾱ⁻¹ u_reported, by the motor equation (:func:`_motor_psi`); the residual
    stays the link's RNEA check.
    ``with_friction``, ``with_elastic``: the path arguments of :mod:`.rk4`.
    """
    n, nq = int(w[ws.N]), int(w[ws.NQ])
    q, v, a, alpha = ws.qat(w, ws.Q), ws.at(w, ws.V), ws.at(w, ws.A1), ws.at(w, ws.ALPHA)
    u, urep, ucmd = ws.at(w, ws.UAPP), ws.at(w, ws.UREP), ws.at(w, ws.U)
    theta_d = ws.ref_at(w, k, ws.REF_THETA)
    active, f0 = w[ws.ACTIVE] != 0.0, int(w[ws.FRICTION])
    log[r, 0] = k * w[ws.H]
    for j in range(nq):
        log[r, 1 + j] = w[q + j]
        log[r, 1 + 2 * nq + 11 * n + 2 + j] = w[ws.qat(w, ws.QMEAS) + j]
    _config_entries(w, log, r, 1 + nq, theta_d)
    base = 1 + 2 * nq  # dq .. error (9 vectors), 2 scalars, u_cmd, u_reported, q_meas, dq_meas,
    # tau_friction
    residual, unc = 0.0, ws.at(w, ws.UNC)
    if active:
        uncertainty(w, q, v, unc)
    e0 = int(w[ws.ELASTIC])
    link = u  # the link's input torque
    if with_elastic is not None and e0 != 0:
        link = e0 + elastic.row(n, elastic.TS1)
    for i in range(n):
        tau = tau_rnea[i]
        if active:
            tau += w[unc + i]
        tau_f = 0.0
        if with_friction is not None and f0 != 0:
            tau_f = logged_torque(w[f0:], i)
        tau += tau_f
        gap = abs(tau - w[link + i])
        residual = gap if gap > residual else residual  # max(residual, gap)
        lumped = tau + (w[urep + i] - w[link + i])
        psi = -(lumped - w[alpha + i] * w[a + i]) / w[alpha + i]
        if with_elastic is not None and motor_sensed(w, i, with_elastic):  # the motor's Ψ
            psi = _motor_psi(w, e0, i)
        cols = (w[v + i], w[ws.ref_at(w, k, ws.REF_DQ) + i], w[a + i], w[ws.at(w, ws.MDDQ) + i],
                w[u + i], psi, w[ws.at(w, ws.PSIH) + i], w[ws.at(w, ws.S) + i],
                w[ws.at(w, ws.ETRUE) + i])  # fmt: skip
        for b in range(9):
            log[r, base + b * n + i] = cols[b]
        log[r, base + 9 * n + 2 + i] = w[ucmd + i]
        log[r, base + 10 * n + 2 + i] = w[urep + i]
        log[r, base + 11 * n + 2 + nq + i] = w[ws.at(w, ws.DQ_MEAS) + i]
        log[r, base + 12 * n + 2 + nq + i] = tau_f
    log[r, base + 9 * n] = w[ws.COND]
    log[r, base + 9 * n + 1] = residual
    if with_elastic is not None and e0 != 0:
        _motor_columns(w, log, r, base + 13 * n + 2 + nq, e0)


@kernel
def _motor_columns(w: NDArray[np.float64], log: NDArray[np.float64], r: int, col: int,
                   e0: int) -> None:  # fmt: skip
    """``q_motor``, ``dq_motor``, ``tau_spring`` (τ_s at the step's start) from ``log[r, col:]``."""
    n = int(w[ws.N])
    th, dth = e0 + elastic.row(n, elastic.TH), e0 + elastic.row(n, elastic.DTH)
    ts = e0 + elastic.row(n, elastic.TS1)
    for i in range(n):
        log[r, col + i] = w[th + i]
        log[r, col + n + i] = w[dth + i]
        log[r, col + 2 * n + i] = w[ts + i]
