"""Sweeps (tdefx-sweep): plan sizes, Dask addresses, damaged sweep folders, signals."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from . import PROGRAMS, TWO_LINK, Case, Outcome, ends_before_the_engine, run_command

#: The test hook of tdefx_pin.sweep.backends (a run waits for ``<dir>/<run_id>.go``).
HOLD_ENV = "TDEFX_SWEEP_TEST_HOLD"
#: Bounded waits of the signal cases [s] (generous: the machine may be loaded).
WAIT_S = 240.0
#: How long processes may outlive the sweep they belonged to [s].
GONE_S = 10.0


def wait_for(what: str, ready: Callable[[], object], timeout: float = WAIT_S) -> object:
    """Poll ``ready()`` until it returns something true; fail after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = ready()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


def started(hold: Path, run_id: str, exclude: set[int] = frozenset()) -> int | None:
    """Pid of the process holding ``run_id`` at the test hook, if one has reached it."""
    for path in hold.glob(f"{run_id}-*.started"):
        pid = int(path.stem.rsplit("-", 1)[1])
        if pid not in exclude:
            return pid
    return None


def children(pid: int) -> set[int]:
    """Pids of the live children of ``pid`` (Linux ``/proc``)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.add(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def csv_rows(path: Path) -> list[dict[str, str]]:
    """The complete rows of a summary.csv (without the package's reader)."""
    if not path.exists():
        return []
    text = path.read_text()
    return list(csv.DictReader(text[: text.rfind("\n") + 1].splitlines()))


def set_summary_cell(out: Path, run: str, column: str, value: str) -> None:
    """Set one cell of ``out/summary.csv`` (the row of ``run``, the column ``column``) as a
    hand edit would: the plain comma-split text, nothing else changed.

    Fails when the file has no such column or not exactly one row of ``run``, so that a test
    tampering with a row cannot pass for a row it never changed.
    """
    lines = (out / "summary.csv").read_text().splitlines()
    header = lines[0].split(",")
    if column not in header:
        raise AssertionError(f"summary.csv has no column {column!r} (it has {header})")
    rows = [i for i, line in enumerate(lines[1:], 1) if line.split(",")[0] == run]
    if len(rows) != 1:
        raise AssertionError(f"summary.csv has {len(rows)} rows of {run!r}, not one")
    cells = lines[rows[0]].split(",")
    cells[header.index(column)] = value
    lines[rows[0]] = ",".join(cells)
    (out / "summary.csv").write_text("\n".join(lines) + "\n")


def held_sweep(
    tmp: Path, *extra: str, runs: str = "0.5,1,2", launcher: Sequence[str] = ()
) -> tuple[subprocess.Popen, Path]:
    """Start ``tdefx-sweep`` with the test hook on: every run waits for its ``.go`` file.

    ``launcher``: a command that runs the sweep's command line given after it.
    """
    hold = tmp / "hold"
    hold.mkdir(exist_ok=True)
    argv = [*launcher, *PROGRAMS["tdefx-sweep"], str(TWO_LINK), "--vary",
            f"initial_error_scale={runs}", "--duration", "0.02", "--out", str(tmp / "o"),
            *extra]  # fmt: skip
    env = {**os.environ, HOLD_ENV: str(hold), "COLUMNS": "200"}
    proc = subprocess.Popen(
        argv, cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    return proc, hold


def _signal_driver(sig: signal.Signals) -> Callable[[Case, Path], Outcome]:
    """Let r0000 finish, hold r0001 and r0002 on both workers, then send ``sig`` to the sweep."""

    def drive(case: Case, tmp: Path) -> Outcome:
        start = time.perf_counter()
        proc, hold = held_sweep(tmp, "--workers", "2")
        try:
            (hold / "r0000.go").touch()
            wait_for("r0000's row", lambda: len(csv_rows(tmp / "o" / "summary.csv")) == 1)
            pids = [
                wait_for(f"{r} to start", lambda r=r: started(hold, r)) for r in ("r0001", "r0002")
            ]
            family = children(proc.pid) | set(pids)  # the workers and multiprocessing's helper
            (tmp / "pids.json").write_text(json.dumps(sorted(family)))
            proc.send_signal(sig)
            out, err = proc.communicate(timeout=WAIT_S)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        return Outcome(proc.returncode, out, err, time.perf_counter() - start)

    return drive


def _nothing_left(tmp: Path) -> None:
    """Every process of the stopped sweep is gone within :data:`GONE_S`; r0000's row is kept."""
    family = json.loads((tmp / "pids.json").read_text())
    assert len(family) >= 2, f"expected the two workers among {family}"
    assert_gone(family)
    rows = csv_rows(tmp / "o" / "summary.csv")
    assert [(r["run_id"], r["status"]) for r in rows] == [("r0000", "ok")], rows


def assert_gone(family: list[int]) -> None:
    """Every process in ``family`` is gone within :data:`GONE_S` (those left are killed)."""
    deadline = time.monotonic() + GONE_S
    while time.monotonic() < deadline and any(alive(p) for p in family):
        time.sleep(0.05)
    left = [p for p in family if alive(p)]
    try:
        assert not left, f"processes {left} outlived the sweep by {GONE_S:.0f} s"
    finally:
        for p in left:
            os.kill(p, signal.SIGKILL)


def _finish(proc: subprocess.Popen, start: float) -> Outcome:
    """Wait for a held sweep (kill it if the driver gave up on it) and return its outcome."""
    try:
        out, err = proc.communicate(timeout=WAIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            out, err = proc.communicate()
    return Outcome(proc.returncode, out, err, time.perf_counter() - start)


def _worker_kill_driver(*extra: str) -> Callable[[Case, Path], Outcome]:
    """SIGKILL the worker process running r0001 while r0000 runs beside it, then let all go."""

    def drive(case: Case, tmp: Path) -> Outcome:
        start = time.perf_counter()
        proc, hold = held_sweep(tmp, "--workers", "2", *extra)
        try:
            wait_for("r0000 to start", lambda: started(hold, "r0000"))
            victim = wait_for("r0001 to start", lambda: started(hold, "r0001"))
            os.kill(victim, signal.SIGKILL)
            again = wait_for("r0001 to start again", lambda: started(hold, "r0001", {victim}))
            (tmp / "pids.json").write_text(json.dumps({"victim": victim, "again": again}))
            (hold / "all.go").touch()
        except BaseException:
            proc.kill()
            raise
        return _finish(proc, start)

    return drive


def _rerun_on_a_new_worker(tmp: Path) -> None:
    """Every run is ok; r0001's row comes from the worker that ran it again."""
    pids = json.loads((tmp / "pids.json").read_text())
    rows = {r["run_id"]: r for r in csv_rows(tmp / "o" / "summary.csv")}
    assert {k: r["status"] for k, r in rows.items()} == dict.fromkeys(
        ("r0000", "r0001", "r0002"), "ok"
    ), rows
    assert rows["r0001"]["worker"].endswith(f":{pids['again']}"), rows["r0001"]["worker"]


def _dask(*args: str, env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(
        [PROGRAMS["tdefx-sweep"][0], "-m", f"distributed.cli.dask_{args[0]}", *args[1:]],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


def _scheduler_kill_driver(case: Case, tmp: Path) -> Outcome:
    """SIGKILL the Dask scheduler (a process of its own) when r0000 is done and r0001 runs."""
    start = time.perf_counter()
    hold = tmp / "hold"
    hold.mkdir()
    env = {**os.environ, HOLD_ENV: str(hold)}
    info = tmp / "scheduler.json"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                   "--scheduler-file", str(info), env=env)]  # fmt: skip
    try:
        address = wait_for("the scheduler's address", lambda: info.exists()
                           and json.loads(info.read_text() or "{}").get("address"))  # fmt: skip
        procs.append(_dask("worker", str(address), "--nworkers", "1", "--nthreads", "1",
                           "--no-dashboard", env=env))  # fmt: skip
        proc, _ = held_sweep(tmp, "--backend", "dask", "--scheduler", str(address))
        try:
            (hold / "r0000.go").touch()
            wait_for("r0000's row", lambda: len(csv_rows(tmp / "o" / "summary.csv")) == 1)
            wait_for("r0001 to start", lambda: started(hold, "r0001"))
            procs[0].kill()
        except BaseException:
            proc.kill()
            raise
        return _finish(proc, start)
    finally:
        for p in procs:
            p.kill()
            p.wait()


def _left_for_resume(tmp: Path) -> None:
    """Only the finished run has a row (no 'failed' rows); --resume then finishes the sweep."""
    rows = csv_rows(tmp / "o" / "summary.csv")
    assert [(r["run_id"], r["status"]) for r in rows] == [("r0000", "ok")], rows
    (tmp / "hold" / "all.go").touch()
    argv = [*PROGRAMS["tdefx-sweep"], str(TWO_LINK), "--vary", "initial_error_scale=0.5,1,2",
            "--duration", "0.02", "--out", str(tmp / "o"), "--backend", "serial",
            "--resume"]  # fmt: skip
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=WAIT_S, check=False)
    assert proc.returncode == 0 and "3 runs (1 already done): 2 ok" in proc.stdout, proc.stderr
    _all_three_ok(tmp)


_TINY = ("{two_link}", "--vary", "initial_error_scale=0.5,1,2", "--duration", "0.02",
         "--backend", "serial", "--out", "{tmp}/o")  # fmt: skip


def _torn_then_resume(case: Case, tmp: Path) -> Outcome:
    """Run a sweep, cut its last row in the middle (as a crash would), then ``--resume``."""
    first = run_command(Case(id="", what="", program="tdefx-sweep", args=_TINY), tmp)
    assert first.returncode == 0, first.stderr
    table = tmp / "o" / "summary.csv"
    text = table.read_text()
    table.write_text(text[: text.rfind(",", 0, len(text) - 1)])  # r0002's row, cut short
    return run_command(case, tmp)


def _all_three_ok(tmp: Path) -> None:
    rows = csv_rows(tmp / "o" / "summary.csv")
    assert sorted((r["run_id"], r["status"]) for r in rows) == [
        ("r0000", "ok"), ("r0001", "ok"), ("r0002", "ok")
    ], rows  # fmt: skip


def _csv_with_a_row() -> bytes:
    """A summary.csv with one row (not of any sweep these cases plan)."""
    return b"run_id,status,seed,initial_error_scale\nr0000,ok,1,0.5\n"


SIGNAL_CASE = Case(
    id="sweep-sigterm",
    what="SIGTERM to tdefx-sweep while both pool workers run (one run already recorded)",
    program="tdefx-sweep",
    exit=3,
    message="terminated (SIGTERM)",
    kept="every finished row; the workers and multiprocessing's helper exit with the sweep",
    driver=_signal_driver(signal.SIGTERM),
    check=_nothing_left,
    timeout=WAIT_S,
)


def _sweep(id: str, what: str, args: tuple[str, ...], message: str, **kw) -> Case:
    return Case(
        id=f"sweep-{id}", what=what, program="tdefx-sweep", message=message,
        args=("{two_link}", "--duration", "0.02", "--out", "{tmp}/o", *args), **kw,
    )  # fmt: skip


CASES = [
    _sweep("too-many-runs", "--samples 100000000 --dry-run (hung building 1e8 runs)",
           ("--samples", "100000000", "--dry-run"),
           "the sweep has 100000000 runs (100000000 samples); the limit is 100000"),
    _sweep("grid-too-large", "two 1000-point linspace axes (1e6 runs)",
           ("--vary", "alpha=linspace:0.1:0.9:1000", "--vary", "mu1=linspace:0.5:0.9:1000",
            "--dry-run"), "1000 x 1000 grid points); the limit is 100000"),
    _sweep("linspace-huge", "--vary alpha=linspace:0.1:0.9:1e9 (8 GB of values)",
           ("--vary", "alpha=linspace:0.1:0.9:1e9", "--dry-run"),
           "1000000000 points is more than a sweep may have"),
    _sweep("scheduler-not-url", "--backend dask --scheduler notaurl",
           ("--backend", "dask", "--scheduler", "notaurl"),
           "cannot connect to the Dask scheduler 'notaurl': missing port number"),
    _sweep("resume-no-sweep-json",
           "--resume (and another --duration) on a summary.csv with rows but no sweep.json",
           ("--resume",), "has a summary.csv but no sweep.json",
           files={"o/summary.csv": _csv_with_a_row()}, kept="the folder is left as it was"),
    _sweep("resume-corrupt-sweep-json", "--resume with sweep.json cut short",
           ("--resume",), "is not a sweep.json written by tdefx-sweep",
           files={"o/sweep.json": b'{"identity": {"robot": "/x',
                  "o/summary.csv": _csv_with_a_row()},
           kept="the folder is left as it was"),
    _sweep("resume-sweep-json-list", "--resume with sweep.json holding a JSON list",
           ("--resume",), "is not a sweep.json written by tdefx-sweep",
           files={"o/sweep.json": b"[1, 2]"}, kept="the folder is left as it was"),
    _sweep("resume-binary-summary-csv", "--resume with summary.csv holding binary bytes",
           ("--resume",), "summary.csv is not a summary.csv written by tdefx-sweep (not UTF-8",
           files={"o/summary.csv": b"\xff\xfe\x00\x81garbage\n\x00\n"},
           kept="the folder is left as it was"),
    _sweep("summary-csv-is-dir", "summary.csv is a directory", ("--resume",),
           "cannot read", files={"o/summary.csv/x": b""}),
    Case(id="sweep-resume-torn-row", program="tdefx-sweep",
         what="--resume of a sweep whose summary.csv ends in a row cut by a crash",
         args=(*_TINY, "--resume"), exit=0, message="dropped its last line, cut by a crash",
         kept="the complete rows; the cut run runs again", driver=_torn_then_resume,
         check=_all_three_ok),
    SIGNAL_CASE,
    Case(id="sweep-sigkill", program="tdefx-sweep",
         what="SIGKILL of tdefx-sweep while both pool workers run (one run already recorded)",
         exit=-9, kept="every finished row; the workers and multiprocessing's helper exit "
         "with the sweep", driver=_signal_driver(signal.SIGKILL), check=_nothing_left,
         timeout=WAIT_S),
    Case(id="sweep-killed-pool-worker", program="tdefx-sweep",
         what="SIGKILL of the pool worker running one run while another runs beside it",
         exit=0, message="died (killed by signal 9); running it again",
         kept="every row ok: only that run is run again, on a new worker",
         driver=_worker_kill_driver(), check=_rerun_on_a_new_worker, timeout=WAIT_S),
    Case(id="sweep-killed-dask-worker", program="tdefx-sweep",
         what="SIGKILL of the local Dask cluster's worker running one run (--backend dask)",
         exit=0, kept="every row ok: Dask starts a new worker and runs that run again",
         driver=_worker_kill_driver("--backend", "dask"), check=_rerun_on_a_new_worker,
         timeout=WAIT_S),
    Case(id="sweep-dask-scheduler-lost", program="tdefx-sweep",
         what="SIGKILL of the Dask scheduler (--scheduler) mid-sweep",
         exit=3, message="lost the Dask scheduler after 1 of 3 runs",
         kept="the finished rows, no 'failed' row for the lost runs; --resume finishes",
         driver=_scheduler_kill_driver, check=_left_for_resume, timeout=WAIT_S),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them): all of them, but the
# folder and backend checks, which come after each planned run passed the checks a single run
# makes before it starts (simulator.check_run: those load the kernels).
CASES = ends_before_the_engine(CASES, but=(
    "sweep-scheduler-not-url", "sweep-resume-no-sweep-json", "sweep-resume-corrupt-sweep-json",
    "sweep-resume-sweep-json-list", "sweep-resume-binary-summary-csv",
    "sweep-summary-csv-is-dir",
))  # fmt: skip
