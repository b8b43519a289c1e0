"""A tampered sweep folder on ``--resume``: sizes bounded, rows not the plan's run again."""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import partial
from pathlib import Path

from . import Case
from .sweeps import csv_rows, set_summary_cell
from .trust_sweep import _TINY, _after, _tiny_sweep


def _tampered(change: Callable[[Path], None]) -> Callable[[Path], None]:
    """Set-up: the finished 3-run sweep of ``_TINY`` in ``tmp/o``, then ``change(tmp/o)``."""

    def setup(tmp: Path) -> None:
        _tiny_sweep(tmp)
        change(tmp / "o")

    return setup


def _billion_runs(out: Path) -> None:
    recorded = json.loads((out / "sweep.json").read_text())
    recorded["identity"]["runs"] = 1_000_000_000
    (out / "sweep.json").write_text(json.dumps(recorded))


def _cell(run: str, column: str, value: str) -> Callable[[Path], None]:
    return partial(set_summary_cell, run=run, column=column, value=value)


def _garbage_line(out: Path) -> None:
    with open(out / "summary.csv", "a") as f:
        f.write("garbage,line\n")


def _line_breaks(out: Path) -> None:
    with open(out / "summary.csv", "a") as f:
        f.write("\n" * 300_000)


def _r0001_ran_again(tmp: Path) -> None:
    rows = {r["run_id"]: r for r in csv_rows(tmp / "o" / "summary.csv")}
    assert sorted(rows) == ["r0000", "r0001", "r0002"], rows
    assert rows["r0001"]["initial_error_scale"] == "1.0", rows["r0001"]


def _three_rows(tmp: Path) -> None:
    rows = [r["run_id"] for r in csv_rows(tmp / "o" / "summary.csv")]
    assert sorted(rows) == ["r0000", "r0001", "r0002"], rows


def _case(id: str, what: str, message: str, change: Callable[[Path], None], **kw) -> Case:
    return Case(id=f"sweep-tamper-{id}", what=what, program="tdefx-sweep", message=message,
                args=(*_TINY, "--resume"), driver=_after(_tampered(change)), **kw)  # fmt: skip


CASES = [
    _case("billion-runs", "--resume of a sweep whose sweep.json records 1000000000 runs",
          "holds a sweep with a different 'runs' (1000000000 there, 3 now)", _billion_runs,
          kept="the folder is left as it was; nothing is planned from the recorded count"),
    _case("varied-value", "--resume of a sweep whose r0001 row holds initial_error_scale 7.0, "
          "a value no run of the plan used", "dropped the rows of 1 run (r0001) whose seed or "
          "varied values are not what this sweep planned", _cell("r0001", "initial_error_scale",
          "7.0"), exit=0, check=_r0001_ran_again,
          kept="the other rows; r0001's row is dropped (one line) and the run runs again"),
    _case("seed", "--resume of a sweep whose r0002 row holds another seed",
          "dropped the rows of 1 run (r0002) whose seed or varied values", _cell("r0002", "seed",
          "12"), exit=0, check=_three_rows, kept="the other rows; r0002 runs again"),
    _case("garbage-line", "--resume of a summary.csv with a line 'garbage,line' appended",
          "dropped line 5, torn or malformed (2 cells", _garbage_line, exit=0, check=_three_rows,
          kept="the sweep's rows; the line is dropped (one line) and the file rewritten"),
    _case("line-breaks", "--resume of a summary.csv with 300000 empty lines appended",
          "lines, more than the 200001 of a sweep's rows", _line_breaks,
          kept="the folder is left as it was; the text is not split into lines"),
]  # fmt: skip
