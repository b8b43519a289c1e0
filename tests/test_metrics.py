"""Metric windows and definitions, exactly, on hand-built logs (tdefx_pin.metrics).

The definitions on logged rows (``tests/oracle_metrics.py::logged_metrics``) are checked
against hand-computed values, then the package's accumulated metrics are held to them.

Every row below has its own error, so a window that starts one row early or late, or a
definition that uses ``>`` for ``>=``, changes the number. The expected values are computed
here from the definitions (SPEC §8): after-transient = rows with t >= transient; TDE rows =
t > dt/2 (no delayed sample at t = 0); settling time = first logged time after which
|ε| <= tolerance for good.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdefx_pin.metrics import settling_time

from .oracle_metrics import logged_metrics

DT = 0.01
T = np.round(np.arange(8) * DT, 12)  # 0, 0.01, ..., 0.07
ERR = np.array(
    [[0.9, -0.5], [-0.7, 0.4], [0.31, -0.3], [-0.2, 0.25], [0.11, -0.02], [-0.05, 0.03],
     [0.04, -0.01], [0.03, 0.015]]
)  # fmt: skip
PSI = np.array(
    [[100.0, -50.0], [3.0, 4.0], [2.0, -1.0], [-6.0, 2.5], [1.5, 0.5], [0.0, 1.0], [4.0, -2.0],
     [1.0, 3.0]]
)  # fmt: skip
PSI_HAT = PSI + np.array(
    [[90.0, 80.0], [0.5, -0.25], [-0.3, 0.2], [0.7, -0.1], [0.05, 0.6], [0.2, -0.4],
     [-0.9, 0.15], [0.35, -0.05]]
)  # fmt: skip
U = np.array([[5.0, -3.0], [-40.0, 2.0], [1.0, 1.0], [0.0, -7.0], [2.0, 2.0], [1.0, 0.0],
              [0.5, 0.5], [0.1, 0.2]])  # fmt: skip


def arrays(**change):
    base = {
        "t": T, "error": ERR, "u": U, "psi": PSI, "psi_hat": PSI_HAT,
        "rnea_residual": np.array([1e-9, 3e-9, 2e-9, 0.0, 5e-9, 1e-9, 0.0, 4e-9]),
        "tde_condition": np.array([0.2, 0.3, 0.7, 0.65, 0.1, 0.4, 0.5, 0.3]),
    }  # fmt: skip
    return {**base, **change}


def metrics(transient=0.03, tolerance=0.1, **change):
    return logged_metrics(
        arrays(**change), dt=DT, transient=transient, settling_tolerance=tolerance,
        torque_peak=np.array([55.0, 8.0]), torque_total_variation=np.array([120.0, 30.0]),
        wall_time_s=2.0, steps=700, effort_limit=[110.0, None],
    )  # fmt: skip


def rms(x):
    return np.sqrt(np.mean(np.asarray(x) ** 2, axis=0))


@pytest.mark.parametrize("transient", [0.03, 0.025, 0.035, 0.0, 0.07])
def test_after_transient_window_is_t_at_or_after_transient(transient):
    m = metrics(transient=transient)
    rows = T >= transient
    np.testing.assert_allclose(m["rms_error_after_transient"], rms(ERR[rows]), rtol=1e-15)
    np.testing.assert_allclose(
        m["max_abs_error_after_transient"], np.max(np.abs(ERR[rows]), axis=0), rtol=1e-15
    )
    assert m["transient_window_s"] == [transient, 0.07]


def test_the_row_at_exactly_the_transient_time_is_inside_the_window():
    m = metrics(transient=float(T[3]))  # 0.03 is a logged time
    assert m["max_abs_error_after_transient"] == [0.2, 0.25]  # row 3's own values
    np.testing.assert_allclose(m["rms_error_after_transient"], rms(ERR[3:]), rtol=1e-15)


def test_whole_run_error_metrics_use_every_row():
    m = metrics()
    np.testing.assert_allclose(m["rms_error"], rms(ERR), rtol=1e-15)
    assert m["max_abs_error"] == [0.9, 0.5]


def test_tde_metrics_skip_the_first_row_only():
    m = metrics(transient=0.0)
    e = PSI - PSI_HAT
    np.testing.assert_allclose(m["tde_rms_error"], rms(e[1:]), rtol=1e-14)
    np.testing.assert_allclose(m["tde_max_abs_error"], np.max(np.abs(e[1:]), axis=0), rtol=1e-15)
    rel = np.sqrt(np.sum(e[1:] ** 2, axis=0)) / np.sqrt(np.sum(PSI[1:] ** 2, axis=0))
    np.testing.assert_allclose(m["tde_relative_error"], rel, rtol=1e-14)
    # with the transient at 0 the after-transient TDE window is the whole TDE window
    assert m["tde_rms_error_after_transient"] == m["tde_rms_error"]


@pytest.mark.parametrize(("transient", "first"), [(0.04, 4), (0.07, 7), (0.065, 7)])
def test_tde_after_transient_window_is_the_intersection(transient, first):
    m = metrics(transient=transient)  # (0.07: a window of one row)
    e = (PSI - PSI_HAT)[first:]
    np.testing.assert_allclose(m["tde_rms_error_after_transient"], rms(e), rtol=1e-14)
    np.testing.assert_allclose(
        m["tde_max_abs_error_after_transient"], np.max(np.abs(e), axis=0), rtol=1e-15
    )
    rel = np.sqrt(np.sum(e**2, axis=0)) / np.sqrt(np.sum(PSI[first:] ** 2, axis=0))
    np.testing.assert_allclose(m["tde_relative_error_after_transient"], rel, rtol=1e-14)


def test_relative_tde_error_of_a_zero_truth_is_zero():
    psi = PSI.copy()
    psi[1:, 1] = 0.0
    m = metrics(psi=psi, psi_hat=psi)
    assert m["tde_relative_error"] == [0.0, 0.0]


def test_peaks_ratios_and_rates():
    m = metrics()
    assert m["max_abs_torque"] == [55.0, 8.0]
    assert m["torque_total_variation"] == [120.0, 30.0]
    assert m["torque_to_effort_ratio"] == [0.5, None]
    assert m["rnea_residual"] == 5e-9
    assert m["rnea_residual_relative"] == 5e-9 / 40.0  # max |u| over the logged rows
    assert m["tde_condition_max"] == 0.7
    assert m["wall_time_s"] == 2.0
    assert m["control_steps_per_s"] == 350.0
    assert m["settling_tolerance_rad"] == 0.1


def test_residual_is_relative_to_at_least_one_newton_metre():
    m = metrics(u=U * 1e-3)  # max |u| = 0.04 N m: the scale is 1
    assert m["rnea_residual_relative"] == 5e-9


def test_no_wall_time_gives_no_rate():
    m = logged_metrics(
        arrays(), dt=DT, transient=0.03, settling_tolerance=0.1, torque_peak=np.ones(2),
        torque_total_variation=np.ones(2), wall_time_s=0.0, steps=700,
    )  # fmt: skip
    assert m["control_steps_per_s"] is None
    assert m["torque_to_effort_ratio"] == [None, None]


@pytest.mark.filterwarnings("error")  # no "Mean of empty slice" from numpy either
def test_empty_window_gives_none_not_nan():
    m = metrics(transient=0.5)  # after the last row
    assert m["rms_error_after_transient"] == [None, None]
    assert m["max_abs_error_after_transient"] == [None, None]
    assert m["tde_max_abs_error_after_transient"] == [None, None]


# --- settling time --------------------------------------------------------------------------


def test_settling_time_is_the_row_after_the_last_excursion():
    # joint 1 last outside 0.1 at row 4 (0.11): settled from t[5]; joint 2 last outside at row 3
    assert settling_time(T, ERR, 0.1) == [float(T[5]), float(T[4])]


def test_settling_band_includes_its_edge():
    err = np.array([[0.5], [0.1], [0.1], [0.1]])
    assert settling_time(T[:4], err, 0.1) == [float(T[1])]
    assert settling_time(T[:4], err, 0.0999) == [None]


def test_settling_time_none_if_last_row_is_outside_and_zero_if_never_outside():
    err = np.array([[0.0, 0.5], [0.01, 0.0], [0.0, 0.2]])
    assert settling_time(T[:3], err, 0.1) == [0.0, None]


def test_settling_time_of_an_empty_log():
    assert settling_time(np.zeros(0), np.zeros((0, 3)), 0.1) == [None, None, None]


def test_settling_time_in_the_summary_uses_the_tolerance():
    assert metrics(tolerance=0.1)["settling_time"] == [float(T[5]), float(T[4])]
    assert metrics(tolerance=0.35)["settling_time"] == [float(T[2]), float(T[2])]
    assert math.isclose(metrics(tolerance=1.0)["settling_time"][0], 0.0)


@pytest.mark.filterwarnings("error")
def test_a_run_stopped_before_its_first_logged_row():
    empty = {k: v[:0] for k, v in arrays().items()}
    m = logged_metrics(
        empty, dt=DT, transient=0.03, settling_tolerance=0.1, torque_peak=np.array([9.0, 1.0]),
        torque_total_variation=np.zeros(2), wall_time_s=1.0, steps=1,
    )  # fmt: skip
    assert m["rms_error"] == m["max_abs_error"] == [None, None]
    assert m["tde_rms_error"] == m["tde_relative_error"] == [None, None]
    assert m["settling_time"] == [None, None]
    assert m["transient_window_s"] == [0.03, None]  # no step in the window: no end
    assert m["rnea_residual"] == 0.0
    assert m["rnea_residual_relative"] == 0.0
    assert m["tde_condition_max"] is None
    assert m["max_abs_torque"] == [9.0, 1.0]


# --- the same windows, accumulated over every control step (score_step) ---------------------


def accumulated(transient=0.03, tolerance=0.1, err=ERR):
    from tdefx_pin.metrics import accumulated_metrics, new_accumulator

    from .oracle_metrics import score_step

    acc = new_accumulator(2, transient, tolerance)
    for k, t in enumerate(T):
        score_step(acc, k, float(t), err[k], U[k], PSI[k], PSI_HAT[k], 0.1 * k, dq=U[k])
    return accumulated_metrics(
        acc, dt=DT, torque_peak=np.array([40.0, 7.0]), torque_total_variation=np.ones(2),
        rnea_residual=0.0, wall_time_s=1.0,
    )  # fmt: skip


WINDOWED = (
    "rms_error", "rms_error_after_transient", "max_abs_error", "max_abs_error_after_transient",
    "transient_window_s", "tde_rms_error", "tde_max_abs_error", "tde_relative_error",
    "tde_rms_error_after_transient", "tde_max_abs_error_after_transient",
    "tde_relative_error_after_transient",
)  # fmt: skip


@pytest.mark.parametrize("transient", [0.03, 0.025, 0.0, 0.07, 0.065])
def test_accumulated_windows_are_the_logged_windows_at_every_step(transient):
    """Logging every step, the per-step accumulator and the logged rows give the same metrics."""
    acc, logged = accumulated(transient), metrics(transient=transient)
    for key in WINDOWED:
        np.testing.assert_allclose(np.array(acc[key], float), np.array(logged[key], float),
                                   rtol=1e-14, err_msg=key)  # fmt: skip
    rows = T >= transient
    np.testing.assert_array_equal(acc["max_abs_torque_after_transient"],
                                  np.max(np.abs(U[rows]), axis=0))  # fmt: skip
    assert acc["tde_condition_max"] == pytest.approx(0.7)


@pytest.mark.parametrize("tolerance", [0.1, 0.35, 1.0])
def test_accumulated_settling_time_is_the_definition(tolerance):
    assert accumulated(tolerance=tolerance)["settling_time"] == settling_time(T, ERR, tolerance)


def test_accumulated_settling_when_only_the_first_step_is_outside():
    err = np.full_like(ERR, 0.01)
    err[0] = [0.5, 0.0]  # joint 1 out at t = 0 only: settled from the next step
    assert accumulated(err=err)["settling_time"] == [float(T[1]), 0.0]
    err[-1] = [0.0, 0.5]  # joint 2 out at the last step: not settled
    assert accumulated(err=err)["settling_time"] == [float(T[1]), None]


def test_condition_max_equals_the_every_step_maximum_when_only_the_diagonal_moves():
    """The Weyl bound must weigh the diagonal of B too: a step that changes only diag(B) and
    raises ρ(I − B) above the running maximum must be evaluated, not skipped."""
    from .oracle_metrics import ConditionMax

    steps = [np.diag([0.2, 0.5]), np.diag([0.5, 0.5]), np.diag([0.5, 0.05])]
    rho = [float(np.max(np.abs(1.0 - np.linalg.eigvalsh(b)))) for b in steps]
    cond = ConditionMax(2)
    cond.update(steps[0], exact=True)
    cond.update(steps[1], exact=True)  # the anchor now has ρ = 0.5 < the maximum 0.8
    cond.update(steps[2])
    assert cond.maximum == pytest.approx(max(rho)) == pytest.approx(0.95)


def test_condition_max_on_a_random_walk_of_mass_matrices():
    from .oracle_metrics import ConditionMax

    rng = np.random.default_rng(3)
    n = 3
    a = rng.normal(size=(n, n))
    b = a @ a.T / n + 0.2 * np.eye(n)
    cond, brute = ConditionMax(n), 0.0
    for k in range(400):
        step = rng.normal(scale=0.02, size=(n, n))
        b = b + (step + step.T) / 2
        brute = max(brute, float(np.max(np.abs(1.0 - np.linalg.eigvalsh(b)))))
        cond.update(b, exact=k == 0)
    assert cond.maximum == pytest.approx(brute, abs=1e-12)
    assert cond.evaluations < 400  # the bound does skip steps


# --- the chattering metric: torque_hf_power_fraction (theory §8) ----------------------------


def hf_accumulated(u, dt, transient):
    """Feed the torque samples ``u`` (k, n) through score_step; the accumulated metrics."""
    from tdefx_pin.metrics import accumulated_metrics, new_accumulator

    from .oracle_metrics import score_step

    n = u.shape[1]
    acc = new_accumulator(n, transient, 1.0).tolist()
    zero = np.zeros(n)
    for k in range(u.shape[0]):
        score_step(acc, k, k * dt, zero, u[k], zero, zero, None, dq=zero)
    return accumulated_metrics(
        np.array(acc), dt=dt, torque_peak=np.max(np.abs(u), axis=0),
        torque_total_variation=np.zeros(n), rnea_residual=0.0, wall_time_s=1.0,
    )  # fmt: skip


def butterworth_gain2(f, fc, dt):
    """|H|² of the bilinear 4th-order Butterworth high-pass at frequency f [Hz]."""
    ratio = math.tan(math.pi * fc * dt) / math.tan(math.pi * f * dt)
    return 1.0 / (1.0 + ratio**8)


def test_hf_filter_is_scipys_butterworth():
    signal = pytest.importorskip("scipy.signal")
    from tdefx_pin.metrics import hf_filter_coefficients

    for dt in (1e-4, 1e-3, 2.5e-3):
        fc = min(50.0, 0.25 / (2 * dt))
        sos = signal.butter(4, fc, "highpass", fs=1 / dt, output="sos")
        mine = np.array(hf_filter_coefficients(dt)).reshape(2, 5)
        # scipy's sections carry the gain differently; the cascade's response is the same
        _, h_ref = signal.sosfreqz(sos, worN=512)
        mine_sos = np.hstack([mine[:, :3], np.ones((2, 1)), mine[:, 3:]])
        _, h_mine = signal.sosfreqz(mine_sos, worN=512)
        np.testing.assert_allclose(h_mine, h_ref, atol=1e-12)
        np.testing.assert_allclose(np.sort(mine[:, 4]), np.sort(sos[:, 5]), rtol=1e-12)


def test_hf_cutoff_is_50_hz_or_a_quarter_of_nyquist():
    from tdefx_pin.metrics import hf_cutoff

    assert hf_cutoff(1e-4) == 50.0  # the paper's period: f_N = 5 kHz
    assert hf_cutoff(1e-3) == 50.0
    assert hf_cutoff(5e-3) == pytest.approx(25.0)  # f_N = 100 Hz: capped at f_N / 4


@pytest.mark.parametrize(("ratio", "upper"), [(0.1, 2e-8), (0.5, 5e-3)])
def test_a_sine_below_the_cutoff_has_almost_no_hf_power(ratio, upper):
    dt, fc = 1e-3, 50.0
    f = ratio * fc
    t = np.arange(40000) * dt
    u = (3.0 + 2.0 * np.sin(2 * np.pi * f * t + 0.3))[:, None]
    m = hf_accumulated(u, dt, transient=1.0)  # 1 s = 50 filter time constants at f_c
    frac = m["torque_hf_power_fraction"][0]
    expected = butterworth_gain2(f, fc, dt)
    assert frac == pytest.approx(expected, rel=0.02)  # the filter's own |H|², in the window
    assert frac < upper
    assert m["torque_hf_cutoff_hz"] == 50.0


@pytest.mark.parametrize("ratio", [2.0, 5.0])
def test_a_sine_above_the_cutoff_is_all_hf_power(ratio):
    dt, fc = 1e-3, 50.0
    t = np.arange(20000) * dt
    u = (-7.0 + 0.5 * np.sin(2 * np.pi * ratio * fc * t))[:, None]
    frac = hf_accumulated(u, dt, transient=1.0)["torque_hf_power_fraction"][0]
    assert frac == pytest.approx(butterworth_gain2(ratio * fc, fc, dt), abs=2e-4)
    assert frac > 0.996


def test_white_noise_fraction_is_one_minus_cutoff_over_nyquist():
    """Ideal filter: 1 − f_c/f_N. This 4th-order Butterworth lets through 1 − 1.026 f_c/f_N
    (its noise bandwidth is (π/8)/sin(π/8) f_c); the tolerance adds 4σ of a 2e5-sample
    variance ratio (σ ≈ 1e-3)."""
    dt = 2.5e-3  # f_N = 200 Hz, f_c = 50 Hz: f_c / f_N = 1/4
    rng = np.random.default_rng(7)
    u = 100.0 + rng.normal(size=(200_000, 2))
    m = hf_accumulated(u, dt, transient=0.5)
    for frac in m["torque_hf_power_fraction"]:
        assert frac == pytest.approx(1 - 1.026 * 0.25, abs=0.004)
        assert abs(frac - 0.75) <= 0.03 * 0.25 + 0.004


def test_hf_fraction_ignores_dc_trends_and_the_transient():
    """A large offset plus a ramp (a trend the 4th-order high-pass removes), a chattering
    burst before the transient, and a small sine above f_c after it: the fraction is the
    sine's share of the window's variance, computed here in closed form."""
    dt, fc = 1e-3, 50.0
    t = np.arange(30000) * dt
    ramp, amp, f = 0.3 * t, 0.05, 200.0
    u = 1000.0 + ramp + amp * np.sin(2 * np.pi * f * t)
    u[t < 1.0] += 40.0 * (-1.0) ** np.arange(int(np.sum(t < 1.0)))  # period-2 chatter early
    m = hf_accumulated(u[:, None], dt, transient=2.0)
    late = t >= 2.0
    var_ramp, var_sine = np.var(ramp[late]), amp**2 / 2
    expected = butterworth_gain2(f, fc, dt) * var_sine / (var_ramp + var_sine)
    assert m["torque_hf_power_fraction"][0] == pytest.approx(expected, rel=2e-3)
    assert m["torque_hf_rms_after_transient"][0] == pytest.approx(amp / math.sqrt(2), rel=2e-3)


def test_hf_fraction_of_a_constant_torque_is_none():
    m = hf_accumulated(np.full((500, 2), 4.0), 1e-3, transient=0.1)
    assert m["torque_hf_power_fraction"] == [None, None]
    assert m["torque_hf_rms_after_transient"] == [0.0, 0.0]


def _hf_oracle(signal, res):
    """scipy's sosfilt of the logged torque (at rest at u_0): Var(y)/Var(u) and std(y), t >= 0.1."""
    u, t = res["u"], res["t"]
    sos = signal.butter(4, 50.0, "highpass", fs=1e4, output="sos")
    zi = signal.sosfilt_zi(sos)
    y = np.stack([signal.sosfilt(sos, u[:, j], zi=zi * u[0, j])[0] for j in range(2)], axis=1)
    late = t >= 0.1
    return np.var(y[late], axis=0) / np.var(u[late], axis=0), np.std(y[late], axis=0)


_PLAIN_RUN = """
import json, sys, numpy as np, tdefx_pin as tp
from tdefx_pin.engine.jit import compiled
assert not compiled()
res = tp.simulate(tp.load_robot(sys.argv[1]), tp.make_controller("tdefxfsmc"), duration=0.3,
                  transient=0.1, log_every=1)
np.savez(sys.argv[2] + "/run.npz", t=res.arrays["t"], u=res.arrays["u"])
json.dump(res.metrics, open(sys.argv[2] + "/metrics.json", "w"))
"""


@pytest.mark.parametrize("mode", ["compiled", "plain"])
def test_simulated_hf_fraction_is_the_scipy_filter_of_the_torque(two_link, tmp_path, mode):
    """The score kernel, compiled (in process) and as plain Python (TDEFX_PIN_FAST=0, in a
    subprocess: the mode is chosen once per process), against scipy's sosfilt of the logged
    torque of a log_every = 1 run."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    signal = pytest.importorskip("scipy.signal")
    import tdefx_pin as tp
    from tdefx_pin.engine.jit import compiled

    if mode == "compiled":
        if not compiled():
            pytest.skip("the compiled mode needs numba (tdefx-pin[fast])")
        res = tp.simulate(two_link, tp.make_controller("tdefxfsmc"), duration=0.3,
                          transient=0.1, log_every=1)  # fmt: skip
        arrays, metrics = res.arrays, res.metrics
    else:
        root = Path(__file__).resolve().parents[1]
        env = {**os.environ, "TDEFX_PIN_FAST": "0", "PYTHONPATH": str(root)}
        urdf = str(root / "robots" / "two_link.urdf")
        subprocess.run([sys.executable, "-c", _PLAIN_RUN, urdf, str(tmp_path)], check=True,
                       env=env, timeout=600)  # fmt: skip
        arrays = dict(np.load(tmp_path / "run.npz"))
        metrics = json.loads((tmp_path / "metrics.json").read_text())
    frac, rms_y = _hf_oracle(signal, arrays)
    np.testing.assert_allclose(metrics["torque_hf_power_fraction"], frac, rtol=1e-6)
    np.testing.assert_allclose(metrics["torque_hf_rms_after_transient"], rms_y, rtol=1e-6)
    assert metrics["torque_hf_cutoff_hz"] == 50.0
