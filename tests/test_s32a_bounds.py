"""Rotor inertia (armature) and backlash bounds per joint kind: kg·m² or kg, rad or m.

Review 32: ``armature = 1e300`` was accepted (by ``--set``, ``[robot]`` tables and
``load_robot``), and the backlash bound π [rad] was applied to prismatic joints too, where b is
in metres (3 m passed on a joint of ±0.2 m travel; 3.5 m was refused "in rad").
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.engine.drive import elastic
from tdefx_pin.exceptions import ParameterError, RobotLoadError, TdefxError
from tdefx_pin.frames import joint_units
from tdefx_pin.scenarios import MAX_BACKLASH, MAX_ROTOR_INERTIA, make_scenario
from tdefx_pin.spec import resolve_spec

from .mixed_arm import mixed_urdf

# A revolute joint then a prismatic one (slides along x, travel ±0.2 m).
MIXED = mixed_urdf("revolute")

TWO_LINK = "robots/two_link.urdf"


@pytest.fixture(scope="module")
def mixed(tmp_path_factory) -> tp.Robot:
    path = tmp_path_factory.mktemp("arm") / "mixed.urdf"
    path.write_text(MIXED)
    return tp.load_robot(path)


def _armature_ways(robot: tp.Robot, value: list[float]) -> dict[str, object]:
    """The model armature each way of giving ``value`` yields, or the refusal's class and text."""

    def outcome(call):
        try:
            return call()
        except TdefxError as exc:
            return type(exc), str(exc)

    def spec_armature(source: object = robot, **layer: object) -> list[float]:
        return list(resolve_spec(source, scenario="nominal", **layer).robot.armature)

    text = ",".join(map(repr, value))

    return {
        "load_robot": outcome(
            lambda: list(tp.load_robot(robot.source, armature=value).model.armature)
        ),
        "--set": outcome(lambda: spec_armature(sets=[f"armature={text}"])),
        # a --config [robot] table applies when the arm is loaded from its source
        "--config": outcome(
            lambda: spec_armature(robot.source, config={"robot": {"armature": value}})
        ),
    }


@pytest.mark.parametrize(
    ("value", "refused_on"),
    [
        ([1e300, 0.1], "revolute joint shoulder"),
        ([2e5, 0.0], "revolute joint shoulder"),  # above 1e5 kg m^2 ...
        ([0.0, 2e6], "prismatic joint slider"),  # ... and above 1e6 kg
        ([1e5, 1e6], None),  # the ceilings themselves are real drives' order x 10
        ([0.1, 5e5], None),  # 5e5 kg on the slider: a fine screw's reflected mass x 5
    ],
)
def test_armature_has_a_ceiling_per_joint_kind_whichever_way_it_is_given(mixed, value, refused_on):
    ways = _armature_ways(mixed, value)
    if refused_on is None:
        assert ways == dict.fromkeys(ways, value)
        return
    for way, got in ways.items():
        assert isinstance(got, tuple), f"{way} accepted armature {value}: {got}"
        cls, text = got
        assert issubclass(cls, TdefxError) and "\n" not in text
        unit = "kg" if "prismatic" in refused_on else "kg m^2"
        limit = MAX_ROTOR_INERTIA["m" if "prismatic" in refused_on else "rad"]
        assert f"on the {refused_on} is above {limit:g} {unit}," in text, (way, text)


def test_the_same_value_is_refused_on_a_revolute_joint_and_accepted_on_a_prismatic_one(mixed):
    with pytest.raises(RobotLoadError, match="revolute joint shoulder is above 100000 kg m"):
        tp.load_robot(mixed.source, armature=5e5)  # one value for every joint
    assert tp.load_robot(mixed.source, armature=[1.0, 5e5]).model.armature[1] == 5e5


@pytest.mark.parametrize("bad", [math.inf, math.nan, -1.0])
def test_non_finite_or_negative_armature_stays_refused(bad):
    with pytest.raises(RobotLoadError, match="armature must be one number or 2 numbers >= 0"):
        tp.load_robot(TWO_LINK, armature=bad)


def test_a_sidecar_armature_above_the_ceiling_is_refused(tmp_path):
    (tmp_path / "two_link.urdf").write_bytes(open(TWO_LINK, "rb").read())
    (tmp_path / "two_link.toml").write_text("[robot]\narmature = [0.5, 1e300]\n")
    with pytest.raises(RobotLoadError, match="revolute joint joint2 is above 100000 kg m"):
        tp.load_robot(tmp_path / "two_link.urdf")


_SOFT = ["joint_stiffness=1000", "motor_inertia=0.1"]


def _backlash(robot: tp.Robot, value: str):
    spec = resolve_spec(robot, scenario="nominal", sets=[*_SOFT, f"backlash={value}"])
    return spec.scenario_params["backlash"]


@pytest.mark.parametrize("value", ["0,3.0", "0,0.5", "0,0.1"])
def test_prismatic_backlash_is_bounded_in_metres(mixed, value):
    with pytest.raises(ParameterError) as info:
        _backlash(mixed, value)
    text = str(info.value)
    b = float(value.split(",")[1])
    assert f"'backlash' = {b:g} is outside its valid range [0, 0.1) m of the prismatic joint " \
           "slider" in text  # fmt: skip
    assert "rad" not in text


def test_revolute_backlash_keeps_its_bound_of_pi_in_radians(mixed, two_link):
    with pytest.raises(ParameterError, match=r"\[0, 3.14159\) rad of the revolute joint shoulder"):
        _backlash(mixed, "3.5,0")
    with pytest.raises(ParameterError, match=r"'backlash' = 3.1416 is outside its valid range "
                       r"\[0, 3.14159\) rad"):  # fmt: skip
        _backlash(two_link, "3.1416")
    # below each kind's bound: accepted, as given (3 rad on the revolute, 5 cm on the slider)
    assert _backlash(mixed, "3.0,0.05") == (3.0, 0.05)
    assert _backlash(two_link, "3.0") == 3.0


def test_the_bounds_follow_the_models_joint_units(mixed):
    assert joint_units(mixed.model) == ["rad", "m"]
    assert MAX_BACKLASH == {"rad": math.pi, "m": 0.1}


def test_the_engine_refuses_a_backlash_beyond_its_joints_bound(mixed):
    """A Scenario made without the arm's units (all revolute) still meets the model's bound."""
    sc = make_scenario("nominal", 2, {"joint_stiffness": 1000, "motor_inertia": 0.1,
                                      "backlash": [0.0, 3.0]})  # fmt: skip
    assert sc.backlash is not None and sc.backlash[1] == 3.0  # π rad is all it knows
    x = np.zeros(2)
    args = (sc.joint_stiffness, sc.motor_inertia, sc.backlash, False, np.zeros(2), x, x)
    elastic.pack(*args)  # the default bound: π on every joint
    with pytest.raises(tp.TdefxError, match="backlash must be below"):
        elastic.pack(*args, np.array([math.pi, 0.1]))


@pytest.mark.parametrize(
    ("value", "refused"),
    [("1e300,0.1", "revolute joint shoulder is above 100000 kg m^2"),
     ("0.1,2e6", "prismatic joint slider is above 1e+06 kg"),
     ("0.1,5e5", None), ("1e5,0.1", None)],
)  # fmt: skip
def test_an_elastic_joints_motor_inertia_has_the_armatures_ceiling(mixed, value, refused):
    sets = ["joint_stiffness=1000", f"motor_inertia={value}"]
    if refused is None:
        spec = resolve_spec(mixed, scenario="nominal", sets=sets)
        assert spec.scenario_params["motor_inertia"] == tuple(map(float, value.split(",")))
        return
    with pytest.raises(ParameterError, match="'motor_inertia' = .* on the " + re.escape(refused)):
        resolve_spec(mixed, scenario="nominal", sets=sets)
