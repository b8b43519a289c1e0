"""Planning and running a sweep: resolve every run up front, then dispatch and record.

Each run is one :class:`~tdefx_pin.spec.RunSpec` from :func:`~tdefx_pin.spec.resolve_spec`, with
the layers of ``tdefx-sim`` — built-in defaults < the robot's sidecar < ``--config`` < ``--set``
< common flags (``--duration``, ``--dt``) — and the run's varied values and seed on top. Every
run is resolved in this process before any starts (bad input is a :class:`ConfigError`, not a
sweep of failed rows); workers get the resolved spec as plain data and build the run from it
alone (see :mod:`tdefx_pin.sweep.worker`), so a row reports exactly what its run used.
"""

from __future__ import annotations

import logging
import os
import time
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..controllers import load_controller_class
from ..exceptions import ConfigError, RobotLoadError, RunInterrupted
from ..progress import Progress, ProgressCallback
from ..run_dir import (
    OutLock,
    OutLockedError,
    ResultWriteError,
    deferred_signals,
    is_write_fault,
    os_error_text,
    refuse_dangling_link,
)
from ..scenarios import parse_scenario_names
from ..spec import load_run_robot, load_spec_robot, resolve_spec, robot_spec_of
from ..stop import sigterm_stops_the_call, stop_requested
from ..wording import command_line, label, resume_hint
from . import backends
from .backends import leave_if_reimporting_main
from .checks import check_sweep_spec
from .factory import check_backend, make_backend
from .files import check_own_dirs, own_dir
from .output import (
    RUNS_DIR,
    SUMMARY_CSV,
    SWEEP_JSON,
    RowPlan,
    SummaryCsv,
    SweepWriteError,
    check_resume,
    columns,
    discard_run_files,
    location_free,
    nothing_to_resume,
    outcome_row,
    write_fault_words,
    write_json,
    write_run_files,
)
from .spec import Axis, RunPoint, expand
from .worker import RunTask

__all__ = ["SweepPlan", "SweepReport", "SweepSpec", "plan_sweep", "run_sweep"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Attributes:
        robot: URDF path or example-robot-data name.
        axes: Varied settings (see :func:`~tdefx_pin.sweep.spec.parse_axis`).
        controller: Controller name, ``module:Class`` or ``path/to/file.py:Class``.
        scenario: Scenario name.
        samples: Runs per grid point.
        seed: Sweep seed (run seeds and random draws derive from it).
        sets: Settings held fixed for every run, by name (``--set``), text or numbers.
        simulation: Common simulation settings (``--duration``, ``--dt``), by name.
        config: Tables of a ``--config`` file (a ``[robot]`` table is applied to the arm).
        keep_series: Also write each run's ``timeseries.npz``.
        reference: Generic reference kind (as ``tdefx-sim --reference``), or ``None``.
        lock: Joints to lock (as ``tdefx-sim --lock``), or ``None`` for the robot's default.
        profile: A real-arm profile of the arm (as ``tdefx-sim --profile``), or ``None``.
    """

    robot: str
    axes: Sequence[Axis] = ()
    controller: str = "tdefxfsmc"
    scenario: str = "uncertain"
    samples: int = 1
    seed: int = 0
    sets: Mapping[str, Any] = field(default_factory=dict)
    simulation: Mapping[str, Any] = field(default_factory=dict)
    config: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    keep_series: bool = False
    reference: str | None = None
    lock: tuple[str, ...] | None = None
    profile: str | None = None

    def __post_init__(self) -> None:
        """Refuse, before any run or folder, what no sweep could run (:mod:`.checks`)."""
        check_sweep_spec(self)


@dataclass
class SweepPlan:
    """A validated sweep: its runs, the tasks the workers get, the CSV header."""

    spec: SweepSpec
    robot_ref: str
    n_dof: int
    varied: list[str]
    runs: list[RunPoint]
    tasks: list[RunTask]
    header: list[str]
    #: The files the runs read by role (``urdf``, ``sidecar``, ``plugin``) -> ``{"path",
    #: "sha256"}``, as they were when the plan was made (:func:`~tdefx_pin.rerun.input_roles`):
    #: recorded in ``sweep.json``, compared by role and digest by a resume.
    inputs: dict[str, dict[str, str]] = field(default_factory=dict)

    def identity(self) -> dict[str, Any]:
        """What must match for ``--resume`` to continue a sweep (stored in ``sweep.json``).

        The robot and a file plugin without the folder of their file (:func:`location_free`):
        the files are compared by content (:attr:`inputs`), so a moved project resumes.
        """
        s = self.spec
        return {
            "robot": location_free("robot", self.robot_ref),
            "controller": location_free("controller", s.controller),
            "scenario": s.scenario,
            "axes": [a.text or repr(a) for a in s.axes],
            "samples": s.samples,
            "seed": s.seed,
            "sets": {k: _plain(v) for k, v in s.sets.items()},
            "simulation": {k: _plain(v) for k, v in s.simulation.items()},
            "config": _plain(dict(s.config)),
            "keep_series": s.keep_series,
            "reference": s.reference,
            "lock": None if s.lock is None else list(s.lock),
            "runs": len(self.runs),
            **({} if s.profile is None else {"profile": s.profile}),
        }


@dataclass
class SweepReport:
    """What a finished sweep did; :meth:`to_dataframe` gives its rows.

    Attributes:
        out: The sweep's folder.
        total: Runs in the plan.
        skipped: Runs already recorded before this call (``--resume``).
        counts: Runs recorded by this call, by status.
        wall_time_s: Wall time of this call [s].
        backend: Where the runs executed.
        status: ``"ok"``, or ``"interrupted"`` in the report a Ctrl-C / SIGTERM raised
            (:class:`~tdefx_pin.exceptions.RunInterrupted`): the rows so far. A stop that
            came after the last row (the workers closing) still raises, so a loop of sweeps
            stops, but its report is the complete one, ``"ok"``, as :func:`simulate`'s result
            after its loop keeps the status it earned.
    """

    out: Path
    total: int
    skipped: int
    counts: dict[str, int]
    wall_time_s: float
    backend: str
    status: str = "ok"

    @property
    def complete(self) -> bool:
        """Whether every run of the plan is recorded (nothing is left for a resume)."""
        return self.skipped + sum(self.counts.values()) >= self.total

    def to_dataframe(self) -> Any:
        """Every row of ``out/summary.csv`` as a typed DataFrame (:func:`load_sweep`)."""
        from .frame import load_sweep

        return load_sweep(self.out)


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, list):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def plan_sweep(spec: SweepSpec) -> SweepPlan:
    """Expand and validate every run of ``spec`` (loads the robot here, once).

    Each run's spec is resolved and passes the checks a single run makes before it starts
    (:func:`~tdefx_pin.simulator.check_run`: delays, RK4's stability, per-joint counts), so a
    bad value is refused (exit 2) before the first run, ``--dry-run`` included.

    Raises:
        ConfigError: Unknown names, keys or out-of-range values, naming the run and the key.
        RobotLoadError: The robot cannot be loaded.
    """
    if not isinstance(spec, SweepSpec):
        raise ConfigError(f"plan_sweep takes a SweepSpec, got {type(spec).__name__}")
    controller_class = load_controller_class(spec.controller)
    parse_scenario_names(spec.scenario)
    varied = [k for a in spec.axes for k in a.keys]  # their keys: checked by SweepSpec
    robot = load_run_robot(spec.robot, spec.config, spec.lock)
    _note_sidecar_seed(robot)
    n = robot.nv
    runs = expand(spec.axes, spec.samples, spec.seed)
    cache: dict[Any, Any] = {}
    tasks, ref, specs = [], None, []
    for run in runs:
        with _naming(run):
            run_spec = resolve_spec(
                robot, controller=spec.controller, scenario=spec.scenario, config=spec.config,
                sets=spec.sets, flags=spec.simulation, vary=run.values, seed=run.seed,
                reference=spec.reference, cache=cache, profile=spec.profile,
            )  # fmt: skip
        ref = run_spec.robot.source
        specs.append(run_spec)
        tasks.append(RunTask(run.run_id, run_spec.to_dict(), spec.keep_series, command_line()))
    # then what a single run refuses before it starts (this loads the engine: after the above)
    from ..integrity import reused_pose_modes
    from ..simulator import check_run

    checked: set[str] = set()
    arms = {robot_spec_of(robot): robot}  # a run varying the arm (armature) checks its own
    nominal_models: dict[Any, Any] = {}  # and its own nominal model: one per arm
    with reused_pose_modes():  # every run checks RK4 on the same sampled poses
        for run, run_spec in zip(runs, specs, strict=True):
            with _naming(run):
                if run_spec.robot not in arms:
                    arms[run_spec.robot] = load_spec_robot(run_spec)
                check_run(run_spec, arms[run_spec.robot], checked, nominal_models)
    from ..rerun import input_roles

    inputs = input_roles(robot, controller_class)
    header = columns(varied, n)
    return SweepPlan(spec, ref or str(spec.robot), n, varied, runs, tasks, header, inputs)


def _note_sidecar_seed(robot: Any) -> None:
    """Warn that the robot's sidecar ``[simulation] seed`` is not the runs' seed.

    The sidecar belongs to the robot (``tdefx-sim`` runs with its seed), not to this sweep:
    refusing it, as ``--config``'s seed is refused, would refuse every sweep of the robot.
    Each run's seed is the one the sweep derives (its row's ``seed``, its ``summary.json``);
    the sidecar's is recorded nowhere as used.
    """
    from ..sidecar import robot_sidecar

    seed = robot_sidecar(robot).get("simulation", {}).get("seed")
    if seed is not None:
        log.warning("the robot's sidecar %s sets [simulation] seed = %r; a sweep derives every "
                    "run's seed from %s, so no run uses it (each run's seed is in its row)",
                    robot.sidecar, seed, label("--seed", "its seed="))  # fmt: skip


@contextmanager
def _naming(run: RunPoint) -> Iterator[None]:
    """A ConfigError (or RobotLoadError: a varied armature) raised inside, naming ``run``.

    ``run r0001 (armature=...)``: its id and its varied values, if it has any.
    """
    try:
        yield
    except (ConfigError, RobotLoadError) as exc:
        where = ", ".join(f"{k}={v}" for k, v in run.values.items())
        raise type(exc)(f"run {run.run_id}{f' ({where})' if where else ''}: {exc}") from None


def _record(
    out: Path, table: SummaryCsv, outcome: Any, run: RunPoint, n_dof: int, counts: Counter[str]
) -> None:
    """Write one run's files, then its row, with stop signals held until both are written.

    One step: if either cannot be written, neither is left (:meth:`SummaryCsv.append` cuts
    off a partial row, :func:`discard_run_files` removes the run's files), so ``--resume``
    runs it again.

    The run is counted in ``counts`` inside the held block, so a signal delivered when the
    block ends (``KeyboardInterrupt``) finds the row it just wrote counted.

    Raises:
        SweepWriteError: They could not be written (full disk: the rows before are kept).
        ConfigError: ``runs/<id>`` is a planted link or file.
    """
    with deferred_signals():
        try:
            write_run_files(out, outcome, run.seed, run.values)
            table.append(outcome_row(outcome, run.seed, run.values, n_dof))
            counts[outcome.status] += 1
        except (OSError, ResultWriteError) as exc:
            # no row (append cut off what it let in): no files either, the run is not done
            discard_run_files(out, outcome.run_id)
            raise _write_error(out / SUMMARY_CSV, exc, len(table.rows), outcome.run_id) from None


def _write_error(
    path: Path, exc: OSError | ResultWriteError, rows: int, run_id: str | None = None
) -> SweepWriteError:
    """The line of a sweep that could not write its files (a fault: exit 3, ``--resume``)."""
    cause = exc if isinstance(exc, OSError) else exc.__context__  # the OSError it wraps
    why, remedy = write_fault_words(cause if isinstance(cause, OSError) else exc)
    what = f"the files of run {run_id}" if run_id is not None else str(path.name)
    return SweepWriteError(
        f"cannot write {what} ({why}); the {rows} row{'s' if rows != 1 else ''} written "
        f"before are kept in {path.parent / SUMMARY_CSV}; {remedy}, then "
        f"{resume_hint()} to finish"
    )


def _setup_error(path: Path, exc: OSError) -> SweepWriteError | ConfigError:
    """A file of the sweep that cannot be written before any run: a write fault is a fault."""
    if is_write_fault(exc):  # the one rule: a full disk or an I/O error
        why, remedy = write_fault_words(exc)
        return SweepWriteError(
            f"cannot write {path} ({why}) before the first run; {remedy}, then run the same "
            "command again"
        )
    where = label("--out", "folder (out=)")
    return ConfigError(f"cannot write {path}: {os_error_text(exc)}; choose a writable {where}")


def run_sweep(
    spec: SweepSpec | SweepPlan,
    out: str | Path,
    *,
    backend: str = "process",
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: ProgressCallback | None = None,
) -> SweepReport:
    """Run a sweep and record it in ``out`` (see :mod:`tdefx_pin.sweep.output`).

    Rows are appended to ``out/summary.csv`` as runs finish; a failed or diverged run is a row
    with its status; ``run_sweep(...).to_dataframe()`` is the table as numbers. Ctrl-C or
    SIGTERM stops the sweep, keeps the rows written and raises
    :class:`~tdefx_pin.exceptions.RunInterrupted` (a ``KeyboardInterrupt``) whose ``result`` is
    the report so far (status ``"interrupted"``); ``resume=True`` later runs only what is
    missing. The sweep holds the lock of ``out`` (the one ``tdefx-sim --out`` takes,
    ``.NAME.tdefx-lock`` beside it) from start to end, so a second sweep or run on the same
    folder is refused at once. A run's files and its row are recorded as one step: a signal
    that arrives meanwhile is handled once the row is written.

    Args:
        spec: What to sweep (or a plan from :func:`plan_sweep`).
        out: Output directory (created).
        backend: ``"serial"``, ``"process"`` or ``"dask"``.
        workers: Worker processes (process pool, local Dask cluster); default: the cores.
        scheduler: ``tcp://host:port`` of a running Dask scheduler.
        resume: Continue the sweep already in ``out`` (same arguments required).
        progress: Called with a :class:`~tdefx_pin.progress.Progress` (task ``"sweep"``, unit
            ``"run"``, the runs so far by status in ``counts``) after each recorded run.

    Raises:
        ConfigError: Bad input, ``out`` not usable, or a resume that does not match.
        OutLockedError: Another sweep or run is writing to ``out``.
        SweepWriteError: The disk filled up (the rows written are kept; resume later).
        RunInterrupted: Ctrl-C or SIGTERM (``__cause__`` is the interrupt that stopped it).
    """
    leave_if_reimporting_main()  # a spawned worker re-running an unguarded script
    _check_run_args(spec, out, backend, workers, scheduler, resume, progress)
    plan = spec if isinstance(spec, SweepPlan) else plan_sweep(spec)
    out = Path(out)
    if resume and not os.path.lexists(out):
        raise nothing_to_resume(out)  # before anything is created
    lock = _locked(out)
    try:
        with sigterm_stops_the_call():  # SIGTERM: RunInterrupted, the rows kept (as Ctrl-C)
            return _run_locked(plan, out, backend, workers, scheduler, resume, progress)
    finally:
        lock.release()


def _check_run_args(
    spec: Any, out: Any, backend: Any, workers: Any, scheduler: Any, resume: Any, progress: Any
) -> None:
    """Refuse an argument of :func:`run_sweep` of the wrong type, before any folder is made.

    Raises:
        ConfigError: Naming the argument and what it takes.
    """
    if not isinstance(spec, (SweepSpec, SweepPlan)):
        hint = ": build it with SweepSpec(robot, axes, ...)" if isinstance(spec, Mapping) else ""
        raise ConfigError(f"run_sweep takes a SweepSpec (or a plan_sweep plan), got "
                          f"{type(spec).__name__}{hint}")  # fmt: skip
    if not isinstance(out, (str, os.PathLike)):
        raise ConfigError(f"run_sweep takes out as a folder path, got {type(out).__name__} "
                          f"{out!r:.60}")  # fmt: skip
    check_backend(backend, workers, scheduler)
    if not isinstance(resume, bool):
        raise ConfigError(f"run_sweep takes resume as True or False, got {resume!r:.60}")
    if progress is not None and not callable(progress):
        raise ConfigError(f"run_sweep takes progress as a callable (e.g. tdefx_pin.TqdmProgress()) "
                          f"or None, got {type(progress).__name__} {progress!r:.60}")  # fmt: skip


def _locked(out: Path) -> OutLock:
    """Create ``out`` and take its lock (before anything in it is read or written)."""
    refuse_dangling_link(out, "--out" if command_line() else "out")  # would create its target
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _setup_error(out, exc) from None
    lock = OutLock(out)
    try:
        lock.acquire()
    except OutLockedError:
        raise
    except OSError as exc:
        raise ConfigError(
            f"{label('--out ', 'out=')}{str(out)!r}: cannot take its lock "
            f"({exc.strerror or exc}); choose another directory"
        ) from None
    return lock


def workers_to_start(
    backend: str, workers: int | None, scheduler: str | None, runs: int
) -> int | None:
    """The workers to start for ``runs`` runs: no more than the runs, given or by default.

    A pool of 10000 for 2 runs starts 2 (and says so), and so does the default (the cores)
    of the process pool and of a local Dask cluster. The batch backend's default (one
    worker) and the workers of a cluster given by ``scheduler`` (not started here) are left
    as they are.
    """
    if scheduler:
        return workers
    if workers is None:
        if backend not in ("process", "dask"):  # whose default is the cores
            return None
        workers = backends.default_workers()
    return min(workers, max(1, runs))


def _run_locked(
    plan: SweepPlan,
    out: Path,
    backend: str,
    workers: int | None,
    scheduler: str | None,
    resume: bool,
    progress: ProgressCallback | None,
) -> SweepReport:
    """:func:`run_sweep` once ``out`` exists and is locked."""
    if stop_requested():  # a stop swallowed while the sweep was planned (e.g. in an import)
        raise KeyboardInterrupt
    identity = plan.identity()
    if resume:
        check_resume(out, identity, plan.inputs)
    check_own_dirs(out / RUNS_DIR, (r.run_id for r in plan.runs))  # planted links: at once
    try:
        own_dir(out / RUNS_DIR)  # before any run: a planted link there is refused at once
    except OSError as exc:
        raise _setup_error(out / RUNS_DIR, exc) from None
    by_id = {r.run_id: r for r in plan.runs}
    table = SummaryCsv(out / SUMMARY_CSV, plan.header, resume, run_ids=RowPlan.of_runs(plan.runs))
    from .._version import package_versions

    try:
        record = {"identity": identity, "columns": plan.header, "versions": package_versions()}
        write_json(out / SWEEP_JSON, {**record, "inputs": plan.inputs})
    except OSError as exc:
        table.close()
        raise _setup_error(out / SWEEP_JSON, exc) from None
    done = table.done_ids
    todo = [t for t in plan.tasks if t.run_id not in done]
    counts: Counter[str] = Counter()
    start = time.perf_counter()
    description = backend

    def report(status: str = "ok") -> SweepReport:
        planned, skipped = len(plan.tasks), len(plan.tasks) - len(todo)
        wall = time.perf_counter() - start
        return SweepReport(out, planned, skipped, dict(counts), wall, description, status)

    try:
        started = workers_to_start(backend, workers, scheduler, len(todo))
        with make_backend(backend, started, scheduler) as be:
            description = be.describe()
            log.info("sweep of %d runs (%d to do) on %s", len(plan.tasks), len(todo), description)
            if progress is not None:
                progress(Progress("sweep", 0, len(todo), "run", counts=dict(counts)))
            for outcome in be.run(todo):
                if outcome.status == "interrupted":  # a run the stop cut short: not a row
                    raise KeyboardInterrupt
                # a run that finished is recorded even if the stop came while it was in flight
                _record(out, table, outcome, by_id[outcome.run_id], plan.n_dof, counts)
                if progress is not None:
                    n = sum(counts.values())
                    progress(Progress("sweep", n, len(todo), "run", counts=dict(counts)))
                if outcome.stopped or stop_requested():  # a stop after that run's last step
                    raise KeyboardInterrupt
            description = be.describe()  # the workers it started (a default pool: <= runs)
    except KeyboardInterrupt as stop:
        recorded, so_far = sum(counts.values()), report("interrupted")
        if so_far.complete:  # the stop came after the last row: the sweep is whole
            so_far = report()
        left = ("every run of the plan is recorded: nothing is left to resume"
                if so_far.complete else "resume=True finishes it")  # fmt: skip
        raise RunInterrupted(
            f"sweep interrupted after {recorded} of {len(todo)} runs; the rows written are in "
            f"{out / SUMMARY_CSV} (this exception's .result.to_dataframe()); {left}",
            so_far,
        ) from stop
    finally:
        table.close()
    return report()
