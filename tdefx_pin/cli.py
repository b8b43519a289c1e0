"""``tdefx-sim``: run a controller on a robot and report how well it tracked and estimated.

Exit codes: 0 success, 2 bad input (one line on stderr, no traceback; ``--debug`` shows it),
3 the run diverged, was interrupted or its controller failed (raised in ``compute()`` or broke
its output contract; ``--debug`` shows the controller's traceback); partial results are still
written with ``--out``. 3 also when the results could not be written into ``--out`` (full disk:
the previous result there is kept and the run is saved in the system's temporary folder
instead, whose path is printed).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import shutil
import signal
import sys
import tempfile
import traceback
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

from . import __version__
from .arm_defaults import MOTIONS
from .compare import COMPARE_FILE
from .controllers import CONTROLLERS, load_controller_class
from .exceptions import ConfigError, RunInterrupted, TdefxError, comma_names, refuse_repeats
from .launch import CompileNotice, forget_caught_interrupts, stop_reason
from .measurement import ACCELERATION_SOURCES
from .overrides import LOCK_HELP, ascii_float, lock_names
from .progress import TqdmProgress
from .report import format_summary, status_line
from .result import SUMMARY_FILE, SimulationResult
from .robot import Robot, available_robots, robot_kind, robot_statuses
from .run_dir import OutLock, OutputWriteError, ResultWriteError, output_write_error, prepare_out
from .scenarios import SCENARIOS, parse_scenario_names
from .simulator import run_spec
from .spec import (
    RunSpec,
    load_run_robot,
    load_spec_robot,
    parse_lock,
    profile_record,
    resolve_spec,
    robot_spec_of,
)
from .stop import clear_stop, request_stop, stop_requested
from .toml_files import read_toml
from .wording import command_line_wording

__all__ = ["get_argument_parser", "main"]

EXIT_OK, EXIT_USAGE, EXIT_STOPPED = 0, 2, 3


class _Parser(argparse.ArgumentParser):
    """Argument errors as one line and exit 2, like every other user error."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"tdefx-sim: error: {message} (see tdefx-sim --help)\n")


def get_argument_parser() -> argparse.ArgumentParser:
    """Build the ``tdefx-sim`` argument parser."""
    p = _Parser(
        prog="tdefx-sim",
        description="Validate a (model-free) robot controller on a Pinocchio plant: tracking, "
        "torque and TDE estimation error against the RNEA ground truth.",
    )
    p.add_argument("robot", nargs="?", help="URDF path or example-robot-data name (e.g. ur5)")
    p.add_argument("--list", action="store_true", help="list loadable robot names and exit")
    p.add_argument("--profile", metavar="NAME",
                   help="layer a shipped real-arm profile of this arm (e.g. panda --profile "
                   "real): sourced armature, friction, drive chain, latency, control period; "
                   "any --set overrides its values")  # fmt: skip
    p.add_argument("--list-profiles", action="store_true",
                   help="list the shipped real-arm profiles and exit")  # fmt: skip
    p.add_argument("--controller", default="tdefxfsmc",
                   help=f"one of: {', '.join(CONTROLLERS)}; or your own as module:Class or "
                   "path/to/file.py:Class")  # fmt: skip
    p.add_argument(
        "--compare",
        action="store_true",
        help="run several controllers on the same set-up and print one table",
    )
    p.add_argument(
        "--controllers",
        metavar="A,B,C",
        help="controllers of --compare (implies it; default: all built-in)",
    )
    p.add_argument(
        "--plot",
        type=Path,
        metavar="FILE.png",
        help="save positions, errors, torques and TDE as a figure (.png/.pdf/.svg)",
    )
    p.add_argument(
        "--scenario",
        default="uncertain",
        help=f"one of {', '.join(SCENARIOS)}, or several joined by commas "
        "(e.g. uncertain,noise); each adds its effect to the rigid-body arm",
    )
    p.add_argument("--duration", type=_float, help="simulated time [s] (default 10)")
    p.add_argument("--dt", type=_float, help="control period = TDE delay z [s] (default 1e-4)")
    p.add_argument("--log-every", help="log one row every K control steps (default 10)")
    p.add_argument("--substeps", help="plant RK4 steps per control period (default 1)")
    p.add_argument(
        "--acceleration",
        choices=ACCELERATION_SOURCES,
        help="q̈ the controller sees: fd = backward difference (default), exact",
    )
    p.add_argument("--seed", help="seed of the run (default 0)")
    p.add_argument(
        "--reference",
        choices=MOTIONS,
        help="generic reference instead of the robot's own (default: the sidecar's, else "
        "exponential)",
    )
    p.add_argument("--lock", metavar="J1,J2", action="append", help=LOCK_HELP)
    p.add_argument(
        "--config", type=Path, help="TOML file with [simulation], [controller], ... tables"
    )
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a controller, scenario or simulation parameter by name; "
                   "per-joint values as a,b,c (repeatable)")  # fmt: skip
    p.add_argument("--rerun", type=Path, metavar="DIR/summary.json",
                   help="run again the run recorded in this summary.json (its 'spec': robot, "
                   "controller, parameters, scenario, reference, initial state, settings); "
                   "gives the same timeseries.npz and says so (exit 3 if not)")  # fmt: skip
    p.add_argument("--allow-plugin", action="append", metavar="PLUGIN",
                   help="with --rerun: run the recorded plugin controller PLUGIN "
                   "(path/file.py:Class or module:Class). A plugin is code: --rerun never "
                   "imports one the file names unless it is given here (repeatable)")  # fmt: skip
    p.add_argument("--rerun-urdf", type=Path, metavar="PATH",
                   help="with --rerun: the recorded run's URDF where it is now (a run folder "
                   "moved or copied from elsewhere); its SHA-256 must be the recorded one. "
                   "Without it, a file of the URDF's name inside the run folder is used if "
                   "its SHA-256 is the recorded one")  # fmt: skip
    p.add_argument("--out", type=Path, help="write summary.json and timeseries.npz here")
    p.add_argument(
        "--force", action="store_true", help="overwrite the results of an earlier run in --out"
    )
    _viewer_arguments(p)
    p.add_argument("--quiet", action="store_true", help="print only errors")
    p.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    p.add_argument("--version", action="version", version=f"tdefx-pin {__version__}")
    return p


def _viewer_arguments(p: argparse.ArgumentParser) -> None:
    """The viewer's options of ``tdefx-sim`` (an argument group)."""
    v = p.add_argument_group("viewer (after the run, once results are saved)")
    v.add_argument("--meshcat", action="store_true",
                   help="animate the run in a Meshcat server on 127.0.0.1, print its URL, "
                   "serve until Ctrl-C")  # fmt: skip
    v.add_argument("--html", type=Path, metavar="FILE",
                   help="write the animation as one self-contained HTML file")  # fmt: skip
    v.add_argument("--speed", type=_float, default=1.0, help="playback speed (1: real time)")
    v.add_argument("--no-hold", action="store_true", help="with --meshcat: return after sending")
    v.add_argument("--zmq-url", metavar="URL",
                   help="with --meshcat: use this running meshcat-server")  # fmt: skip


def _float(text: str) -> float:
    try:
        return ascii_float(text)
    except ConfigError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (ASCII digits)") from None


def _controller_names(args: argparse.Namespace) -> list[str]:
    """The controllers of this invocation: ``--controller``, or those of ``--compare``."""
    if args.controllers is not None:
        return listed_controllers(args.controllers)
    if args.compare:
        return list(CONTROLLERS)
    return [args.controller]


def listed_controllers(text: str) -> list[str]:
    """The names of ``--controllers A,B``, each given once (as ``--scenario``'s are).

    Raises:
        ConfigError: An empty name (``tdc,,ctc``) or one named twice (the same run twice),
            in the words of ``--scenario``'s (:func:`~tdefx_pin.exceptions.comma_names`).
    """
    names = comma_names("--controllers", text, "tdc,ctc", CONTROLLERS)
    refuse_repeats("--controllers", text, names, "controller", "tdc,ctc")
    return names


def _resolve(
    args: argparse.Namespace, names: list[str], config: dict[str, Any]
) -> tuple[Robot, list[RunSpec]]:
    """Load the robot and resolve one run specification per controller (every layer)."""
    robot = load_run_robot(args.robot, config, parse_lock(lock_names(args.lock)))
    # --log-every, --substeps, --seed are text here: resolve_spec reads them as --set's values
    # (tdefx_pin.settings.integer_setting), so both accept and refuse alike, in the same words
    flags = {
        "duration": args.duration, "dt": args.dt, "log_every": args.log_every,
        "substeps": args.substeps, "acceleration": args.acceleration, "seed": args.seed,
    }  # fmt: skip
    cache: dict[Any, Any] = {}
    specs = [
        resolve_spec(
            robot,
            controller=name,
            scenario=args.scenario,
            config=config,
            sets=args.set,
            flags=flags,
            reference=args.reference,
            known=names,
            cache=cache,
            profile=args.profile,
        )
        for name in names
    ]
    if specs and specs[0].robot != robot_spec_of(robot):  # --set armature: the spec's arm
        robot = load_spec_robot(specs[0])
    return robot, specs


def _check_rerun_args(args: argparse.Namespace) -> None:
    """``--rerun`` takes the recorded settings: refuse any flag that would change them."""
    given = [flag for flag, value in (
        ("a robot", args.robot), ("--config", args.config), ("--set", args.set),
        ("--controller", args.controller != "tdefxfsmc"), ("--compare", args.compare),
        ("--controllers", args.controllers), ("--scenario", args.scenario != "uncertain"),
        ("--reference", args.reference), ("--lock", args.lock is not None),
        ("--duration", args.duration is not None), ("--dt", args.dt is not None),
        ("--log-every", args.log_every is not None), ("--substeps", args.substeps is not None),
        ("--acceleration", args.acceleration), ("--seed", args.seed is not None),
        ("--profile", args.profile),
    ) if value]  # fmt: skip
    if given:
        raise ConfigError(f"--rerun runs the recorded run as it was: drop {given[0]}")


def _check_allow_plugin(args: argparse.Namespace) -> None:
    if args.allow_plugin and args.rerun is None:
        raise ConfigError(
            "--allow-plugin goes with --rerun (a plugin given with --controller runs as given)"
        )
    if args.rerun_urdf is not None and args.rerun is None:
        raise ConfigError("--rerun-urdf goes with --rerun (to run a URDF, give it as the robot)")


def _rerun(args: argparse.Namespace) -> tuple[dict[str, Any], Robot, list[RunSpec]]:
    """``--rerun DIR/summary.json``: the recorded summary, its robot and run specification.

    Nothing the file names is imported unless ``--allow-plugin`` names it; what differs from
    the recorded run (its spec edited, its files or versions changed) is warned before the run.
    """
    from .rerun import (
        changed_inputs,
        check_plugin_allowed,
        find_recorded_urdf,
        interrupted_at,
        load_rerun_robot,
        read_recorded_run,
        spec_differences,
    )

    folder = args.rerun.is_dir()  # the folder the user named (it may be a link)
    path = args.rerun / SUMMARY_FILE if folder else args.rerun
    if folder and (args.rerun / COMPARE_FILE).is_file() and not os.path.lexists(path):
        raise ConfigError(f"--rerun {str(args.rerun)!r} holds a comparison: give one of its "
                          "runs, DIR/<controller>/summary.json")  # fmt: skip
    data, spec = read_recorded_run(path, follow=not folder)  # a folder's file: never a link
    check_plugin_allowed(spec, args.allow_plugin, path)
    urdf = find_recorded_urdf(data, spec, path, args.rerun_urdf)  # read once, checked
    spec, found = urdf.spec, urdf.line
    if found is not None and not args.quiet:  # an unchecked URDF is urdf.warning
        print(f"tdefx-sim: {found}", file=sys.stderr)
    if urdf.warning is not None:
        print(f"tdefx-sim: warning: {urdf.warning}", file=sys.stderr)
    robot = load_rerun_robot(urdf, path)  # parses the bytes checked, not the file again
    try:  # the profile block as this run gives it, never the file's copied on
        spec = dataclasses.replace(spec, profile=profile_record(spec, robot))
    except ConfigError as exc:
        raise ConfigError(f"--rerun {str(path)!r}: not a valid spec.profile: {exc}") from None
    stop = interrupted_at(data, spec)
    if stop is not None:  # a run depends on its duration (reference, memory): run it whole
        print(f"tdefx-sim: warning: --rerun {str(path)!r}: the recorded run was interrupted at "
              f"t = {stop:g} s of {spec.simulation.duration:g} s (status interrupted); the rerun "
              "runs the whole duration and compares its arrays up to that time",
              file=sys.stderr)  # fmt: skip
    for what, items in (("its spec was edited", spec_differences(data)),
                        ("what it reads changed",
                         changed_inputs(data, robot, spec, urdf.sha256))):  # fmt: skip
        if items:
            print(f"tdefx-sim: warning: --rerun {str(path)!r}: {what} since the recorded run: "
                  f"{'; '.join(items)}", file=sys.stderr)  # fmt: skip
    return data, robot, [spec]


def _check_reproduced(args: argparse.Namespace, recorded: dict[str, Any], result: Any) -> bool:
    """Print whether the rerun gave the recorded run; False if it did not (exit 3).

    Other digits of a batch-sweep row or of the other engine mode are a warning only (they may
    be rounding); nothing recorded to compare with is a warning too.
    """
    from .rerun import reproduction

    outcome = reproduction(recorded, result)
    if outcome.same:
        if not args.quiet:
            print(outcome.line())
        return True
    print(f"tdefx-sim: warning: {outcome.line()}", file=sys.stderr)
    return outcome.rounding is not None or outcome.same is None


def _run(args: argparse.Namespace) -> int:
    if args.list:
        _print_robot_list()
        return EXIT_OK
    if args.list_profiles:
        _print_profiles()
        return EXIT_OK
    _check_allow_plugin(args)
    if args.rerun is not None:
        _check_rerun_args(args)
    elif not args.robot:
        raise ConfigError("give a robot: a URDF path or an example-robot-data name (see --list)")
    compare_mode = args.rerun is None and (args.compare or args.controllers is not None)
    names = _controller_names(args)
    if args.rerun is None:
        for name in names:  # fail early, before loading the robot
            load_controller_class(name)
        parse_scenario_names(args.scenario)
    config = read_toml(args.config) if args.config is not None else {}
    if compare_mode and (args.meshcat or args.html is not None):
        raise ConfigError("--meshcat and --html show one run: drop them or --compare")
    _check_outside_out(args)
    _check_distinct_files(args)
    _check_plot_path(args.plot)
    _check_viewer_flags(args)
    recorded: dict[str, Any] | None = None
    if args.rerun is not None:
        recorded, robot, specs = _rerun(args)
    else:
        robot, specs = _resolve(args, names, config)
    if args.out is not None:  # only now: a failed load must not leave an empty --out behind
        _OUT_LOCKS.append(_prepare_out(args.out, args.force))
    if compare_mode:
        return _run_compare(args, robot, specs)
    progress = TqdmProgress() if sys.stderr.isatty() and not args.quiet else None
    try:
        result = run_spec(specs[0], robot, progress=progress)
    except RunInterrupted as stop:  # the run so far is saved and printed; exit 3
        if stop.result is None:  # stopped while prepared: nothing to save (main says it)
            raise
        result = stop.result
    if progress is not None:
        progress.close()
    saved = _save_out(args, result.save)
    if args.quiet:
        _print_status(result)
    else:
        print(format_summary(result))
        if args.out is not None and saved:
            print(f"results written to {args.out}/summary.json and {args.out}/timeseries.npz")
    if not saved:
        return EXIT_STOPPED
    reproduced = recorded is None or _check_reproduced(args, recorded, result)
    try:
        if _rows_to_draw(args, len(result.arrays["t"])):
            _save_plot(args, result.plot)
            if args.meshcat or args.html is not None:
                _view(args, robot, result)
    except OutputWriteError as exc:
        return _output_fault(args, exc)
    return EXIT_OK if result.status == "ok" and reproduced else EXIT_STOPPED


def _print_status(result: SimulationResult) -> None:
    """Under --quiet: one line on stderr for a run whose status is not ok (none for an ok run).

    A non-ok status is no chatter: without it a quiet diverged run would exit 3 in silence.
    """
    line = status_line(result)
    if line is not None:
        s = result.summary
        print(f"tdefx-sim: {s['controller']} on {s['robot']}: {line}", file=sys.stderr)


def _run_compare(args: argparse.Namespace, robot: Robot, specs: list[RunSpec]) -> int:
    from .compare import compare_specs, format_comparison

    progress = TqdmProgress() if sys.stderr.isatty() and not args.quiet else None
    try:
        comparison = compare_specs(specs, robot, progress=progress)
    except RunInterrupted as stop:  # the runs so far are saved and printed; exit 3
        if stop.result is None:  # stopped while the first run was prepared: nothing to save
            raise
        comparison = stop.result
    if progress is not None:
        progress.close()
    saved = _save_out(args, comparison.save)
    if args.quiet:
        for result in comparison.results.values():
            _print_status(result)
    else:
        print(format_comparison(comparison))
        if args.out is not None and saved:
            print(f"results written to {args.out}/compare.csv and {args.out}/<controller>/")
    if not saved:
        return EXIT_STOPPED
    try:
        if _rows_to_draw(args, max(len(r.arrays["t"]) for r in comparison.results.values())):
            _save_plot(args, comparison.plot)
    except OutputWriteError as exc:
        return _output_fault(args, exc)
    return EXIT_OK if comparison.status == "ok" else EXIT_STOPPED


def _print_profiles() -> None:
    """--list-profiles: one line per shipped profile, ``ARM --profile NAME: description``."""
    from .profiles import list_profiles

    for p in list_profiles():
        print(f"{p.robot} --profile {p.name}: {p.description}")


def _print_robot_list() -> None:
    """--list: the arms that run as given, then the other names and what they are or need.

    One source with :func:`tdefx_pin.available_robots`: the record of scripts/check_robots.py.
    """
    rows, caveat = robot_statuses()
    if caveat:
        print(f"tdefx-sim: note: {caveat}", file=sys.stderr)
    width = max((len(r[0]) for r in rows), default=0)
    arms = available_robots(arms_only=True)
    print("\n".join(arms))
    for name, status, flags, note in rows:
        kind, dof = robot_kind(name)
        if name in arms:
            continue
        if status == "unchecked":
            print(f"{name:<{width}}  {status}: {note}")
        elif status == "runs" and kind == "tree":
            print(f"{name:<{width}}  loads, but is not one arm: its {dof} joints branch "
                  "(hands, two arms or a mobile base)")  # fmt: skip
        elif status == "runs":  # a record without the kind (rerun scripts/check_robots.py)
            print(f"{name:<{width}}  loads; whether it is one arm is not recorded")
        elif status == "needs":
            what = f"; {'an arm' if kind == 'arm' else 'a tree'} of {dof} joints" if kind else ""
            print(f"{name:<{width}}  runs with {flags}  ({note}{what})")
        elif status == "fails":
            print(f"{name:<{width}}  does not run: {note}")


def _check_plot_path(path: Path | None) -> None:
    if path is None:
        return
    if path.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise ConfigError(f"--plot {str(path)!r}: give a .png, .pdf or .svg file name")
    if not path.parent.is_dir():
        raise ConfigError(f"--plot {str(path)!r}: directory {str(path.parent)!r} does not exist")
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise ConfigError(
            f"--plot {str(path)!r} is a symbolic link or not a regular file; the figure is never "
            "written through a link (its target is left untouched): give a new file name"
        )
    try:  # before the run, not after it
        import matplotlib.figure  # noqa: F401
    except ImportError:
        raise ConfigError(
            "--plot needs matplotlib, which is not installed: pip install 'tdefx-pin[plot]' "
            "(or drop --plot)"
        ) from None


def _rows_to_draw(args: argparse.Namespace, rows: int) -> bool:
    """Whether there are logged rows for the --plot, --html or --meshcat asked (a warning if not).

    A run that ended before its first logged row (a law failing at step 0) has nothing to draw;
    its results are written and it keeps its own exit code.
    """
    asked = args.plot is not None or args.html is not None or getattr(args, "meshcat", False)
    if rows or not asked:
        return True
    print("tdefx-sim: warning: the run logged no rows: no --plot, --html or --meshcat view",
          file=sys.stderr)  # fmt: skip
    return False


def _save_plot(args: argparse.Namespace, make_figure: Any) -> None:
    if args.plot is None:
        return
    from .plotting import headless_figures
    from .result import atomic_write

    try:
        with headless_figures():  # a bare Figure: no pyplot, no GUI backend, nothing to close
            figure = make_figure()
        kind = args.plot.suffix.lower()[1:]
        _check_plot_path(args.plot)  # again: a link may have been planted during the run
        atomic_write(args.plot, lambda f: figure.savefig(f, format=kind, dpi=110))
    except ImportError as exc:
        raise ConfigError(str(exc)) from None
    except OSError as exc:
        raise output_write_error(args.plot, exc, "--plot file") from None
    if not args.quiet:
        print(f"figure written to {args.plot}")


def _output_fault(args: argparse.Namespace, exc: OutputWriteError) -> int:
    """An output that a full disk (or an I/O error) kept from being written: exit 3, a fault.

    The results were saved before (``--out``) and are complete; the line says so.
    """
    kept = f"; the results in {str(args.out)!r} are complete" if args.out is not None else ""
    print(f"tdefx-sim: error: {exc}{kept}", file=sys.stderr)
    return EXIT_STOPPED


def _prepare_out(out: Path, force: bool) -> OutLock:
    """Lock ``out`` before the run and check that it can take the results (none is lost)."""
    return prepare_out(out, force)


#: The file suffix ``--plot`` and ``--html`` suggest in a message.
_SUFFIX = {"--plot": ".png", "--html": ".html"}


def _check_outside_out(args: argparse.Namespace) -> None:
    """``--plot`` and ``--html`` go beside ``--out``: a run's directory holds only its files."""
    if args.out is None:
        return
    out = Path(os.path.realpath(args.out))
    for flag, path in (("--plot", args.plot), ("--html", args.html)):
        if path is not None and Path(os.path.realpath(path)) == out:
            raise ConfigError(
                f"{flag} {str(path)!r} is --out itself, the run's folder; give the file a name "
                f"of its own beside it, e.g. {flag} {str(args.out).rstrip('/')}{_SUFFIX[flag]}"
            )
        if path is not None and out in Path(os.path.realpath(path)).parents:
            raise ConfigError(
                f"{flag} {str(path)!r} is inside --out {str(args.out)!r}, which holds only the "
                f"run's own files (it is replaced as a whole); write it beside it, e.g. "
                f"{flag} {str(args.out).rstrip('/')}{path.suffix}"
            )


def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file: one real path, or two names of one existing file."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)  # (hard links)
    except OSError:  # one of them does not exist yet: two different files
        return False


def _check_distinct_files(args: argparse.Namespace) -> None:
    """``--plot`` and ``--html`` are files of their own: neither the other one nor an input.

    One path for both kept only the animation (written last) over the figure, exit 0; an input
    (the URDF, ``--config``, ``--rerun``'s summary) named as an output would be overwritten.
    """
    outputs = [(flag, p) for flag, p in (("--plot", args.plot), ("--html", args.html)) if p]
    if len(outputs) == 2 and _same_file(args.plot, args.html):
        raise ConfigError(
            f"--plot {str(args.plot)!r} and --html {str(args.html)!r} name one file, so the "
            "animation would replace the figure; give each its own name, e.g. --plot run.png "
            "--html run.html"
        )
    robot = Path(args.robot) if args.robot and os.path.isfile(args.robot) else None
    inputs = [("the robot's URDF", robot), ("the --config file", args.config),
              ("the --rerun summary", args.rerun)]  # fmt: skip
    for flag, path in outputs:
        for what, source in inputs:
            if source is not None and _same_file(path, source):
                raise ConfigError(
                    f"{flag} {str(path)!r} is {what}, an input of this run, which an output "
                    f"would overwrite; give the file a name of its own, e.g. "
                    f"{flag} run{_SUFFIX[flag]}"
                )


def _save_out(args: argparse.Namespace, save: Callable[[Path], Path]) -> bool:
    """Save into ``--out``; if that fails, into a new temporary folder (printed). True if saved."""
    if args.out is None:
        return True
    try:
        save(args.out)
        return True
    except ResultWriteError as exc:
        rescue = None
        try:
            rescue = Path(tempfile.mkdtemp(prefix="tdefx-run-"))
            save(rescue)
            tail = f"this run was saved to {rescue} instead"
        except (OSError, ResultWriteError):
            if rescue is not None:
                shutil.rmtree(rescue, ignore_errors=True)
            tail = "this run could not be saved anywhere else either and is lost"
        print(f"tdefx-sim: error: {exc}; {tail}", file=sys.stderr)
        return False
    finally:
        _release_out()  # the files are complete: a viewer serving them holds no lock


#: The --out lock of the running ``main`` (held from the check before the run to the save).
_OUT_LOCKS: list[OutLock] = []


def _release_out() -> None:
    while _OUT_LOCKS:
        _OUT_LOCKS.pop().release()


def _raise_interrupt(signum: int, frame: Any) -> None:
    """SIGINT, SIGTERM and SIGHUP stop the run; its partial results are kept.

    The flag is the part that cannot be lost: Python drops the ``KeyboardInterrupt`` if it lands
    in a destructor, and the control loops check the flag between chunks of steps.
    """
    request_stop()
    _SIGNALS.append(signum)
    raise KeyboardInterrupt


#: The stop signals this process received while :func:`main` ran (the last one is said).
_SIGNALS: list[int] = []


def _check_viewer_flags(args: argparse.Namespace) -> None:
    """Reject bad viewer flags before the run, not after it."""
    if (args.no_hold or args.zmq_url) and not args.meshcat:
        raise ConfigError("--no-hold and --zmq-url go with --meshcat")
    from .viewer import check_html_path, check_speed

    check_speed(args.speed, "--speed")
    if args.html is not None:
        check_html_path(args.html)
    if args.zmq_url is not None:
        from .viewer.server import check_zmq_url

        check_zmq_url(args.zmq_url)


_NO_HOLD = (
    "--no-hold: the animation went to tdefx-sim's own Meshcat server, which stops as tdefx-sim "
    "exits (no URL to open); drop --no-hold to watch it, or add --zmq-url of a running "
    "meshcat-server"
)


def _view(args: argparse.Namespace, robot: Robot, result: SimulationResult) -> None:
    """--html / --meshcat: show the finished run (its results are already saved and printed)."""
    from .viewer import RunViewer, SceneOptions

    try:
        with RunViewer(result, robot, SceneOptions(speed=args.speed)) as viewer:
            if args.html is not None:
                viewer.save_html(args.html)
                if not args.quiet:
                    print(f"animation written to {args.html}")
            if args.meshcat:
                url = viewer.serve(args.zmq_url)
                if args.no_hold and args.zmq_url is None:  # our server stops on return
                    if not args.quiet:
                        print(_NO_HOLD)
                    return
                print(url, flush=True)
                if args.zmq_url is None:
                    if not args.quiet:
                        print("serving the Meshcat viewer until Ctrl-C", flush=True)
                    viewer.hold()
    except KeyboardInterrupt:  # the way to end the viewer (its run is saved): not a stop
        clear_stop()
        print("viewer interrupted", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tdefx-sim``; returns the exit code."""
    parser = get_argument_parser()
    args = parser.parse_args(argv)
    level = logging.DEBUG if args.debug else logging.ERROR if args.quiet else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    package_logger = logging.getLogger("tdefx_pin")
    # The answer to the user's own Ctrl-C during the save ("stopping once they are complete")
    # is not a warning --quiet silences.
    signal_logger = logging.getLogger("tdefx_pin.run_dir")
    loggers = {package_logger: package_logger.level, signal_logger: signal_logger.level}
    if args.quiet and not args.debug:  # also when main() runs where logging is set up already
        package_logger.setLevel(logging.ERROR)
        signal_logger.setLevel(logging.WARNING)
    notice = CompileNotice("tdefx-sim", quiet=args.quiet and not args.debug)  # our own line
    notice.install()
    clear_stop()
    _SIGNALS.clear()
    previous = {s: signal.signal(s, _raise_interrupt) for s in _STOP_SIGNALS}
    try:
        code = _answer(args)
    except KeyboardInterrupt:  # a second stop while the answer to the first was printed
        code = _said_stop("")
    finally:
        late = _clean_up(previous, loggers)
        notice.remove()
        forget_caught_interrupts()  # the exit code is the one returned (launch.py)
    if late and code == EXIT_OK:  # a stop while main cleaned up: everything was written
        print(f"tdefx-sim: {stop_reason(late[-1])} after the run finished; what it wrote is "
              "complete", file=sys.stderr)  # fmt: skip
        return EXIT_STOPPED
    return code


#: The signals that stop tdefx-sim (the terminal's Ctrl-C, a kill, the terminal closed).
_STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)


def _answer(args: argparse.Namespace) -> int:
    """Run ``args`` and answer: the exit code, one line on stderr for an error or a stop."""
    try:
        with warnings.catch_warnings(), command_line_wording():  # messages name the flags
            if args.quiet and not args.debug:  # --quiet: print only errors
                warnings.simplefilter("ignore")
            code = _run(args)
        if code == EXIT_OK and stop_requested():  # a stop swallowed after the loop: said too
            return _said_stop(" after the run finished; what it wrote is complete")
        return code
    except KeyboardInterrupt:  # outside the control loop (loading, saving): nothing to keep
        return _said_stop("")
    except BrokenPipeError:  # e.g. `tdefx-sim ... | head`: the reader left; not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_OK
    except TdefxError as exc:
        if args.debug:  # the traceback, then the same line and exit code as without --debug
            traceback.print_exc()
        print(f"tdefx-sim: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


def _said_stop(tail: str) -> int:
    """``tdefx-sim: terminated (SIGTERM){tail}`` (the last stop signal) on stderr; exit 3."""
    why = stop_reason(_SIGNALS[-1]) if _SIGNALS else "interrupted"
    print(f"tdefx-sim: {why}{tail}", file=sys.stderr)
    return EXIT_STOPPED


def _clean_up(
    previous: Mapping[signal.Signals, Any], loggers: dict[logging.Logger, int]
) -> list[int]:
    """Release ``--out``, forget the stop, give back the signal handlers and logging levels.

    A stop signal that arrives meanwhile is noted, not raised (a ``KeyboardInterrupt`` here
    would end main with a traceback); returns the signals noted, which main says (exit 3).
    """
    late: list[int] = []
    for stop in _STOP_SIGNALS:
        signal.signal(stop, lambda signum, frame: late.append(signum))
    _release_out()
    clear_stop()  # this run's stop is answered: later runs in this process start afresh
    for logger, level in loggers.items():
        logger.setLevel(level)
    for stop, handler in previous.items():
        signal.signal(stop, handler)
    return late


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
