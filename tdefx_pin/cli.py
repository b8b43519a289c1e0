"""``tdefx-sim``: run a controller on a robot and report how well it tracked and estimated.

Exit codes: 0 success, 2 bad input (one line on stderr, no traceback; ``--debug`` shows it),
3 the run diverged or was interrupted (partial results are still written with ``--out``).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .controllers import (
    CONTROLLERS,
    Controller,
    controller_name,
    controller_params,
    load_controller_class,
)
from .exceptions import ConfigError, TdefxError, unknown_choice
from .measurement import ACCELERATION_SOURCES
from .parameters import parse_value
from .report import format_summary
from .robot import available_robots, load_robot
from .scenarios import SCENARIO_PARAMS, SCENARIOS
from .settings import SimulationSettings
from .toml_files import merge, read_toml

__all__ = ["get_argument_parser", "main"]

EXIT_OK, EXIT_USAGE, EXIT_STOPPED = 0, 2, 3


class _Parser(argparse.ArgumentParser):
    """Argument errors as one line and exit 2, like every other user error."""

    def error(self, message: str) -> None:  # type: ignore[override]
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
    p.add_argument("--scenario", default="uncertain", help=f"one of: {', '.join(SCENARIOS)}")
    p.add_argument("--duration", type=_float, help="simulated time [s] (default 10)")
    p.add_argument("--dt", type=_float, help="control period = TDE delay z [s] (default 1e-4)")
    p.add_argument("--log-every", type=int, help="log one row every K control steps (default 10)")
    p.add_argument("--substeps", type=int, help="plant RK4 steps per control period (default 1)")
    p.add_argument(
        "--acceleration",
        choices=ACCELERATION_SOURCES,
        help="q̈ the controller sees: fd = backward difference (default), exact",
    )
    p.add_argument("--seed", type=int, help="seed of the run (default 0)")
    p.add_argument(
        "--config", type=Path, help="TOML file with [simulation], [controller], ... tables"
    )
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a controller, scenario or simulation parameter by name; "
                   "per-joint values as a,b,c (repeatable)")  # fmt: skip
    p.add_argument("--out", type=Path, help="write summary.json and timeseries.npz here")
    p.add_argument("--quiet", action="store_true", help="print only errors")
    p.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    p.add_argument("--version", action="version", version=f"tdefx-pin {__version__}")
    return p


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _split_sets(items: Sequence[str], controller_keys: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Route each ``--set key=value`` to the controller, scenario or simulation section."""
    scenario_keys = [s.name for s in SCENARIO_PARAMS]
    sim_keys = list(SimulationSettings.__dataclass_fields__)
    out: dict[str, dict[str, Any]] = {"controller": {}, "scenario": {}, "simulation": {}}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set expects KEY=VALUE, got {item!r}")
        if key in controller_keys:
            out["controller"][key] = value
        elif key in scenario_keys:
            out["scenario"][key] = value
        elif key in sim_keys:
            field_type = SimulationSettings.__dataclass_fields__[key].type
            if field_type == "str":
                out["simulation"][key] = value
            else:
                v = parse_value(value, f"--set {key}")
                if isinstance(v, tuple):
                    raise ConfigError(f"--set {key} takes one value, got {value!r}")
                out["simulation"][key] = int(v) if field_type == "int" and v == int(v) else v
        else:
            raise ConfigError(
                unknown_choice("--set key", key, [*controller_keys, *scenario_keys, *sim_keys])
            )
    return out


def _run(args: argparse.Namespace) -> int:
    if args.list:
        print("\n".join(available_robots()))
        return EXIT_OK
    if not args.robot:
        raise ConfigError("give a robot: a URDF path or an example-robot-data name (see --list)")
    if args.scenario not in SCENARIOS:
        raise ConfigError(unknown_choice("scenario", args.scenario, SCENARIOS))
    compare_mode = args.compare or args.controllers is not None
    names = (
        (args.controllers or ",".join(CONTROLLERS)).split(",")
        if compare_mode
        else [args.controller]
    )
    classes = [load_controller_class(n.strip()) for n in names if n.strip()]
    _check_plot_path(args.plot)
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {str(args.out)!r} exists and is not a directory")

    robot = load_robot(args.robot)
    layers = dict(robot.settings)
    config = read_toml(args.config) if args.config is not None else {}
    layers = merge(layers, config)
    prefixes = [(c, ("", f"{controller_name(c)}.")) for c in classes]
    keys = [f"{pre}{spec.name}" for c, pres in prefixes for pre in pres for spec in c.PARAMS]
    sets = _split_sets(args.set, list(dict.fromkeys(keys)))
    layers = merge(layers, sets)
    tables = [d.get("controller", {}) for d in (robot.settings, config, sets)]
    flags = {
        "duration": args.duration, "dt": args.dt, "log_every": args.log_every,
        "substeps": args.substeps, "acceleration": args.acceleration, "seed": args.seed,
    }  # fmt: skip
    layers = merge(layers, {"simulation": {k: v for k, v in flags.items() if v is not None}})
    robot.settings = {k: v for k, v in layers.items() if k != "robot"}

    from .simulator import simulate

    controllers = [c(**controller_params(c, *tables, known=classes)) for c in classes]
    settings = SimulationSettings().updated(**layers.get("simulation", {}))
    if compare_mode:
        return _run_compare(args, robot, controllers, settings)
    controller = controllers[0]
    progress = _ProgressBar() if sys.stdout.isatty() and not args.quiet else None
    result = simulate(robot, controller, args.scenario, settings, progress=progress)
    if progress is not None:
        progress.close()
    if args.out is not None:
        result.save(args.out)
    if not args.quiet:
        print(format_summary(result))
        if args.out is not None:
            print(f"results written to {args.out}/summary.json and {args.out}/timeseries.npz")
    _save_plot(args, result.plot)
    return EXIT_OK if result.status == "ok" else EXIT_STOPPED


def _run_compare(
    args: argparse.Namespace, robot: Any, controllers: list[Controller], settings: Any
) -> int:
    from .compare import compare, format_comparison

    bar = _ProgressBar() if sys.stdout.isatty() and not args.quiet else None
    progress = None if bar is None else (lambda name, done, total: bar(done, total))
    comparison = compare(robot, controllers, args.scenario, settings, progress=progress)
    if bar is not None:
        bar.close()
    if args.out is not None:
        comparison.save(args.out)
    if not args.quiet:
        print(format_comparison(comparison))
        if args.out is not None:
            print(f"results written to {args.out}/compare.csv and {args.out}/<controller>/")
    _save_plot(args, comparison.plot)
    return EXIT_OK if comparison.status == "ok" else EXIT_STOPPED


def _check_plot_path(path: Path | None) -> None:
    if path is None:
        return
    if path.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise ConfigError(f"--plot {str(path)!r}: give a .png, .pdf or .svg file name")
    if not path.parent.is_dir():
        raise ConfigError(f"--plot {str(path)!r}: directory {str(path.parent)!r} does not exist")


def _save_plot(args: argparse.Namespace, make_figure: Any) -> None:
    if args.plot is None:
        return
    try:
        make_figure().savefig(args.plot, dpi=110)
    except ImportError as exc:
        raise ConfigError(str(exc)) from None
    except OSError as exc:
        raise ConfigError(f"cannot write --plot {str(args.plot)!r}: {exc}") from None
    if not args.quiet:
        print(f"figure written to {args.plot}")


class _ProgressBar:
    """A one-line progress bar on a terminal, shown once a run has taken more than 2 s."""

    def __init__(self) -> None:
        self._start = time.perf_counter()
        self._shown = False

    def __call__(self, done: int, total: int) -> None:
        elapsed = time.perf_counter() - self._start
        if elapsed < 2.0 and not self._shown:
            return
        self._shown = True
        frac = done / total
        eta = elapsed * (1 - frac) / frac if frac > 0 else 0.0
        bar = "#" * int(30 * frac)
        sys.stdout.write(f"\r[{bar:<30}] {100 * frac:5.1f}%  {elapsed:5.1f} s, ETA {eta:5.1f} s")
        sys.stdout.flush()

    def close(self) -> None:
        if self._shown:
            sys.stdout.write("\n")
            sys.stdout.flush()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tdefx-sim``; returns the exit code."""
    parser = get_argument_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return _run(args)
    except TdefxError as exc:
        if args.debug:
            raise
        print(f"tdefx-sim: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
