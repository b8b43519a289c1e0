"""The batch sweep backend: lock-step runs give the rows of one run at a time.

Reference: ``--backend serial`` (each run alone through :func:`tdefx_pin.simulator.run_spec`). A
batched run must give the same row, every number to 1e-9 relative; ``rnea_residual`` (a
rounding-level check, ~1e-14 of the torque) to 1e-9 of the run's peak torque, and the energy
balance (rounding-level too, ~1e-16 of the energy that flowed) to 1e-9 of that energy scale.
"""

from __future__ import annotations

import json
import logging
import math
import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

import tdefx_pin as tp
from tdefx_pin import engine
from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep, read_rows, run_sweep
from tdefx_pin.sweep.backends import BACKENDS
from tdefx_pin.sweep.batch import BatchBackend, _shards, prepare_engine, run_shard
from tdefx_pin.sweep.factory import make_backend
from tdefx_pin.sweep.output import TIMING_COLUMNS

from .conftest import ROOT, TWO_LINK

#: The tests of batched runs need the compiled kernels in this process (else all fall back).
compiled_only = pytest.mark.skipif(not engine.compiled(), reason="the batch loop needs numba")

REL = 1e-9


def sweep_spec(axes: str, **kw) -> SweepSpec:
    base = dict(robot=str(TWO_LINK), axes=[parse_axis(a) for a in axes.split(";")],
                simulation={"duration": 0.05})  # fmt: skip
    base.update(kw)
    return SweepSpec(**base)


def rows_of(spec: SweepSpec, out, backend: str, workers: int = 1) -> dict[str, dict]:
    run_sweep(spec, out, backend=backend, workers=workers)
    return {r["run_id"]: r for r in read_rows(out)}


def assert_batched_here(rows: dict[str, dict]) -> None:
    """Every row came from this process: the runs were batched, not sent to the fallback."""
    here = f"{os.uname().nodename}:{os.getpid()}"
    assert {r["worker"] for r in rows.values()} == {here}


def assert_same_rows(ref: dict[str, dict], got: dict[str, dict]) -> None:
    assert sorted(ref) == sorted(got)
    for rid, row in ref.items():
        other = got[rid]
        peak = float(row["max_abs_torque"] or 1.0)
        for key, value in row.items():
            if key in TIMING_COLUMNS:
                continue
            try:
                a, b = float(value), float(other[key])
            except ValueError:  # text (status, error) and empty cells: exactly equal
                assert value == other[key], (rid, key, value, other[key])
                continue
            if math.isnan(a):
                assert math.isnan(b), (rid, key)
            elif key == "rnea_residual":
                assert abs(a - b) <= REL * peak, (rid, key, a, b)
            elif key.startswith("energy_balance_residual"):  # relative = residual / scale [J]
                rel = float(row["energy_balance_residual_relative"] or 0.0)
                scale = a / rel if key == "energy_balance_residual" and rel > 0 else 1.0
                assert abs(a - b) <= REL * scale, (rid, key, a, b)
            else:
                assert abs(a - b) <= REL * max(abs(a), 1e-300), (rid, key, a, b)


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """Runs that settle, one whose error is huge, and one that diverges early (alpha = 5)."""
    spec = sweep_spec("initial_error_scale=0.5,30;alpha=0.6,5")
    out = tmp_path_factory.mktemp("serial")
    return spec, rows_of(spec, out, "serial"), out


@compiled_only
def test_batch_gives_the_serial_rows_including_a_diverged_run(mixed, tmp_path):
    spec, serial, serial_dir = mixed
    statuses = sorted(r["status"] for r in serial.values())
    assert statuses == ["diverged", "diverged", "ok", "ok"]  # the test covers both kinds
    batch = rows_of(spec, tmp_path, "batch")
    assert_batched_here(batch)
    assert_same_rows(serial, batch)
    shares = [json.loads((tmp_path / "runs" / rid / "summary.json").read_text()) for rid in batch]
    info = shares[0]["batch"]
    assert info["runs"] == 4 and all(s["batch"] == info for s in shares)
    assert info["run_steps"] == sum(s["steps"] for s in shares)
    loop = sum(s["metrics"]["wall_time_s"] for s in shares)
    assert loop == pytest.approx(info["wall_time_s"], rel=1e-9)  # the shares add up
    for rid, got in zip(batch, shares, strict=True):  # summary.json: the run alone's
        ref = json.loads((serial_dir / "runs" / rid / "summary.json").read_text())
        for key in ("status", "spec", "parameters", "tde_stability", "divergence", "steps"):
            assert got[key] == ref[key], (rid, key)


@compiled_only
def test_a_diverged_run_drops_out_and_keeps_its_logged_rows():
    """Engine level: the diverged run stops where it stops alone; the others run on."""
    from tdefx_pin.engine.batch import BatchLoop
    from tdefx_pin.spec import RunSpec
    from tdefx_pin.sweep.worker import spec_robot as _robot

    plan = plan_sweep(sweep_spec("alpha=0.6,5,0.5"))

    def loops():
        out = []
        for task in plan.tasks:
            spec = RunSpec.from_dict(task.spec)
            out.append(prepare_engine(spec, _robot(spec))[1])
        return out

    alone = [lp.run() for lp in loops()]
    batch = BatchLoop(loops()).run()
    assert alone[1].stop is not None and 0 < alone[1].done < alone[0].done  # diverged early
    assert batch.run_steps == sum(o.done for o in alone)
    for a, b in zip(alone, batch.outcomes, strict=True):
        assert (a.done, a.rows, a.stop is None) == (b.done, b.rows, b.stop is None)
        if a.stop is not None:
            assert a.stop[:2] == b.stop[:2]
            np.testing.assert_allclose(b.stop[2], a.stop[2], rtol=REL)
        for key, x in a.logs.items():
            y = b.logs[key]
            assert x.shape == y.shape
            column = a.logs["u"] if key == "rnea_residual" else x  # a rounding-level residual
            scale = np.nanmax(np.abs(column[: a.rows])) if a.rows else 1.0
            np.testing.assert_allclose(y[: b.rows], x[: a.rows], rtol=0, atol=REL * scale)
        np.testing.assert_allclose(b.acc, a.acc, rtol=REL, atol=0)


@compiled_only
def test_runs_of_different_length_and_logging_share_a_batch(tmp_path):
    spec = sweep_spec("duration=0.02,0.05;log_every=1,7", simulation={})
    serial = rows_of(spec, tmp_path / "s", "serial")
    batch = rows_of(spec, tmp_path / "b", "batch")
    assert_batched_here(batch)
    assert_same_rows(serial, batch)
    assert sorted(float(r["simulated_time"]) for r in serial.values()) == [0.02, 0.02, 0.05, 0.05]


@compiled_only
def test_keep_series_writes_the_serial_time_series(tmp_path):
    spec = sweep_spec("initial_error_scale=0.5,2", keep_series=True)
    rows_of(spec, tmp_path / "s", "serial")
    rows_of(spec, tmp_path / "b", "batch")
    for rid in ("r0000", "r0001"):
        a = np.load(tmp_path / "s" / "runs" / rid / "timeseries.npz")
        b = np.load(tmp_path / "b" / "runs" / rid / "timeseries.npz")
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            x, y = a[key], b[key]
            column = a["u"] if key == "rnea_residual" else x  # a rounding-level residual
            scale = np.max(np.abs(column)) if x.size else 1.0
            np.testing.assert_allclose(y, x, rtol=0, atol=REL * max(scale, 1e-300), err_msg=key)


@compiled_only
def test_runs_it_cannot_batch_go_to_the_process_backend_with_a_log_line(tmp_path, caplog):
    spec = sweep_spec("initial_error_scale=0.5,2", sets={"substeps": 2},
                      simulation={"duration": 0.02})  # fmt: skip
    serial = rows_of(spec, tmp_path / "s", "serial")
    with caplog.at_level(logging.WARNING, logger="tdefx_pin.sweep.batch"):
        batch = rows_of(spec, tmp_path / "b", "batch")
    assert_same_rows(serial, batch)
    assert "2 runs not batched (substeps > 1): on the process backend" in caplog.text
    assert {r["worker"] for r in batch.values()} != {f"{os.uname().nodename}:{os.getpid()}"}


@compiled_only
def test_a_shard_keeps_bad_runs_as_failed_rows_and_defers_the_unbatchable():
    plan = plan_sweep(sweep_spec("initial_error_scale=0.5,2", simulation={"duration": 0.01}))
    good, other = plan.tasks
    broken = type(good)(good.run_id, {**good.spec, "robot": {**good.spec["robot"],
                                      "source": "/nonexistent/arm.urdf"}})  # fmt: skip
    tdc = plan_sweep(sweep_spec("initial_error_scale=1", sets={"substeps": 2})).tasks[0]
    tdc = type(tdc)("r0009", tdc.spec)
    res = run_shard(_shards([broken, other, tdc], 1, 1)[0])
    by_id = {o.run_id: o for o in res.outcomes}
    assert by_id["r0000"].status == "failed" and "does not exist" in by_id["r0000"].error
    assert by_id["r0001"].status == "ok"
    assert [(t.run_id, why) for t, why in res.deferred] == [("r0009", "substeps > 1")]


def test_shards_cover_every_run_once_in_order():
    plan = plan_sweep(sweep_spec("initial_error_scale=linspace:0.5:2:7"))
    for count in (1, 2, 3, 7, 9):
        shards = _shards(plan.tasks, count, 1)
        assert len(shards) == min(count, 7)
        flat = [t.run_id for s in shards for t in s.tasks]
        assert flat == [t.run_id for t in plan.tasks]
        assert max(len(s.tasks) for s in shards) - min(len(s.tasks) for s in shards) <= 1


@compiled_only
@pytest.mark.slow
def test_two_worker_processes_give_the_serial_rows(mixed, tmp_path):
    spec, serial, _ = mixed
    batch = rows_of(spec, tmp_path, "batch", workers=2)
    assert_same_rows(serial, batch)
    assert len({r["worker"] for r in batch.values()}) == 2  # one shard per worker


def test_the_backend_is_registered_and_defaults_to_one_process():
    assert "batch" in BACKENDS
    be = make_backend("batch")
    assert isinstance(be, BatchBackend) and be.workers == 1 and be.describe() == "batch (1 worker)"
    assert make_backend("batch", workers=3).describe() == "batch (3 workers)"


@given(seed=st.integers(0, 2**32 - 1), scale=st.sampled_from([1e-6, 1.0, 1e3]))
def test_batch_stage3_writes_pin_integrate_of_its_own_step(two_link, seed, scale):
    """The kernel's QN (q + dq) is pin.integrate(q, dq) of the step's own increment, bit for bit,
    and row j of its outputs is run idx[j]'s."""
    from tdefx_pin.engine import workspace as ws
    from tdefx_pin.engine.batch import batch_arrays, batch_entries
    from tdefx_pin.engine.loop import RunPath

    n, rng = 2, np.random.default_rng(seed)
    W = np.zeros((2, ws.size(n, n, 1)))
    W[:, ws.N], W[:, ws.NQ], W[:, ws.CHUNK] = n, n, 1
    W[:, ws.H] = W[:, ws.DT_RK] = 1e-3
    for r in range(2):
        W[r, ws.rows_slice(n, ws.JQ)] = np.arange(n)  # JKIND = 0: lines
        W[r, ws.qrow_slice(n, n, ws.Q)] = rng.uniform(-3, 3, n) * scale
        for row in (ws.V, ws.VS, ws.ACCQ, ws.ACCV):
            W[r, ws.rows_slice(n, row)] = rng.uniform(-3, 3, n) * scale
    B = batch_arrays(W, np.zeros((2, 1)), np.zeros((2, 1)), np.zeros((2, 1, 1)), n)
    B.AB[:] = rng.uniform(-50, 50, (2, n)) * scale
    B.idx[:] = idx = np.array([1, 0], dtype=np.int64)
    batch_entries(RunPath(0, False, False, False))["stage3"](B, 2)  # as a batch calls it
    QN, QB, VB = B.QN, B.QB, B.VB
    for j, r in enumerate(idx):
        q, dq = W[r, ws.qrow_slice(n, n, ws.Q)], W[r, ws.rows_slice(n, ws.DQ)]
        assert np.array_equal(QN[j], pin.integrate(two_link.model, q, dq))
        assert np.array_equal(QB[j], W[r, ws.qrow_slice(n, n, ws.QS)])
        assert np.array_equal(VB[j], W[r, ws.rows_slice(n, ws.VS)])


def test_a_continuous_joint_cannot_batch():
    """The batch forms pin.integrate as q + dq: only line joints (a continuous one is a circle)."""
    from types import SimpleNamespace

    from tdefx_pin.engine.batch import batchable

    model = pin.Model()
    model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    assert "not a line" in batchable(SimpleNamespace(plant=SimpleNamespace(model=model)))


def test_the_batch_inverse_mass_matrix_is_computeminverse():
    """The batch's M⁻¹ (RNEA at v = 0 under unit accelerations, no gravity, inverted in place by
    spd_inverse) equals computeMinverse to rounding, on a 7-joint arm at random poses."""
    from tdefx_pin.engine.batch import spd_inverse

    model = pin.buildModelFromUrdf(str(ROOT / "robots" / "planar_7link.urdf"))
    n, R = model.nv, 5
    free = model.copy()
    free.gravity = pin.Motion.Zero()
    pool = pin.ModelPool(free, 1)
    q = np.random.default_rng(0).uniform(-3, 3, (R, n))
    QR, out = np.repeat(q, n, axis=0), np.zeros((R * n, n))
    pin.rneaInParallel(1, pool, QR.T, np.zeros((R * n, n)).T, np.tile(np.eye(n), (R, 1)).T, out.T)
    data = model.createData()
    for r in range(R):
        mass = out.reshape(R, n, n)[r]
        crba = pin.crba(model, data, q[r])
        crba = np.triu(crba) + np.triu(crba, 1).T
        np.testing.assert_allclose(mass, crba, rtol=0, atol=1e-12 * np.abs(crba).max())
        spd_inverse(mass)
        ref = pin.computeMinverse(model, data, q[r])
        ref = np.triu(ref) + np.triu(ref, 1).T
        np.testing.assert_allclose(mass, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_without_numba_every_run_falls_back_and_says_why(tmp_path):
    """TDEFX_PIN_FAST=0: the batch backend runs everything on the process backend."""
    argv = [sys.executable, "-m", "tdefx_pin.sweep.cli", str(TWO_LINK), "--vary",
            "initial_error_scale=0.5,2", "--duration", "0.01", "--backend", "batch",
            "--out", str(tmp_path / "o")]  # fmt: skip
    env = {**os.environ, engine.ENV_VAR: "0"}
    proc = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "2 runs not batched (the kernels run as plain Python" in proc.stderr
    rows = read_rows(tmp_path / "o")
    assert sorted(r["status"] for r in rows) == ["ok", "ok"]


@compiled_only
def test_a_seven_joint_arm_gives_the_serial_rows(tmp_path):
    """n = 7: the stacked layouts (n copies of q per run, M⁻¹ blocks) beyond the paper's arm."""
    arm = str(ROOT / "robots" / "planar_7link.urdf")
    spec = sweep_spec("initial_error_scale=0.5,2,8", robot=arm, simulation={"duration": 0.02})
    serial = rows_of(spec, tmp_path / "s", "serial")
    batch = rows_of(spec, tmp_path / "b", "batch")
    assert_batched_here(batch)
    assert_same_rows(serial, batch)


@compiled_only
@pytest.mark.parametrize("controller", list(tp.CONTROLLERS))
def test_every_built_in_law_batches_and_gives_the_serial_rows(tmp_path, controller):
    """Every registered law (each dispatches to its own kernel: tests/test_law_registry.py):
    torque laws, and acceleration laws with their nominal RNEA batched in between."""
    spec = sweep_spec("initial_error_scale=0.5,4", controller=controller,
                      scenario="uncertain,noise", simulation={"duration": 0.02})  # fmt: skip
    serial = rows_of(spec, tmp_path / "s", "serial")
    batch = rows_of(spec, tmp_path / "b", "batch")
    assert_batched_here(batch)
    assert_same_rows(serial, batch)  # seeded sensor noise: the engine's own draws per run


@compiled_only
def test_the_composed_scenario_batches_and_gives_the_serial_rows(tmp_path):
    """Drive fault, saturation and seeded noise run in the batch as in the run alone."""
    spec = sweep_spec("initial_error_scale=0.5,4", scenario="uncertain,fault,noise,saturation",
                      sets={"fault_time": 0.01}, simulation={"duration": 0.03})  # fmt: skip
    serial = rows_of(spec, tmp_path / "s", "serial")
    batch = rows_of(spec, tmp_path / "b", "batch")
    assert_batched_here(batch)
    assert_same_rows(serial, batch)
