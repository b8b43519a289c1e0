"""Session 27: motor_inertia on rigid joints warns like the other idle elastic settings."""

from __future__ import annotations

import logging

import pytest

from tdefx_pin.scenarios import make_scenario


@pytest.mark.parametrize(
    ("params", "joints"),
    [({"motor_inertia": 0.3}, "every joint"),
     ({"motor_inertia": 0.3, "joint_stiffness": [1e5, 0.0]}, "joint(s) 2")],
)  # fmt: skip
def test_motor_inertia_on_a_rigid_joint_is_said_to_have_no_effect(caplog, params, joints):
    with caplog.at_level(logging.WARNING):
        make_scenario("uncertain", 2, params)
    said = [r.getMessage() for r in caplog.records if "motor_inertia" in r.getMessage()]
    assert said and joints in said[0] and "no effect" in said[0], said


def test_motor_inertia_on_elastic_joints_is_not_called_idle(caplog):
    with caplog.at_level(logging.WARNING):
        make_scenario("uncertain", 2, {"motor_inertia": 0.3, "joint_stiffness": 1e5})
    assert not [r for r in caplog.records if "no effect" in r.getMessage()]
