"""The metrics accumulator written plainly: the oracle of the engine's scoring kernel.

``tdefx_pin.engine.score`` adds every control step to the accumulator laid out in
``tdefx_pin.metrics`` (one float64 array). These functions do the same on the same layout in
plain Python (they were the numpy loop's scoring before the package had one engine), and
:class:`ConditionMax` keeps the every-step maximum of ρ(I − ᾱ^½M⁻¹ᾱ^½) with numpy's
``eigvalsh``; tests hold the kernel and the engine to them. :func:`logged_metrics` is the
metrics' definition on logged rows (whole-window numpy), the reference of the accumulated
metrics.
"""

from __future__ import annotations

from collections.abc import Mapping, MutableSequence
from typing import Any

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
    R_VMAX,
    R_YMEAN,
    hf_cutoff,
    hf_filter_coefficients,
    settling_time,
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
    *,
    dq: NDArray[np.float64],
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
        psi_hat: The controller's Ψ̂, or None: the step has no estimate and is left out of the
            TDE metrics.
        cond: ρ(I − M⁻¹ᾱ) at q(t), or None where it cannot raise the maximum.
        dq: The plant's true velocity q̇ at t, the step's start [rad/s]: max|q̇| per joint
            (row ``R_VMAX``) is what the forcing-phase check reads
            (:func:`forcing_phase_of`).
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
    tde = k > 0 and psi_hat is not None
    if tde:
        acc[A_TDE] += 1
        if late:
            acc[A_TDE_LATE] += 1
    e_, u_, p_, v_ = err.tolist(), u.tolist(), psi.tolist(), dq.tolist()
    h_ = [0.0] * n if psi_hat is None else psi_hat.tolist()
    if k == 1:
        _hf_start(acc, n, t)  # t_1 = h
    for i in range(n):
        j = A_HEADER + R_VMAX * n + i
        acc[j] = max(acc[j], abs(v_[i]))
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


def forcing_phase_of(acc: MutableSequence[float], n: int, freq: NDArray[np.float64],
                     amp: NDArray[np.float64], h_rk: float) -> float:  # fmt: skip
    """The forcing-phase check's number, written plainly: max_j |w_j|·max|q̇_j|·h_rk [rad].

    Over the joints with a position-periodic forcing a_j sin(w_j θ_j) (a_j ≠ 0), max|q̇_j| from
    the accumulator's row ``R_VMAX`` [rad/s]; 0 when no joint is forced. ``h_rk`` = dt / substeps
    [s]. A run is ``untrusted`` above :data:`tdefx_pin.integrity.FORCING_PHASE_LIMIT`.
    """
    phase = 0.0
    for i in range(n):
        if amp[i] != 0.0:
            phase = max(phase, abs(float(freq[i])) * acc[A_HEADER + R_VMAX * n + i] * h_rk)
    return phase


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


def _rms(x: NDArray[np.float64]) -> NDArray[np.float64]:
    if x.shape[0] == 0:
        return np.full(x.shape[1], np.nan)
    return np.sqrt(np.mean(x**2, axis=0))


def _condition_max(cond: NDArray[np.float64] | None, rows: int) -> float | None:
    """The max of the logged ρ(I − M⁻¹ᾱ); None without rows or without the column (no TDE)."""
    if cond is None or not rows or np.all(np.isnan(cond)):
        return None
    return float(np.nanmax(cond))


def _lst(x: NDArray[np.float64]) -> list[float | None]:
    return [None if not np.isfinite(v) else float(v) for v in np.asarray(x, dtype=float)]


def tde_truth(
    arrays: Mapping[str, NDArray[np.float64]],
    alpha: float | NDArray[np.float64],
    motor_sensed: list[bool],
    motor_inertia: list[float],
) -> NDArray[np.float64]:
    """Ψ = a − ᾱ⁻¹ u_reported per logged row, a on the sensors' side (theory §2, elastic joints).

    The rule the metrics follow: on a joint whose sensors read its motor (an elastic joint with
    ``measure_side = motor``) a = θ̈ = (u − τ_s)/B from the logged ``u``, ``tau_spring`` (the
    motor equation), on every other joint the link's logged ``ddq``.
    """
    acc = np.array(arrays["ddq"], dtype=float)
    for i, motor in enumerate(motor_sensed):
        if motor:
            acc[:, i] = (arrays["u"][:, i] - arrays["tau_spring"][:, i]) / motor_inertia[i]
    return acc - np.asarray(arrays["u_reported"], dtype=float) / alpha


def logged_metrics(
    arrays: Mapping[str, NDArray[np.float64]],
    *,
    dt: float,
    transient: float,
    settling_tolerance: float,
    torque_peak: NDArray[np.float64],
    torque_total_variation: NDArray[np.float64],
    wall_time_s: float,
    steps: int,
    effort_limit: list[float | None] | None = None,
) -> dict[str, Any]:
    """The metrics of a timeseries, scored on its rows (= every step at ``log_every = 1``).

    The definitions of theory §8 written directly on logged rows (numpy over whole windows),
    independent of the package's per-step accumulator: the tests hold
    ``tdefx_pin.metrics.accumulated_metrics`` to it.

    Args:
        arrays: The logged time series (``t``, ``error``, ``u``, ``psi`` (the Ψ the law
            estimates, motor side on motor-sensed elastic joints: :func:`tde_truth`), ``psi_hat``,
            ``rnea_residual``, and ``tde_condition`` for a law with TDE: absent or NaN for
            one without, whose ``tde_condition_max`` is then None).
        dt: Control period [s].
        transient: Start of the "after transient" window [s].
        settling_tolerance: Band for the settling time [rad].
        torque_peak: max |u| per joint over every control step [N·m].
        torque_total_variation: Σ_k |u_k − u_{k−1}| per joint over every step [N·m].
        wall_time_s: Wall time of the control loop [s].
        steps: Control steps simulated.
        effort_limit: URDF effort limit per joint (None where the URDF gives none).
    """
    t, err = arrays["t"], arrays["error"]  # times increase: each window is a suffix (a view)
    late = slice(int(np.searchsorted(t, transient, side="left")), None)  # t >= transient
    tde_rows = slice(int(np.searchsorted(t, 0.5 * dt, side="right")), None)  # t > dt / 2
    tde_err = arrays["psi"] - arrays["psi_hat"]
    psi = arrays["psi"]

    def tde_block(rows: slice) -> dict[str, list[float | None]]:
        e, p = tde_err[rows], psi[rows]
        some = len(e) > 0
        denom = np.sqrt(np.sum(p**2, axis=0)) if some else np.zeros(err.shape[1])
        rel = np.where(denom > 0, np.sqrt(np.sum(e**2, axis=0)) / np.where(denom > 0, denom, 1), 0)
        return {
            "rms": _lst(_rms(e)),
            "max": _lst(np.max(np.abs(e), axis=0) if some else np.full(e.shape[1], np.nan)),
            "rel": _lst(rel if some else np.full(e.shape[1], np.nan)),
        }

    whole = tde_block(tde_rows)
    after = tde_block(slice(max(tde_rows.start, late.start), None))
    u_scale = max(float(np.max(np.abs(arrays["u"]))) if len(t) else 0.0, 1.0)
    residual = float(np.max(arrays["rnea_residual"])) if len(t) else 0.0
    return {
        "rms_error": _lst(_rms(err)),
        "rms_error_after_transient": _lst(_rms(err[late])),
        "transient_window_s": [float(transient), float(t[-1]) if len(t[late]) else None],
        "max_abs_error": _lst(
            np.max(np.abs(err), axis=0) if len(err) else np.full(err.shape[1], np.nan)
        ),
        "max_abs_error_after_transient": _lst(
            np.max(np.abs(err[late]), axis=0) if len(err[late]) else np.full(err.shape[1], np.nan)
        ),
        "settling_time": settling_time(t, err, settling_tolerance),
        "settling_tolerance_rad": float(settling_tolerance),
        "max_abs_torque": _lst(torque_peak),
        "torque_to_effort_ratio": [
            None if lim is None else float(peak / lim)
            for peak, lim in zip(
                torque_peak, effort_limit or [None] * len(torque_peak), strict=True
            )
        ],
        "torque_total_variation": _lst(torque_total_variation),
        "tde_rms_error": whole["rms"],
        "tde_max_abs_error": whole["max"],
        "tde_relative_error": whole["rel"],
        "tde_rms_error_after_transient": after["rms"],
        "tde_max_abs_error_after_transient": after["max"],
        "tde_relative_error_after_transient": after["rel"],
        "rnea_residual": residual,
        "rnea_residual_relative": residual / u_scale,
        "tde_condition_max": _condition_max(arrays.get("tde_condition"), len(t)),
        "wall_time_s": float(wall_time_s),
        "control_steps_per_s": float(steps / wall_time_s) if wall_time_s > 0 else None,
    }
