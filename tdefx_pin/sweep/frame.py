"""A sweep's ``summary.csv`` as a pandas DataFrame with numeric columns.

``load_sweep(dir)`` reads the rows (:func:`~tdefx_pin.sweep.output.read_rows`) and types them:
numbers become floats (an empty cell, a metric a run has not got, becomes NaN), and a varied
per-joint setting written as ``a,b`` becomes one column per joint (``alpha_j1``, ``alpha_j2``;
a scalar value of the same setting applies to every joint), like the per-joint metrics;
``seed`` is an integer column. The index is ``run_id``, in the plan's run order (``r0000``,
``r0001``, ...), not the order the runs happened to finish in. pandas is optional
(``pip install 'tdefx-pin[data]'``).

Units: ``df.attrs["units"]`` maps each metric column (and ``initial_error``,
``simulated_time``, ``task_time_s``) to its unit, from the metric table
(:mod:`tdefx_pin.metric_table`), as :meth:`~tdefx_pin.result.SimulationResult.to_dataframe`
does for a run: ``rms_error_j2`` in ``rad`` (``m`` on a prismatic joint), the worst-joint
column ``rms_error`` in ``rad`` (``m`` on an all-prismatic arm). The joint kinds are read from
the first run's ``runs/<id>/summary.json`` that records them; without one, the
joint-dependent columns have no unit entry (never a guessed one).

An arm with revolute and prismatic joints: a worst joint over radians and metres is no
number, so a metric whose unit depends on the kind gets one worst-joint column per kind,
``rms_error_revolute`` (revolute and continuous joints, ``rad``) and ``rms_error_prismatic``
(``m``), each with one unit; ``rms_error`` itself (empty in ``summary.csv``) and
``initial_error`` are NaN with no unit, and ``df.attrs["notes"]`` says why.
"""

from __future__ import annotations

import logging
import os
import re
import stat
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError
from ..metric_table import METRICS, kind_columns, kind_dependent, kind_note, unit_in
from ..report import table_units
from ..result import MAX_SUMMARY_BYTES
from .files import read_json
from .output import RUNS_DIR, mixed_kinds, read_header, read_rows

log = logging.getLogger(__name__)

__all__ = ["load_sweep"]

#: Columns that stay text.
TEXT_COLUMNS = frozenset({"run_id", "status", "worker", "error"})
#: Columns of integers (read as such, never through a float).
INTEGER_COLUMNS = frozenset({"seed"})
_JOINT = re.compile(r"_j(\d+)$")
_RUN_ID = re.compile(r"r\d+")


def _number(cell: str) -> float:
    return float(cell) if cell != "" else float("nan")


def _n_joints(header: Sequence[str]) -> int:
    found = [int(m.group(1)) for c in header if (m := _JOINT.search(c))]
    return max(found, default=1)


def _per_joint_settings(rows: Sequence[Mapping[str, str]], header: Sequence[str]) -> list[str]:
    """Columns holding ``a,b`` lists in some row: per-joint settings."""
    fixed = TEXT_COLUMNS | INTEGER_COLUMNS
    return [c for c in header if c not in fixed and any("," in r[c] for r in rows)]


def _split(cell: str, n: int, column: str) -> list[float]:
    values = [_number(v) for v in cell.split(",")] if cell else [float("nan")]
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise ConfigError(f"column {column!r} holds {len(values)} values for a {n}-joint arm")
    return values


def _typed_row(row: Mapping[str, str], per_joint: Sequence[str], n: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for column, cell in row.items():
        if column in TEXT_COLUMNS:
            out[column] = cell
        elif column in INTEGER_COLUMNS:
            out[column] = int(cell) if cell.strip().lstrip("-").isdigit() else None
        elif column in per_joint:
            for j, value in enumerate(_split(cell, n, column), start=1):
                out[f"{column}_j{j}"] = value
        else:
            try:
                out[column] = _number(cell)
            except ValueError:
                out[column] = cell  # a categorical setting (e.g. a scenario name)
    return out


def load_sweep(directory: str | Path) -> Any:
    """The rows of ``directory/summary.csv`` as a DataFrame indexed by ``run_id``.

    Raises:
        ConfigError: The file cannot be read, or pandas is not installed.
    """
    from ..frames import require_module

    pd = require_module("pandas")
    rows = read_rows(directory)
    if not rows:  # a sweep stopped before its first row: no rows, its columns all the same
        header = read_header(directory)
        empty = pd.DataFrame(columns=header[1:], index=pd.Index([], name="run_id"))
        units = column_units(None, _n_joints(header))  # no run says its joints' units yet
        empty.attrs["units"] = {c: u for c, u in units.items() if c in empty.columns}
        return empty
    header = list(rows[0])
    n = _n_joints(header)
    per_joint = _per_joint_settings(rows, header)
    frame = pd.DataFrame([_typed_row(r, per_joint, n) for r in rows])
    for column in INTEGER_COLUMNS & set(frame.columns):  # nullable Int64 if a cell is empty
        whole = frame[column].notna().all()
        frame[column] = frame[column].astype("int64" if whole else "Int64")
    order = sorted(range(len(frame)), key=lambda i: _run_order(str(frame["run_id"].iloc[i])))
    frame = frame.iloc[order].set_index("run_id")
    joints = _recorded_joint_units(Path(directory), rows)
    units = column_units(joints, n)
    notes = _per_kind_worst(frame, joints[0], units) if joints and mixed_kinds(joints[0]) else {}
    frame.attrs["units"] = {c: u for c, u in units.items() if c in frame.columns}
    if notes:
        frame.attrs["notes"] = notes
    return frame


def _per_kind_worst(
    frame: Any, joint_units: Sequence[str], units: dict[str, str]
) -> dict[str, str]:
    """On an arm with revolute and prismatic joints: the worst joint of each kind.

    A metric whose unit depends on the kind gets ``<metric>_revolute`` (revolute and
    continuous joints, unit with rad / N m) and ``<metric>_prismatic`` (m / N) beside its
    per-joint columns; its own worst-joint column (a max over radians and metres) and
    ``initial_error`` are NaN with no unit. Returns the note of each such column.
    """
    notes: dict[str, str] = {}
    for m in METRICS:
        name = m.name
        if not (m.sweep and kind_dependent(m)) or name not in frame.columns:
            continue
        at = frame.columns.get_loc(name) + 1
        for column, joint_unit, unit in kind_columns(name, m.unit):
            cols = [f"{name}_j{j + 1}" for j, u in enumerate(joint_units) if u == joint_unit]
            cols = [c for c in cols if c in frame.columns]
            if not cols:
                continue
            frame.insert(at, column, frame[cols].max(axis=1, skipna=False))
            units[column] = unit
            at += 1
        frame[name] = float("nan")
        units.pop(name, None)
        notes[name] = kind_note(name, "and a max over radians and metres is no number")
    if "initial_error" in frame.columns:
        frame["initial_error"] = float("nan")
        units.pop("initial_error", None)
        notes["initial_error"] = (
            "NaN: the arm has revolute and prismatic joints (max_i |e_i(0)| would mix rad and m)"
        )
    return notes


def column_units(joints: tuple[list[str], list[str]] | None, n: int) -> dict[str, str]:
    """The unit of each metric column of ``summary.csv`` (and of its fixed number columns).

    Args:
        joints: ``(joint_units, effort_units)`` per joint (``rad``/``m``, ``N m``/``N``), or
            None when unknown: the columns whose unit depends on the joint are left out.
        n: Joints (the ``_j1`` .. ``_jn`` columns).
    """
    units = {"simulated_time": "s", "task_time_s": "s"}
    x, f = (
        table_units({"joint_units": joints[0], "effort_units": joints[1]}) if joints else ("", "")
    )
    for m in METRICS:
        if not m.sweep:
            continue
        if not m.per_joint:
            units[m.name] = m.unit
        elif joints is not None:
            units[m.name] = unit_in(m.unit, x, f)  # the worst joint's column
            for j in range(min(n, len(joints[0]))):
                units[f"{m.name}_j{j + 1}"] = unit_in(m.unit, joints[0][j], joints[1][j])
    if joints is not None:
        units["initial_error"] = x  # max_i |ε_i(0)|
    return units


def _recorded_joint_units(
    directory: Path, rows: Sequence[Mapping[str, str]]
) -> tuple[list[str], list[str]] | None:
    """``(joint_units, effort_units)`` from the first run summary that records them, or None.

    Only through real folders: ``runs/`` or ``runs/<id>/`` planted as a link (a folder from
    outside) would let a file elsewhere label the columns; such a run is passed over.
    """
    runs = directory / RUNS_DIR
    if not _real_dir(runs):
        return None
    for row in rows:
        if not _RUN_ID.fullmatch(row.get("run_id", "")):  # a cell names no path outside runs/
            continue
        if not _real_dir(runs / row["run_id"]):
            continue
        try:
            summary = read_json(directory / RUNS_DIR / row["run_id"] / "summary.json",
                                MAX_SUMMARY_BYTES)  # fmt: skip
        except (FileNotFoundError, ConfigError):
            continue
        if not isinstance(summary, dict):
            continue
        ju = _unit_list(summary.get("joint_units"), ("rad", "m"))
        eu = _unit_list(summary.get("effort_units"), ("N m", "N"))
        if ju and eu and len(ju) == len(eu):
            return ju, eu
    return None


def _real_dir(path: Path) -> bool:
    """Whether ``path`` is a directory itself, not a symbolic link (to one or not)."""
    try:
        mode = os.lstat(path).st_mode
    except OSError:
        return False
    if stat.S_ISLNK(mode):
        log.warning("%s is a symbolic link: the units of its runs are not read from it", path)
    return stat.S_ISDIR(mode)


def _unit_list(value: Any, allowed: tuple[str, ...]) -> list[str]:
    """``value`` if it is a list of the ``allowed`` units, else ``[]``."""
    ok = isinstance(value, list) and all(v in allowed for v in value)
    return list(value) if ok else []


def _run_order(run_id: str) -> tuple[int, str]:
    """Sort key of a run: its number in the plan (``r0007`` -> 7), whatever order it ended in."""
    digits = run_id.lstrip("r")
    return (int(digits), "") if digits.isdigit() else (2**63, run_id)
