"""The engine's kernels against independent references, and the engine's stops and variants.

Kernels: the SOE step against FractionalOperator's numpy step, the Jacobi eigenvalues against
LAPACK, the scoring kernel against ``metrics.score_step``, the vectorised reference blocks
against the per-sample reference. Runs: variants and every kind of stop against the oracle
loop of ``tests/oracle_loop.py`` (tests/test_engine.py holds every controller and scenario).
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
from tdefx_pin.engine.jit import compiled
from tdefx_pin.fractional import FractionalOperator, grunwald_letnikov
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


@pytest.mark.skipif(not compiled(), reason="compares the compiled step (TDEFX_PIN_FAST=0 here)")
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


def same_as_oracle(robot, controller="tdefxfsmc", scenario="uncertain", params=None, **settings):
    """Run the engine and the oracle loop on the same prepared run; return the engine's result."""
    from tdefx_pin import simulator
    from tdefx_pin.spec import CallLayer, resolve_call

    from .oracle_loop import run_oracle
    from .test_engine import assert_same

    settings = {"log_every": 1, **settings}
    reference = settings.pop("reference", None)
    got = tp.simulate(robot, tp.make_controller(controller, robot, **(params or {})), scenario,
                      reference=reference, **settings)  # fmt: skip
    ctrl = tp.make_controller(controller, robot, **(params or {}))
    spec = resolve_call(robot, ctrl, CallLayer(scenario, reference=reference, overrides=settings))
    ref = run_oracle(simulator.prepare_run(spec, robot))
    assert_same(got, ref, rtol=1e-6 if got.status == "diverged" else 1e-9)
    return got


def test_paper_run_crosses_reference_chunks_like_the_oracle(two_link):
    same_as_oracle(two_link, duration=0.21)  # 2100 steps: three reference chunks


@pytest.mark.parametrize(
    ("scenario", "settings"),
    [("nominal", {"acceleration": "exact"}), ("uncertain", {"reference": "sinusoid"})],
)
def test_variants_equal_the_oracle(two_link, scenario, settings):
    same_as_oracle(two_link, scenario=scenario, duration=0.05, **settings)


def test_seven_joint_run_equals_the_oracle():
    same_as_oracle(tp.load_robot(os.path.join(ROBOTS, "planar_7link.urdf")), duration=0.03)


@pytest.mark.parametrize(
    ("setting", "cause"),
    [({"max_torque": 1500.0}, "torque"), ({"max_velocity": 0.5}, "velocity")],
)
def test_stops_equal_the_oracle(two_link, setting, cause):
    got = same_as_oracle(two_link, duration=0.05, **setting)
    assert got.status == "diverged"
    assert cause in got.summary["divergence"]["cause"]
    assert 0 < len(got.arrays["t"]) < 500


def test_stop_at_the_first_step(two_link):
    """No row logged at all (the first torque is over the bound): metrics are null, no crash."""
    got = same_as_oracle(two_link, duration=0.01, max_torque=500.0)
    assert got.status == "diverged" and len(got.arrays["t"]) == 0
    assert got.metrics["max_abs_error"] == [None, None]


def test_diverging_arm_stops_like_the_oracle():
    robot = tp.load_robot("ur5")  # alpha = 0.6 violates the TDE condition on this arm
    got = same_as_oracle(robot, params={"alpha": 0.6}, duration=0.3)
    assert got.status == "diverged"


def test_a_joint_the_engine_cannot_simulate_is_refused_in_one_line():
    from tdefx_pin.engine.runner import joint_geometry

    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")  # nq = 4, nv = 3
    with pytest.raises(tp.ConfigError, match=r"nq = 4, nv = 3.*lock"):
        joint_geometry(model)


def test_everything_works_without_numba(tmp_path):
    """A fresh interpreter in which ``import numba`` fails runs the same kernels as Python."""
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import tdefx_pin as tp\n"
        f"r = tp.load_robot({os.path.join(ROBOTS, 'two_link.urdf')!r})\n"
        "res = tp.simulate(r, tp.make_controller('tdefxfsmc', robot=r), duration=0.01)\n"
        "op = tp.FractionalOperator(-0.5, 1e-4, 2)\n"
        "print(res.summary['engine'], res.status, op._kernel)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["python", "ok", "None"]


def test_compiled_scoring_matches_score_step():
    """_score.score adds a step to the metrics accumulator exactly as the plain oracle."""
    from tdefx_pin import metrics
    from tdefx_pin.engine import score as _score
    from tdefx_pin.engine import workspace as ws
    from tdefx_pin.engine.truth import tde_condition

    from .oracle_metrics import score_step

    n, h = 3, 1e-3
    rng = np.random.default_rng(4)
    w = np.zeros(ws.size(n, n, 4))
    w[ws.N], w[ws.NQ], w[ws.H], w[ws.EVERY] = n, n, h, 7
    w[ws.PSI_ON] = w[ws.COND_ON] = 1.0
    w[ws.rows_slice(n, ws.ALPHA)] = w[ws.rows_slice(n, ws.ALPHA_B)] = [0.5, 0.9, 1.3]
    alpha = w[ws.rows_slice(n, ws.ALPHA)].copy()
    fast = _score.accumulator(n, transient=0.02, settling_tolerance=0.05)
    ref = metrics.new_accumulator(n, transient=0.02, settling_tolerance=0.05)
    for k in range(40):  # crosses the transient at k = 20; errors leave the band now and then
        err = rng.normal(scale=0.2 if k < 30 else 0.01, size=n)
        a1, u, psi_hat = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        dq = rng.normal(scale=3.0, size=n)  # the plant's q̇ at the step: max|q̇| (R_VMAX)
        m = rng.normal(size=(n, n))
        minv = m @ m.T + n * np.eye(n)
        u_rep = u + rng.normal(size=n)  # a fault: the drives report more than acts
        for r, value in ((ws.ETRUE, err), (ws.A1, a1), (ws.UAPP, u), (ws.UREP, u_rep),
                         (ws.PSIH, psi_hat), (ws.V, dq)):  # fmt: skip
            w[ws.rows_slice(n, r)] = value
        cond = tde_condition(minv.copy(), w, ws.at(w, ws.ALPHA_B))
        _score.score(w, fast, k, minv.copy())
        if k % 7 == 0:  # logged rows always get the exact ρ of their step
            assert w[ws.COND] == cond
        score_step(ref, k, k * h, err, u, a1 - u_rep / alpha, psi_hat, cond, dq=dq)
    np.testing.assert_allclose(fast[: len(ref)], ref, rtol=1e-14, atol=0)
    assert np.all(metrics.max_speed(fast, n) > 3.0)  # the row was filled, not left at 0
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
    w = np.zeros(ws.size(n, n, 4))
    w[ws.N], w[ws.NQ], w[ws.H], w[ws.EVERY], w[ws.COND_ON] = n, n, H, 10**6, 1.0
    alpha = np.array([0.6, 0.45])
    w[ws.rows_slice(n, ws.ALPHA)] = w[ws.rows_slice(n, ws.ALPHA_B)] = alpha
    acc = _score.accumulator(n, 1.0, 0.01)
    exact = []
    for k in range(steps):  # the elbow swings twice through its worst pose
        q = np.array([0.3 * np.sin(k / 400), 2.5 * np.sin(k / 250)])
        _score.score(w, acc, k, pin.computeMinverse(model, data, q).copy())
        exact.append(tde_condition(model, data, q, alpha))
    assert acc[metrics.A_COND] == pytest.approx(max(exact), rel=1e-12)
    evaluations = acc[-1]
    assert 1 <= evaluations < 0.5 * steps, evaluations
