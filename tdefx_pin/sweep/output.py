"""A sweep's files: ``summary.csv``, ``sweep.json`` and ``runs/<id>/``.

``summary.csv`` has one row per run, appended (and flushed) as runs finish, one line per row
(a line break inside a text is written as a backslash and ``n``), so a crash can only cut the
last line, which readers drop with a warning; ``sweep.json`` records what was swept, to check
a ``--resume`` against; ``runs/<id>/summary.json`` is the run's full summary
(``timeseries.npz`` too with ``--keep-series``).

``status`` is ``ok``, ``diverged``, ``failed`` (the run raised) or ``crashed`` (its worker
process died each time it started); ``--resume`` runs the last two again.

``summary.csv`` columns: ``run_id``, ``status``, ``seed``, the varied settings, then metrics.
A per-joint metric ``m`` gives a column ``m`` (the worst joint: the max over joints, empty if
some joint has none, e.g. never settled) and ``m_j1``, ``m_j2``, ... per joint (1-based, in
velocity order). Metrics of a run that did not finish ``ok`` describe the part that ran,
except ``settling_time``, which is left empty. Numbers are written with ``repr`` so they read
back exactly; per-joint setting values as ``a,b``. Also: ``initial_error`` (max_i |ε_i(0)|
[rad]), ``simulated_time``, ``task_time_s`` (the worker's wall time, loading included),
``worker`` (``host:pid``) and ``error`` (why a run failed or diverged).
"""

from __future__ import annotations

import csv
import io
import json
import logging
import os
import re
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from ..metric_table import kind_dependent_metrics, mixed_kinds, sweep_metrics, timing_metrics
from ..result import SUMMARY_FILE, TIMESERIES_FILE, atomic_write
from ..run_dir import is_write_fault, os_error_text, space_remedy
from ..safe_io import open_no_follow
from ..wording import another_out, command_line, label, resume_hint, resume_words
from .files import (
    MAX_SUMMARY_CSV_BYTES,
    MAX_SUMMARY_CSV_LINE_CHARS,
    MAX_SUMMARY_CSV_LINES,
    MAX_SWEEP_JSON_BYTES,
    own_dir,
    read_json,
    read_own,
)
from .spec import MAX_RUNS, MAX_VARIED, Axis, RunPoint, layout, parse_axis, run_id
from .worker import RunOutcome

__all__ = [
    "PER_JOINT_METRICS",
    "SCALAR_METRICS",
    "TIMING_COLUMNS",
    "SummaryCsv",
    "SweepWriteError",
    "columns",
    "discard_run_files",
    "outcome_row",
    "read_header",
    "read_rows",
    "write_run_files",
]

log = logging.getLogger(__name__)

SUMMARY_CSV = "summary.csv"
SWEEP_JSON = "sweep.json"
RUNS_DIR = "runs"

#: Per-joint metrics of summary.json that become columns (worst joint + one per joint) and
#: the scalar ones: the metrics of :mod:`tdefx_pin.metric_table` marked ``sweep``, as that
#: table declared them when this module was imported (:func:`columns` and
#: :func:`outcome_row` read :func:`~tdefx_pin.metric_table.sweep_metrics` when they run).
PER_JOINT_METRICS: tuple[str, ...] = sweep_metrics(per_joint=True)
SCALAR_METRICS: tuple[str, ...] = sweep_metrics(per_joint=False)
_HEAD = ("run_id", "status", "seed")
#: Columns that depend on the machine, not on the run (left out when comparing sweeps).
TIMING_COLUMNS: tuple[str, ...] = (*timing_metrics(), "task_time_s", "worker")


class SweepWriteError(RuntimeError):
    """The sweep's files could not be written (full disk): the sweep stops, its rows are kept.

    ``tdefx-sweep`` exits 3 with this line; ``--resume`` continues once there is room.
    """


def write_fault_words(exc: BaseException | None) -> tuple[str, str]:
    """(why, remedy) of a sweep's write that failed with ``exc``, for its one-line message.

    A full disk, quota or file-size limit gives its words and what frees room
    (:func:`~tdefx_pin.run_dir.space_remedy`); any other error its words with its code
    (``Input/output error (EIO)``) and "fix that". Whether it is a fault (exit 3) is
    :func:`~tdefx_pin.run_dir.is_write_fault`'s one rule, not this.
    """
    remedy = space_remedy(exc)
    if remedy is not None and isinstance(exc, OSError):
        return exc.strerror or str(exc), remedy
    return (os_error_text(exc) if isinstance(exc, OSError) else str(exc)), "fix that"


def columns(varied: Sequence[str], n_dof: int) -> list[str]:
    """The header of ``summary.csv`` for a sweep varying ``varied`` on an ``n_dof`` arm."""
    metric_cols: list[str] = []
    for m in sweep_metrics(per_joint=True):
        metric_cols += [m, *(f"{m}_j{j + 1}" for j in range(n_dof))]
    tail = ("initial_error", "simulated_time", *sweep_metrics(per_joint=False), "task_time_s",
            "worker", "error")  # fmt: skip
    return [*_HEAD, *varied, *metric_cols, *tail]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (float, np.floating)):
        return repr(float(value)) if np.isfinite(value) else ""
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (tuple, list)):
        return ",".join(_cell(v) for v in value)
    return str(value)


def outcome_row(
    outcome: RunOutcome, seed: int, values: Mapping[str, Any], n_dof: int
) -> dict[str, str]:
    """The ``summary.csv`` row of one finished run."""
    row: dict[str, Any] = {"run_id": outcome.run_id, "status": outcome.status, "seed": seed}
    row.update(values)
    summary = outcome.summary or {}
    metrics = summary.get("metrics", {})
    mixed = mixed_kinds(summary.get("joint_units"))
    for m in sweep_metrics(per_joint=True):
        per = list(metrics.get(m) or [None] * n_dof)
        if m == "settling_time" and outcome.status != "ok":
            per = [None] * n_dof
        finite = [v for v in per if v is not None]
        row[m] = max(finite) if finite and len(finite) == len(per) else None
        if mixed and m in kind_dependent_metrics():  # no max of radians and metres: an empty cell
            row[m] = None
        for j in range(n_dof):
            row[f"{m}_j{j + 1}"] = per[j] if j < len(per) else None
    for m in sweep_metrics(per_joint=False):
        row[m] = metrics.get(m)
    row["task_time_s"] = outcome.wall_time_s
    row["initial_error"] = None if mixed else outcome.initial_error
    row["simulated_time"] = summary.get("simulated_time")
    row["worker"] = outcome.worker
    row["error"] = outcome.error or _divergence_text(summary)
    return {k: _cell(v) for k, v in row.items()}


def _divergence_text(summary: Mapping[str, Any]) -> str | None:
    d = summary.get("divergence")
    if not d:  # a controller that failed (raised, or broke its output contract)
        f = summary.get("failure")
        return f"failed at t = {f['time']:.4g} s: {f['cause']}" if f else None
    return f"diverged at t = {d.get('time', float('nan')):.4g} s: {d.get('cause', '')}"


class SummaryCsv:
    """``summary.csv``, opened for appending one row at a time.

    Each row is one line (no cell holds a raw line break), written with a single ``write``
    and pushed to disk before the next run is recorded, so a crash can at worst cut the last
    line, which the next reader drops with a warning.

    Args:
        path: The file.
        header: Its columns.
        resume: Keep the rows already there (the header must match); rows of runs to run
            again (:data:`RERUN_STATUSES`), torn and malformed lines and rows of runs not in
            ``run_ids`` are dropped, and the file is rewritten without them in one step.
            Otherwise the file must not exist or be empty.
        run_ids: The runs of the sweep (``None``: any id is kept); a :class:`RowPlan` also
            drops the rows whose seed or varied values are not the plan's for their run id.

    Attributes:
        rows: The rows kept from an earlier session, then each appended row.
        rerun: Status -> number of rows dropped so that their runs run again.

    Raises:
        ConfigError: The file exists without ``resume``, cannot be read or written, is not
            a regular file of text, its header differs, or it holds two different rows of
            one run.
        SweepWriteError: The disk is full.
    """

    def __init__(
        self,
        path: Path,
        header: Sequence[str],
        resume: bool,
        run_ids: Collection[str] | RowPlan | None = None,
    ) -> None:
        self.path = path
        self.header = list(header)
        self.rows: list[dict[str, str]] = []
        self.rerun: dict[str, int] = {}
        text = _read_text(path, missing_ok=True)
        if text.strip().count("\n") and not resume:  # a header alone records no run
            raise ConfigError(
                f"{path} already holds a sweep; pass {resume_words()} to continue it or "
                f"choose {another_out()}"
            )
        rows = _parse(text, path, self.header, plan=run_ids) if text.strip() else []
        self.rows, self.rerun = _kept_and_rerun(rows)
        fresh = _line(self.header) + "".join(_line([r[c] for c in self.header]) for r in self.rows)
        try:
            if fresh != text:  # drop torn lines and rows to rerun, in one step
                _atomic_text(path, fresh)
            self._fd = open_no_follow(path, os.O_WRONLY | os.O_APPEND, what=SUMMARY_CSV)
        except OSError as exc:
            if is_write_fault(exc):
                why, remedy = write_fault_words(exc)
                raise SweepWriteError(
                    f"cannot write {path}: {why}; {remedy}, then {resume_hint()}"
                ) from None
            raise ConfigError(f"cannot write {path}: {os_error_text(exc)}") from None

    @property
    def done_ids(self) -> set[str]:
        """Run ids that have a row (and do not run again)."""
        return {r["run_id"] for r in self.rows}

    def append(self, row: Mapping[str, str]) -> None:
        """Write one row (one line, one ``write``) and push it to disk, or leave no part of it.

        A write that fails part-way (a file-size limit or a full disk lets the first bytes
        in: ``EFBIG``, ``ENOSPC``, ``EIO``) is cut off again, so the file holds exactly the
        rows before, each ending in its newline, and the run has no row (``--resume`` runs it).

        Raises:
            OSError: The row could not be written (the file is as it was before).
        """
        data = _line([row.get(c, "") for c in self.header]).encode()
        size = os.fstat(self._fd).st_size  # [bytes]; one sweep per folder (its lock)
        try:
            while data:
                data = data[os.write(self._fd, data) :]
            os.fsync(self._fd)
        except BaseException:
            self._cut_back(size)
            raise
        self.rows.append({c: row.get(c, "") for c in self.header})

    def _cut_back(self, size: int) -> None:
        """Truncate the file to ``size`` [bytes]: the part of a row a failed write let in."""
        try:
            os.ftruncate(self._fd, size)
            os.fsync(self._fd)
        except OSError as exc:  # the next reader drops the cut line with a warning
            log.warning("could not remove the part of a row written to %s: %s", self.path,
                        os_error_text(exc))  # fmt: skip

    def close(self) -> None:
        """Close the file."""
        os.close(self._fd)


def _kept_and_rerun(rows: Sequence[dict[str, str]]) -> tuple[list[dict[str, str]], dict[str, int]]:
    """The rows a resume keeps, and status -> number of rows it drops to run them again."""
    rerun: dict[str, int] = {}
    for r in rows:
        if r["status"] in RERUN_STATUSES:
            rerun[r["status"]] = rerun.get(r["status"], 0) + 1
    return [r for r in rows if r["status"] not in RERUN_STATUSES], rerun


def resume_preview(
    directory: Path, header: Sequence[str], runs: Sequence[RunPoint]
) -> tuple[set[str], dict[str, int]]:
    """What a resume of the sweep in ``directory`` would find, read only (``--dry-run``).

    The rows of ``directory/summary.csv`` read as a resume reads them (the same header check,
    torn and tampered rows dropped with the same warnings) without rewriting the file: the ids
    of the runs already done, and status -> number of rows whose runs would run again.
    Check the arguments first (:func:`check_resume`).

    Raises:
        ConfigError: As :class:`SummaryCsv` with ``resume``: the file cannot be read, its
            header differs, or it holds two different rows of one run.
    """
    path = directory / SUMMARY_CSV
    text = _read_text(path, missing_ok=True)
    rows = _parse(text, path, header, plan=RowPlan.of_runs(runs)) if text.strip() else []
    kept, rerun = _kept_and_rerun(rows)
    return {r["run_id"] for r in kept}, rerun


#: Statuses whose rows ``--resume`` drops so that their runs run again.
RERUN_STATUSES: tuple[str, ...] = ("failed", "crashed")
#: Every status a sweep writes in a row (an interrupted run is no row): a row with another
#: is not the sweep's (dropped as tampered, its run not done).
ROW_STATUSES: tuple[str, ...] = ("ok", "untrusted", "diverged", *RERUN_STATUSES)
_ROW_STATUS_WORDS = "/".join(ROW_STATUSES)

_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")


def _flat(text: str) -> str:
    r"""``text`` on one line: line breaks as ``\n``, other control characters as ``\xNN``."""
    text = text.replace("\r\n", "\\n").replace("\n", "\\n").replace("\r", "\\n")
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", text)


def _line(cells: Sequence[str]) -> str:
    """One CSV line (ending in a newline) of ``cells``, none of which holds a line break."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_flat(c) for c in cells])
    return buf.getvalue()


def _read_text(path: Path, missing_ok: bool = False) -> str:
    """The text of ``summary.csv`` (a regular file, not a link, bounded; see :mod:`.files`).

    A UTF-8 byte-order mark (what a spreadsheet's "CSV UTF-8" writes) is dropped.
    """
    try:
        data = read_own(path, MAX_SUMMARY_CSV_BYTES)
    except FileNotFoundError:
        if missing_ok:
            return ""
        raise ConfigError(f"cannot read {path}: no such file") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ConfigError(
            f"{path} is not a summary.csv written by tdefx-sweep (not UTF-8 text); move it "
            f"away or choose {another_out()}"
        ) from None


def _parse(
    text: str,
    path: Path,
    header: Sequence[str] | None,
    warn: bool = True,
    plan: Collection[str] | RowPlan | None = None,
) -> list[dict[str, str]]:
    """The rows of a ``summary.csv`` text, one per line.

    Torn or malformed lines, rows of a run not in ``plan``, rows whose status is none a sweep
    writes (:data:`ROW_STATUSES`) and (``plan`` a :class:`RowPlan`) rows whose seed or varied
    values are not the plan's for their run id, are dropped with a warning (their runs count
    as not done; the last two kinds in one line naming the runs). A sweep writes one row per
    run; two rows of one run (two sweeps wrote into one folder at
    once) are kept once with a warning if they differ only in the :data:`TIMING_COLUMNS`,
    and refused otherwise.

    Args:
        text: The file's content.
        path: The file (for messages).
        header: The columns it must have, or ``None`` to take them from its first line.
        warn: Log a warning for each dropped line.
        plan: The run ids of the sweep (or its :class:`RowPlan`), or ``None`` to keep every id.

    Raises:
        ConfigError: The header is not ``header``, or two rows of one run differ.
    """
    breaks = text.count("\n")  # before splitting: a file of line breaks is no sweep's
    if breaks > MAX_SUMMARY_CSV_LINES:
        raise ConfigError(
            f"{path} is not a {SUMMARY_CSV} written by tdefx-sweep ({breaks} lines, more than "
            f"the {MAX_SUMMARY_CSV_LINES} of a sweep's rows); move it away or choose "
            f"{another_out()}"
        )
    lines = text.split("\n")
    if lines[-1] and warn:
        log.warning("%s: dropped its last line, cut by a crash: %.60r", path, lines[-1])
    lines = lines[:-1]
    if not lines:  # only a cut header: the file held no row yet
        return []
    found = _cells(lines[0])
    if header is not None and found != list(header):
        raise ConfigError(
            f"{path} has other columns than this sweep; resume with the same arguments or "
            f"choose {another_out()}"
        )
    columns_ = list(header) if header is not None else (found or [])
    if not columns_ or columns_[0] != "run_id":
        raise ConfigError(
            f"{path} is not a {SUMMARY_CSV} written by tdefx-sweep (its first column is "
            f"{_flat(columns_[0] if columns_ else '')[:40]!r}, not 'run_id'); move it away or "
            f"choose {another_out()}"
        )
    rows: dict[str, dict[str, str]] = {}
    seen: dict[str, int] = {}  # run id -> its line
    tampered: list[tuple[str, str, str, str]] = []  # run id, column, found, planned
    for number, line in enumerate(lines[1:], start=2):
        cells = _cells(line)
        if cells is None or len(cells) != len(columns_) or not cells[0]:
            if not warn:
                continue
            log.warning(
                "%s: dropped line %d, torn or malformed (%s cells, %d expected); its run "
                "counts as not done",
                path,
                number,
                "unreadable" if cells is None else len(cells),
                len(columns_),
            )
            continue
        row = dict(zip(columns_, cells, strict=True))
        rid = row["run_id"]
        if plan is not None and rid not in plan:
            if warn:
                log.warning(
                    "%s: dropped line %d, a row of run %.40r, which is not one of this "
                    "sweep's %d runs",
                    path, number, rid, len(plan),
                )  # fmt: skip
            continue
        differ = plan.differ(row) if isinstance(plan, RowPlan) else None
        if row.get("status") not in ROW_STATUSES:  # a status no sweep writes: not its row
            differ = ("status", row.get("status", ""), _ROW_STATUS_WORDS)
        if differ is not None:
            tampered.append((rid, *differ))
            continue
        if rid in rows:
            _check_duplicate(path, rid, (seen[rid], rows[rid]), (number, row), warn)
        rows[rid] = row
        seen[rid] = number
    if tampered and warn:
        _warn_not_the_plans(path, tampered)
    return list(rows.values())


def _warn_not_the_plans(path: Path, tampered: Sequence[tuple[str, str, str, str]]) -> None:
    """One warning line naming the runs whose rows are not the plan's (dropped)."""
    ids = [t[0] for t in tampered]
    named = ", ".join(ids[:10]) + (f" and {len(ids) - 10} more" if len(ids) > 10 else "")
    rid, column, found, planned = tampered[0]
    log.warning(
        "%s: dropped the rows of %d run%s (%s) whose seed or varied values are not what "
        "this sweep planned for that run (%s's %r is %.40r, the plan's is %.40r); not this "
        "sweep's rows: their runs count as not done",
        path, len(ids), "" if len(ids) == 1 else "s", named, rid, column, found, planned,
    )  # fmt: skip


def _check_duplicate(
    path: Path,
    rid: str,
    first: tuple[int, Mapping[str, str]],
    second: tuple[int, Mapping[str, str]],
    warn: bool,
) -> None:
    """Two rows of run ``rid`` (line, row): a warning if they are one result, else an error."""
    (a, old), (b, new) = first, second
    differ = [c for c in new if c not in TIMING_COLUMNS and old.get(c) != new[c]]
    if differ:
        raise ConfigError(
            f"{path} holds two different rows of run {rid!r} (lines {a} and {b}: "
            f"{differ[0]!r} is {old.get(differ[0])!r} and {new[differ[0]]!r}); two sweeps "
            "wrote into this folder at once, so its rows are not one sweep: run the sweep "
            f"again into {'a new --out' if command_line() else 'a new folder'}"
        )
    if warn:
        log.warning(
            "%s: run %r has two rows (lines %d and %d: two sweeps wrote into this folder at "
            "once?); they hold the same result, kept once",
            path, rid, a, b,
        )  # fmt: skip


def _cells(line: str) -> list[str] | None:
    """The cells of one CSV line, or ``None`` if it is not a complete line of CSV."""
    if len(line) > MAX_SUMMARY_CSV_LINE_CHARS:  # not parsed: it could hold a billion cells
        return None
    try:
        parsed = list(csv.reader([line], strict=True))
    except csv.Error:
        return None
    return parsed[0] if len(parsed) == 1 else None


def _atomic_text(path: Path, text: str) -> None:
    atomic_write(path, lambda f: f.write(text.encode()))


def write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Write ``data`` as JSON via a temporary file and a rename."""
    _atomic_text(path, json.dumps(data, indent=2, allow_nan=False, default=_plain) + "\n")


def _plain(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def write_run_files(
    directory: Path, outcome: RunOutcome, seed: int, values: Mapping[str, Any]
) -> None:
    """``runs/<id>/summary.json`` (and ``timeseries.npz`` if the outcome carries arrays)."""
    run_dir = own_dir(own_dir(directory / RUNS_DIR) / outcome.run_id)
    sweep_info = {"run_id": outcome.run_id, "values": dict(values), "worker": outcome.worker}
    if outcome.arrays is None:  # a rerun must not leave an earlier attempt's series beside it
        (run_dir / "timeseries.npz").unlink(missing_ok=True)
    if outcome.summary is None:
        summary = {
            "status": outcome.status,
            "seed": seed,
            "error": outcome.error,
            "sweep": sweep_info,
        }
        write_json(run_dir / "summary.json", summary)
        return
    summary = {**outcome.summary, "sweep": sweep_info}
    if outcome.arrays is not None:
        from ..result import SimulationResult

        SimulationResult(
            arrays=outcome.arrays, summary=json.loads(json.dumps(summary, default=_plain))
        ).save(run_dir)
    else:
        write_json(run_dir / "summary.json", summary)


def discard_run_files(directory: Path, run_id: str) -> None:
    """Remove the files :func:`write_run_files` wrote for ``run_id`` (its row was not written).

    A run's files and its row are one step: a run without a row is not done and runs again
    on ``--resume``, so its files go too. Only the sweep's own file names are removed (and
    the folder, if that empties it); what cannot be removed is logged at debug level and
    replaced when the run runs again.
    """
    run_dir = directory / RUNS_DIR / run_id
    if not run_dir.is_dir() or run_dir.is_symlink():
        return
    for name in (TIMESERIES_FILE, SUMMARY_FILE):  # each on its own: one may fail, not both
        try:
            (run_dir / name).unlink(missing_ok=True)
        except OSError as exc:
            log.debug("could not remove %s of run %s: %s", name, run_id, os_error_text(exc))
    try:
        run_dir.rmdir()  # only if that emptied it
    except OSError as exc:
        log.debug("left the folder of run %s: %s", run_id, os_error_text(exc))


def read_rows(directory: str | Path) -> list[dict[str, str]]:
    """The rows of ``directory/summary.csv`` as dicts of text (empty cell = no value).

    A line cut by a crash, or otherwise not a row, is left out with a warning, and so is a
    row of a run that the folder's ``sweep.json`` (if there is one) does not plan, or whose
    seed or varied values are not the ones it plans for that run (:func:`recorded_plan`; one
    warning line names them). Two rows of one run: see :func:`_parse`.

    Raises:
        ConfigError: The file cannot be read, is not a regular file of text, holds two
            different rows of one run, or ``sweep.json`` is damaged.
    """
    path = Path(directory) / SUMMARY_CSV
    return _parse(_read_text(path), path, None, plan=recorded_plan(Path(directory)))


def read_header(directory: str | Path) -> list[str]:
    """The columns of ``directory/summary.csv``'s header line; empty if it has none yet.

    For a sweep stopped before its first row: its rows are none, its columns still these.

    Raises:
        ConfigError: The file cannot be read or is not a regular file of text.
    """
    first, complete, _ = _read_text(Path(directory) / SUMMARY_CSV).partition("\n")
    cells = _cells(first) if complete else None  # a header cut by a crash is no header
    return cells if cells and cells[0] == "run_id" else []


#: A grid value that ``sweep.json`` does not record (a linked axis records its point count).
_UNKNOWN = object()
_LINKED = re.compile(r"(?P<keys>[^=]+) linked \((?P<n>\d+) points\)")
#: The most commas of the recorded axes parsed again (100000 values of 8 joints each).
_MAX_AXIS_COMMAS = 8 * MAX_RUNS
_RUN_NUMBER = re.compile(r"r(\d{1,7})")


@dataclass(frozen=True)
class RowPlan:
    """The rows a ``summary.csv`` should hold: the run ids, and per run its planned cells.

    Attributes:
        total: Runs (ids ``run_id(i, total)``).
        cells_of: Run index -> the cells its row must hold (``seed`` and the varied settings
            as :func:`outcome_row` writes them); settings it does not know are left out.
    """

    total: int
    cells_of: Callable[[int], dict[str, str]]

    @classmethod
    def of_runs(cls, runs: Sequence[RunPoint]) -> RowPlan:
        """The plan of a sweep's runs (``runs[i]`` is run ``i``)."""
        return cls(len(runs), lambda i: planned_cells(runs[i]))

    def __len__(self) -> int:
        return self.total

    def __contains__(self, rid: object) -> bool:
        return isinstance(rid, str) and self.index(rid) is not None

    def index(self, rid: str) -> int | None:
        """The index of run ``rid``, or ``None`` if the plan has no such run."""
        m = _RUN_NUMBER.fullmatch(rid)
        index = int(m.group(1)) if m else -1
        return index if 0 <= index < self.total and run_id(index, self.total) == rid else None

    def differ(self, row: Mapping[str, str]) -> tuple[str, str, str] | None:
        """``(column, found, planned)`` of the first planned cell ``row`` differs in, or None."""
        index = self.index(row["run_id"])
        if index is None:
            return None
        for column, planned in self.cells_of(index).items():
            found = row.get(column)
            if found is not None and found != planned:  # a column the file lacks: its header's
                return column, found, planned
        return None


def planned_cells(run: RunPoint) -> dict[str, str]:
    """The cells of run ``run`` that its row holds: its seed and varied values (as written)."""
    cells = {"seed": _flat(_cell(run.seed))}
    cells.update((k, _flat(_cell(v))) for k, v in run.values.items() if not _unknown(v))
    return cells


def _unknown(value: Any) -> bool:
    return value is _UNKNOWN or (isinstance(value, tuple) and _UNKNOWN in value)


def recorded_plan(directory: Path) -> RowPlan | None:
    """The plan ``directory/sweep.json`` records, or ``None`` if there is no ``sweep.json``.

    The runs are re-expanded from the recorded axes, samples and seed (the values of a linked
    axis, which ``sweep.json`` does not hold, are not checked).

    Raises:
        ConfigError: ``sweep.json`` is not one written by tdefx-sweep (not a regular file, no
            or too large a run count, axes that cannot be read again or plan another number
            of runs, a seed or samples that are not integers): its rows could not be checked.
    """
    identity = _recorded_identity(directory, missing_ok=True)
    if identity is None:
        return None
    total = recorded_run_count(directory, identity)
    seed: Any = identity.get("seed")
    samples: Any = identity.get("samples")
    texts: Any = identity.get("axes")
    axes = _recorded_axes(texts)
    junk = None
    if axes is None:
        junk = f"its 'axes' {_shown(texts)} cannot be read again"
    else:
        for key, value, low in (("seed", seed, 0), ("samples", samples, 1)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                junk = f"its '{key}' is {_shown(value)}, not an integer >= {low}"
                break
    if junk is None:
        try:
            shape = layout(axes or [], samples, seed)
        except ConfigError:
            junk = "its axes, samples and seed plan no sweep"
        else:
            if shape.total != total:
                junk = f"its axes plan {shape.total} runs, it records {total}"
    if junk is not None:  # the rows could not be checked against the plan: refuse the folder
        raise ConfigError(
            f"{directory / SWEEP_JSON} is not a {SWEEP_JSON} written by tdefx-sweep ({junk}); "
            f"move it away or choose {another_out()}"
        )
    return RowPlan(total, lambda i: planned_cells(shape.point(i)))


def _shown(value: Any) -> str:
    """``value`` for a message: its JSON, cut to 40 characters."""
    text = json.dumps(value, default=str)
    return text if len(text) <= 40 else text[:37] + "..."


def _recorded_axes(texts: Any) -> list[Axis] | None:
    """The axes of ``identity["axes"]`` parsed again, or ``None`` if they cannot be."""
    if not isinstance(texts, list) or len(texts) > MAX_VARIED:
        return None
    axes: list[Axis] = []
    points = 1  # the grid so far: values stop being parsed once it is larger than a sweep
    commas = 0  # and once they hold more numbers than the largest per-joint grid (bounded)
    for text in texts:
        if not isinstance(text, str):
            return None
        commas += text.count(",")
        if points > MAX_RUNS or commas > _MAX_AXIS_COMMAS:
            return None
        linked = _LINKED.fullmatch(text) if text.count(",") < MAX_VARIED else None
        try:
            if linked is not None:
                keys = tuple(linked.group("keys").split(","))
                n = int(linked.group("n"))
                if n > MAX_RUNS:
                    return None
                axes.append(Axis(keys=keys, values=((_UNKNOWN,) * len(keys),) * n, text=text))
            else:
                axes.append(parse_axis(text))
        except ConfigError:
            return None
        points *= max(1, len(axes[-1].values))
    return axes


def recorded_run_count(directory: Path, identity: Mapping[str, Any]) -> int:
    """The run count ``identity["runs"]`` of ``directory/sweep.json``, checked before any use.

    At most :data:`~tdefx_pin.sweep.spec.MAX_RUNS` (the limit a sweep is planned with), so a
    tampered count cannot make a reader plan (allocate) a billion run ids.

    Raises:
        ConfigError: No run count, or more runs than a sweep may have.
    """
    total = identity.get("runs")
    if isinstance(total, bool) or not isinstance(total, int) or total < 0:
        raise ConfigError(
            f"{directory / SWEEP_JSON} is not a {SWEEP_JSON} written by tdefx-sweep (no run "
            f"count); move it away or choose {another_out()}"
        )
    if total > MAX_RUNS:
        raise ConfigError(
            f"{directory / SWEEP_JSON} is not a {SWEEP_JSON} written by tdefx-sweep (it records "
            f"{total} runs, more than the {MAX_RUNS} a sweep may have); move it away or choose "
            f"{another_out()}"
        )
    return total


def _recorded_identity(directory: Path, missing_ok: bool) -> dict[str, Any] | None:
    """The ``identity`` recorded in ``directory/sweep.json`` (``None``: no such file)."""
    sweep_file = directory / SWEEP_JSON
    try:
        data = read_json(sweep_file, MAX_SWEEP_JSON_BYTES)
    except FileNotFoundError:
        if missing_ok:
            return None
        raise
    old = data.get("identity") if isinstance(data, dict) else None
    if not isinstance(old, dict):
        raise ConfigError(
            f"{sweep_file} is not a {SWEEP_JSON} written by tdefx-sweep (damaged?); "
            f"move the folder away to start again, or choose {another_out()}"
        )
    return old


def rows_to_rerun(directory: str | Path) -> dict[str, int]:
    """Status -> number of rows of ``directory/summary.csv`` that ``--resume`` runs again."""
    path = Path(directory) / SUMMARY_CSV
    try:  # quietly: the sweep itself warns about torn lines when it opens the file
        rows = _parse(_read_text(path), path, None, warn=False)
    except ConfigError:
        return {}
    counts: dict[str, int] = {}
    for r in rows:
        if r.get("status") in RERUN_STATUSES:
            counts[r["status"]] = counts.get(r["status"], 0) + 1
    return counts


def location_free(key: str, value: Any) -> Any:
    """The ``robot`` or ``controller`` of a sweep's identity without the folder of its file.

    A URDF given by path (recorded as an absolute path) is its file name; a file plugin
    (``path/to/law.py:Class``) is ``law.py:Class``; a name, a ``module:Class`` and any other
    key's value are as they are. The file's content is what a resume compares (``inputs``),
    so a project folder that was moved or renamed resumes. Text only: a recorded value is
    never looked up on disk.
    """
    if not isinstance(value, str):
        return value
    if key == "robot" and (os.path.isabs(value) or "/" in value or "\\" in value):
        return _file_name(value)
    if key == "controller" and ":" in value:
        where, _, cls_name = value.rpartition(":")
        if where.endswith(".py") or "/" in where or "\\" in where:
            return f"{_file_name(where)}:{cls_name}"
    return value


def _file_name(path: str) -> str:
    """The last part of ``path``, split at either kind of slash."""
    return path.replace("\\", "/").rstrip("/").rpartition("/")[2]


def nothing_to_resume(directory: Path) -> ConfigError:
    """The error of a resume of ``directory``, which holds no sweep (no ``sweep.json``).

    Refused, not started anew: a mistyped folder would run the whole sweep again.
    """
    return ConfigError(
        f"{resume_words()}: {directory} holds no sweep to resume (no {SWEEP_JSON}); give the "
        f"folder of the sweep to resume, or leave out {resume_words()} to start one"
    )


def check_resume(
    directory: Path,
    identity: Mapping[str, Any],
    inputs: Mapping[str, Mapping[str, str]] | None = None,
) -> None:
    """Check that the sweep in ``directory`` is the one described by ``identity``.

    ``inputs``: the files the runs read now, by role (:func:`~tdefx_pin.rerun.input_roles`),
    compared by digest with those ``sweep.json`` recorded when the sweep started, wherever
    they sit now (a folder of a version that recorded none is not compared).

    Raises:
        ConfigError: ``sweep.json`` is missing (nothing to resume, or nothing to check a
            ``summary.csv``'s rows against), is not a ``sweep.json`` of tdefx-sweep, records
            other arguments, or an input file changed since the sweep started.
    """
    table = directory / SUMMARY_CSV
    try:
        old = _recorded_identity(directory, missing_ok=True)
    except ConfigError as exc:
        raise ConfigError(f"{resume_words()}: {exc}") from None
    if old is None:
        if _read_text(table, missing_ok=True).count("\n") > 1:  # a header and a row
            raise ConfigError(
                f"{resume_words()}: {directory} has a {SUMMARY_CSV} but no {SWEEP_JSON}, so "
                "its arguments cannot be checked against these; move the folder away to start "
                f"again, or choose {another_out()}"
            )
        raise nothing_to_resume(directory)
    # an earlier version recorded the robot's absolute path: compared without its folder
    old = {k: location_free(k, v) for k, v in old.items()}
    # both ways: a key only the recorded sweep has (its --profile) is an argument dropped now
    diff = [k for k in (*identity, *(k for k in old if k not in identity))
            if old.get(k) != identity.get(k)]  # fmt: skip
    if diff and diff[0] == "profile":
        there, now = old.get("profile"), identity.get("profile")
        raise ConfigError(
            f"{resume_words()}: {directory} holds a sweep run with "
            f"{_profile_words(there) if there else 'no ' + label('--profile', 'profile=')}, "
            f"{_profile_words(now) if now else 'none'} now; pass the same "
            f"{label('--profile', 'profile=')} or {another_out()}"
        )
    if diff:
        raise ConfigError(
            f"{resume_words()}: {directory} holds a sweep with a different {diff[0]!r} "
            f"({old.get(diff[0])!r} there, {identity.get(diff[0])!r} now); give the same "
            f"arguments or {another_out()}"
        )
    if inputs is not None:
        _check_inputs(directory, inputs)


def _check_inputs(directory: Path, inputs: Mapping[str, Mapping[str, str]]) -> None:
    """Refuse a resume whose URDF, sidecar or plugin file changed since the sweep started.

    The rows already written ran the files as they were then: runs of the edited files would
    mix two arms (or two laws) in one table. Compared by role and digest: where the files sit
    now does not matter (a moved project resumes), only what they hold.
    """
    data = read_json(directory / SWEEP_JSON, MAX_SWEEP_JSON_BYTES)
    then = data.get("inputs") if isinstance(data, dict) else None
    if then is None:  # a sweep.json of a version that recorded none: nothing to compare
        return
    if _by_path(then):  # an earlier version's record: path -> digest
        _check_inputs_by_digest(then, inputs)
        return
    if not _by_role(then):
        raise ConfigError(
            f"{resume_words()}: {directory / SWEEP_JSON} is not a {SWEEP_JSON} written by "
            f"tdefx-sweep (damaged inputs); move the folder away to start again, or choose "
            f"{another_out()}"
        )
    for role in [*then, *(r for r in inputs if r not in then)]:
        was, now = then.get(role), inputs.get(role)
        if was is not None and now is not None and was["sha256"] == now["sha256"]:
            continue
        raise ConfigError(f"{resume_words()}: {_change_words(role, was, now)}: start a new "
                          f"sweep in {another_out()}")  # fmt: skip


def _by_path(record: Any) -> bool:
    """Whether ``record`` is an earlier version's ``inputs``: absolute path -> digest."""
    return isinstance(record, dict) and all(
        isinstance(k, str) and isinstance(v, str) for k, v in record.items()
    )


def _by_role(record: Any) -> bool:
    """Whether ``record`` is ``inputs`` by role: role -> ``{"path", "sha256"}`` (text)."""
    from ..rerun import INPUT_ROLES

    return isinstance(record, dict) and all(
        k in INPUT_ROLES and isinstance(v, dict) and isinstance(v.get("path"), str)
        and isinstance(v.get("sha256"), str) for k, v in record.items()
    )  # fmt: skip


_ROLE_WORDS = {"urdf": "URDF", "sidecar": "sidecar", "plugin": "plugin file"}


def _change_words(role: str, was: Mapping[str, str] | None, now: Mapping[str, str] | None) -> str:
    """What changed in the input file of ``role``: then ``was``, now ``now`` (not both None)."""
    if now is None:
        assert was is not None
        return (f"the sweep read the {_ROLE_WORDS[role]} {_shown_path(was['path']):.300} when it "
                f"started (sha256 {was['sha256'][:12]}) and reads none now")  # fmt: skip
    if was is None:
        return (f"{_shown_path(now['path']):.300} is read now (the {_ROLE_WORDS[role]}, sha256 "
                f"{now['sha256'][:12]}) but was not when the sweep started")  # fmt: skip
    where = "" if was["path"] == now["path"] else f"was {_shown_path(was['path']):.300}, "
    return (f"{_shown_path(now['path']):.300} changed since the sweep started ({where}sha256 "
            f"{was['sha256'][:12]} then, sha256 {now['sha256'][:12]} now)")  # fmt: skip


def _check_inputs_by_digest(
    then: Mapping[str, str], inputs: Mapping[str, Mapping[str, str]]
) -> None:
    """A resume of a sweep whose ``sweep.json`` records its files by path (an earlier version).

    Each file read now must hold what one file read then held (by digest): the paths may
    differ (a moved project). Else one line names a file: by its path when it is one the
    sweep recorded, else with the digests the sweep recorded.
    """
    left = [then[path] for path in sorted(then)]
    changed = []
    for role, now in inputs.items():
        if now["sha256"] in left:
            left.remove(now["sha256"])
        else:
            changed.append((role, now))
    if changed:
        role, now = changed[0]
        was = then.get(now["path"])
        if was is not None:
            words = _change_words(role, {"path": now["path"], "sha256": was}, now)
        else:
            recorded = ", ".join(f"sha256 {d[:12]}" for d in sorted(then.values())) or "none"
            words = (f"{_shown_path(now['path']):.300} changed since the sweep started (sha256 "
                     f"{now['sha256'][:12]} now; the files it read then: {recorded})")  # fmt: skip
    elif left:
        path = next(p for p in sorted(then) if then[p] in left)
        words = (f"the sweep read {_shown_path(path):.300} when it started (sha256 "
                 f"{then[path][:12]}) and reads no such file now")  # fmt: skip
    else:
        return
    raise ConfigError(f"{resume_words()}: {words}: start a new sweep in {another_out()}")


def _shown_path(path: str) -> str:
    """``path`` relative to the working directory when it is inside it, else as it is."""
    try:
        rel = os.path.relpath(path)
    except ValueError:  # another drive (Windows)
        return path
    return path if rel.startswith(os.pardir) else rel


def _profile_words(name: Any) -> str:
    """``--profile real`` or ``profile='real'``, for a message."""
    return f"--profile {name}" if command_line() else f"profile={name!r}"
