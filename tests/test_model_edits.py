"""A run on a model changed in place after load_robot says so: its spec cannot record the edit.

Replaying a spec loads its arm again from the URDF, so a link mass changed in ``robot.model``
ran but would not be replayed. The run records which parts were changed
(``model_edited_after_load``) with a warning, and ``--rerun`` names it as a difference.
"""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin.cli import main
from tdefx_pin.model_edits import PARTS, changed_parts, fingerprint

from .conftest import TWO_LINK


def test_an_unchanged_arm_records_nothing(caplog: pytest.LogCaptureFixture) -> None:
    robot = tp.load_robot("two_link")
    with caplog.at_level(logging.WARNING, logger="tdefx_pin"):
        result = tp.simulate(robot, tp.TDC(), "nominal", duration=0.01)
    assert "model_edited_after_load" not in result.summary
    assert "changed after load_robot" not in caplog.text


def test_a_mass_edit_is_recorded_and_warned(caplog: pytest.LogCaptureFixture) -> None:
    robot = tp.load_robot("two_link")
    plain = tp.simulate(robot, tp.TDC(), "nominal", duration=0.02)
    inertia = robot.model.inertias[2]
    robot.model.inertias[2] = pin.Inertia(inertia.mass * 10, inertia.lever, inertia.inertia * 10)
    with caplog.at_level(logging.WARNING, logger="tdefx_pin"):
        edited = tp.simulate(robot, tp.TDC(), "nominal", duration=0.02)
    assert not np.array_equal(edited.arrays["q"], plain.arrays["q"])  # the edit ran
    assert edited.summary["model_edited_after_load"] == ["link inertias"]
    assert "robot.model was changed after load_robot (link inertias)" in caplog.text
    replay = tp.run_spec(tp.RunSpec.from_dict(edited.summary["spec"]))
    assert np.array_equal(replay.arrays["q"], plain.arrays["q"])  # what the record replays


@pytest.mark.parametrize("part", list(PARTS))
def test_each_part_is_seen(part: str) -> None:
    robot = tp.load_robot("two_link")
    m, loaded = robot.model, robot.loaded_fingerprint
    assert loaded == fingerprint(m) and changed_parts(m, loaded) == []
    edit = {
        "link inertias": lambda: setattr(m.inertias[1], "mass", m.inertias[1].mass + 1),
        "joint placements": lambda: m.jointPlacements[2].translation.__setitem__(0, 0.3),
        "effort limits": lambda: setattr(m, "effortLimit", m.effortLimit * 2),
        "velocity limits": lambda: setattr(m, "velocityLimit", m.velocityLimit * 2),
        "position limits": lambda: setattr(m, "upperPositionLimit", m.upperPositionLimit + 1),
        "joint damping": lambda: setattr(m, "damping", m.damping + 1),
        "joint friction": lambda: setattr(m, "friction", m.friction + 1),
    }[part]
    edit()
    assert changed_parts(m, loaded) == [part]
    m.gravity.linear = np.zeros(3)  # recorded by the spec itself: not an edit
    assert changed_parts(m, loaded) == [part]


def test_rerun_names_the_edit_as_the_difference(tmp_path, capsys) -> None:
    robot = tp.load_robot(TWO_LINK)
    robot.model.damping[:] = robot.model.damping + 2.0  # an edit the spec does not hold
    tp.simulate(robot, tp.TDC(), "nominal", duration=0.02).save(tmp_path / "edited")
    capsys.readouterr()
    rerun = ["--rerun", str(tmp_path / "edited" / "summary.json"), "--out", str(tmp_path / "o")]
    main(rerun)
    said = capsys.readouterr()
    out = said.out + said.err
    assert "--rerun did not reproduce the recorded run" in out
    assert 'model_edited_after_load: recorded ["joint damping"], this run (none)' in out
