"""The compiled fast paths against the straightforward numpy code they replace.

Each kernel is held against its readable reference (FractionalOperator's numpy step,
TDEFxFSMC.compute, Plant.step, Plant.lumped_truth / numpy eigvalsh, the simulator's numpy
loop) on the same inputs. They differ only in rounding (summation order, libm vs numpy SIMD
transcendentals), so the tolerances are a few hundred ulps of the quantity's scale.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin import engine as _fast
from tdefx_pin.fractional import FractionalOperator, grunwald_letnikov
from tdefx_pin.measurement import Measurement, ReferenceSample
from tdefx_pin.references import ExponentialReference, SinusoidReference

numba = pytest.importorskip("numba", reason="the compiled paths need numba (tdefx-pin[fast])")

H = 1e-4
ROBOTS = os.path.join(os.path.dirname(__file__), "..", "robots")


@pytest.fixture
def numpy_only(monkeypatch):
    """Within the test, every caller takes the numpy path (as without numba)."""

    def use_numpy():
        monkeypatch.setenv(_fast.ENV_VAR, "0")

    return use_numpy


def rel_dev(a, b):
    """max |a − b| / max |b| (per whole array)."""
    return float(np.max(np.abs(np.asarray(a) - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("order", [0.01, -0.01, -0.99, 0.5])
@pytest.mark.parametrize("size", [1, 3, 7])
def test_compiled_soe_step_matches_numpy_step(order, size, numpy_only):
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.normal(size=(4000, size)), axis=0) + 5 * rng.normal(size=(4000, size))
    fast = FractionalOperator(order, H, size, horizon=4000)
    assert fast._kernel is not None
    numpy_only()
    ref = FractionalOperator(order, H, size, horizon=4000)
    assert ref._kernel is None
    y_fast = np.array([fast.step(xi) for xi in x])
    y_ref = np.array([ref.step(xi) for xi in x])
    assert rel_dev(y_fast, y_ref) < 1e-13
    # and both are the GL operator they claim to be (the SOE's own accuracy is tested elsewhere)
    assert rel_dev(y_fast, grunwald_letnikov(x, order, H)) < 1e-6


def test_compiled_soe_step_checks_the_sample_shape():
    op = FractionalOperator(-0.5, H, 3)
    with pytest.raises(ValueError, match=r"\(3,\)"):
        op.step(np.ones(2))
    a, b = FractionalOperator(-0.5, H, 3), FractionalOperator(-0.5, H, 3)
    for _ in range(3):
        np.testing.assert_array_equal(a.step([1, 2, 3]), b.step(np.array([1.0, 2.0, 3.0])))


def law_inputs(n, steps, seed):
    """A measurement sequence that crosses ε = 0 and hits the |ε| floor now and then."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * H
    out = []
    for k, tk in enumerate(t):
        eps = 1.5 * np.exp(-20 * tk) * np.cos(30 * tk + np.arange(n)) + 1e-4 * rng.normal(size=n)
        if k % 97 == 0:
            eps[k % n] = 0.0 if k % 2 else 3e-7  # exactly zero / below the floor
        deps = rng.normal(size=n) * 5
        ddq = rng.normal(size=n) * 10 if k else np.zeros(n)
        u_prev = rng.normal(size=n) * 100 if k else np.zeros(n)
        out.append((eps, deps, ddq, u_prev, rng.normal(size=n)))
    return out


@pytest.mark.parametrize(("n", "alpha"), [(2, 0.6), (7, (0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5))])
def test_compiled_law_matches_compute(n, alpha):
    from tdefx_pin.laws import tdefxfsmc as _tdefxfsmc

    seq = law_inputs(n, 3000, seed=n)
    ref_ctrl = tp.TDEFxFSMC(alpha=alpha, error_floor=1e-6)
    ref_ctrl.reset(n, H, len(seq))
    fast_ctrl = tp.TDEFxFSMC(alpha=alpha, error_floor=1e-6)
    fast_ctrl.reset(n, H, len(seq))
    state = fast_ctrl.compiled_law()
    assert state is not None
    ref_out, fast_out = [], []
    for k, (eps, deps, ddq, u_prev, ddq_d) in enumerate(seq):
        meas = Measurement(k * H, eps, deps, ddq, eps, deps, u_prev)
        o = ref_ctrl.compute(meas, ReferenceSample(np.zeros(n), np.zeros(n), ddq_d))
        ref_out.append(np.concatenate([o.u, o.psi_hat, o.s]))
        out = np.empty(3 * n)
        _tdefxfsmc.law(state, np.concatenate([eps, deps, ddq, u_prev, ddq_d]), out)
        fast_out.append(out)
    ref_out, fast_out = np.array(ref_out), np.array(fast_out)
    for j, what in enumerate(("u", "psi_hat", "s")):
        block = slice(j * n, (j + 1) * n)
        assert rel_dev(fast_out[:, block], ref_out[:, block]) < 1e-12, what
    fast_ctrl.absorb_compiled_state(state)
    assert ref_ctrl.diagnostics()["guard_activations"] > 0
    assert fast_ctrl.diagnostics() == ref_ctrl.diagnostics()


def test_compiled_law_is_only_offered_where_it_is_the_same_law():
    ctrl = tp.TDEFxFSMC(fractional_method="exact")
    ctrl.reset(2, H, 10)
    assert ctrl.compiled_law() is None

    class Changed(tp.TDEFxFSMC):
        def compute(self, meas, ref):
            return super().compute(meas, ref)

    changed = Changed()
    changed.reset(2, H, 10)
    assert changed.compiled_law() is None


def test_jacobi_eigenvalues_match_lapack():
    from tdefx_pin.engine.truth import jacobi_eigenvalues

    rng = np.random.default_rng(5)
    for n in range(1, 10):
        for _ in range(20):
            a = rng.normal(size=(n, n))
            a = a @ a.T + 1e-3 * np.eye(n) if n % 2 else a + a.T  # SPD and indefinite
            work = a.copy()
            jacobi_eigenvalues(work)
            np.testing.assert_allclose(
                np.sort(np.diag(work)), np.linalg.eigvalsh(a), rtol=0, atol=1e-13 * np.abs(a).max()
            )


@pytest.mark.parametrize(
    "reference",
    [
        ExponentialReference(
            np.array([1.0, -0.5]), np.array([[0.3, 0.2], [-1.0, 0.1]]), np.array([2.0, 0.5])
        ),
        ExponentialReference(np.array([1.0, -0.5]), np.zeros((0, 2)), np.zeros(0)),
        SinusoidReference(*np.array([[0.1, 0.2], [0.5, 0.3], [3.0, 7.0], [0.0, 1.0]])),
    ],
)
def test_reference_blocks_equal_samples(reference):
    t = np.arange(3000) * H + 0.123
    block = reference.sample_block(t)
    for c in range(3):
        np.testing.assert_array_equal(block[c], [reference.sample(tk)[c] for tk in t])


def both_engines(numpy_only, robot, scenario="uncertain", controller_params=None, **settings):
    runs = {}
    for engine in ("numba", "numpy"):
        if engine == "numpy":
            numpy_only()
        ctrl = tp.make_controller("tdefxfsmc", robot=robot, **(controller_params or {}))
        runs[engine] = tp.simulate(robot, ctrl, scenario, **settings)
        assert runs[engine].summary["engine"] == engine
    return runs["numba"], runs["numpy"]


def assert_same_run(fast, ref, rtol=1e-10):
    assert fast.status == ref.status
    for key in ("steps", "divergence", "controller_provides", "tde_stability"):
        assert fast.summary[key] == ref.summary[key], key
    assert fast.arrays.keys() == ref.arrays.keys()
    for key, value in ref.arrays.items():
        assert fast.arrays[key].shape == value.shape, key
        if not len(value):
            continue
        if key == "rnea_residual":  # round-off itself (~1e-13 N m): compare its size only
            assert np.max(fast.arrays[key]) < 1e-9 * max(1.0, np.max(np.abs(ref.arrays["u"])))
        else:
            assert rel_dev(fast.arrays[key], value) <= rtol, key
    for key, value in ref.metrics.items():
        if key in ("wall_time_s", "control_steps_per_s", "rnea_residual",
                   "rnea_residual_relative"):  # fmt: skip
            continue
        if isinstance(value, list):
            np.testing.assert_allclose(
                np.array(fast.metrics[key], dtype=float), np.array(value, dtype=float),
                rtol=1e-8, atol=1e-12, err_msg=key)  # fmt: skip
        elif isinstance(value, float):
            assert fast.metrics[key] == pytest.approx(value, rel=1e-8, abs=1e-12), key
        else:
            assert fast.metrics[key] == value, key


def test_paper_run_is_the_same_on_both_engines(two_link, numpy_only):
    fast, ref = both_engines(numpy_only, two_link, duration=0.3)  # 3000 steps: 3 ref chunks
    assert_same_run(fast, ref)
    assert fast.metrics["guard_activations"] == ref.metrics["guard_activations"]


@pytest.mark.parametrize(
    ("scenario", "settings"),
    [
        ("nominal", {"acceleration": "exact", "log_every": 7}),
        ("uncertain", {"log_every": 1, "reference": "sinusoid"}),
    ],
)
def test_variants_are_the_same_on_both_engines(two_link, numpy_only, scenario, settings):
    fast, ref = both_engines(numpy_only, two_link, scenario, duration=0.05, **settings)
    assert_same_run(fast, ref)


def test_seven_joint_run_is_the_same_on_both_engines(numpy_only):
    robot = tp.load_robot(os.path.join(ROBOTS, "planar_7link.urdf"))
    fast, ref = both_engines(numpy_only, robot, duration=0.05, log_every=3)
    assert_same_run(fast, ref)


@pytest.mark.parametrize(
    ("setting", "cause"),
    [({"max_torque": 1500.0}, "torque"), ({"max_velocity": 0.5}, "velocity")],
)
def test_stops_are_the_same_on_both_engines(two_link, numpy_only, setting, cause):
    fast, ref = both_engines(numpy_only, two_link, duration=0.05, log_every=1, **setting)
    assert fast.status == "diverged"
    assert cause in fast.summary["divergence"]["cause"]
    assert 0 < len(fast.arrays["t"]) < 500
    assert_same_run(fast, ref)


def test_stop_at_the_first_step_is_the_same_on_both_engines(two_link, numpy_only):
    """No row logged at all (the first torque is over the bound): metrics are null, no crash."""
    fast, ref = both_engines(numpy_only, two_link, duration=0.01, max_torque=500.0)
    assert fast.status == "diverged" and len(fast.arrays["t"]) == 0
    assert fast.metrics["max_abs_error"] == [None, None]
    assert_same_run(fast, ref)


def test_diverging_arm_stops_the_same_on_both_engines(numpy_only):
    robot = tp.load_robot("ur5")  # alpha = 0.6 violates the TDE condition on this arm
    fast, ref = both_engines(
        numpy_only, robot, duration=0.3, controller_params={"alpha": 0.6}, log_every=1
    )
    assert fast.status == "diverged"
    assert_same_run(fast, ref, rtol=1e-6)  # the last rows before divergence grow fast


def test_runs_the_fast_loop_does_not_implement_use_numpy(two_link):
    for ctrl, settings in (
        (tp.TDEFxFSMC(fractional_method="exact"), {}),
        (tp.TDEFxFSMC(), {"substeps": 2}),
    ):
        res = tp.simulate(two_link, ctrl, duration=0.002, **settings)
        assert res.summary["engine"] == "numpy"
        assert res.status == "ok"


def test_fast_loop_refuses_continuous_joints():
    from tdefx_pin.engine import loop as _loop
    from tdefx_pin.measurement import Sensor
    from tdefx_pin.plant import Plant
    from tdefx_pin.scenarios import make_scenario
    from tdefx_pin.settings import SimulationSettings

    model = pin.Model()
    model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")  # nq = 2, nv = 1
    model.appendBodyToJoint(1, pin.Inertia.Random(), pin.SE3.Identity())
    ctrl = tp.TDEFxFSMC()
    ctrl.reset(1, H, 10)
    plant = Plant(model, make_scenario("nominal", 1))
    reason = _loop.unsupported(plant, Sensor(model, H), ctrl, SimulationSettings())
    assert reason is not None and "nq = 2" in reason


def test_everything_works_without_numba(tmp_path):
    """A fresh interpreter in which ``import numba`` fails runs the numpy path."""
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import tdefx_pin as tp\n"
        f"r = tp.load_robot({os.path.join(ROBOTS, 'two_link.urdf')!r})\n"
        "res = tp.simulate(r, tp.make_controller('tdefxfsmc', robot=r), duration=0.01)\n"
        "op = tp.FractionalOperator(-0.5, 1e-4, 2)\n"
        "print(res.summary['engine'], res.status, op._kernel)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["numpy", "ok", "None"]


def test_compiled_scoring_matches_score_step():
    """_score.score adds a step to the metrics accumulator exactly as metrics.score_step."""
    from tdefx_pin import metrics
    from tdefx_pin.engine import score as _score
    from tdefx_pin.engine import workspace as ws
    from tdefx_pin.engine.truth import tde_condition

    n, h = 3, 1e-3
    rng = np.random.default_rng(4)
    w = np.zeros(ws.size(n, 4))
    w[ws.N], w[ws.H], w[ws.EVERY] = n, h, 7
    w[ws.rows_slice(n, ws.ALPHA)] = [0.5, 0.9, 1.3]
    alpha = w[ws.rows_slice(n, ws.ALPHA)].copy()
    fast = _score.accumulator(n, transient=0.02, settling_tolerance=0.05)
    ref = metrics.new_accumulator(n, transient=0.02, settling_tolerance=0.05)
    for k in range(40):  # crosses the transient at k = 20; errors leave the band now and then
        err = rng.normal(scale=0.2 if k < 30 else 0.01, size=n)
        a1, u, psi_hat = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        m = rng.normal(size=(n, n))
        minv = m @ m.T + n * np.eye(n)
        for r, value in ((ws.ERR, err), (ws.A1, a1), (ws.U, u), (ws.PSIH, psi_hat)):
            w[ws.rows_slice(n, r)] = value
        cond = tde_condition(minv.copy(), w, ws.at(w, ws.ALPHA))
        _score.score(w, fast, k, minv.copy())
        if k % 7 == 0:  # logged rows always get the exact ρ of their step
            assert w[ws.COND] == cond
        metrics.score_step(ref, k, k * h, err, u, a1 - u / alpha, psi_hat, cond)
    np.testing.assert_allclose(fast[: len(ref)], ref, rtol=1e-14, atol=0)
    assert fast[metrics.A_TDE] == 39 and fast[metrics.A_LATE] == 20


def test_condition_max_skips_eigenvalues_only_where_they_cannot_raise_it(two_link):
    """Along a smooth path the compiled ρ max equals the exact every-step max (numpy eigvalsh)
    while most steps skip the eigenvalues (Weyl bound, see tdefx_pin.engine.score)."""
    from tdefx_pin import metrics
    from tdefx_pin.arm_defaults import tde_condition
    from tdefx_pin.engine import score as _score
    from tdefx_pin.engine import workspace as ws

    model, data = two_link.model, two_link.model.createData()
    n, steps = 2, 3000
    w = np.zeros(ws.size(n, 4))
    w[ws.N], w[ws.H], w[ws.EVERY] = n, H, 10**6
    alpha = np.array([0.6, 0.45])
    w[ws.rows_slice(n, ws.ALPHA)] = alpha
    acc = _score.accumulator(n, 1.0, 0.01)
    exact = []
    for k in range(steps):  # the elbow swings twice through its worst pose
        q = np.array([0.3 * np.sin(k / 400), 2.5 * np.sin(k / 250)])
        _score.score(w, acc, k, pin.computeMinverse(model, data, q).copy())
        exact.append(tde_condition(model, data, q, alpha))
    assert acc[metrics.A_COND] == pytest.approx(max(exact), rel=1e-12)
    evaluations = acc[-1]
    assert 1 <= evaluations < 0.5 * steps, evaluations
