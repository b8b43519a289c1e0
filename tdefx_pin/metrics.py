"""Metrics of a run (theory §8), accumulated over every control step, independent of the log.

Tracking metrics use the tangent-space error ε = q ⊖ q_d [rad]. TDE metrics compare the
controller's estimate Ψ̂ with the truth Ψ from the second control step on (at t = 0 there is no
delayed sample to estimate from). The engine feeds every control step into one accumulator
(:func:`new_accumulator`, laid out here, filled by ``tdefx_pin.engine.score``) and
:func:`accumulated_metrics` turns it into the metrics dict, so ``log_every`` changes what is
logged, never a metric. The Ψ truth scored at every step is the exact identity
Ψ = q̈ − ᾱ⁻¹ u_known (q̈ = ABA under the applied torque, so RNEA(q̈) + f̃ + d̃ = u; on an
elastic joint whose sensors read the motor, ``measure_side = motor``, q̈ is the motor's θ̈, the
acceleration the law's Ψ̂ is formed from: ``tdefx_pin.engine.truth.psi_acceleration``); the RNEA
computation of Ψ itself runs on the logged rows, and ``rnea_residual`` is that independent
check, over the logged rows. The same definitions written on logged rows are the tests'
reference (``tests/oracle_metrics.py::logged_metrics``; with ``log_every = 1`` it equals the
accumulated metrics).
"""

from __future__ import annotations

import math
from decimal import Decimal
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "HF_CUTOFF_HZ",
    "HF_NYQUIST_SHARE",
    "accumulated_metrics",
    "hf_cutoff",
    "hf_filter_coefficients",
    "max_speed",
    "new_accumulator",
    "settling_time",
    "step_time",
]

# Accumulator layout: one flat float64 array (both engines write it the same way).
# Scalar slots: settings, counts, maxima; then the cut-off f_c [Hz] of the torque's high-pass
# filter and its coefficients (two biquads b0, b1, b2, a1, a2), set at step 1 from h = t_1.
A_TRANSIENT, A_TOLERANCE, A_STEPS, A_LATE, A_TDE, A_TDE_LATE, A_COND, A_LAST_T, A_PSI_HAT = range(9)
A_HF_FC = 9
A_HF_COEF = 10  # 10 slots: section 1 (b0, b1, b2, a1, a2), section 2 (the same)
A_HEADER = 20
# Per-joint rows (each n long): Σε², max|ε| (whole run, after the transient), the last step
# with |ε| > tolerance (−1: none), Σ(Ψ − Ψ̂)², ΣΨ², max|Ψ − Ψ̂| (whole run from step 1, after
# the transient), max|u| and Σ|u_k − u_{k−1}| after the transient, u of the last step; then the
# chattering rows: Welford's running mean and sum of squared deviations of u and of its
# high-passed y after the transient, and the filter's state (2 per biquad, transposed form II);
# last, max|q̇| over the control steps (the plant's velocity at each step's start, rad/s): no
# metric, the along-the-run check of a position-periodic forcing
# (:func:`tdefx_pin.integrity.forcing_phase`).
(R_ESS, R_ESS_LATE, R_EMAX, R_EMAX_LATE, R_LAST_OUT,
 R_DSS, R_PSS, R_DMAX, R_DSS_LATE, R_PSS_LATE, R_DMAX_LATE,
 R_UMAX_LATE, R_TV_LATE, R_ULAST,
 R_UMEAN, R_UM2, R_YMEAN, R_YM2, R_HF1, R_HF2, R_HF3, R_HF4, R_VMAX) = range(23)  # fmt: skip
A_ROWS = 23

#: Cut-off of the chattering metric ``torque_hf_power_fraction`` [Hz] (theory §8): 10× above
#: the closed-loop bandwidth of the paper's gains (≈ 5 Hz), 100× below the Nyquist frequency
#: of its control period (5 kHz at 1e-4 s).
HF_CUTOFF_HZ = 50.0
#: The cut-off never exceeds this share of the Nyquist frequency 1/(2h) (long control periods).
HF_NYQUIST_SHARE = 0.25
#: Order of the Butterworth high-pass (two biquad sections).
HF_ORDER = 4


def hf_cutoff(dt: float) -> float:
    """The cut-off f_c [Hz] used at control period ``dt`` [s]: min(50 Hz, 0.25 / (2 dt))."""
    return min(HF_CUTOFF_HZ, HF_NYQUIST_SHARE * 0.5 / dt)


def hf_filter_coefficients(dt: float, cutoff_hz: float | None = None) -> list[float]:
    """The 4th-order Butterworth high-pass as two biquads, by the bilinear transform.

    Prewarped at f_c (K = tan(π f_c h)); section j has Q_j = 1 / (2 cos θ_j), θ_j = π/8, 3π/8:
    b = [1, −2, 1] / D, a1 = 2 (K² − 1) / D, a2 = (1 − K/Q_j + K²) / D, D = 1 + K/Q_j + K²
    (scipy.signal.butter(4, f_c, "highpass", fs=1/h, output="sos") gives the same sections).

    Args:
        dt: Control period h [s].
        cutoff_hz: f_c [Hz]; default :func:`hf_cutoff` (dt).

    Returns:
        Ten numbers: (b0, b1, b2, a1, a2) of section 1, then of section 2.
    """
    fc = hf_cutoff(dt) if cutoff_hz is None else cutoff_hz
    k = math.tan(math.pi * fc * dt)
    out: list[float] = []
    for j in range(HF_ORDER // 2):
        inv_q = 2.0 * math.cos(math.pi * (2 * j + 1) / (2 * HF_ORDER))
        norm = 1.0 / (1.0 + k * inv_q + k * k)
        a1, a2 = 2.0 * (k * k - 1.0) * norm, (1.0 - k * inv_q + k * k) * norm
        out += [norm, -2.0 * norm, norm, a1, a2]
    return out


def settling_time(
    t: NDArray[np.float64], err: NDArray[np.float64], tolerance: float
) -> list[float | None]:
    """Per joint, the first logged time after which ``|err| <= tolerance`` for good.

    Returns ``None`` for a joint whose last logged error is still outside the band, and for
    every joint when nothing was logged.
    """
    if len(t) == 0:
        return [None] * err.shape[1]
    out: list[float | None] = []
    for j in range(err.shape[1]):
        outside = np.flatnonzero(np.abs(err[:, j]) > tolerance)
        if outside.size == 0:
            out.append(0.0)
        elif outside[-1] == len(t) - 1:
            out.append(None)
        else:
            out.append(float(t[outside[-1] + 1]))
    return out


def _lst(x: NDArray[np.float64]) -> list[float | None]:
    return [None if not np.isfinite(v) else float(v) for v in np.asarray(x, dtype=float)]


def new_accumulator(n: int, transient: float, settling_tolerance: float) -> NDArray[np.float64]:
    """An empty accumulator for ``n`` joints (see the layout constants ``A_*``, ``R_*``).

    Args:
        n: Joints (nv).
        transient: Start of the "after transient" window [s].
        settling_tolerance: Band |ε| <= tol of the settling time [rad].
    """
    acc = np.zeros(A_HEADER + A_ROWS * n)
    acc[A_TRANSIENT], acc[A_TOLERANCE] = transient, settling_tolerance
    acc[_row(n, R_LAST_OUT)] = -1.0
    return acc


def _row(n: int, r: int) -> slice:
    return slice(A_HEADER + r * n, A_HEADER + (r + 1) * n)


def max_speed(acc: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """Per joint, max|q̇| [rad/s] over the scored control steps (the row ``R_VMAX``)."""
    return np.array(acc[_row(n, R_VMAX)], dtype=float)


def accumulated_metrics(
    acc: NDArray[np.float64],
    *,
    dt: float,
    torque_peak: NDArray[np.float64],
    torque_total_variation: NDArray[np.float64],
    rnea_residual: float,
    wall_time_s: float,
    effort_limit: list[float | None] | None = None,
) -> dict[str, Any]:
    """The metrics dict of ``summary.json`` from an accumulator filled over every step.

    Args:
        acc: The accumulator the engine filled (``tdefx_pin.engine.score``).
        dt: Control period [s].
        torque_peak: max |u| per joint over every control step [N·m].
        torque_total_variation: Σ_k |u_k − u_{k−1}| per joint over every step [N·m].
        rnea_residual: max |RNEA(q, q̇, q̈) + f̃ + d̃ − u| over the logged rows [N·m].
        wall_time_s: Wall time of the control loop [s].
        effort_limit: URDF effort limit per joint (None where the URDF gives none).

    Over no step (a run that failed at step 0) the torque metrics and the RNEA residual are
    None, as the error metrics are: nothing was applied or checked.
    """
    n = torque_peak.shape[0]
    steps = int(acc[A_STEPS])
    late, tde, tde_late = int(acc[A_LATE]), int(acc[A_TDE]), int(acc[A_TDE_LATE])
    nan = np.full(n, np.nan)

    def row(r: int) -> NDArray[np.float64]:
        return acc[_row(n, r)]

    def mean_root(r: int, count: int) -> NDArray[np.float64]:
        return np.sqrt(row(r) / count) if count else nan

    def ratio(num: int, den: int, count: int) -> NDArray[np.float64]:
        if not count:
            return nan
        d = np.sqrt(row(den))
        with np.errstate(invalid="ignore", over="ignore"):  # inf / inf of a diverged run: NaN
            return np.where(d > 0, np.sqrt(row(num)) / np.where(d > 0, d, 1.0), 0.0)

    transient = float(acc[A_TRANSIENT])
    u_scale = max(float(np.max(torque_peak)) if steps else 0.0, 1.0)
    # over no step (a run that failed at step 0) no torque was applied and no row checked
    peak = torque_peak if steps else nan
    residual = float(rnea_residual) if steps else None
    return {
        "rms_error": _lst(mean_root(R_ESS, steps)),
        "rms_error_after_transient": _lst(mean_root(R_ESS_LATE, late)),
        # [start, last step scored in it]; no step in it (t < transient throughout): end null
        "transient_window_s": [transient, float(acc[A_LAST_T]) if late else None],
        "max_abs_error": _lst(row(R_EMAX) if steps else nan),
        "max_abs_error_after_transient": _lst(row(R_EMAX_LATE) if late else nan),
        "settling_time": _settling(row(R_LAST_OUT), steps, dt),
        "settling_tolerance_rad": float(acc[A_TOLERANCE]),
        "max_abs_torque": _lst(peak),
        "torque_to_effort_ratio": [
            None if lim is None or not steps else float(p / lim)
            for p, lim in zip(torque_peak, effort_limit or [None] * n, strict=True)
        ],
        "torque_total_variation": _lst(torque_total_variation if steps else nan),
        "max_abs_torque_after_transient": _lst(row(R_UMAX_LATE) if late else nan),
        "torque_total_variation_after_transient": _lst(row(R_TV_LATE) if late else nan),
        **_chattering(acc, n, late),
        "tde_rms_error": _lst(mean_root(R_DSS, tde)),
        "tde_max_abs_error": _lst(row(R_DMAX) if tde else nan),
        "tde_relative_error": _lst(ratio(R_DSS, R_PSS, tde)),
        "tde_rms_error_after_transient": _lst(mean_root(R_DSS_LATE, tde_late)),
        "tde_max_abs_error_after_transient": _lst(row(R_DMAX_LATE) if tde_late else nan),
        "tde_relative_error_after_transient": _lst(ratio(R_DSS_LATE, R_PSS_LATE, tde_late)),
        "rnea_residual": residual,
        "rnea_residual_relative": None if residual is None else residual / u_scale,
        "tde_condition_max": float(acc[A_COND]) if steps else None,
        "wall_time_s": float(wall_time_s),
        "control_steps_per_s": float(steps / wall_time_s) if wall_time_s > 0 else None,
    }


def _chattering(acc: NDArray[np.float64], n: int, late: int) -> dict[str, Any]:
    """``torque_hf_power_fraction`` and ``torque_hf_rms_after_transient`` from the Welford rows.

    The fraction is Var(y) / Var(u) over the steps after the transient (y: u high-passed at
    f_c); None for a joint whose torque has no variance there, or with fewer than 2 steps.
    """
    var_u = acc[_row(n, R_UM2)]
    var_y = acc[_row(n, R_YM2)]
    ok = late >= 2 and acc[A_HF_FC] > 0
    frac = [float(y / v) if ok and v > 0 else None for y, v in zip(var_y, var_u, strict=True)]
    rms = [float(math.sqrt(y / late)) if ok else None for y in var_y]
    return {
        "torque_hf_power_fraction": frac,
        "torque_hf_rms_after_transient": rms,
        "torque_hf_cutoff_hz": float(acc[A_HF_FC]) if ok else None,
    }


def step_time(k: int, dt: float) -> float:
    """The time k h [s] of control step ``k``, as the decimal the step size ``dt`` [s] carries.

    The float product ``k * dt`` carries the rounding of the binary ``dt``
    (``1604 * 1e-4 == 0.16040000000000001``); the step's time is k h, a multiple of the
    decimal the run was given (``0.0001``), so the product is rounded to that decimal's places
    (its shortest repr: 4 for ``1e-4``, 6 for ``2.5e-05``): ``step_time(1604, 1e-4) == 0.1604``.
    A step size with 17 significant digits (``1 / 3000``) keeps the product as it is.
    """
    exponent = Decimal(repr(float(dt))).as_tuple().exponent
    if not isinstance(exponent, int):  # dt is not finite: nothing to round to
        return k * dt
    return round(k * dt, max(-exponent, 0))


def _settling(last_out: NDArray[np.float64], steps: int, dt: float) -> list[float | None]:
    """Per joint, the time of the step after the last one outside the band (None: still out)."""
    if not steps:
        return [None] * last_out.shape[0]
    out: list[float | None] = []
    for k in last_out.astype(int):
        if k < 0:
            out.append(0.0)
        elif k == steps - 1:
            out.append(None)
        else:
            out.append(step_time(int(k) + 1, dt))
    return out
