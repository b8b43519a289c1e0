"""Sweeps that run: rows, seeding across backends, resume, failures as rows, Dask, the CLI."""

from __future__ import annotations

import json
import os
import signal
import sys

import numpy as np
import pytest

import tdefx_pin.simulator
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.spec import resolve_spec
from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep, read_rows, run_sweep
from tdefx_pin.sweep.cli import main
from tdefx_pin.sweep.output import TIMING_COLUMNS, SummaryCsv
from tdefx_pin.sweep.worker import RunTask, run_task

from .conftest import TWO_LINK

SHORT = {"duration": 0.05, "log_every": 5}


def spec(**kw):
    base = dict(
        robot=str(TWO_LINK),
        axes=[parse_axis("initial_error_scale=0.5,2"), parse_axis("alpha=loguniform:0.4:0.7")],
        samples=2,
        seed=11,
        scenario="uncertain,noise",  # seeded sensor noise: rows depend on each run's seed
        sets={"settling_tolerance": "0.05"},
        simulation=SHORT,
    )
    base.update(kw)
    return SweepSpec(**base)


def comparable(rows):
    """Rows by run id, without the columns that depend on the machine or the worker."""
    return {r["run_id"]: {k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows}


@pytest.fixture(scope="module")
def serial_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    report = run_sweep(spec(), out, backend="serial")
    return out, report


def test_rows_hold_parameters_seed_status_and_metrics(serial_sweep):
    out, report = serial_sweep
    rows = read_rows(out)
    assert report.total == 4 and report.counts == {"ok": 4}
    assert sorted(r["run_id"] for r in rows) == [f"r{i:04d}" for i in range(4)]
    for row in rows:
        summary = json.loads((out / "runs" / row["run_id"] / "summary.json").read_text())
        assert not (out / "runs" / row["run_id"] / "timeseries.npz").exists()
        assert summary["seed"] == int(row["seed"]) and summary["status"] == row["status"] == "ok"
        params = summary["parameters"]
        assert params["controller"]["alpha"] == float(row["alpha"])  # repr reads back exactly
        assert params["simulation"]["initial_error_scale"] == float(row["initial_error_scale"])
        assert params["simulation"]["settling_tolerance"] == 0.05
        assert summary["duration"] == 0.05
        m = summary["metrics"]
        settle = m["settling_time"]
        assert row["settling_time"] == ("" if None in settle else repr(max(settle)))
        assert float(row["tde_rms_error_j2"]) == m["tde_rms_error"][1]
        assert float(row["tde_rms_error"]) == max(m["tde_rms_error"])
        # initial_error = max |ε(0)| = scale · max(|2.1 − 0.2|, |0.3 − 1.0|)
        np.testing.assert_allclose(float(row["initial_error"]),
                                   1.9 * float(row["initial_error_scale"]))  # fmt: skip
    ids = {r["run_id"]: r for r in rows}
    assert ids["r0000"]["initial_error_scale"] == ids["r0001"]["initial_error_scale"] == "0.5"
    assert ids["r0000"]["alpha"] != ids["r0001"]["alpha"]


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_same_seed_same_rows_on_a_process_pool(serial_sweep, tmp_path, workers):
    out, _ = serial_sweep
    run_sweep(spec(), tmp_path, backend="process", workers=workers)
    assert comparable(read_rows(tmp_path)) == comparable(read_rows(out))


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_rows(serial_sweep, tmp_path):
    pytest.importorskip("distributed")
    out, _ = serial_sweep
    report = run_sweep(spec(), tmp_path, backend="dask", workers=2)
    assert report.backend == "dask (local cluster, 2 workers)"
    rows = read_rows(tmp_path)
    assert comparable(rows) == comparable(read_rows(out))
    assert len({r["worker"] for r in rows}) <= 2


def test_resume_runs_only_what_is_missing(serial_sweep, tmp_path, monkeypatch):
    out, _ = serial_sweep
    full = (out / "summary.csv").read_text().splitlines(keepends=True)
    (tmp_path / "summary.csv").write_text("".join(full[:3]) + full[3][:20])  # cut mid-row
    (tmp_path / "sweep.json").write_text((out / "sweep.json").read_text())
    ran = []
    import tdefx_pin.sweep.backends as backends

    def counting(task):
        ran.append(task.run_id)
        return run_task(task)

    monkeypatch.setattr(backends, "run_task", counting)
    report = run_sweep(spec(), tmp_path, backend="serial", resume=True)
    done = {full[1].split(",")[0], full[2].split(",")[0]}
    assert report.skipped == 2 and sum(report.counts.values()) == 2
    assert sorted(ran) == sorted({f"r{i:04d}" for i in range(4)} - done)
    assert comparable(read_rows(tmp_path)) == comparable(read_rows(out))
    ran.clear()
    run_sweep(spec(), tmp_path, backend="serial", resume=True)
    assert ran == []


def test_existing_sweep_needs_resume_and_the_same_arguments(serial_sweep):
    out, _ = serial_sweep
    with pytest.raises(ConfigError, match="pass resume=True"):  # Python words (run_sweep)
        run_sweep(spec(), out, backend="serial")
    with pytest.raises(ConfigError, match="different 'seed'"):
        run_sweep(spec(seed=12), out, backend="serial", resume=True)


def test_failed_and_diverged_runs_are_rows(tmp_path, monkeypatch):
    real = tdefx_pin.simulator.prepare_run

    def flaky(spec, *args, **kw):
        if spec.simulation.initial_error_scale == 2.0:
            raise RuntimeError("solver blew up")
        return real(spec, *args, **kw)

    monkeypatch.setattr(tdefx_pin.simulator, "prepare_run", flaky)
    s = spec(axes=[parse_axis("initial_error_scale=1,2"), parse_axis("alpha=0.6,5")], samples=1)
    report = run_sweep(s, tmp_path, backend="serial")
    rows = {(r["initial_error_scale"], r["alpha"]): r for r in read_rows(tmp_path)}
    assert report.counts == {"ok": 1, "diverged": 1, "failed": 2}
    assert rows[("1.0", "0.6")]["status"] == "ok"
    div = rows[("1.0", "5.0")]
    assert div["status"] == "diverged" and div["settling_time"] == ""
    assert div["error"].startswith("diverged at t = ")
    assert float(div["simulated_time"]) < 0.05
    for alpha in ("0.6", "5.0"):
        failed = rows[("2.0", alpha)]
        assert failed["status"] == "failed" and failed["error"] == "RuntimeError: solver blew up"
        assert failed["settling_time"] == "" and failed["rms_error"] == ""
        js = json.loads((tmp_path / "runs" / failed["run_id"] / "summary.json").read_text())
        assert js["status"] == "failed" and js["sweep"]["values"]["alpha"] == float(alpha)


def test_worker_never_raises():
    data = resolve_spec(str(TWO_LINK), flags={"duration": 0.01}).to_dict()
    data["robot"]["source"] = "/nonexistent/arm.urdf"
    task = RunTask("r9", data)
    outcome = run_task(task)
    assert outcome.status == "failed" and "does not exist" in outcome.error


def test_keep_series_writes_the_time_series(tmp_path):
    s = spec(axes=[parse_axis("initial_error_scale=1")], samples=1, keep_series=True)
    run_sweep(s, tmp_path, backend="serial")
    with np.load(tmp_path / "runs" / "r0000" / "timeseries.npz") as npz:
        assert npz["error"].shape == (100, 2)


def test_cli_runs_a_sweep(tmp_path, capsys):
    out = tmp_path / "cli"
    argv = [str(TWO_LINK), "--vary", "initial_error_scale=0.1,1", "--duration", "0.02",
            "--backend", "serial", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert "2 runs: 2 ok" in capsys.readouterr().out
    rows = read_rows(out)
    assert [r["initial_error_scale"] for r in sorted(rows, key=lambda r: r["run_id"])] == [
        "0.1", "1.0"
    ]  # fmt: skip
    assert "settling_time" in rows[0]
    assert main([*argv, "--resume"]) == 0
    assert "2 already done" in capsys.readouterr().out
    assert len(read_rows(out)) == 2


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--vary", "kapa1=1,2"], "Did you mean 'kappa1'"),
        (
            ["--vary", "mu1=0.5,1.5"],
            "run r0001 (mu1=1.5): tdefxfsmc parameter 'mu1' = 1.5 is outside",
        ),
        (["--vary", "alpha=uniform:0.1:1"], "need --samples N"),
        (["--vary", "seed=1,2"], "derives every run's seed"),
        (["--vary", "alpha=1,2", "--set", "alpha=3"], "both varied"),
        (["--vary", "duration=1,2", "--duration", "3"], "both varied"),
        (["--vary", "log_every=2.5"], "'log_every' must be an integer"),
        (["--backend", "mpi"], "Valid choices: batch, dask, process, serial"),
        (["--scheduler", "tcp://x:1"], "--scheduler is for --backend dask"),
        (["--workers", "0"], "--workers must be an integer >= 1"),
        (
            ["--controller", "pid"],
            "Valid choices: aftfosmc, afxsmc, ctc, tdc, tde-nftsmc, tdefxfsmc",
        ),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, args, needle):
    argv = [str(TWO_LINK), "--duration", "0.01", "--out", str(tmp_path / "o"), *args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_missing_dask_names_the_install_command(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    argv = [str(TWO_LINK), "--duration", "0.01", "--backend", "dask", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "pip install 'tdefx-pin[sweep]'" in capsys.readouterr().err


def crash_on_r0001(task):
    """Runs in a pool worker: kills the process for one run (like a segfault would)."""

    if task.run_id == "r0001":
        os._exit(1)
    return run_task(task)


def tiny_tasks(n):
    """``n`` planned runs of 0.01 s (ids r0000, r0001, ...)."""
    scales = ",".join(str(1.0 + i) for i in range(n))
    axes = [parse_axis(f"initial_error_scale={scales}")]
    return plan_sweep(SweepSpec(str(TWO_LINK), axes, simulation={"duration": 0.01})).tasks


@pytest.mark.slow
def test_a_run_that_kills_its_worker_each_time_is_crashed_and_the_rest_go_on(caplog):
    from tdefx_pin.sweep.backends import ATTEMPTS, ProcessBackend

    with ProcessBackend(1, task_fn=crash_on_r0001) as be:
        outcomes = {o.run_id: o for o in be.run(tiny_tasks(4))}
    assert sorted(outcomes) == ["r0000", "r0001", "r0002", "r0003"]
    crashed = outcomes["r0001"]
    assert crashed.status == "crashed" and crashed.summary is None
    assert f"died each of the {ATTEMPTS} times" in crashed.error and "exit 1" in crashed.error
    assert all(outcomes[r].status == "ok" for r in ("r0000", "r0002", "r0003"))
    assert "running it again" in caplog.text  # the first death was retried


HEADER = ["run_id", "status", "seed", "error"]


def test_a_row_cut_inside_a_cell_loses_no_later_row(tmp_path, caplog):
    """A line break inside an error text was a quoted multi-line cell: cut there, the file
    swallowed every row appended after it."""
    path = tmp_path / "summary.csv"
    table = SummaryCsv(path, HEADER, resume=False)
    table.append({"run_id": "r0", "status": "ok", "seed": "1", "error": ""})
    table.append({"run_id": "r1", "status": "ok", "seed": "2", "error": 'a, "b"\nsecond\r\nthird'})
    table.close()
    lines = path.read_text().split("\n")
    assert len(lines) == 4 and lines[-1] == ""  # header, two rows: no line break in a cell
    assert read_rows(tmp_path)[1]["error"] == 'a, "b"\\nsecond\\nthird'
    path.write_text(path.read_text()[: -len('cond\\nthird"\n')])  # a crash cuts r1 in its cell
    table = SummaryCsv(path, HEADER, resume=True)
    assert table.done_ids == {"r0"}
    assert "dropped its last line, cut by a crash" in caplog.text
    table.append({"run_id": "r1", "status": "ok", "seed": "2", "error": ""})
    table.append({"run_id": "r2", "status": "ok", "seed": "3", "error": ""})
    table.close()
    assert [r["run_id"] for r in read_rows(tmp_path)] == ["r0", "r1", "r2"]


def test_the_reader_drops_torn_and_malformed_lines_with_a_warning(tmp_path, caplog):
    (tmp_path / "summary.csv").write_text(
        'run_id,status,seed,error\nr0,ok,1,\nr1,ok\nr2,ok,3,"never closed\nr3,ok,4,\nr4,o'
    )
    assert [r["run_id"] for r in read_rows(tmp_path)] == ["r0", "r3"]
    assert "dropped line 3" in caplog.text and "dropped line 4" in caplog.text
    assert "dropped its last line" in caplog.text


def test_resume_reruns_failed_and_crashed_rows_and_says_so(tmp_path, monkeypatch, capsys):
    """--resume counted a failed row as done and never ran it again."""
    real = tdefx_pin.simulator.prepare_run
    broken = {2.0}

    def flaky(spec, *args, **kw):
        if spec.simulation.initial_error_scale in broken:
            raise RuntimeError("licence server down\ntry later")
        return real(spec, *args, **kw)

    monkeypatch.setattr(tdefx_pin.simulator, "prepare_run", flaky)
    out = tmp_path / "o"
    argv = [str(TWO_LINK), "--vary", "initial_error_scale=0.5,1,2", "--duration", "0.02",
            "--backend", "serial", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert "3 runs: 1 failed, 2 ok" in capsys.readouterr().out
    text = (out / "summary.csv").read_text()
    assert "licence server down\\ntry later" in text
    first = {r["run_id"]: r for r in read_rows(out)}
    crashed = first["r0001"]["seed"]
    (out / "summary.csv").write_text(text.replace("r0001,ok,", "r0001,crashed,"))
    broken.clear()
    assert main([*argv, "--resume"]) == 0
    said = capsys.readouterr().out
    assert "--resume: running the 1 failed and 1 crashed runs again" in said
    assert "3 runs (1 already done): 2 ok" in said
    rows = read_rows(out)
    assert sorted((r["run_id"], r["status"]) for r in rows) == [
        ("r0000", "ok"), ("r0001", "ok"), ("r0002", "ok")
    ]  # fmt: skip
    assert {r["run_id"]: r["seed"] for r in rows}["r0001"] == crashed
    js = json.loads((out / "runs" / "r0002" / "summary.json").read_text())
    assert js["status"] == "ok"  # the rerun replaced the failed run's files


def test_sigterm_handler_is_restored_after_the_sweep(tmp_path):
    before = signal.getsignal(signal.SIGTERM)
    argv = [str(TWO_LINK), "--duration", "0.01", "--backend", "serial", "--out",
            str(tmp_path / "o"), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    assert signal.getsignal(signal.SIGTERM) is before


def test_a_sweep_run_is_the_tdefx_sim_run_with_the_same_settings(tmp_path):
    from tdefx_pin.cli import main as sim_main

    common = [str(TWO_LINK), "--duration", "0.02", "--reference", "sinusoid"]
    assert sim_main([*common, "--set", "initial_error_scale=2", "--set", "alpha=0.5",
                     "--out", str(tmp_path / "sim"), "--quiet"]) == 0  # fmt: skip
    assert main([*common, "--vary", "initial_error_scale=2", "--set", "alpha=0.5",
                 "--backend", "serial", "--out", str(tmp_path / "sw"), "--quiet"]) == 0  # fmt: skip
    sim = json.loads((tmp_path / "sim" / "summary.json").read_text())
    run = json.loads((tmp_path / "sw" / "runs" / "r0000" / "summary.json").read_text())
    timing = {"wall_time_s", "control_steps_per_s"}
    assert {k: v for k, v in run["metrics"].items() if k not in timing} == {
        k: v for k, v in sim["metrics"].items() if k not in timing
    }
    for section in ("controller", "scenario", "robot", "initial", "reference"):
        assert run["parameters"][section] == sim["parameters"][section], section
    assert run["seed"] != sim["seed"]  # the sweep hands each run its own seed


def test_repetitions_differ_only_by_their_seed(tmp_path):
    s = spec(axes=[], samples=2)
    run_sweep(s, tmp_path / "a", backend="serial")
    run_sweep(s, tmp_path / "b", backend="serial")
    a, b = comparable(read_rows(tmp_path / "a")), comparable(read_rows(tmp_path / "b"))
    assert a == b
    r0, r1 = a["r0000"], a["r0001"]
    assert r0["seed"] != r1["seed"]
    assert r0["tde_rms_error"] != r1["tde_rms_error"]  # the noise follows the run's seed


def test_varied_controller_gains_reach_the_controller_over_the_sidecar(tmp_path):
    """two_link.toml sets the paper's gains in [controller.tdefxfsmc]; --vary must win."""
    out = tmp_path / "v"
    argv = [str(TWO_LINK), "--duration", "0.01", "--out", str(out), "--backend", "serial",
            "--vary", "mu1=0.5,0.95", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    used = sorted(
        json.loads(p.read_text())["parameters"]["controller"]["mu1"]
        for p in (out / "runs").glob("*/summary.json")
    )
    assert used == [0.5, 0.95]
