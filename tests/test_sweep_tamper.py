"""A tampered sweep folder: sizes read from sweep.json/summary.csv are bounded, rows checked.

A sweep folder is untrusted input: a run count of a billion in ``sweep.json`` grew
``load_sweep`` to 23.6 GB (it planned a billion run ids); a row whose varied values are not
the plan's for its run id was kept as done.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.sweep import load_sweep, read_rows
from tdefx_pin.sweep.cli import main
from tdefx_pin.sweep.files import MAX_SUMMARY_CSV_LINES
from tdefx_pin.sweep.output import _cells
from tdefx_pin.sweep.spec import MAX_RUNS

from .conftest import SWEEP_ARGS as ARGS
from .conftest import TWO_LINK, copy_of, read_in_a_bounded_child


def set_identity(out: Path, **changes) -> None:
    recorded = json.loads((out / "sweep.json").read_text())
    recorded["identity"].update(changes)
    (out / "sweep.json").write_text(json.dumps(recorded))


def _load_in_a_child(out: Path) -> str:
    """``load_sweep(out)`` in a child limited to 2 GB of address space (a bomb cannot grow)."""
    return read_in_a_bounded_child("load_sweep", out, 300)


# --- 1: sizes read from the folder are bounded before anything is planned ----------------------


def test_a_billion_runs_in_sweep_json_is_one_line_without_allocating(finished, tmp_path):
    """identity.runs = 1e9 grew load_sweep to 23.6 GB; --resume refused it in one line."""
    out = copy_of(finished, tmp_path)
    set_identity(out, runs=1_000_000_000)
    said = _load_in_a_child(out)
    assert f"records 1000000000 runs, more than the {MAX_RUNS} a sweep may have" in said
    assert len(said.strip().splitlines()) == 1


def test_the_run_count_limit_is_the_plans(finished, tmp_path):
    out = copy_of(finished, tmp_path)
    set_identity(out, runs=MAX_RUNS + 1)
    with pytest.raises(ConfigError, match=f"more than the {MAX_RUNS} a sweep may have"):
        read_rows(out)


def test_a_summary_csv_of_more_lines_than_a_sweep_writes_is_refused(finished, tmp_path):
    out = copy_of(finished, tmp_path)
    with open(out / "summary.csv", "a") as f:
        f.write("\n" * MAX_SUMMARY_CSV_LINES)
    with pytest.raises(ConfigError, match="lines, more than the"):
        load_sweep(out)


def test_a_line_of_a_billion_cells_is_not_parsed():
    """A 1 GB line of commas parsed into a billion cells (8 GB of list)."""
    assert _cells("," * 2_000_000) is None
    assert _cells("a,b") == ["a", "b"]


# --- 2: a row whose varied values are not the plan's for its run id ---------------------------


def _change_cell(out: Path, run: str, column: str, value: str) -> None:
    """Set ``column`` of run ``run``'s row in summary.csv to ``value``."""
    lines = (out / "summary.csv").read_text().splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    for i, line in enumerate(lines):
        cells = line.rstrip("\n").split(",")
        if cells[0] == run:
            cells[header.index(column)] = value
            lines[i] = ",".join(cells) + "\n"
    (out / "summary.csv").write_text("".join(lines))


@pytest.mark.parametrize(("column", "value"), [("initial_error_scale", "7.0"), ("seed", "12")])
def test_a_row_not_the_plans_for_its_id_is_dropped_and_run_again(
    finished, tmp_path, caplog, column, value
):
    """r0001's varied value set to one no run used: --resume kept it, load_sweep showed it."""
    out = copy_of(finished, tmp_path)
    _change_cell(out, "r0001", column, value)
    with caplog.at_level(logging.WARNING):
        frame = load_sweep(out)
    assert list(frame.index) == ["r0000", "r0002"]
    assert frame["initial_error_scale"].tolist() == [0.5, 2.0]
    said = [r.getMessage() for r in caplog.records if "not what this sweep planned" in r.message]
    assert len(said) == 1 and "(r0001)" in said[0] and f"{column!r} is {value!r}" in said[0]
    caplog.clear()
    assert main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert sum("not what this sweep planned" in r.getMessage() for r in caplog.records) == 1
    rows = {r["run_id"]: r for r in read_rows(out)}
    assert sorted(rows) == ["r0000", "r0001", "r0002"]  # r0001 ran again
    assert rows["r0001"]["initial_error_scale"] == "1.0"
    assert (
        rows["r0001"]["seed"] == (finished / "summary.csv").read_text().split("\n")[2].split(",")[2]
    )


def test_the_warning_names_every_tampered_run_in_one_line(finished, tmp_path, caplog):
    out = copy_of(finished, tmp_path)
    _change_cell(out, "r0000", "initial_error_scale", "0.25")
    _change_cell(out, "r0002", "initial_error_scale", "1.0")  # another run's value
    with caplog.at_level(logging.WARNING):
        assert [r["run_id"] for r in read_rows(out)] == ["r0001"]
    said = [r.getMessage() for r in caplog.records if "not what this sweep planned" in r.message]
    assert len(said) == 1 and "2 runs (r0000, r0002)" in said[0]
    assert "\n" not in said[0]


def test_a_line_that_is_not_a_row_is_dropped_with_a_warning(finished, tmp_path, caplog):
    out = copy_of(finished, tmp_path)
    with open(out / "summary.csv", "a") as f:
        f.write("garbage,line\n")
    with caplog.at_level(logging.WARNING):
        assert [r["run_id"] for r in read_rows(out)] == ["r0000", "r0001", "r0002"]
    said = [r.getMessage() for r in caplog.records]
    assert len(said) == 1 and "dropped line 5, torn or malformed (2 cells" in said[0]


def _sweep(tmp: Path, *vary: str, extra: tuple[str, ...] = ()) -> Path:
    out = tmp / "honest"
    argv = [str(TWO_LINK), *(a for v in vary for a in ("--vary", v)), "--duration", "0.005",
            "--backend", "serial", "--quiet", "--out", str(out), *extra]  # fmt: skip
    assert main(argv) == 0
    return out


def test_honest_rows_of_random_per_joint_and_text_axes_all_match(tmp_path, caplog):
    """Floats compare as the CSV writes them: every honest row is the plan's."""
    out = _sweep(tmp_path, "alpha=[0.5,0.6],0.45", "kappa1=loguniform:0.3:30",
                 "acceleration=exact,fd", extra=("--samples", "2", "--seed", "5"))  # fmt: skip
    with caplog.at_level(logging.WARNING):
        rows = read_rows(out)
    assert len(rows) == 8 and caplog.records == []
    assert "not what this sweep planned" not in caplog.text


def test_a_linked_axis_checks_the_seed_and_the_other_axes(tmp_path, caplog):
    """sweep.json holds a linked axis's point count, not its values: those cannot be checked."""
    from tdefx_pin.sweep import SweepSpec, run_sweep
    from tdefx_pin.sweep.spec import Axis, parse_axis

    linked = Axis.linked(["dt", "log_every"], [(0.001, 1), (0.0005, 2)])
    spec = SweepSpec(str(TWO_LINK), axes=[linked, parse_axis("kappa1=2,5")],
                     simulation={"duration": 0.005, "transient": 0.0})  # fmt: skip
    out = tmp_path / "linked"
    run_sweep(spec, out, backend="serial")
    with caplog.at_level(logging.WARNING):
        assert len(read_rows(out)) == 4
    assert caplog.records == []
    _change_cell(out, "r0003", "kappa1", "2")
    _change_cell(out, "r0002", "dt", "0.002")  # not recorded: not checked
    with caplog.at_level(logging.WARNING):
        assert [r["run_id"] for r in read_rows(out)] == ["r0000", "r0001", "r0002"]
    assert "(r0003)" in caplog.text


@pytest.mark.parametrize(
    "axes",
    [["initial_error_scale=[" + "1," * 4_000_000 + "1]"],  # one per-joint value of 4e6 numbers
     ["initial_error_scale=" + "1," * 4_000_000 + "1"]],  # a list of 4e6 values
    ids=["per-joint", "list"],
)  # fmt: skip
def test_recorded_axes_are_parsed_again_within_bounds(finished, tmp_path, axes):
    """The axes of sweep.json (8 MB here) are parsed again to check rows: never a 4e6 list."""
    import tracemalloc

    out = copy_of(finished, tmp_path)
    set_identity(out, axes=axes)
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError, match=r"its 'axes' .* cannot be read again"):
            read_rows(out)  # no sweep's axes: its rows cannot be checked, the folder is refused
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 120e6, f"{peak / 1e6:.0f} MB"
