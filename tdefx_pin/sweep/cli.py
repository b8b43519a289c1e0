"""``tdefx-sweep``: run many simulations over varied settings, locally or on a Dask cluster.

Exit codes: 0 the sweep finished (every run has a row, whatever its status), 2 bad input (one
line on stderr), 3 stopped before every run had a row — Ctrl-C, SIGTERM, SIGHUP (the terminal
closed), a full disk, or the Dask scheduler lost (the rows written so far are kept; ``--resume``
continues). The stop signals are handled from start-up (:mod:`tdefx_pin.launch`) to the end of
``main``, and a run's files and row are written as one step (a signal waits for it).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

from .. import __version__
from ..arm_defaults import MOTIONS
from ..controllers import CONTROLLERS
from ..exceptions import ConfigError, TdefxError
from ..launch import STOP_SIGNALS, CompileNotice, forget_caught_interrupts, stop_reason
from ..overrides import LOCK_HELP, lock_names, parse_assignment
from ..progress import TqdmProgress
from ..scenarios import SCENARIOS
from ..settings import MAX_SEED, read_integer
from ..stop import clear_stop, request_stop, stop_requested
from ..toml_files import read_toml
from ..wording import command_line_wording
from .backends import BACKENDS, BackendLostError, default_workers
from .factory import check_backend
from .files import check_own_dirs
from .output import (
    RERUN_STATUSES,
    RUNS_DIR,
    SUMMARY_CSV,
    SweepWriteError,
    check_resume,
    resume_preview,
    rows_to_rerun,
)
from .runner import SweepPlan, SweepReport, SweepSpec, plan_sweep, run_sweep
from .spec import MAX_RUNS, parse_axis

__all__ = ["get_argument_parser", "main", "stopped_line"]

EXIT_OK, EXIT_USAGE, EXIT_STOPPED = 0, 2, 3

#: Loggers whose warnings show even without --debug: dropped torn lines, rerun runs, a
#: sidecar's seed no run uses.
log = logging.getLogger(__name__)

_SHOWN_LOGGERS = (
    "tdefx_pin.sweep.output",
    "tdefx_pin.sweep.backends",
    "tdefx_pin.sweep.batch",
    "tdefx_pin.sweep.runner",
)


class _Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP: stop the sweep as Ctrl-C does (rows kept, workers ended, exit 3)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class _NoForeignTracebacks(logging.Filter):
    """Keep the message but not the traceback of other libraries' log records.

    E.g. the Dask client's reconnection attempts when the scheduler is gone; ``--debug``
    shows them.
    """

    def filter(self, record: logging.LogRecord) -> bool:
        if not record.name.startswith("tdefx_pin"):
            record.exc_info = None
            record.exc_text = None
            record.stack_info = None
        return True


_NO_FOREIGN_TRACEBACKS = _NoForeignTracebacks()


class _NoRoutineNotes(logging.Filter):
    """--quiet: leave out the warnings marked routine; real warnings still show.

    Routine (``extra=tdefx_pin.sweep.batch.ROUTINE``): how the sweep runs (runs not batched),
    not what it found.
    """

    def filter(self, record: logging.LogRecord) -> bool:
        return not getattr(record, "routine", False)


_NO_ROUTINE_NOTES = _NoRoutineNotes()


#: The last stop signal received (a run stopped in this process says only "interrupted").
_RECEIVED: list[int] = []


def _on_sigterm(signum: int, frame: Any) -> None:
    """SIGTERM, SIGHUP: the flag, then :class:`_Terminated`; a second one ends the process."""
    request_stop()
    _RECEIVED.append(signum)
    signal.signal(signum, signal.SIG_DFL)
    raise _Terminated(signum)


def _on_sigint(signum: int, frame: Any) -> None:
    """Ctrl-C: the flag (which a destructor cannot swallow), then ``KeyboardInterrupt``."""
    request_stop()
    _RECEIVED.append(signum)
    raise KeyboardInterrupt


@contextlib.contextmanager
def _signals_stop() -> Iterator[None]:
    """Make SIGINT, SIGTERM and SIGHUP stop the sweep in this (main) thread while it runs.

    Both are installed whatever the process inherited: a shell script's background job
    (``tdefx-sweep ... &``, and so a test suite started that way) starts with SIGINT ignored,
    and Python then never raises ``KeyboardInterrupt``, so a Ctrl-C or ``kill -INT`` would
    let the sweep run to its end. The handlers also set the stop flag
    (:mod:`tdefx_pin.stop`), which the control loops check between chunks of steps.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    clear_stop()
    _RECEIVED.clear()
    previous = {
        s: signal.signal(s, _on_sigint if s == signal.SIGINT else _on_sigterm) for s in STOP_SIGNALS
    }
    try:
        yield
    finally:
        clear_stop()  # this sweep's stop is answered: later work in this process starts afresh
        for signum, handler in previous.items():
            signal.signal(signum, handler)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"tdefx-sweep: error: {message} (see tdefx-sweep --help)\n")


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def get_argument_parser() -> argparse.ArgumentParser:
    """Build the ``tdefx-sweep`` argument parser."""
    p = _Parser(
        prog="tdefx-sweep",
        description="Sweep settings of tdefx-sim (grid or random sampling) and write one "
        "summary.csv row per run. Any key of tdefx-sim --set can be varied, plus "
        "initial_error_scale (multiplies the initial tracking error).",
        epilog="examples:\n"
        "  tdefx-sweep robots/two_link.urdf --vary initial_error_scale=logspace:0.01:100:9 "
        "--duration 3 --out sw\n"
        "  tdefx-sweep robots/two_link.urdf --vary alpha=loguniform:0.1:1 --samples 20 "
        "--seed 1 --out mc\n"
        "  tdefx-sweep robots/two_link.urdf --vary kappa1=2,5 --backend dask "
        "--scheduler tcp://10.0.0.5:8786 --out sw",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("robot", help="URDF path or example-robot-data name")
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=VALUES",
        help="a varied setting: v1,v2,... ([a,b] for per-joint values), "
        "linspace:lo:hi:n, logspace:lo:hi:n, or random uniform:lo:hi / "
        "loguniform:lo:hi (with --samples); repeatable, grid = cartesian product",
    )
    p.add_argument(
        "--samples",
        default=None,
        help="runs per grid point; random axes draw anew for each (default 1)",
    )
    p.add_argument("--seed", default=0, help="sweep seed (default 0)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a setting held fixed for every run (as tdefx-sim --set)",
    )
    p.add_argument("--controller", default="tdefxfsmc",
                   help=f"one of: {', '.join(CONTROLLERS)}; or your own as module:Class or "
                   "path/to/file.py:Class (every worker imports it: the module must be "
                   "importable there, the file must exist at the same path)")  # fmt: skip
    p.add_argument(
        "--scenario",
        default="uncertain",
        help=f"one of {', '.join(SCENARIOS)}, or several joined by commas",
    )
    p.add_argument(
        "--reference",
        choices=MOTIONS,
        help="generic reference instead of the robot's own (as tdefx-sim)",
    )
    p.add_argument("--lock", metavar="J1,J2", action="append", help=LOCK_HELP)
    p.add_argument("--profile", metavar="NAME",
                   help="layer a shipped real-arm profile of the arm (as tdefx-sim)")  # fmt: skip
    p.add_argument("--duration", type=_float, help="simulated time of each run [s]")
    p.add_argument("--dt", type=_float, help="control period = TDE delay z [s]")
    p.add_argument("--config", type=Path, help="TOML file with [simulation], [controller], ...")
    _add_execution_arguments(p)
    p.add_argument("--version", action="version", version=f"tdefx-pin {__version__}")
    return p


def _add_execution_arguments(p: argparse.ArgumentParser) -> None:
    """Where and how the sweep runs, and what it writes and prints."""
    p.add_argument(
        "--backend", default="process", help=f"one of: {', '.join(BACKENDS)} (default process)"
    )
    p.add_argument(
        "--workers",
        default=None,
        help=f"worker processes (default: the cores, here {default_workers()}; "
        "--backend batch: 1, every run in one lock-step batch)",
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="address of a running Dask scheduler (--backend dask)",
    )
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument(
        "--resume",
        action="store_true",
        help="run what DIR/summary.csv lacks, and its failed and crashed runs again",
    )
    p.add_argument("--keep-series", action="store_true", help="also write runs/<id>/timeseries.npz")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="list the runs and exit (with --resume: check the folder "
        "as --resume does, list the runs it would run and count those done)",
    )
    p.add_argument("--quiet", action="store_true", help="print only errors")
    p.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")


def _spec(args: argparse.Namespace) -> SweepSpec:
    axes = [parse_axis(text) for text in args.vary]
    if any(a.is_random for a in axes) and args.samples is None:
        raise ConfigError("random axes (uniform:, loguniform:) need --samples N")
    sets = dict(parse_assignment(item, "--set") for item in args.set)
    flags = {"duration": args.duration, "dt": args.dt}
    return SweepSpec(
        robot=args.robot,
        axes=axes,
        controller=args.controller,
        scenario=args.scenario,
        samples=1 if args.samples is None else args.samples,
        seed=args.seed,
        sets=sets,
        simulation={k: v for k, v in flags.items() if v is not None},
        config=read_toml(args.config) if args.config is not None else {},
        keep_series=args.keep_series,
        reference=args.reference,
        profile=args.profile,
        lock=lock_names(args.lock),
    )


def _print_report(report: SweepReport) -> None:
    counts = ", ".join(f"{v} {k}" for k, v in sorted(report.counts.items())) or "nothing to run"
    skipped = f" ({report.skipped} already done)" if report.skipped else ""
    print(f"{report.total} runs{skipped}: {counts}; {report.wall_time_s:.1f} s on {report.backend}")
    print(f"rows in {report.out / SUMMARY_CSV}")
    if report.counts.get("crashed"):
        print(
            f"{report.counts['crashed']} crashed: the worker process died each time the run "
            "started (memory? a crash in C code?); --resume runs them again"
        )


def _print_resume(out: Path) -> None:
    """Say which rows ``--resume`` drops to run them again."""
    rerun = rows_to_rerun(out)
    if rerun:
        what = " and ".join(f"{rerun[k]} {k}" for k in RERUN_STATUSES if k in rerun)
        print(f"--resume: running the {what} runs again (their old rows are dropped)")


def _read_integers(args: argparse.Namespace) -> None:
    """``--samples``, ``--seed``, ``--workers`` as integers, read as ``tdefx-sim`` reads ``--seed``.

    One reader (:func:`~tdefx_pin.settings.read_integer`): ASCII digits only, ``1e3`` and
    ``1_000`` accepted, a fraction or a malformed underscore refused, in the same words.
    A seed is at most what an int64 holds; more workers than a sweep may have runs never
    serve; the run count bounds ``--samples`` (:func:`~tdefx_pin.sweep.spec.layout`).
    """
    args.seed = read_integer("--seed", args.seed, 0, MAX_SEED)
    if args.samples is not None:
        args.samples = read_integer("--samples", args.samples, 1, MAX_SEED,
                                    above=f"--samples {{}} is more than a sweep may have "
                                          f"({MAX_RUNS} runs); use fewer samples")  # fmt: skip
    if args.workers is not None:
        args.workers = read_integer("--workers", args.workers, 1, MAX_RUNS)


def _run(args: argparse.Namespace) -> int:
    _read_integers(args)
    if args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {str(args.out)!r} exists and is not a directory")
    check_backend(args.backend, args.workers, args.scheduler)  # before the plan loads the engine
    plan = plan_sweep(_spec(args))
    if args.dry_run:
        _dry_run(args, plan)
        return EXIT_OK
    if args.resume:
        check_resume(args.out, plan.identity(), plan.inputs)  # before saying what it will run again
        if not args.quiet:
            _print_resume(args.out)
    progress = TqdmProgress(delay=0.0) if sys.stderr.isatty() and not args.quiet else None
    start = time.perf_counter()
    try:
        report = run_sweep(
            plan,
            args.out,
            backend=args.backend,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=progress,
        )
    except (KeyboardInterrupt, BackendLostError, SweepWriteError) as exc:
        if progress is not None:
            progress.close()
        _say(stopped_line(exc, args.out, f"after {time.perf_counter() - start:.1f} s"))
        return EXIT_STOPPED
    if progress is not None:
        progress.close()
    try:
        if not args.quiet:
            _print_report(report)
        if stop_requested():  # a stop after the last row, swallowed in a destructor: said too
            raise KeyboardInterrupt
    except KeyboardInterrupt:  # every row is written: nothing to resume
        _say(f"tdefx-sweep: {stop_reason(_last_signal())} after the sweep finished; its rows "
             f"are in {args.out / SUMMARY_CSV}")  # fmt: skip
        return EXIT_STOPPED
    return EXIT_OK


def _dry_run(args: argparse.Namespace, plan: SweepPlan) -> None:
    """List the runs of the plan; with ``--resume``, those a resume would run (checked as one).

    A ``--resume --dry-run`` makes the checks ``--resume`` makes (the same arguments, the same
    input files, the table's header: the same line, exit 2), writes nothing, and says how many
    runs are done and how many a resume would run.
    """
    done: set[str] = set()
    rerun: dict[str, int] = {}
    if args.resume:
        check_resume(args.out, plan.identity(), plan.inputs)
        check_own_dirs(args.out / RUNS_DIR, (r.run_id for r in plan.runs))  # as --resume does
        done, rerun = resume_preview(args.out, plan.header, plan.runs)
    todo = [run for run in plan.runs if run.run_id not in done]
    for run in todo:
        values = " ".join(f"{k}={v}" for k, v in run.values.items())
        print(f"{run.run_id} seed={run.seed} {values}")
    if not args.resume:
        print(f"{len(plan.runs)} runs")
        return
    again = " and ".join(f"{rerun[k]} {k}" for k in RERUN_STATUSES if k in rerun)
    again = f" (the {again} again)" if again else ""
    if not todo:
        print(f"{len(plan.runs)} runs, all done: --resume would run none")
    else:
        print(f"{len(plan.runs)} runs, {len(plan.runs) - len(todo)} done: --resume would run "
              f"{len(todo)}{again}")  # fmt: skip


def stopped_line(exc: BaseException, out: Path, when: str) -> str:
    """The one line of a sweep that stopped before its end (exit 3)."""
    if isinstance(exc, SweepWriteError):
        return f"tdefx-sweep: error: {exc}"
    # (a run stopped in this process raises a plain KeyboardInterrupt: the signal is noted)
    signum = exc.signum if isinstance(exc, _Terminated) else _last_signal()
    why = f"{stop_reason(signum)} {when}".rstrip()
    if not isinstance(exc, KeyboardInterrupt):  # the Dask scheduler lost
        why = str(exc)
    if not os.path.lexists(out / SUMMARY_CSV):
        if isinstance(exc, KeyboardInterrupt) and when.startswith("after"):
            why = f"{stop_reason(signum)} before the first run"
        return f"tdefx-sweep: {why}; nothing was written"
    report = getattr(exc, "result", None)
    if getattr(report, "complete", False):  # the stop came once the last run was recorded
        return f"tdefx-sweep: {why}; every run is recorded in {out / SUMMARY_CSV}"
    return (
        f"tdefx-sweep: {why}; the rows written are in {out / SUMMARY_CSV}; rerun with "
        "--resume to finish"
    )


def _last_signal() -> int:
    return _RECEIVED[-1] if _RECEIVED else signal.SIGINT


def _say(line: str) -> None:
    """Print ``line`` on stderr; a terminal that hung up (SIGHUP) cannot take it: no matter."""
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tdefx-sweep``; returns the exit code."""
    with _signals_stop():
        try:
            return _main(argv)
        except KeyboardInterrupt as exc:  # while starting, planning or reporting
            _say(stopped_line(exc, _out_of(argv), "during start-up"))
            return EXIT_STOPPED
        except Exception as exc:
            # A stop that landed inside an import of a C extension surfaces as its error
            # (e.g. ImportError): after a stop, any error is the stop's.
            if not stop_requested():
                raise
            _say(stopped_line(_Terminated(_last_signal()), _out_of(argv), ""))
            log.debug("stopped by a signal, which surfaced as %r", exc)
            return EXIT_STOPPED
        finally:
            forget_caught_interrupts()  # the exit code is the one returned (launch.py)


def _out_of(argv: Sequence[str] | None) -> Path:
    """The ``--out`` of ``argv`` (for the line of a sweep stopped while it started)."""
    args = list(sys.argv[1:] if argv is None else argv)
    for i, arg in enumerate(args):
        if arg == "--out" and i + 1 < len(args):
            return Path(args[i + 1])
        if arg.startswith("--out="):
            return Path(arg.split("=", 1)[1])
    return Path(".")


def _main(argv: Sequence[str] | None) -> int:
    args = get_argument_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    package_logger = logging.getLogger("tdefx_pin")
    shown = [logging.getLogger(name) for name in (*_SHOWN_LOGGERS, "tdefx_pin")]
    previous_levels = [lg.level for lg in shown]
    if not args.debug:
        # A sweep records each failed or diverged run as a row; don't repeat them as warnings.
        package_logger.setLevel(logging.ERROR)
        for lg in shown[:-1]:
            lg.setLevel(logging.WARNING)
        # dask.distributed sets INFO on its own loggers: filter at the handler instead.
        for handler in logging.getLogger().handlers:
            handler.setLevel(logging.WARNING)
            handler.addFilter(_NO_FOREIGN_TRACEBACKS)
            if args.quiet:
                handler.addFilter(_NO_ROUTINE_NOTES)
    notice = CompileNotice("tdefx-sweep", quiet=args.quiet and not args.debug)  # as tdefx-sim
    notice.install()
    try:
        with command_line_wording():  # messages name the flags
            return _run(args)
    except TdefxError as exc:
        if args.debug:  # the traceback, then the same line and exit code as without --debug
            traceback.print_exc()
        print(f"tdefx-sweep: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    finally:
        notice.remove()
        for handler in logging.getLogger().handlers:
            handler.removeFilter(_NO_FOREIGN_TRACEBACKS)
            handler.removeFilter(_NO_ROUTINE_NOTES)
        for lg, level in zip(shown, previous_levels, strict=True):
            lg.setLevel(level)  # main() may be called in-process (tests)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
