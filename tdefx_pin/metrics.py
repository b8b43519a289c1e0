"""Metrics of a run (SPEC §8), computed from the logged rows and per-step accumulators.

Tracking metrics use the tangent-space error ε = q ⊖ q_d [rad]. TDE metrics compare the
controller's estimate Ψ̂ with the RNEA ground truth Ψ on the logged rows from the second
control step on (at t = 0 there is no delayed sample to estimate from). Torque peak and total
variation are accumulated at every control step, not on the decimated log, so chattering
between logged rows is not hidden.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["compute_metrics", "settling_time"]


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


def _rms(x: NDArray[np.float64]) -> NDArray[np.float64]:
    if x.shape[0] == 0:
        return np.full(x.shape[1], np.nan)
    return np.sqrt(np.mean(x**2, axis=0))


def _lst(x: NDArray[np.float64]) -> list[float | None]:
    return [None if not np.isfinite(v) else float(v) for v in np.asarray(x, dtype=float)]


def compute_metrics(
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
    """Compute the metrics dict of ``summary.json``.

    Args:
        arrays: The logged time series (``t``, ``error``, ``u``, ``psi``, ``psi_hat``,
            ``rnea_residual``, ``tde_condition``).
        dt: Control period [s].
        transient: Start of the "after transient" window [s].
        settling_tolerance: Band for the settling time [rad].
        torque_peak: max |u| per joint over every control step [N·m].
        torque_total_variation: Σ_k |u_k − u_{k−1}| per joint over every step [N·m].
        wall_time_s: Wall time of the control loop [s].
        steps: Control steps simulated.
        effort_limit: URDF effort limit per joint (None where the URDF gives none).
    """
    t, err = arrays["t"], arrays["error"]
    # Logged times increase, so each window is a suffix of the rows: slices (views, where
    # boolean masks would copy) keep the memory of long runs down.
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
        "transient_window_s": [float(transient), float(t[-1]) if len(t) else float(transient)],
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
        "tde_condition_max": float(np.max(arrays["tde_condition"])) if len(t) else None,
        "wall_time_s": float(wall_time_s),
        "control_steps_per_s": float(steps / wall_time_s) if wall_time_s > 0 else None,
    }
