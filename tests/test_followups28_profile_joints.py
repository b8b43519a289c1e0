"""A profile file's per-joint lists need ``[profile] joints`` (docs/guide/arms.md).

Before: a profile without ``[profile] joints`` had its per-joint lists applied by position
onto whichever joints the run moved (a run locking other joints took another joint's values,
silently), and a list of another length than the joints named was left unmapped. Now either
is one line (exit 2) naming the entry and ``[profile] joints``; a scalar needs no names.
"""

from __future__ import annotations

import pytest

import tdefx_pin as tp
import tdefx_pin.profiles as profiles
from tdefx_pin.cli import main
from tdefx_pin.exceptions import ConfigError

from .conftest import TWO_LINK

_HEAD = """
[profile]
robot = "two_link"
name = "mine"
description = "a user's profile of the paper's arm"
{joints}

[robot.armature]
value = {armature}
source = "assumed: a test"
"""


@pytest.fixture
def arm(tmp_path):
    """The paper's arm without its sidecar (whose armature would win over the profile's)."""
    urdf = tmp_path / "bare" / "two_link.urdf"
    urdf.parent.mkdir()
    urdf.write_bytes(TWO_LINK.read_bytes())
    return urdf


@pytest.fixture
def profile_dir(tmp_path, monkeypatch):
    """The profile folder holds the shipped files and one written by the test."""
    folder = tmp_path / "profiles"
    folder.mkdir()
    for shipped in profiles.PROFILE_DIR.glob("*.toml"):
        (folder / shipped.name).write_bytes(shipped.read_bytes())
    monkeypatch.setattr(profiles, "PROFILE_DIR", folder)

    def write(joints: str, armature: str) -> None:
        (folder / "two_link_mine.toml").write_text(_HEAD.format(joints=joints,
                                                                armature=armature))  # fmt: skip

    return write


def test_a_list_without_joint_names_is_one_line_exit_2(profile_dir, arm, tmp_path, capsys):
    profile_dir("", "[0.1, 0.2]")
    code = main([str(arm), "--profile", "mine", "--duration", "0.01",
                 "--out", str(tmp_path / "o")])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2, err  # was 0: armature [0.1, 0.2] applied to joints by position
    assert err == (
        "tdefx-sim: error: profile two_link_mine.toml: [robot.armature] is a per-joint list "
        '(2 values) but [profile] has no joints: add joints = ["...", ...] naming the joints '
        "its lists are for, in order (lists are mapped onto a run's joints by these names), "
        "or give one number for every joint"
    )
    assert not (tmp_path / "o").exists()


def test_a_list_of_another_length_than_the_joints_named(profile_dir, arm):
    profile_dir('joints = ["joint1", "joint2"]', "[0.1, 0.2, 0.3]")
    with pytest.raises(ConfigError, match=r"\[robot.armature\] has 3 values but \[profile\] "
                       r"joints names 2"):  # fmt: skip
        tp.resolve_spec(tp.load_robot(arm), profile="mine")


def test_named_joints_map_by_name(profile_dir, arm):
    robot = tp.load_robot(arm)
    first, second = robot.joint_names
    profile_dir(f'joints = ["{second}", "{first}"]', "[0.2, 0.1]")  # the file's own order
    spec = tp.resolve_spec(robot, profile="mine")
    assert list(spec.robot.armature) == [0.1, 0.2]


def test_a_scalar_needs_no_joint_names(profile_dir, arm):
    profile_dir("", "0.25")
    spec = tp.resolve_spec(tp.load_robot(arm), profile="mine")
    assert list(spec.robot.armature) == [0.25, 0.25]


def test_every_shipped_profile_names_the_joints_of_its_lists():
    for p in profiles.list_profiles():  # reading checks them
        lists = [v for t in p.sections.values() for v in t.values() if isinstance(v, list)]
        assert all(len(v) == len(p.joints) for v in lists), p.name
