"""Scoring of one control step into the metrics accumulator (its oracle: tests/oracle_metrics.py).

The loop calls :func:`score` at every control step, once RK4's first stage has given the step's
true acceleration: it adds the true ε, Ψ = q̈ − ᾱ⁻¹ u_reported (the exact truth identity; q̈
the sensors' side, θ̈ on an elastic joint with ``measure_side = motor``), Ψ̂,
the applied torque and ρ(I − ᾱ^½M⁻¹ᾱ^½) to the accumulator whose layout
:mod:`tdefx_pin.metrics` defines, and leaves ρ in the workspace for a logged row. The chattering
metric runs the torque of every step through a 4th-order Butterworth high-pass at f_c
(:func:`tdefx_pin.metrics.hf_filter_coefficients`, set at step 1 from h, the filter at rest at
u_0) and keeps Welford's running variance of u and of the filter's output after the transient.

Only the maximum of ρ over the run is a metric, and the eigenvalues (cyclic Jacobi, a few µs on
7 joints) are most of a step's scoring cost; so they are computed only where the step could
raise the maximum. With B = ᾱ^½M⁻¹ᾱ^½ and ρ(I − B) = max(1 − λ_min(B), λ_max(B) − 1), Weyl's
inequality gives |λ_i(B_k) − λ_i(B_a)| ≤ ‖B_k − B_a‖₂ ≤ ‖B_k − B_a‖_F, hence
ρ_k ≤ ρ_a + ‖B_k − B_a‖_F for the last step a whose ρ was computed (the anchor). A step whose
bound stays below the running maximum (less 1e-12) cannot change it and skips the eigenvalues;
every other step, step 0 and every logged row compute ρ exactly and become the anchor. The
maximum is therefore the every-step maximum (to 1e-12), at about the cost of M⁻¹ alone.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .. import metrics as m
from . import workspace as ws
from .friction import decide
from .jit import WITH, kernel
from .rk4 import stage
from .scalar import raise_to
from .truth import psi_acceleration, tde_condition

__all__ = ["accumulator", "score", "stage1_and_score"]


@kernel
def _hf_start(acc: NDArray[np.float64], n: int, h: float) -> None:
    """:func:`tdefx_pin.metrics._hf_start`: f_c, the Butterworth sections, state at rest at u_0."""
    fc, share = m.HF_CUTOFF_HZ, m.HF_NYQUIST_SHARE * 0.5 / h
    if share < fc:  # min(HF_CUTOFF_HZ, share): metrics' cut-off, Python's rule
        fc = share
    acc[m.A_HF_FC] = fc
    k = math.tan(math.pi * fc * h)
    for j in range(m.HF_ORDER // 2):
        inv_q = 2.0 * math.cos(math.pi * (2 * j + 1) / (2 * m.HF_ORDER))
        norm = 1.0 / (1.0 + k * inv_q + k * k)
        c = m.A_HF_COEF + 5 * j
        acc[c], acc[c + 1], acc[c + 2] = norm, -2.0 * norm, norm
        acc[c + 3] = 2.0 * (k * k - 1.0) * norm
        acc[c + 4] = (1.0 - k * inv_q + k * k) * norm
    for i in range(n):
        u0 = acc[m.A_HEADER + m.R_ULAST * n + i]
        acc[m.A_HEADER + m.R_HF1 * n + i] = -acc[m.A_HF_COEF] * u0
        acc[m.A_HEADER + m.R_HF2 * n + i] = acc[m.A_HF_COEF + 2] * u0
        acc[m.A_HEADER + m.R_HF3 * n + i] = 0.0
        acc[m.A_HEADER + m.R_HF4 * n + i] = 0.0


@kernel
def _hf_step(acc: NDArray[np.float64], n: int, i: int, x: float) -> float:
    """Joint ``i``: one sample through the two biquads (transposed direct form II); y."""
    for sec in range(2):
        c = m.A_HEADER + (m.R_HF1 + 2 * sec) * n + i
        q = m.A_HF_COEF + 5 * sec
        y = acc[q] * x + acc[c]
        acc[c] = acc[q + 1] * x - acc[q + 3] * y + acc[c + n]
        acc[c + n] = acc[q + 2] * x - acc[q + 4] * y
        x = y
    return x


@kernel
def _welford(acc: NDArray[np.float64], n: int, r: int, i: int, x: float, count: float) -> None:
    j = m.A_HEADER + r * n + i
    delta = x - acc[j]
    acc[j] += delta / count
    acc[j + n] += delta * (x - acc[j])


def accumulator(n: int, transient: float, settling_tolerance: float) -> NDArray[np.float64]:
    """:func:`tdefx_pin.metrics.new_accumulator` plus :func:`score`'s memory at its end.

    The memory: ρ at the anchor, then B at the anchor (n × n), then the number of exact
    ρ evaluations (see the module docstring).
    """
    base = m.new_accumulator(n, transient, settling_tolerance)
    return np.concatenate([base, np.zeros(2 + n * n)])


@kernel
def _condition(
    w: NDArray[np.float64], acc: NDArray[np.float64], k: int, minv: NDArray[np.float64]
) -> None:
    """ρ(I − ᾱ^½M⁻¹ᾱ^½) into ``w[COND]`` and the running max, or skipped where it cannot matter."""
    n = int(w[ws.N])
    alpha = ws.at(w, ws.ALPHA_B)  # ᾱ B(t): the loop gain of TDE under a fault
    anchor = m.A_HEADER + m.A_ROWS * n  # ρ_a, then B_a (n × n), then the evaluation count
    exact = k == 0 or k % int(w[ws.EVERY]) == 0
    if not exact:
        dist = 0.0
        for i in range(n):
            root_i = math.sqrt(w[alpha + i])
            for j in range(i, n):
                b = root_i * minv[i, j] * math.sqrt(w[alpha + j])
                d = b - acc[anchor + 1 + i * n + j]
                dist += d * d if i == j else 2.0 * d * d
        exact = acc[anchor] + math.sqrt(dist) + 1e-12 > acc[m.A_COND]
    if not exact:
        return
    for i in range(n):
        root_i = math.sqrt(w[alpha + i])
        for j in range(i, n):
            acc[anchor + 1 + i * n + j] = root_i * minv[i, j] * math.sqrt(w[alpha + j])
    cond = tde_condition(minv, w, alpha)
    w[ws.COND] = cond
    acc[anchor] = cond
    acc[anchor + 1 + n * n] += 1.0
    if cond > acc[m.A_COND]:  # the largest ρ so far
        acc[m.A_COND] = cond


@kernel
def score(
    w: NDArray[np.float64],
    acc: NDArray[np.float64],
    k: int,
    minv: NDArray[np.float64],
    with_elastic: bool | None = WITH,
) -> None:
    """Add control step ``k`` to ``acc``; ``minv`` = M(q_k)⁻¹ (upper triangle; overwritten).

    Ψ = a − ᾱ⁻¹ u_reported with a the acceleration the law's sensors read
    (:func:`tdefx_pin.engine.truth.psi_acceleration`: θ̈ on a motor-sensed elastic joint).
    """
    n = int(w[ws.N])
    if w[ws.COND_ON] != 0.0:  # laws without TDE have no condition
        _condition(w, acc, k, minv)
    t = k * w[ws.H]
    late = t >= acc[m.A_TRANSIENT]
    tol = acc[m.A_TOLERANCE]
    acc[m.A_STEPS] += 1.0
    acc[m.A_LAST_T] = t
    estimate = w[ws.PSI_ON] != 0.0  # the law gave Ψ̂ this step (a Python law may skip some)
    if estimate:
        acc[m.A_PSI_HAT] += 1.0
    if late:
        acc[m.A_LATE] += 1.0
    tde = k > 0 and estimate  # step 0 has no TDE sample
    if tde:
        acc[m.A_TDE] += 1.0
        if late:
            acc[m.A_TDE_LATE] += 1.0
    err, u, urep = ws.at(w, ws.ETRUE), ws.at(w, ws.UAPP), ws.at(w, ws.UREP)
    psih, alpha = ws.at(w, ws.PSIH), ws.at(w, ws.ALPHA)
    if k == 1:
        _hf_start(acc, n, w[ws.H])
    # the accumulator's rows (tdefx_pin.metrics), looked up once for all joints
    r0 = m.A_HEADER
    ess, emax, last_out = r0 + m.R_ESS * n, r0 + m.R_EMAX * n, r0 + m.R_LAST_OUT * n
    ulast = r0 + m.R_ULAST * n
    ess_late, emax_late = r0 + m.R_ESS_LATE * n, r0 + m.R_EMAX_LATE * n
    umax_late, tv_late = r0 + m.R_UMAX_LATE * n, r0 + m.R_TV_LATE * n
    dss, pss, dmax = r0 + m.R_DSS * n, r0 + m.R_PSS * n, r0 + m.R_DMAX * n
    dss_late, pss_late = r0 + m.R_DSS_LATE * n, r0 + m.R_PSS_LATE * n
    dmax_late = r0 + m.R_DMAX_LATE * n
    vmax, v = r0 + m.R_VMAX * n, ws.at(w, ws.V)
    for i in range(n):
        raise_to(acc, vmax + i, abs(w[v + i]))
        e = w[err + i]
        e2, ae = e * e, abs(e)
        acc[ess + i] += e2
        raise_to(acc, emax + i, ae)
        if ae > tol:
            acc[last_out + i] = k
        ui = w[u + i]
        y = _hf_step(acc, n, i, ui) if k > 0 else 0.0
        if late:
            acc[ess_late + i] += e2
            raise_to(acc, emax_late + i, ae)
            raise_to(acc, umax_late + i, abs(ui))
            if k > 0:
                acc[tv_late + i] += abs(ui - acc[ulast + i])
            _welford(acc, n, m.R_UMEAN, i, ui, acc[m.A_LATE])
            _welford(acc, n, m.R_YMEAN, i, y, acc[m.A_LATE])
        acc[ulast + i] = ui
        if not tde:
            continue
        # Ψ = q̈ − ᾱ⁻¹ u_reported (theory §4), q̈ on the sensors' side (θ̈: motor-sensed)
        psi = psi_acceleration(w, i, with_elastic) - w[urep + i] / w[alpha + i]
        d = psi - w[psih + i]
        d2, p2, ad = d * d, psi * psi, abs(d)
        acc[dss + i] += d2
        acc[pss + i] += p2
        raise_to(acc, dmax + i, ad)
        if late:
            acc[dss_late + i] += d2
            acc[pss_late + i] += p2
            raise_to(acc, dmax_late + i, ad)


@kernel
def stage1_and_score(
    w: NDArray[np.float64],
    a: NDArray[np.float64],
    acc: NDArray[np.float64],
    k: int,
    minv: NDArray[np.float64],
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
) -> None:
    """``_rk4.stage1`` then :func:`score`, in one call from Python (a call costs ~0.2 µs).

    With joint friction, ``friction.decide`` first turns ABA's ``a`` into the stage-1
    acceleration with the stuck joints held (``minv``: M⁻¹ at q, which ``score`` overwrites).
    ``with_friction``, ``with_elastic``: the path arguments of :mod:`.rk4`.
    """
    f0 = int(w[ws.FRICTION])
    if with_friction is not None and f0 != 0:
        decide(w[f0:], minv, a)
    stage(w, a, np.int64(1), with_friction, with_elastic)
    score(w, acc, k, minv, with_elastic)
