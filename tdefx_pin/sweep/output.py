"""A sweep's files: ``summary.csv``, ``sweep.json`` and ``runs/<id>/``.

``summary.csv`` has one row per run, appended (and flushed) as runs finish; ``sweep.json``
records what was swept, to check a ``--resume`` against; ``runs/<id>/summary.json`` is the
run's full summary (``timeseries.npz`` too with ``--keep-series``).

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
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from ..result import atomic_write
from .worker import RunOutcome

__all__ = [
    "PER_JOINT_METRICS",
    "SCALAR_METRICS",
    "TIMING_COLUMNS",
    "SummaryCsv",
    "columns",
    "outcome_row",
    "read_rows",
    "write_run_files",
]

SUMMARY_CSV = "summary.csv"
SWEEP_JSON = "sweep.json"
RUNS_DIR = "runs"

#: Per-joint metrics of summary.json that become columns (worst joint + one per joint).
PER_JOINT_METRICS: tuple[str, ...] = (
    "settling_time",
    "rms_error",
    "rms_error_after_transient",
    "max_abs_error",
    "max_abs_error_after_transient",
    "max_abs_torque",
    "torque_total_variation",
    "tde_rms_error",
    "tde_max_abs_error",
    "tde_relative_error",
    "tde_rms_error_after_transient",
    "tde_relative_error_after_transient",
)
#: Scalar metrics that become columns.
SCALAR_METRICS: tuple[str, ...] = (
    "tde_condition_max",
    "rnea_residual",
    "guard_activations",
    "wall_time_s",
    "control_steps_per_s",
)
_HEAD = ("run_id", "status", "seed")
_TAIL = ("initial_error", "simulated_time", *SCALAR_METRICS, "task_time_s", "worker", "error")
#: Columns that depend on the machine, not on the run (left out when comparing sweeps).
TIMING_COLUMNS: tuple[str, ...] = ("wall_time_s", "control_steps_per_s", "task_time_s", "worker")


def columns(varied: Sequence[str], n_dof: int) -> list[str]:
    """The header of ``summary.csv`` for a sweep varying ``varied`` on an ``n_dof`` arm."""
    metric_cols: list[str] = []
    for m in PER_JOINT_METRICS:
        metric_cols += [m, *(f"{m}_j{j + 1}" for j in range(n_dof))]
    return [*_HEAD, *varied, *metric_cols, *_TAIL]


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
    for m in PER_JOINT_METRICS:
        per = list(metrics.get(m) or [None] * n_dof)
        if m == "settling_time" and outcome.status != "ok":
            per = [None] * n_dof
        finite = [v for v in per if v is not None]
        row[m] = max(finite) if finite and len(finite) == len(per) else None
        for j in range(n_dof):
            row[f"{m}_j{j + 1}"] = per[j] if j < len(per) else None
    for m in SCALAR_METRICS:
        row[m] = metrics.get(m)
    row["task_time_s"] = outcome.wall_time_s
    row["initial_error"] = outcome.initial_error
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
    """``summary.csv``, opened for appending one flushed row at a time.

    Args:
        path: The file.
        header: Its columns.
        resume: Keep the rows already there (the header must match); otherwise the file
            must not exist or be empty.

    Raises:
        ConfigError: The file exists without ``resume``, or its header differs.
    """

    def __init__(self, path: Path, header: Sequence[str], resume: bool) -> None:
        self.path = path
        self.header = list(header)
        self.rows: list[dict[str, str]] = []
        text = path.read_text() if path.exists() else ""
        if text and not resume:
            raise ConfigError(
                f"{path} already holds a sweep; pass --resume to continue it or choose "
                "another --out"
            )
        if text:
            if not text.endswith("\n"):  # the last row was cut by a crash: drop it
                text = text[: text.rfind("\n") + 1]
                path.write_text(text)
            reader = csv.DictReader(io.StringIO(text))
            if reader.fieldnames != self.header:
                raise ConfigError(
                    f"{path} has other columns than this sweep; resume with the same "
                    "arguments or choose another --out"
                )
            self.rows = list(reader)
        self._file = path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=self.header)
        if not text:
            self._writer.writeheader()
            self._flush()

    @property
    def done_ids(self) -> set[str]:
        """Run ids already in the file."""
        return {r["run_id"] for r in self.rows}

    def append(self, row: Mapping[str, str]) -> None:
        """Write one row and push it to disk."""
        self._writer.writerow(row)
        self._flush()
        self.rows.append(dict(row))

    def _flush(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        """Close the file."""
        self._file.close()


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
    run_dir = directory / RUNS_DIR / outcome.run_id
    run_dir.mkdir(parents=True, exist_ok=True)
    sweep_info = {"run_id": outcome.run_id, "values": dict(values), "worker": outcome.worker}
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


def read_rows(directory: str | Path) -> list[dict[str, str]]:
    """The rows of ``directory/summary.csv`` as dicts of text (empty cell = no value)."""
    path = Path(directory) / SUMMARY_CSV
    try:
        with path.open(newline="") as f:
            return list(csv.DictReader(f))
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror or exc}") from None
