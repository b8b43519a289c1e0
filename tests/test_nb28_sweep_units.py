"""A sweep of an arm with revolute and prismatic joints: no max over rad and m (F9).

``summary.csv``'s worst-joint column of a kind-dependent metric was a max over radians and
metres, labelled ``rad|m`` by ``load_sweep``. Now its cell is empty, and the frame has one
worst-joint column per kind with one unit each; a single-kind arm is as before.
"""

from __future__ import annotations

import math

import pytest

import tdefx_pin as tp
from tdefx_pin.metric_table import kind_dependent_metrics
from tdefx_pin.sweep import SweepSpec, parse_axis, read_rows, run_sweep
from tdefx_pin.sweep.output import columns

from .conftest import TWO_LINK

pytest.importorskip("pandas")

# Joints: revolute, prismatic (m), revolute.
MIXED = """<robot name="mixed3">
<link name="base"/>
<link name="l1"><inertial><origin xyz="0.3 0 0"/><mass value="1"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<link name="l2"><inertial><mass value="0.5"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<link name="l3"><inertial><origin xyz="0.2 0 0"/><mass value="0.3"/>
<inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/></inertial></link>
<joint name="shoulder" type="revolute"><parent link="base"/><child link="l1"/>
<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
<joint name="slider" type="prismatic"><parent link="l1"/><child link="l2"/>
<origin xyz="0.5 0 0"/><axis xyz="1 0 0"/>
<limit lower="-0.2" upper="0.2" effort="50" velocity="1"/></joint>
<joint name="wrist" type="revolute"><parent link="l2"/><child link="l3"/>
<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="20" velocity="5"/></joint>
</robot>"""


def _sweep(tmp_path, robot: str):
    spec = SweepSpec(robot, [parse_axis("initial_error_scale=0.5,2")],
                     simulation={"duration": 0.02})  # fmt: skip
    out = tmp_path / "o"
    run_sweep(spec, out, backend="serial")
    return out


def test_a_mixed_arm_has_one_worst_joint_per_kind(tmp_path):
    urdf = tmp_path / "mixed3.urdf"
    urdf.write_text(MIXED)
    out = _sweep(tmp_path, str(urdf))
    for row in read_rows(out):  # the file: no max over rad and m
        assert row["rms_error"] == row["max_abs_torque"] == row["initial_error"] == ""
        assert row["rms_error_j2"] != "" and row["max_abs_torque_j2"] != ""
    df = tp.load_sweep(out)
    units, notes = df.attrs["units"], df.attrs["notes"]
    assert not any("|" in u for u in units.values())  # one unit string per column
    for name in kind_dependent_metrics():
        assert df[name].isna().all() and name not in units and "radians and metres" in notes[name]
        revolute = df[[f"{name}_j1", f"{name}_j3"]].max(axis=1)
        assert df[f"{name}_revolute"].equals(revolute)
        assert df[f"{name}_prismatic"].equals(df[f"{name}_j2"])
    assert units["rms_error_revolute"] == "rad" and units["rms_error_prismatic"] == "m"
    assert units["max_abs_torque_revolute"] == "N m" and units["max_abs_torque_prismatic"] == "N"
    assert df["initial_error"].isna().all() and "initial_error" in notes
    cols = list(df.columns)
    assert cols.index("rms_error_revolute") == cols.index("rms_error") + 1  # beside it


def test_a_single_kind_arm_keeps_its_columns_and_worst_joint(tmp_path):
    out = _sweep(tmp_path, str(TWO_LINK))
    df = tp.load_sweep(out)
    header = columns(["initial_error_scale"], 2)
    assert [c for c in header if c != "run_id"] == list(df.columns)
    assert "notes" not in df.attrs and df.attrs["units"]["rms_error"] == "rad"
    for _, row in df.iterrows():
        assert row["rms_error"] == max(row["rms_error_j1"], row["rms_error_j2"])
        assert math.isfinite(row["initial_error"])
