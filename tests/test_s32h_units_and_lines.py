"""A Stribeck cause in the joint's own unit, and the elastic stage's errors on one line."""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin import integrity
from tdefx_pin.engine.drive import elastic
from tdefx_pin.plant import Plant

from .mixed_arm import mixed_urdf


@pytest.mark.parametrize(("sharp", "unit", "other"), [(1, "N·s/m", "N·m·s/rad"),
                                                      (0, "N·m·s/rad", "N·s/m")])  # fmt: skip
def test_stribeck_cause_says_the_slopes_unit_of_its_joint(tmp_path, sharp, unit, other):
    path = tmp_path / "mixed.urdf"
    path.write_text(mixed_urdf())
    robot = tp.load_robot(str(path))  # joint 1 revolute, joint 2 prismatic
    f_s, v_s = [0.0, 0.0], [0.1, 0.1]
    f_s[sharp], v_s[sharp] = 3.0, 1e-4
    scenario = tp.make_scenario("friction", 2, {"stribeck": f_s, "stribeck_velocity": v_s})
    found = integrity.check_stability(Plant(robot.model, scenario, 1), 1e-4,
                                      [np.zeros(robot.model.nq)])  # fmt: skip
    assert found is not None and found.stribeck_joint == sharp + 1
    cause = integrity.unresolved_cause(found, 1, 1e-4)
    assert f"{found.stribeck_slope:.4g} {unit}" in cause and other not in cause


@pytest.mark.parametrize("bad", ["stiffness", "inertia", "backlash"])
def test_elastic_errors_are_one_line_for_many_joints(bad):
    n = 9
    k, b, bl = np.full(n, 1e4), np.full(n, 0.1), np.full(n, 0.01)
    if bad == "stiffness":
        k[4] = -1.0
    elif bad == "inertia":
        b[4] = 0.0
    else:
        bl[4] = 4.0
    with pytest.raises(tp.TdefxError) as info:
        elastic.pack(k, b, bl, False, np.zeros(n), np.zeros(n), np.zeros(n))
    text = str(info.value)
    assert "\n" not in text
    assert ("-1.0" if bad == "stiffness" else "0.0" if bad == "inertia" else "4.0") in text
