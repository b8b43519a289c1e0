"""``load_sweep`` of a sweep stopped before its first row: no rows, the sweep's columns."""

from __future__ import annotations

from pathlib import Path

from tdefx_pin.sweep import load_sweep

from .conftest import copy_of


def test_a_sweep_without_rows_keeps_its_columns(finished: Path, tmp_path: Path) -> None:
    full = load_sweep(finished)
    out = copy_of(finished, tmp_path)
    header = (out / "summary.csv").read_text().split("\n", 1)[0]
    (out / "summary.csv").write_text(header + "\n")  # what a sweep stopped in its warm-up left
    empty = load_sweep(out)
    assert empty.shape == (0, full.shape[1]) and list(empty.columns) == list(full.columns)
    assert empty.index.name == "run_id"
    assert empty[["initial_error_scale", "seed", "status"]].empty  # the tutorial's selection
    units = full.attrs["units"]
    assert empty.attrs["units"] == {c: u for c, u in units.items() if c in empty.attrs["units"]}
    assert empty.attrs["units"]["simulated_time"] == "s"


def test_a_cut_header_is_no_columns(finished: Path, tmp_path: Path) -> None:
    out = copy_of(finished, tmp_path)
    (out / "summary.csv").write_text("run_id,stat")  # a header line cut by a crash
    assert load_sweep(out).shape == (0, 0)
