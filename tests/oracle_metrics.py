"""The metrics accumulator written plainly: the oracle of the engine's scoring kernel.

``tdefx_pin.engine.score`` adds every control step to the accumulator laid out in
``tdefx_pin.metrics`` (one float64 array). These functions do the same on the same layout in
plain Python (they were the numpy loop's scoring before the package had one engine), and
:class:`ConditionMax` keeps the every-step maximum of ρ(I − ᾱ^½M⁻¹ᾱ^½) with numpy's
``eigvalsh``; tests hold the kernel and the engine to them.
"""

from __future__ import annotations

from collections.abc import MutableSequence

import numpy as np
from numpy.typing import NDArray

from tdefx_pin.metrics import (
    A_COND,
    A_HEADER,
    A_HF_COEF,
    A_HF_FC,
    A_LAST_T,
    A_LATE,
    A_PSI_HAT,
    A_STEPS,
    A_TDE,
    A_TDE_LATE,
    A_TOLERANCE,
    A_TRANSIENT,
    R_DMAX,
    R_DMAX_LATE,
    R_DSS,
    R_DSS_LATE,
    R_EMAX,
    R_EMAX_LATE,
    R_ESS,
    R_ESS_LATE,
    R_HF1,
    R_HF2,
    R_HF3,
    R_HF4,
    R_LAST_OUT,
    R_PSS,
    R_PSS_LATE,
    R_TV_LATE,
    R_ULAST,
    R_UMAX_LATE,
    R_UMEAN,
    R_YMEAN,
    hf_cutoff,
    hf_filter_coefficients,
)  # fmt: skip


def _hf_start(acc: MutableSequence[float], n: int, dt: float) -> None:
    """Step 1: the filter's cut-off and coefficients, its state at rest at u_0 (y_0 = 0)."""
    acc[A_HF_FC] = hf_cutoff(dt)
    coef = hf_filter_coefficients(dt)
    for c in range(10):
        acc[A_HF_COEF + c] = coef[c]
    for i in range(n):
        u0 = acc[A_HEADER + R_ULAST * n + i]  # a constant u_0 in, y = 0 out (b0 + b1 + b2 = 0)
        acc[A_HEADER + R_HF1 * n + i] = -coef[0] * u0
        acc[A_HEADER + R_HF2 * n + i] = coef[2] * u0
        acc[A_HEADER + R_HF3 * n + i] = 0.0
        acc[A_HEADER + R_HF4 * n + i] = 0.0


def _hf_step(acc: MutableSequence[float], n: int, i: int, x: float) -> float:
    """Joint ``i``: advance the high-pass by one input sample ``x`` [N·m]; its output y."""
    for sec in range(2):
        c = A_HEADER + (R_HF1 + 2 * sec) * n + i  # s1; s2 is one row (n slots) further
        b0, b1, b2, a1, a2 = (acc[A_HF_COEF + 5 * sec + j] for j in range(5))
        y = b0 * x + acc[c]
        acc[c] = b1 * x - a1 * y + acc[c + n]
        acc[c + n] = b2 * x - a2 * y
        x = y
    return x


def _welford(acc: MutableSequence[float], n: int, i: int, r_mean: int, x: float, count: float
             ) -> None:  # fmt: skip
    """Welford's update of the running mean (row r_mean) and Σ(x − mean)² (the next row)."""
    j = A_HEADER + r_mean * n + i
    delta = x - acc[j]
    acc[j] += delta / count
    acc[j + n] += delta * (x - acc[j])


def score_step(
    acc: MutableSequence[float],
    k: int,
    t: float,
    err: NDArray[np.float64],
    u: NDArray[np.float64],
    psi: NDArray[np.float64],
    psi_hat: NDArray[np.float64] | None,
    cond: float | None,
) -> None:
    """Add control step ``k`` (time ``t`` [s]) to ``acc``.

    Scalar code over the layout (the numpy loop passes ``new_accumulator(...).tolist()``, which
    is several times faster than numpy calls on 2–7 joints; the compiled twin is the same code).

    Args:
        acc: From :func:`new_accumulator` (an array, or its ``tolist()``).
        k: Control step index (step 0 has no TDE sample and is left out of TDE metrics).
        t: Its time k h [s].
        err: True tracking error ε = q ⊖ q_d at t [rad].
        u: Torque applied over [t, t + h) [N·m].
        psi: Truth Ψ at t [rad/s²].
        psi_hat: The controller's Ψ̂, or None (scored as 0; TDE metrics are then nulled).
        cond: ρ(I − M⁻¹ᾱ) at q(t), or None where it cannot raise the maximum.
    """
    n = len(err)
    late = t >= acc[A_TRANSIENT]
    tol = acc[A_TOLERANCE]
    acc[A_STEPS] += 1
    acc[A_LAST_T] = t
    if cond is not None:
        acc[A_COND] = max(acc[A_COND], cond)
    if late:
        acc[A_LATE] += 1
    if psi_hat is not None:
        acc[A_PSI_HAT] += 1
    tde = k > 0
    if tde:
        acc[A_TDE] += 1
        if late:
            acc[A_TDE_LATE] += 1
    e_, u_, p_ = err.tolist(), u.tolist(), psi.tolist()
    h_ = [0.0] * n if psi_hat is None else psi_hat.tolist()
    if k == 1:
        _hf_start(acc, n, t)  # t_1 = h
    for i in range(n):
        e, ui = e_[i], u_[i]
        ae = abs(e)
        _acc_joint(acc, n, i, R_ESS, R_EMAX, e * e, ae)
        if ae > tol:
            acc[A_HEADER + R_LAST_OUT * n + i] = k
        last = A_HEADER + R_ULAST * n + i
        y = _hf_step(acc, n, i, ui) if k else 0.0
        if late:
            _acc_joint(acc, n, i, R_ESS_LATE, R_EMAX_LATE, e * e, ae)
            j = A_HEADER + R_UMAX_LATE * n + i
            acc[j] = max(acc[j], abs(ui))
            if k:
                acc[A_HEADER + R_TV_LATE * n + i] += abs(ui - acc[last])
            _welford(acc, n, i, R_UMEAN, ui, acc[A_LATE])
            _welford(acc, n, i, R_YMEAN, y, acc[A_LATE])
        acc[last] = ui
        if tde:
            d, p = p_[i] - h_[i], p_[i]
            acc[A_HEADER + R_PSS * n + i] += p * p
            _acc_joint(acc, n, i, R_DSS, R_DMAX, d * d, abs(d))
            if late:
                acc[A_HEADER + R_PSS_LATE * n + i] += p * p
                _acc_joint(acc, n, i, R_DSS_LATE, R_DMAX_LATE, d * d, abs(d))


def _acc_joint(
    acc: MutableSequence[float], n: int, i: int, r_sum: int, r_max: int, sq: float, mag: float
) -> None:
    """Joint ``i``: add ``sq`` to row ``r_sum``, raise row ``r_max`` to ``mag``."""
    acc[A_HEADER + r_sum * n + i] += sq
    j = A_HEADER + r_max * n + i
    acc[j] = max(acc[j], mag)


class ConditionMax:
    """Running maximum of ρ(I − B) over control steps, B = ᾱ^½M⁻¹ᾱ^½ (the TDE condition).

    The eigenvalues are computed only where a step could raise the maximum: by Weyl's
    inequality ρ(I − B_k) ≤ ρ(I − B_a) + ‖B_k − B_a‖_F for the last step a whose ρ was computed
    (the anchor); a step whose bound stays below the maximum (less 1e-12) is skipped. The
    maximum is therefore the every-step maximum to 1e-12 (the compiled loop does the same in
    ``tdefx_pin.engine.score``).

    Args:
        n: Joints.
    """

    def __init__(self, n: int) -> None:
        self.maximum = 0.0
        self.evaluations = 0
        self._weights = np.triu(np.full((n, n), 2.0), 1) + np.eye(n)  # upper triangle of B
        self._anchor: NDArray[np.float64] | None = None
        self._rho = 0.0

    def update(self, b: NDArray[np.float64], exact: bool = False) -> float | None:
        """Take one step's B (upper triangle read); its ρ, or None if it cannot raise the max.

        Args:
            b: ᾱ^½ M(q)⁻¹ ᾱ^½ at the step (only the upper triangle is read).
            exact: Compute ρ whatever the bound (a logged row, the first step).
        """
        if not exact and self._anchor is not None:
            d = b - self._anchor
            bound = self._rho + float(np.sqrt(np.sum(self._weights * d * d)))
            if bound + 1e-12 <= self.maximum:
                return None
        rho = float(np.max(np.abs(1.0 - np.linalg.eigvalsh(b, UPLO="U"))))
        self._anchor, self._rho = b, rho
        self.maximum = max(self.maximum, rho)
        self.evaluations += 1
        return rho
