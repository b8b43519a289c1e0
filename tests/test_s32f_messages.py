"""Session 32f: limit messages that keep the digits differing from the limit, joints by name.

``--set armature=0.1,1.000001e6`` said "armature = 1e+06 kg ... is above 1e+06 kg";
``motor_inertia``/``backlash`` named "joint 1" where ``armature`` named the joint; a sweep's
armature error named no run, and one with nothing varied said "run r0000 ()".
"""

from __future__ import annotations

import math
import re

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import TdefxError
from tdefx_pin.scenarios import MAX_BACKLASH, MAX_ROTOR_INERTIA
from tdefx_pin.spec import resolve_spec
from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep

from .test_s32a_bounds import MIXED

_SOFT = ["joint_stiffness=1000"]


@pytest.fixture(scope="module")
def mixed(tmp_path_factory) -> tp.Robot:
    path = tmp_path_factory.mktemp("arm") / "mixed.urdf"
    path.write_text(MIXED)
    return tp.load_robot(path)


@pytest.mark.parametrize(
    ("value", "limit"),
    [(1.000001e6, 1e6), (100000.001, 1e5), (0.1000001, 0.1), (math.pi + 1e-9, math.pi),
     (2e6, 1e6), (1e300, 1e5), (1e6, 1e6)],
)  # fmt: skip
def test_a_value_beside_its_limit_is_shown_with_the_digits_that_differ(value, limit):
    from tdefx_pin.scenarios import shown_beside

    shown = shown_beside(value, limit)
    assert float(shown) == value  # what it was given, not a rounding of it
    assert (shown != f"{limit:g}") == (value != limit)  # never the limit's text unless equal


def _refusal(call) -> str:
    with pytest.raises(TdefxError) as info:
        call()
    return str(info.value)


def test_armature_just_above_its_ceiling_is_not_shown_as_the_ceiling(mixed, tmp_path):
    text = _refusal(lambda: tp.load_robot(mixed.source, armature=[0.1, 1.000001e6]))
    m = re.search(r"armature = (\S+) kg on the prismatic joint slider is above (\S+) kg", text)
    assert m, text
    assert float(m.group(1)) == 1.000001e6 and float(m.group(2)) == MAX_ROTOR_INERTIA["m"]
    assert m.group(1) != m.group(2)


@pytest.mark.parametrize(
    ("sets", "pattern", "value"),
    [([*_SOFT, "motor_inertia=100000.001,0.1"],
      r"'motor_inertia' = (\S+) kg m\^2 on the revolute joint shoulder is above 100000",
      100000.001),
     ([*_SOFT, "motor_inertia=0.1,1.000001e6"],
      r"'motor_inertia' = (\S+) kg on the prismatic joint slider is above 1e\+06", 1.000001e6),
     ([*_SOFT, "motor_inertia=0.1", "backlash=0,0.1000001"],
      r"'backlash' = (\S+) is outside its valid range \[0, 0.1\) m of the prismatic joint "
      r"slider:", 0.1000001),
     ([*_SOFT, "motor_inertia=0.1", f"backlash={math.pi + 1e-9!r},0"],
      r"'backlash' = (\S+) is outside its valid range \[0, 3.14159\) rad of the revolute joint "
      r"shoulder:", math.pi + 1e-9)],
)  # fmt: skip
def test_elastic_limits_name_the_joint_and_keep_the_value(mixed, sets, pattern, value):
    text = _refusal(lambda: resolve_spec(mixed, scenario="nominal", sets=sets))
    m = re.search(pattern, text)
    assert m, text
    assert float(m.group(1)) == value
    assert "joint 1" not in text and "joint 2" not in text


def test_a_soft_joint_without_motor_inertia_is_named(mixed):
    text = _refusal(lambda: resolve_spec(mixed, scenario="nominal",
                                         sets=["joint_stiffness=1000,0"]))  # fmt: skip
    assert "'motor_inertia' is 0 on joint(s) shoulder whose joint_stiffness is > 0" in text


def test_a_sweep_names_the_run_of_an_armature_refusal(mixed):
    spec = SweepSpec(robot=str(mixed.source), controller="tdc", simulation={"duration": 0.01},
                     axes=[parse_axis("armature=[0.1,1],[0.1,1.5e6]")])  # fmt: skip
    text = _refusal(lambda: plan_sweep(spec))
    assert text.startswith("run r0001 (armature=(0.1, 1500000.0)): armature = 1.5e+06 kg on "
                           "the prismatic joint slider"), text  # fmt: skip


def test_a_run_with_nothing_varied_is_named_without_empty_parentheses(mixed):
    spec = SweepSpec(robot=str(mixed.source), controller="tdc", axes=[],
                     simulation={"duration": 0.01}, sets={"armature": "0.1,1.5e6"})  # fmt: skip
    text = _refusal(lambda: plan_sweep(spec))
    assert text.startswith("run r0000: armature = 1.5e+06 kg"), text
    assert "()" not in text


def test_the_bounds_are_unchanged():
    assert MAX_ROTOR_INERTIA == {"rad": 1e5, "m": 1e6}
    assert MAX_BACKLASH == {"rad": math.pi, "m": 0.1}
