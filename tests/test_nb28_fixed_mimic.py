"""A fixed joint's ``<mimic>`` is moot and ignored: talos_arm loads (issue 22 item 8, F2).

``check_mimic_joints`` refused a ``type="fixed"`` joint carrying ``<mimic>`` and advised
``lock=[that joint]``, which ``load_robot`` then refused ("unknown joint to lock"): talos_arm,
listed as running, could not be loaded at all.
"""

from __future__ import annotations

import logging
import sys

import pytest

import tdefx_pin as tp
from tdefx_pin.robot import robot_statuses

from .conftest import ROOT

_INERTIAL = (
    '<inertial><origin xyz="0.2 0 0"/><mass value="1"/>'
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
)


def _arm(fixed_mimic: str, wrist_mimic: str = "") -> str:
    """Two revolute joints; a fixed finger that may carry ``fixed_mimic``."""
    return f"""<robot name="arm">
<link name="base"/><link name="l1">{_INERTIAL}</link><link name="l2">{_INERTIAL}</link>
<link name="finger">{_INERTIAL}</link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
<limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.4 0 0"/>
<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="5"/>{wrist_mimic}</joint>
<joint name="finger_joint" type="fixed"><parent link="l2"/><child link="finger"/>
<origin xyz="0.4 0 0"/>{fixed_mimic}</joint>
</robot>"""


@pytest.mark.parametrize(
    "tag",
    ['<mimic joint="j1" multiplier="2"/>', '<mimic joint="no_such_joint"/>', "<mimic/>"],
)
def test_a_fixed_joint_with_a_mimic_tag_loads_as_if_it_had_none(tmp_path, tag, caplog):
    plain = tmp_path / "plain.urdf"
    plain.write_text(_arm(""))
    tagged = tmp_path / "tagged.urdf"
    tagged.write_text(_arm(tag))
    with caplog.at_level(logging.DEBUG, logger="tdefx_pin.robot"):
        robot = tp.load_robot(tagged)
    assert robot.nv == tp.load_robot(plain).nv == 2 and robot.model.nq == 2
    assert any("finger_joint" in m and "ignored" in m for m in caplog.messages)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]


def test_a_moving_joint_that_mimics_a_fixed_one_is_still_refused_and_the_advice_works(
    tmp_path,
):
    path = tmp_path / "arm.urdf"
    path.write_text(_arm("", wrist_mimic='<mimic joint="finger_joint"/>'))
    with pytest.raises(tp.RobotLoadError, match="fixed joint") as refused:
        tp.load_robot(path)
    assert "lock=['j2']" in str(refused.value)
    assert tp.load_robot(path, lock=["j2"]).nv == 1  # the advice is one that loads


def test_talos_arm_loads_and_runs_as_listed():
    record = {name: rest for name, *rest in robot_statuses()[0]}
    assert record["talos_arm"][0] == "runs" and record["talos_arm"][1] == ""
    robot = tp.load_robot("talos_arm")
    assert robot.nv == 7
    result = tp.simulate(robot, tp.TDEFxFSMC(), duration=0.01)
    assert result.status == "ok"


def test_check_robots_still_records_talos_arm_as_it_is():
    sys.path.insert(0, str(ROOT / "scripts"))
    import check_robots

    record = {name: tuple(rest) for name, *rest in robot_statuses()[0]}
    assert check_robots.check("talos_arm", duration=0.01) == record["talos_arm"]
