"""Several controllers on the same robot, scenario and settings: one table, one CSV.

:func:`compare` runs each controller through :func:`tdefx_pin.simulate` with identical
settings (same reference, initial state, scenario, seed) and returns a :class:`Comparison`.
Its rows are controller × joint with the metrics of ``summary.json``; TDE columns are empty for
laws that make no estimate of Ψ. On disk (``Comparison.save``)::

    DIR/compare.csv                         one row per controller and joint
    DIR/<controller>/summary.json           the usual contract files, one directory each
    DIR/<controller>/timeseries.npz

``<controller>`` is the controller's name made a safe folder name (:func:`folder_names`).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import html
import io
import logging
import os
import re
import stat
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .api_checks import check_progress, check_robot, check_run_setup
from .compile_notice import said_once
from .controllers import Controller
from .controllers.registry import controller_label
from .exceptions import ConfigError, RunInterrupted
from .metric_table import (
    KINDS,
    compare_metrics,
    estimate_scored_in,
    format_value,
    kind_columns,
    kind_dependent,
    kind_note,
    mixed_kinds,
    prismatic_joints,
    unit_in,
)
from .progress import ProgressCallback
from .report import profile_line, status_line
from .report import table_units as _units
from .reprs import comparison_text
from .result import MAX_SUMMARY_BYTES, SimulationResult
from .robot import Robot
from .run_dir import RUN_FILES, write_file, write_run_dir
from .safe_io import file_kind, read_regular_file
from .scenarios import Scenario
from .settings import SimulationSettings
from .stop import sigterm_stops_the_call
from .wording import label

if TYPE_CHECKING:
    from .spec import RunSpec

__all__ = [
    "COMPARE_COLUMNS",
    "COMPARE_FILE",
    "Comparison",
    "compare",
    "compare_specs",
    "folder_names",
    "format_comparison",
]

log = logging.getLogger(__name__)

COMPARE_FILE = "compare.csv"

#: Metric columns of compare.csv (after ``controller``, ``joint``, ``status``), with the label
#: and unit of the printed table: the metrics of :mod:`tdefx_pin.metric_table` with a
#: ``column`` (each the summary.json metric of the same name, accumulated over every control
#: step of the run), as that table declared them when this module was imported; the tables
#: themselves read :func:`~tdefx_pin.metric_table.compare_metrics` when they are made.
COMPARE_COLUMNS: tuple[tuple[str, str, str], ...] = tuple(
    (m.name, str(m.column), m.unit) for m in compare_metrics()
)


def _check_run_folder(d: Path, name: Any, folder: str) -> None:
    """Refuse a ``compare.csv`` controller whose folder is not a real folder directly in ``d``.

    ``folder`` is the controller's folder name (:func:`folder_names`), a plain name by
    construction: a name such as ``..`` or ``a/b`` in ``compare.csv`` cannot lead outside.

    Raises:
        ValueError: Not a controller name, or its folder is not a directory there (a symbolic
            link included).
    """
    if not isinstance(name, str):
        raise ValueError(f"{COMPARE_FILE} names controller {name!r}, which is no name")
    try:
        mode = os.lstat(d / folder).st_mode
    except FileNotFoundError:
        shown = repr(name) if name == folder else f"{name!r} (folder {folder!r})"
        raise ValueError(f"{COMPARE_FILE} names controller {shown}, which has no folder") from None
    if not stat.S_ISDIR(mode):
        raise ValueError(f"{folder!r} is {file_kind(mode)}, not the folder of a run")


@dataclass(repr=False)
class Comparison:
    """Results of several controllers on the same run set-up.

    Attributes:
        results: One result per controller, by its unique name (the name its runs report,
            ``tdc``, ``file.py:Class``; ``tdc-2`` for a second ``tdc``), in run order. Each
            is saved in a folder of that name made safe (:func:`folder_names`).
    """

    results: dict[str, SimulationResult] = field(default_factory=dict)

    def __repr__(self) -> str:
        return comparison_text(self.results)

    def _repr_html_(self) -> str:
        try:
            return str(self.to_dataframe().to_html(float_format=lambda v: f"{v:.4g}"))
        except ConfigError:  # no pandas: the text summary, escaped
            return f"<pre>{html.escape(repr(self))}</pre>"

    def to_dataframe(self) -> Any:
        """One row per controller x joint (index ``controller``, ``joint``), metrics as columns.

        The columns are those of ``compare.csv`` (:data:`COMPARE_COLUMNS`), numeric; their
        units are in ``df.attrs["units"]``, one unit string each. On an arm with revolute and
        prismatic joints, as for a sweep (:func:`tdefx_pin.load_sweep`), a metric whose unit
        depends on the joint's kind has one column per kind beside its own,
        ``rms_error_revolute`` [rad] (the revolute and continuous joints' rows) and
        ``rms_error_prismatic`` [m] (NaN on the other rows); its own column is then NaN with
        no unit, and ``df.attrs["notes"]`` says why. Needs ``pip install 'tdefx-pin[data]'``.
        """
        from .frames import require_module

        pd = require_module("pandas")
        frame = pd.DataFrame(self.rows())
        frame = frame.set_index(["controller", "joint"]) if len(frame) else frame
        # float64 throughout: a value that does not exist (None in rows(), e.g. an
        # after-transient metric of a run shorter than the transient) is NaN, never object
        metrics = [m.name for m in compare_metrics() if m.name in frame.columns]
        frame = frame.astype(dict.fromkeys(metrics, "float64")) if len(frame) else frame
        if self.results:
            summary = next(iter(self.results.values())).summary
            x, f = _units(summary)
            units = {m.name: unit_in(m.unit, x, f) for m in compare_metrics()}
            if mixed_kinds(summary.get("joint_units")):
                frame.attrs["notes"] = self._per_kind_columns(frame, units)
            frame.attrs["units"] = units
        return frame

    def _per_kind_columns(self, frame: Any, units: dict[str, str]) -> dict[str, str]:
        """On an arm of both joint kinds: each kind's rows of a kind-dependent metric apart.

        ``<metric>_revolute`` holds the metric of the revolute and continuous joints' rows
        (NaN on the others), ``<metric>_prismatic`` that of the prismatic ones, each with one
        unit; the metric's own column is NaN with no unit. Returns the note of each.
        """
        kind = {
            (name, joint): x
            for name, result in self.results.items()
            for joint, x in zip(result.summary["joint_names"], result.summary["joint_units"],
                                strict=True)
        }  # fmt: skip
        rows = [kind[key] for key in frame.index]
        notes: dict[str, str] = {}
        for m in compare_metrics():
            if not kind_dependent(m):
                continue
            at = frame.columns.get_loc(m.name) + 1
            for column, joint_unit, unit in kind_columns(m.name, m.unit):
                picked = [r == joint_unit for r in rows]
                frame.insert(at, column, frame[m.name].where(picked))
                units[column] = unit
                at += 1
            frame[m.name] = float("nan")
            units.pop(m.name)
            notes[m.name] = kind_note(m.name, "and its rows mix their units (rad or m, N m or N)")
        return notes

    @property
    def status(self) -> str:
        """``"ok"`` if every run finished, else the first other status."""
        for result in self.results.values():
            if result.status != "ok":
                return result.status
        return "ok"

    def rows(self) -> list[dict[str, Any]]:
        """One dict per controller × joint: ``controller``, ``joint``, ``status`` + metrics."""
        out = []
        columns = compare_metrics()
        for name, result in self.results.items():
            m, s = result.metrics, result.summary
            provides_tde = estimate_scored_in(s)
            for j, joint in enumerate(s["joint_names"]):
                row: dict[str, Any] = {"controller": name, "joint": joint, "status": result.status}
                for col in columns:
                    if col.scores_estimate and not provides_tde:
                        value = None
                    else:
                        value = (m.get(col.name) or [None] * (j + 1))[j]
                    row[col.name] = value
                out.append(row)
        return out

    def to_csv(self) -> str:
        """The rows as CSV text (empty cells for values that do not apply or do not exist)."""
        buf = io.StringIO()
        keys = ["controller", "joint", "status", *(m.name for m in compare_metrics())]
        writer = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
        writer.writeheader()
        for row in self.rows():
            writer.writerow({k: "" if row[k] is None else _csv_value(row[k]) for k in keys})
        return buf.getvalue()

    def save(self, directory: str | Path) -> Path:
        """Write ``compare.csv`` and ``<controller>/summary.json`` + ``timeseries.npz``.

        All of it is one unit (:func:`tdefx_pin.run_dir.write_run_dir`): the directory is
        replaced as a whole, so no per-controller folder of an earlier comparison survives.

        Raises:
            ConfigError: If the directory is locked, holds other files, or cannot be written
                (``ResultWriteError``; the directory is then unchanged).
        """
        text = self.to_csv()

        folders = folder_names(self.results)

        def fill(folder: Path) -> None:
            for name, result in self.results.items():
                (folder / folders[name]).mkdir()
                result.write_files(folder / folders[name])
            write_file(folder / COMPARE_FILE, lambda f: f.write(text.encode()))

        return write_run_dir(directory, fill)

    @classmethod
    def load(cls, directory: str | Path) -> Comparison:
        """Read a comparison written by :meth:`save` (order of ``compare.csv``).

        The folder may come from elsewhere: ``compare.csv`` and every file under it are read
        as untrusted (never through a symbolic link, bounded), and the folder of a controller
        of ``compare.csv`` (its name made safe, :func:`folder_names`: never ``..`` or a path)
        must be a real folder directly inside it (not a link, which could lead a reader
        anywhere).

        Raises:
            ConfigError: A file is missing, unreadable or a link, a controller names no
                folder of the comparison, or ``compare.csv`` is not the table of the
                per-controller runs beside it (files of two comparisons).
        """
        d = Path(directory)
        try:  # a regular file, bounded, not a link (a FIFO would block, /dev/zero never end)
            text = read_regular_file(
                d / COMPARE_FILE, MAX_SUMMARY_BYTES, COMPARE_FILE, follow=False
            ).decode()
            rows = list(csv.DictReader(io.StringIO(text, newline="")))
            names = list(dict.fromkeys(row["controller"] for row in rows))
            folders = folder_names(names)  # csv gives str: "controller" is the first column
            for name in names:
                _check_run_folder(d, name, folders[name])
        except (OSError, KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"cannot read a comparison from {str(d)!r}: {exc}") from None
        comparison = cls({name: SimulationResult.load(d / folders[name]) for name in names})
        with_ids = all("run_digest" in r.summary for r in comparison.results.values())
        if with_ids and comparison.to_csv() != text:  # older files carry no run digests
            raise ConfigError(
                f"{str(d)!r} holds files of two comparisons: {COMPARE_FILE} is not the table "
                "of the per-controller runs beside it; "
                + label("re-run into it with --force",
                        "save the comparison into it again (save() replaces the folder whole)")
            )  # fmt: skip
        return comparison

    def to_xarray(self) -> Any:
        """Every run as one xarray Dataset with a ``controller`` dimension.

        See :func:`tdefx_pin.frames.comparison_to_xarray`; e.g.
        ``abs(ds.error).sel(joint="joint2").max("t")`` is each controller's peak error of
        joint 2.
        Needs ``pip install 'tdefx-pin[data]'``.
        """
        from .frames import comparison_to_xarray

        return comparison_to_xarray(self.results)

    def plot(
        self,
        joints: Any = None,
        panels: Sequence[str] | None = None,
        *,
        ax: Any = None,
        axes: Any = None,
    ) -> Any:
        """Positions, errors, torques and TDE error of every controller overlaid.

        ``joints``, ``panels`` and ``ax`` (or ``axes``) as in
        :meth:`tdefx_pin.SimulationResult.plot`; returns the
        :class:`~tdefx_pin.plotting.ResultPlot`.
        """
        from .plotting import DEFAULT_PANELS, plot_comparison

        return plot_comparison(self.results, joints, DEFAULT_PANELS if panels is None else panels,
                               ax=ax, axes=axes)  # fmt: skip


def _csv_value(v: Any) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def _spec_name(spec: RunSpec) -> str:
    """The name of the controller of ``spec`` (its ``name``, else the class name)."""
    from .controllers import controller_name, load_controller_class

    return controller_name(load_controller_class(spec.controller))


#: Longest folder name of a controller [characters]; a longer name is cut and keeps a digest.
FOLDER_NAME_MAX = 64
_DIGEST_CHARS = 12


def _unique_name(label: str, taken: set[str]) -> str:
    """``label``, or ``label-2``, ``label-3``... if a run of the comparison already has it."""
    name, k = label, 2
    while name in taken:
        name, k = f"{label}-{k}", k + 1
    taken.add(name)
    return name


def _safe_folder(name: str) -> str:
    """``name`` as one plain folder name: letters, digits, ``_.-``; no leading dot; bounded.

    A run of other characters becomes one ``_`` (``a/b`` → ``a_b``, ``file.py:Class`` →
    ``file.py_Class``), and so do leading dots (``.``, ``..``, ``.hidden`` are no run's
    folder); an empty name is ``_``. A name longer than :data:`FOLDER_NAME_MAX` keeps its
    start and a digest of the whole name, so two long names stay two folders. A plain name is
    its own folder (``tdc``).
    """
    base = re.sub(r"^\.+", "_", re.sub(r"[^A-Za-z0-9_.-]+", "_", name)) or "_"
    if len(base) > FOLDER_NAME_MAX:
        digest = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()
        base = f"{base[: FOLDER_NAME_MAX - _DIGEST_CHARS - 1]}-{digest[:_DIGEST_CHARS]}"
    return base


def folder_names(names: Iterable[str]) -> dict[str, str]:
    """The folder of each controller of a comparison (in order), by its name.

    Each is the name made safe (:func:`_safe_folder`); two that would meet (``a:b`` and
    ``a_b``, ``tdc`` and ``TDC`` on a case-insensitive disk, a name such as ``compare.csv``
    that is a file of the comparison) get ``-2``, ``-3``... in order, so :meth:`Comparison.save`
    and :meth:`Comparison.load` find the same folders.
    """
    taken = {f.casefold() for f in RUN_FILES}
    out: dict[str, str] = {}
    for name in names:
        if name in out:
            continue
        base = folder = _safe_folder(name)
        k = 2
        while folder.casefold() in taken:
            folder, k = f"{base}-{k}", k + 1
        taken.add(folder.casefold())
        out[name] = folder
    return out


def compare(
    robot: Robot,
    controllers: Sequence[Controller],
    scenario: str | Scenario = "uncertain",
    settings: SimulationSettings | None = None,
    *,
    progress: ProgressCallback | None = None,
    **simulate_kwargs: Any,
) -> Comparison:
    """Run every controller on the same set-up and collect the results.

    Args:
        robot: From :func:`tdefx_pin.load_robot`.
        controllers: A list of Controller instances, run in this order (each is reset by its
            run). One controller alone is refused (``compare(robot, [c])`` or ``simulate``);
            so are names: build them with :func:`tdefx_pin.make_controller`.
        scenario: Scenario name or resolved :class:`~tdefx_pin.scenarios.Scenario`.
        settings: Simulation settings shared by every run (default: the sidecar's).
        progress: Called with a :class:`~tdefx_pin.progress.Progress` during each run
            (its ``task`` is the controller's name).
        **simulate_kwargs: Passed to :func:`tdefx_pin.simulate` (``scenario_params``,
            ``reference``, ``initial``, setting overrides such as ``duration=2.0``).

    Raises:
        ConfigError: No controller given, or not a list of Controller instances.
        RunInterrupted: Ctrl-C or SIGTERM stopped a run; its ``result`` is the
            :class:`Comparison` of the runs so far (the last one interrupted), the later
            controllers not run, or None when the stop came while the first run was
            prepared (nothing computed yet).
    """
    from .simulator import simulate

    check_progress(progress, "compare()")  # before it is wrapped per run (_named)
    controllers = _controller_list(controllers)
    check_robot(robot, "compare()")  # what every run is handed, said as compare's own
    shared = ("scenario_params", "reference", "initial")
    check_run_setup(scenario, settings, where="compare()",
                    **{k: v for k, v in simulate_kwargs.items() if k in shared})  # fmt: skip
    taken: set[str] = set()
    results: dict[str, SimulationResult] = {}
    with sigterm_stops_the_call(), said_once():  # one handler, one compile notice for all
        for controller in controllers:
            name = _unique_name(controller_label(controller), taken)
            log.info("compare: running %s", name)
            try:
                results[name] = simulate(
                    robot, controller, scenario, settings, progress=_named(progress, name),
                    **simulate_kwargs,
                )  # fmt: skip
            except KeyboardInterrupt as stop:
                raise _interrupted(results, name, stop, len(controllers)) from None
    return Comparison(results)


def _controller_list(controllers: Any) -> list[Controller]:
    """``controllers`` as a list of :class:`Controller` instances, or one line saying what fits.

    One law alone is refused (a comparison is of several, as python-control's functions take
    a list of systems): ``simulate`` runs one. Names are refused with the hint ``simulate``
    gives: build each with :func:`tdefx_pin.make_controller`.

    Raises:
        ConfigError: Not a list, empty, or an item that is not a Controller instance.
    """
    if isinstance(controllers, Controller):
        raise ConfigError(f"compare() takes a list of controllers, e.g. [tdefx_pin.TDC(), "
                          f"tdefx_pin.TDEFxFSMC()], got one {type(controllers).__name__}: "
                          "compare(robot, [controller]) or simulate(robot, controller) runs "
                          "it alone")  # fmt: skip
    if isinstance(controllers, (str, Mapping)) or not isinstance(controllers, Iterable):
        raise ConfigError(f"compare() takes a list of Controller instances, got "
                          f"{type(controllers).__name__} {controllers!r:.60}")  # fmt: skip
    items = list(controllers)
    if not items:
        raise ConfigError("compare needs at least one controller")
    names = [c for c in items if isinstance(c, str)]
    if names:
        built = ", ".join(f"tdefx_pin.make_controller({n!r})" for n in items if isinstance(n, str))
        raise ConfigError(f"compare() takes Controller instances, got the name {names[0]!r}: "
                          f"build them first, [{built}]")  # fmt: skip
    for i, c in enumerate(items):
        if not isinstance(c, Controller):
            raise ConfigError(f"compare() takes Controller instances, got {type(c).__name__} "
                              f"{c!r:.60} at position {i}")  # fmt: skip
    return items


def compare_specs(
    specs: Sequence[RunSpec],
    robot: Robot | None = None,
    *,
    progress: ProgressCallback | None = None,
) -> Comparison:
    """Run one resolved :class:`~tdefx_pin.spec.RunSpec` per controller (``--compare``).

    Args:
        specs: From :func:`tdefx_pin.spec.resolve_spec`, one per controller, on one robot.
        robot: A loaded copy of the specs' robot (loaded once here if ``None``).
        progress: Called with a :class:`~tdefx_pin.progress.Progress` during each run
            (its ``task`` is the controller's name).

    Raises:
        ConfigError: No specification given, or specifications of different robots.
        RunInterrupted: As :func:`compare`.
    """
    from .simulator import run_spec
    from .spec import load_spec_robot

    check_progress(progress, "compare_specs()")
    if not specs:
        raise ConfigError("compare needs at least one controller")
    if any(s.robot != specs[0].robot for s in specs):
        raise ConfigError("compare runs every controller on one robot; the specs differ")
    robot = load_spec_robot(specs[0]) if robot is None else robot
    taken: set[str] = set()
    results: dict[str, SimulationResult] = {}
    with sigterm_stops_the_call(), said_once():
        for spec in specs:
            name = _unique_name(_spec_name(spec), taken)
            log.info("compare: running %s", name)
            try:
                results[name] = run_spec(spec, robot, progress=_named(progress, name))
            except KeyboardInterrupt as stop:
                raise _interrupted(results, name, stop, len(specs)) from None
    return Comparison(results)


def _interrupted(
    results: dict[str, SimulationResult], name: str, stop: KeyboardInterrupt, total: int
) -> KeyboardInterrupt:
    """What a comparison stopped during the run ``name`` raises: the runs so far, if any.

    The interrupted run's rows (``stop.result``) join the results (a run stopped while it was
    prepared has none); a stop before any run logged a row (while the first one was
    prepared) has nothing to keep and stays as it is (``RunInterrupted`` with ``result=None``).
    """
    kept = stop.result if isinstance(stop, RunInterrupted) else None  # None: in preparation
    cut = kept is not None and kept.status == "interrupted"  # else complete (stopped after)
    if kept is not None:
        results[name] = kept
    if not results:
        return stop
    not_run = total - len(results)
    log.warning("compare interrupted: %d of %d controllers not run", not_run, total)
    return RunInterrupted(
        f"compare interrupted in {name!r}; {len(results)} of {total} runs kept"
        f"{' (the last one interrupted)' if cut else ''}, {not_run} not run: the comparison "
        "so far is in this exception's .result",
        Comparison(results),
    )


def _named(progress: ProgressCallback | None, name: str) -> ProgressCallback | None:
    """``progress`` with each report's task set to the run's name in the comparison."""
    if progress is None:
        return None
    return lambda report: progress(dataclasses.replace(report, task=name))


def _fmt(v: Any) -> str:
    return format_value(v, exp_digits=2)


def _profile_lines(comparison: Comparison) -> list[str]:
    """The profile line of the runs (as a single run prints it), once if every law's is alike."""
    lines = {name: profile_line(r.summary) for name, r in comparison.results.items()}
    distinct = {line for line in lines.values() if line}
    if len(distinct) <= 1:
        return sorted(distinct)
    return [f"{name}: {line}" for name, line in lines.items() if line]


def format_comparison(comparison: Comparison) -> str:
    """The comparison as a text table (rows controller × joint), with the run set-up."""
    first = next(iter(comparison.results.values()))
    s, m = first.summary, first.metrics
    window = m.get("transient_window_s", [0.0, 0.0])
    x, f = _units(s)
    mixed = mixed_kinds(s.get("joint_units"))
    if mixed:  # one unit line per kind (the tolerance is in m on a prismatic joint)
        x = "rad (m on a prismatic joint)"
    header = [
        f"compare on {s['robot']} ({s['n_dof']} DOF), scenario {s['scenario']}, "
        f"dt = {s['dt']:g} s, duration {s['duration']:g} s",
        f"late = t >= {window[0]:g} s; settle = last entry into |e| <= "
        f"{m.get('settling_tolerance_rad', 0.01):g} {x}; every metric over every control step; "
        "TV(u) = sum |u_k - u_k-1|; HF frac = share of Var(u) above "
        f"{m.get('torque_hf_cutoff_hz') or 50:g} Hz; — = not applicable",
        *_profile_lines(comparison),
        "",
    ]
    rows = comparison.rows()
    metrics = [(m.name, str(m.column), m.unit) for m in compare_metrics()]
    cols = [("controller", "controller", ""), ("joint", "joint", ""), *metrics]
    cells = [[_fmt(r[k]) for k, _, _ in cols] for r in rows]
    titles = [label for _, label, _ in cols]
    kinds = KINDS if mixed else {x: ("", f)}
    unit_lines = [
        [kind, "", *(f"[{unit_in(u, joint_unit, effort)}]" if u else "" for _, _, u in metrics)]
        for joint_unit, (kind, effort) in kinds.items()
    ]
    widths = [
        max(len(t), *(len(u[i]) for u in unit_lines), *(len(c[i]) for c in cells))
        for i, t in enumerate(titles)
    ]

    def line(values: Sequence[str]) -> str:
        left = [v.ljust(w) for v, w in zip(values[:2], widths[:2], strict=True)]
        right = [v.rjust(w) for v, w in zip(values[2:], widths[2:], strict=True)]
        return "  ".join(left + right).rstrip()

    body = [line(titles), *(line(u) for u in unit_lines)]
    previous = None
    for row, cell in zip(rows, cells, strict=True):
        if previous is not None and row["controller"] != previous:
            body.append("")
        previous = row["controller"]
        body.append(line(cell))
    footer = [""]
    if mixed:
        prismatic = prismatic_joints(s["joint_names"], s["joint_units"])
        footer.append(f"units: the prismatic line for the prismatic joints "
                      f"{', '.join(prismatic)}, the revolute line for the others")  # fmt: skip
    for name, result in comparison.results.items():
        stopped = status_line(result)
        if stopped is not None:
            footer.append(f"{name}: {stopped}")
    return "\n".join(header + body + (footer if len(footer) > 1 else []))
