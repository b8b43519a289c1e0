"""A sweep folder is untrusted input and a sweep owns its --out (issue 19, items 10-12).

One sweep at a time on a folder (the lock of ``tdefx-sim --out``); two rows of one run are
reported, never silently merged; the folder's own files are read only as bounded regular files
(never through a link, never a FIFO or device); a full disk or a hang-up stops a sweep as a
fault (exit 3, rows kept, ``--resume``).
"""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.sweep import read_rows
from tdefx_pin.sweep.cli import main
from tdefx_pin.sweep.output import TIMING_COLUMNS

from .conftest import SWEEP_ARGS as ARGS
from .conftest import TWO_LINK, copy_of, read_in_a_bounded_child


def lines_of(path: Path) -> list[str]:
    return path.read_text().splitlines(keepends=True)


# --- item 10: one sweep per --out ------------------------------------------------------------


def test_a_sweep_is_refused_while_another_process_holds_the_out_lock(tmp_path, capsys):
    """Two sweeps on one --out both ran and every row was written twice."""
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from tdefx_pin.run_dir import OutLock; "
         "OutLock(sys.argv[1]).acquire(); print('held', flush=True); time.sleep(600)",
         str(tmp_path / "o")],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        assert main([*ARGS, "--out", str(tmp_path / "o")]) == 2
    finally:
        holder.kill()
        holder.wait()
    err = capsys.readouterr().err
    assert f"process {holder.pid} holds .o.tdefx-lock" in err, err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o" / "summary.csv").exists()  # nothing written beside the holder


def test_the_lock_is_released_after_the_sweep(tmp_path):
    out = tmp_path / "o"
    assert main([*ARGS, "--out", str(out)]) == 0
    assert not (tmp_path / ".o.tdefx-lock").exists()
    assert main([*ARGS, "--out", str(out), "--resume"]) == 0  # the lock is free again


def test_two_rows_of_one_result_are_kept_once_with_a_warning(finished, tmp_path, caplog):
    out = copy_of(finished, tmp_path)
    lines = lines_of(out / "summary.csv")
    header = lines[0].rstrip("\n").split(",")
    twin = lines[1].rstrip("\n").split(",")
    twin[header.index("task_time_s")] = "123.0"  # a second sweep's timing: the same result
    (out / "summary.csv").write_text("".join(lines) + ",".join(twin) + "\n")
    with caplog.at_level(logging.WARNING):
        rows = read_rows(out)
    assert [r["run_id"] for r in rows] == ["r0000", "r0001", "r0002"]
    assert "run 'r0000' has two rows (lines 2 and 5" in caplog.text


def test_two_different_rows_of_one_run_are_refused(finished, tmp_path, capsys):
    """load_sweep silently kept the later of two rows of one run."""
    out = copy_of(finished, tmp_path)
    lines = lines_of(out / "summary.csv")
    header = lines[0].rstrip("\n").split(",")
    twin = lines[1].rstrip("\n").split(",")
    column = next(c for c in header if c.startswith("rms_error") and c not in TIMING_COLUMNS)
    twin[header.index(column)] = "9.5"
    (out / "summary.csv").write_text("".join(lines) + ",".join(twin) + "\n")
    with pytest.raises(ConfigError, match=r"two different rows of run 'r0000' \(lines 2 and 5"):
        read_rows(out)
    pd = pytest.importorskip("pandas")
    del pd
    from tdefx_pin import load_sweep

    with pytest.raises(ConfigError, match="two sweeps wrote into this folder"):
        load_sweep(out)
    assert main([*ARGS, "--out", str(out), "--resume"]) == 2
    assert "two different rows of run 'r0000'" in capsys.readouterr().err


# --- item 11: the folder's own files are untrusted ----------------------------------------------


def _read_rows_in_a_child(out: Path) -> str:
    """``read_rows(out)`` in a child with 2 GB of address space and 120 s (a hang fails)."""
    return read_in_a_bounded_child("read_rows", out, 120)


@pytest.mark.parametrize("kind", ["dev-zero", "fifo", "link-to-a-real-table"])
def test_a_summary_csv_that_is_not_a_regular_file_is_refused_at_once(finished, tmp_path, kind):
    """A link to /dev/zero grew the reader to 3 GB; a FIFO blocked it forever."""
    out = tmp_path / "o"
    out.mkdir()
    table = out / "summary.csv"
    if kind == "dev-zero":
        table.symlink_to("/dev/zero")
    elif kind == "fifo":
        os.mkfifo(table)
    else:  # even a link to a good table: the folder's files are its own
        table.symlink_to(finished / "summary.csv")
    said = _read_rows_in_a_child(out)
    what = {"dev-zero": "a symbolic link", "fifo": "a FIFO", "link-to-a-real-table": "a symbolic"}
    assert f"cannot read {table}: it is {what[kind]}" in said, said


def test_resume_refuses_a_summary_csv_link_and_writes_nothing_through_it(finished, tmp_path):
    out = copy_of(finished, tmp_path)
    victim = tmp_path / "victim.csv"
    victim.write_text("keep me\n")
    (out / "summary.csv").unlink()
    (out / "summary.csv").symlink_to(victim)
    proc = subprocess.run(
        [sys.executable, "-m", "tdefx_pin.sweep.cli", *ARGS, "--out", str(out), "--resume"],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "summary.csv: it is a symbolic link" in proc.stderr
    assert victim.read_text() == "keep me\n"


def test_a_sweep_writes_no_run_file_through_a_planted_runs_link(tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "o"
    out.mkdir()
    (out / "runs").symlink_to(elsewhere)
    assert main([*ARGS, "--out", str(out)]) == 2
    assert "runs is a symbolic link, not a folder written by tdefx-sweep" in capsys.readouterr().err
    assert list(elsewhere.iterdir()) == []


def test_a_planted_run_folder_link_is_refused(tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "o"
    (out / "runs").mkdir(parents=True)
    (out / "runs" / "r0001").symlink_to(elsewhere)
    assert main([*ARGS, "--out", str(out)]) == 2
    assert "r0001 is a symbolic link" in capsys.readouterr().err
    assert list(elsewhere.iterdir()) == []


def test_a_row_not_in_the_plan_is_dropped_and_said(finished, tmp_path, caplog, capsys):
    """A row r9999 in a 3-run sweep was kept by --resume and shown by load_sweep."""
    out = copy_of(finished, tmp_path)
    lines = lines_of(out / "summary.csv")
    stray = lines[1].replace("r0000", "r9999", 1)
    (out / "summary.csv").write_text("".join(lines) + stray)
    with caplog.at_level(logging.WARNING):
        assert [r["run_id"] for r in read_rows(out)] == ["r0000", "r0001", "r0002"]
    assert "a row of run 'r9999', which is not one of this sweep's 3 runs" in caplog.text
    caplog.clear()
    assert main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert "which is not one of this sweep's 3 runs" in caplog.text
    assert "r9999" not in (out / "summary.csv").read_text()  # --resume rewrote it without


@pytest.mark.parametrize("content", ["[" * 100_000, '{"identity": ' * 50_000])
def test_a_deeply_nested_sweep_json_is_one_line(finished, tmp_path, content, capsys):
    out = copy_of(finished, tmp_path)
    (out / "sweep.json").write_text(content)
    with pytest.raises(ConfigError, match=r"is not a sweep\.json written by tdefx-sweep"):
        read_rows(out)
    assert main([*ARGS, "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "deep, more than the 64 read" in err and len(err.strip().splitlines()) == 1


def test_an_oversized_sweep_json_is_refused_without_reading_it_whole(finished, tmp_path):
    out = copy_of(finished, tmp_path)
    with open(out / "sweep.json", "wb") as f:
        f.truncate(30_000_000_000)  # sparse: 30 GB that a reader would read whole
    with pytest.raises(ConfigError, match="larger than 20 MB"):
        read_rows(out)


def test_the_plan_check_needs_a_run_count(finished, tmp_path):
    out = copy_of(finished, tmp_path)
    recorded = json.loads((out / "sweep.json").read_text())
    recorded["identity"]["runs"] = "3"
    (out / "sweep.json").write_text(json.dumps(recorded))
    with pytest.raises(ConfigError, match="no run count"):
        read_rows(out)


# --- item 12: faults stop a sweep with exit 3, from start-up to its last write ---------------

SWEEP_MODULE = [sys.executable, "-m", "tdefx_pin.sweep"]  # the console script's start-up
SIM_MODULE = [sys.executable, "-m", "tdefx_pin"]
_START_HOOK = "TDEFX_PIN_PAUSE"
HOLD_ENV = "TDEFX_SWEEP_TEST_HOLD"


def _wait_for(what: str, ready, timeout: float = 240.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = ready()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def _complete_rows(path: Path) -> list[str]:
    text = path.read_text() if path.exists() else ""
    return [line.split(",", 1)[0] for line in text[: text.rfind("\n") + 1].splitlines()[1:]]


def _started(program: list[str], args: list[str], tmp: Path, **env: str) -> subprocess.Popen:
    """Start ``program`` paused at its start-up hook (its stop handlers already installed)."""
    flag = tmp / "started.flag"
    proc = subprocess.Popen(
        [*program, *args], cwd=tmp, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, _START_HOOK: f"start-up:{flag}", **env},
    )  # fmt: skip
    try:
        _wait_for("the start-up hook", flag.exists)
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    return proc


def _signal_and_wait(proc: subprocess.Popen, sig: signal.Signals) -> tuple[int, str]:
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, err


def test_the_start_up_imports_nothing_heavy_before_the_handlers():
    """The handlers came after the numerical stack (seconds): a SIGTERM then killed silently."""
    code = ("import sys, tdefx_pin.launch, tdefx_pin.sweep; "
            "print(sorted({'numpy', 'pinocchio', 'numba'} & set(sys.modules)))")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]", proc.stdout


@pytest.mark.parametrize("program", ["tdefx-sweep", "tdefx-sim"])
def test_sigterm_during_start_up_is_exit_3_with_one_line(tmp_path, program):
    cmd = SWEEP_MODULE if program == "tdefx-sweep" else SIM_MODULE
    proc = _started(cmd, [str(TWO_LINK), "--duration", "0.01", "--out", str(tmp_path / "o")],
                    tmp_path)  # fmt: skip
    proc.send_signal(signal.SIGTERM)  # held at the hook, then the imports: noted, not raised
    (tmp_path / "started.flag").unlink()
    code, err = _signal_and_wait(proc, signal.SIGCONT)
    assert code == 3, err
    assert err == f"{program}: terminated (SIGTERM) during start-up; nothing was written\n"
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.0, 0.15, 0.4, 0.8, 1.5, 3.0])
def test_a_sigterm_at_any_moment_of_a_sweep_is_exit_3_and_one_line(tmp_path, delay):
    """A SIGTERM while the package loaded (before the handlers) ended the sweep with -15."""
    args = [str(TWO_LINK), "--vary", "initial_error_scale=0.5,1,2", "--duration", "0.05",
            "--backend", "serial", "--out", str(tmp_path / "o")]  # fmt: skip
    proc = _started(SWEEP_MODULE, args, tmp_path)
    (tmp_path / "started.flag").unlink()
    time.sleep(delay)
    if proc.poll() is not None:  # it finished before the signal: nothing to check
        proc.communicate()
        pytest.skip(f"the sweep ended within {delay} s")
    code, err = _signal_and_wait(proc, signal.SIGTERM)
    rows = _complete_rows(tmp_path / "o" / "summary.csv")
    if code == -signal.SIGTERM and not err and sorted(rows) == ["r0000", "r0001", "r0002"]:
        # the signal landed after the sweep's last write, as the process exited: nothing to
        # keep any more (the promise is exit 3 from start-up to the last write)
        return
    assert code == 3, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("tdefx-sweep: terminated (SIGTERM)"), err  # "; nothing was written"
    assert len(rows) == len(set(rows)) <= 3  # before the first run, or " after 0.8 s; ..."


def test_sighup_stops_a_sweep_like_sigterm_and_keeps_its_rows(tmp_path):
    """SIGHUP (the terminal closed) killed the sweep with -1, without its line."""
    hold = tmp_path / "hold"
    hold.mkdir()
    args = [str(TWO_LINK), "--vary", "initial_error_scale=0.5,1,2", "--duration", "0.02",
            "--backend", "serial", "--out", str(tmp_path / "o")]  # fmt: skip
    proc = _started(SWEEP_MODULE, args, tmp_path, **{HOLD_ENV: str(hold)})
    (tmp_path / "started.flag").unlink()
    try:
        (hold / "r0000.go").touch()
        _wait_for("r0000's row", lambda: _complete_rows(tmp_path / "o" / "summary.csv"))
        _wait_for("r0001 to be held", lambda: list(hold.glob("r0001-*.started")))
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    code, err = _signal_and_wait(proc, signal.SIGHUP)
    assert code == 3, err
    assert err.startswith("tdefx-sweep: interrupted (SIGHUP) after "), err
    assert "rerun with --resume to finish" in err and len(err.splitlines()) == 1
    assert _complete_rows(tmp_path / "o" / "summary.csv") == ["r0000"]


@pytest.mark.parametrize("delay", [0.6, 0.9, 1.0, 1.1, 1.3, 2.0])
def test_sighup_stops_tdefx_sim_with_exit_3(tmp_path, delay):
    """A SIGHUP while tdefx-sim imported numba (~1 s in) sometimes ended it by SIGINT (-2).

    The stop landed in code numba runs from a string (``exec("from m import *")``); several
    moments, from the imports to the run (tests/test_s29_followups.py makes it land there
    on cue).
    """
    proc = _started(SIM_MODULE, [str(TWO_LINK), "--duration", "30", "--out", str(tmp_path / "o")],
                    tmp_path)  # fmt: skip
    (tmp_path / "started.flag").unlink()
    time.sleep(delay)
    code, err = _signal_and_wait(proc, signal.SIGHUP)
    assert code == 3, err
    assert "Traceback" not in err and "interrupted" in err, err


def test_a_full_disk_stops_the_sweep_with_exit_3_naming_resume(finished, tmp_path):
    """A full disk exited 2 (the code of bad input), or ended in a traceback."""
    args = [str(TWO_LINK), "--vary", "initial_error_scale=linspace:0.5:2:20", "--duration",
            "0.01", "--backend", "serial", "--out", str(tmp_path / "o")]  # fmt: skip

    def small_files() -> None:  # a run's summary.json fits, summary.csv fills up after ~13 rows
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (9000, 9000))

    proc = subprocess.run([*SWEEP_MODULE, *args], capture_output=True, text=True, timeout=600,
                          preexec_fn=small_files, check=False)  # fmt: skip
    assert proc.returncode == 3, proc.stderr
    err = proc.stderr
    assert err.startswith("tdefx-sweep: error: cannot write the files of run r00"), err
    assert "(File too large)" in err and "run the same command with --resume" in err
    assert len(err.splitlines()) == 1
    kept = _complete_rows(tmp_path / "o" / "summary.csv")
    assert 0 < len(kept) < 20 and f"the {len(kept)} rows written before are kept" in err
    again = subprocess.run([*SWEEP_MODULE, *args, "--resume"], capture_output=True, text=True,
                           timeout=600, check=False)  # fmt: skip
    assert again.returncode == 0, again.stderr
    rows = _complete_rows(tmp_path / "o" / "summary.csv")
    assert sorted(rows) == [f"r{i:04d}" for i in range(20)]
