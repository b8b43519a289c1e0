"""The shared test helpers (one copy each, used by the tests and the catalogue).

A summary.csv tamperer that silently changes nothing would let a tampering test pass without
tampering; a chain writer that writes another arm than asked would test another limit.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from lxml import etree

import tdefx_pin as tp
from tdefx_pin.urdf_check import MAX_DOF, check_urdf_tree

from .catalogue import fixc27, sweep_tamper
from .catalogue.robot_trees import deep_chain
from .catalogue.sweeps import csv_rows, set_summary_cell

_CSV = "run_id,status,seed\nr0000,ok,1\nr0001,ok,2\nr0002,ok,3\n"


def _summary(tmp_path: Path) -> Path:
    (tmp_path / "summary.csv").write_text(_CSV)
    return tmp_path


def test_one_cell_changes_and_nothing_else(tmp_path):
    out = _summary(tmp_path)
    set_summary_cell(out, "r0001", "seed", "99")
    rows = csv_rows(out / "summary.csv")
    assert [r["seed"] for r in rows] == ["1", "99", "3"]
    assert [r["status"] for r in rows] == ["ok", "ok", "ok"]


@pytest.mark.parametrize(("run", "column", "said"), [
    ("r0009", "seed", "0 rows of 'r0009'"),
    ("r0001", "nope", "no column 'nope'"),
])  # fmt: skip
def test_a_cell_that_is_not_there_fails_instead_of_changing_nothing(tmp_path, run, column, said):
    out = _summary(tmp_path)
    with pytest.raises(AssertionError, match=said):
        set_summary_cell(out, run, column, "x")
    assert (out / "summary.csv").read_text() == _CSV


def test_the_catalogue_tampers_through_the_same_helper(tmp_path):
    out = _summary(tmp_path)
    sweep_tamper._cell("r0002", "status", "bogus")(out)
    assert [r["status"] for r in csv_rows(out / "summary.csv")] == ["ok", "ok", "bogus"]


@pytest.mark.parametrize("n", [1, 3, 7])
def test_the_chain_has_n_joints_in_one_line_of_links(tmp_path, n):
    urdf = tmp_path / "deep.urdf"
    urdf.write_bytes(deep_chain(n))
    robot = tp.load_robot(urdf)
    assert robot.model.nv == n
    assert [robot.model.names[i] for i in range(1, n + 1)] == [f"j{i}" for i in range(1, n + 1)]
    assert all(robot.model.parents[i] == i - 1 for i in range(1, n + 1))


def test_the_chain_kind_is_every_joint_kind():
    tree = etree.fromstring(deep_chain(4, "prismatic"))
    assert [j.get("type") for j in tree.iter("joint")] == ["prismatic"] * 4
    check_urdf_tree(etree.fromstring(deep_chain(MAX_DOF)), Path("x.urdf"))  # at the cap


def test_the_catalogue_case_writes_the_same_chain():
    (case,) = [c for c in fixc27.CASES if "deep900.urdf" in c.files]
    assert case.files["deep900.urdf"] == deep_chain(900)
