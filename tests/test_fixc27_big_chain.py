"""A chain too big for memory is refused before Pinocchio builds it (outside tester #7).

A 900-link chain (under the 1000-link limit) made ``load_robot`` allocate > 20 GB: Pinocchio's
``Data`` grows as nv^3. The loader now counts the URDF's degrees of freedom first. The load
runs in a child limited to 2 GB of address space, so the old behaviour cannot hurt the machine.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from lxml import etree

from tdefx_pin.exceptions import RobotLoadError
from tdefx_pin.urdf_check import MAX_DOF, check_urdf_tree

from .catalogue.robot_trees import deep_chain
from .conftest import _two_gigabytes_of_memory


def test_a_900_link_chain_is_one_line_in_bounded_memory(tmp_path):
    urdf = tmp_path / "deep900.urdf"
    urdf.write_bytes(deep_chain(900))
    code = (
        "import sys, tdefx_pin as tp\n"
        "try:\n    tp.load_robot(sys.argv[1])\n"
        "except tp.TdefxError as exc:\n    print(type(exc).__name__, exc)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, str(urdf)], capture_output=True, text=True, timeout=300,
        preexec_fn=_two_gigabytes_of_memory, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = proc.stdout.strip()
    assert "\n" not in line and line.startswith("RobotLoadError"), line
    assert f"900 joint degrees of freedom; at most {MAX_DOF}" in line


def _check(n: int, kind: str = "revolute") -> None:
    check_urdf_tree(etree.fromstring(deep_chain(n, kind)), Path("x.urdf"))


def test_the_cap_counts_degrees_of_freedom_not_links():
    _check(MAX_DOF)  # at the cap: accepted
    with pytest.raises(RobotLoadError, match=f"{MAX_DOF + 1} joint degrees"):
        _check(MAX_DOF + 1)
    _check(MAX_DOF + 1, "fixed")  # fixed joints add no state
    with pytest.raises(RobotLoadError, match=f"{6 * 30} joint degrees"):
        _check(30, "floating")  # 6 each


def test_the_biggest_example_robot_is_under_the_cap():
    erd = pytest.importorskip("example_robot_data.robots_loader")
    loader = erd.ROBOTS["tiago_dual"]
    rel = f"{loader.path}/{loader.urdf_subpath}/{loader.urdf_filename}"
    root = etree.parse(erd.getModelPath(rel) + "/" + rel).getroot()
    moving = ("revolute", "continuous", "prismatic")
    dof = sum(j.get("type") in moving for j in root.findall("joint"))
    assert 90 < dof <= MAX_DOF
