"""model_key of a model with mimic joints is the key of the plant's copy (outside review 32).

A ``JointModelMimic`` carries the index of its primary joint's model as the loader built it;
``pin.Model(model)`` (the plant's copy) renumbers it, so the serialisations differed and the
loaded arm and its plant had two keys for one arm (Pinocchio itself calls them equal).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin.mimic import forward_dynamics, has_mimic
from tdefx_pin.model_digest import model_key
from tdefx_pin.plant import Plant
from tdefx_pin.scenarios import make_scenario

from .test_mimic import three_link, write


@pytest.fixture(scope="module")
def baxter():
    robot = tp.load_robot("baxter")
    assert has_mimic(robot.model)  # its gripper fingers mimic each other
    return robot


def _generated(tmp_path):
    robot = tp.load_robot(write(tmp_path, three_link()))
    assert has_mimic(robot.model)
    return robot


@pytest.mark.parametrize("which", ["baxter", "generated"])
def test_a_mimic_arm_and_its_plants_copy_have_one_key(which, baxter, tmp_path):
    robot = baxter if which == "baxter" else _generated(tmp_path)
    model = robot.model
    copy = pin.Model(model)
    assert copy == model  # Pinocchio's own equality: the same model
    plant = Plant(model, make_scenario("nominal", model.nv))
    assert model_key(model) == model_key(copy) == plant.model_key
    # ... and the same arm: equal dynamics
    rng = np.random.default_rng(5)
    q, v, u = pin.randomConfiguration(model), rng.normal(size=model.nv), rng.normal(size=model.nv)
    aba, _ = forward_dynamics(model)
    mine = aba(model, model.createData(), q, v, u)
    np.testing.assert_array_equal(mine, plant.aba(plant.model, plant.model.createData(), q, v, u))


@pytest.mark.parametrize("edit", ["mass", "damping", "effort"])
def test_an_edited_mimic_arm_still_has_another_key(edit, baxter):
    model = pin.Model(baxter.model)
    before = model_key(baxter.model)
    if edit == "mass":
        inertia = model.inertias[3]
        inertia.mass = inertia.mass * 1.01
        model.inertias[3] = inertia
    elif edit == "damping":
        model.damping[0] += 0.1
    else:
        model.effortLimit[1] *= 2.0
    assert model_key(model) != before
    assert model_key(pin.Model(model)) == model_key(model)


def test_an_edited_mimic_ratio_has_another_key(tmp_path):
    one = _generated(tmp_path)
    (tmp_path / "b").mkdir()
    other = tp.load_robot(write(tmp_path / "b", three_link(multiplier=-1.6)))
    assert model_key(one.model) != model_key(other.model)
