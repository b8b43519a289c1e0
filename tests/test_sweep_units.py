"""load_sweep's DataFrame carries its units (df.attrs["units"], column -> unit) from the metric
table, per joint kind, as a run's to_dataframe and a comparison's DataFrame do."""

from __future__ import annotations

import shutil

import pytest

import tdefx_pin as tp
from tdefx_pin.metric_table import METRICS, kind_dependent_metrics, metric
from tdefx_pin.sweep import SweepSpec, run_sweep

from .test_frames import MIXED

pytest.importorskip("pandas")


def sweep(robot: str, out):
    spec = SweepSpec(robot, [], controller="tdc", scenario="nominal", samples=2,
                     simulation={"duration": 0.02})  # fmt: skip
    run_sweep(spec, out, backend="serial")
    return tp.load_sweep(out)


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """A sweep of an arm whose first joint turns and whose second slides."""
    folder = tmp_path_factory.mktemp("mixed")
    (folder / "mixed.urdf").write_text(MIXED.format(first="revolute"))
    return folder / "out", sweep(str(folder / "mixed.urdf"), folder / "out")


def test_every_metric_column_has_the_metric_tables_unit_for_its_joint(mixed):
    _, df = mixed
    units = df.attrs["units"]
    swept = [m for m in METRICS if m.sweep]
    for m in swept:
        if m.per_joint:
            assert units[f"{m.name}_j1"] == m.unit, m.name  # revolute: as written
            assert units[f"{m.name}_j2"] == m.unit.replace("rad", "m").replace("N m", "N")
            if m.name in kind_dependent_metrics():  # no max over rad and m: one per kind
                assert m.name not in units and units[f"{m.name}_revolute"] == m.unit
                assert units[f"{m.name}_prismatic"] == units[f"{m.name}_j2"]
            else:
                assert units[m.name] == m.unit, m.name
        else:
            assert units[m.name] == m.unit, m.name
    assert units["rms_error_j2"] == "m" and units["max_abs_torque_j2"] == "N"
    assert units["settling_time_j1"] == metric("settling_time").unit == "s"
    assert "initial_error" not in units and units["simulated_time"] == "s"
    assert set(units) <= set(df.columns)
    numeric = {c for c in df.columns if df[c].dtype.kind == "f"} - {"seed", *df.attrs["notes"]}
    assert {c for c in numeric if c.startswith(tuple(m.name for m in swept))} <= set(units)


def test_the_units_match_a_comparisons_dataframe_of_the_same_arm(mixed, tmp_path):
    _, df = mixed
    urdf = tmp_path / "mixed.urdf"
    urdf.write_text(MIXED.format(first="revolute"))
    arm = tp.load_robot(urdf)
    table = tp.compare(arm, [tp.make_controller("tdc", robot=arm)], "nominal", duration=0.01)
    theirs = table.to_dataframe().attrs["units"]
    for name, unit in theirs.items():
        if name in df.attrs["units"]:
            assert df.attrs["units"][name] == unit, name


def test_without_a_run_summary_joint_dependent_units_are_left_out_not_guessed(mixed, tmp_path):
    out, _ = mixed
    bare = tmp_path / "bare"
    shutil.copytree(out, bare)
    shutil.rmtree(bare / "runs")
    units = tp.load_sweep(bare).attrs["units"]
    assert "rms_error_j2" not in units and "rms_error" not in units
    assert units["tde_condition_max"] == metric("tde_condition_max").unit
    assert units["simulated_time"] == "s"


def test_a_revolute_arms_sweep_reads_rad_and_n_m(tmp_path):
    units = sweep("two_link", tmp_path / "s").attrs["units"]
    assert units["rms_error"] == units["rms_error_j2"] == "rad"
    assert units["max_abs_torque_j1"] == "N m" and units["initial_error"] == "rad"


@pytest.mark.parametrize("planted", ["runs", "runs/r0000"])
def test_a_planted_runs_link_does_not_label_the_columns(mixed, tmp_path, planted):
    """A review's case: runs/ (or a run's folder) linked to a summary elsewhere set the units
    of every column without a word; a link is passed over (the writer refuses one too)."""
    copy = tmp_path / "copy"
    shutil.copytree(mixed[0], copy)
    evil = tmp_path / "evil" / "r0000"
    evil.mkdir(parents=True)
    (evil / "summary.json").write_text('{"joint_units": ["m", "m"], "effort_units": ["N", "N"]}')
    target = copy / planted
    shutil.rmtree(target)
    target.symlink_to(evil.parent if planted == "runs" else evil, target_is_directory=True)
    units = tp.load_sweep(copy).attrs["units"]
    assert units.get("rms_error_j1") != "m"
