"""Planning a sweep builds each arm's nominal model once, not once per run.

Before: ``plan_sweep`` checked every run's controller with :func:`check_run`, which built a
model-based law's nominal model from the URDF again for each run (300 parses for a 300-run
``--dry-run`` of ``ctc``). Now one per arm; a run whose own arm differs (varied armature)
still gets its own, and every check still binds a model of its run's arm.
"""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin.simulator as simulator
from tdefx_pin.controllers.model_based import ModelBasedController
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep

from .conftest import TWO_LINK


@pytest.fixture
def built(monkeypatch):
    """Every nominal model built from the URDF, and every model a check binds (in order)."""
    seen: dict[str, list] = {"built": [], "bound": []}
    real_build, real_bind = simulator.build_nominal_model, ModelBasedController.bind_nominal_model

    def build(robot):
        seen["built"].append(robot.model.armature.copy())
        return real_build(robot)

    def bind(self, model):
        seen["bound"].append(model)
        real_bind(self, model)

    monkeypatch.setattr(simulator, "build_nominal_model", build)
    monkeypatch.setattr(ModelBasedController, "bind_nominal_model", bind)
    return seen


def _plan(*axes: str, sets=None):
    return plan_sweep(SweepSpec(str(TWO_LINK), [parse_axis(a) for a in axes], controller="ctc",
                                sets=sets or {}, simulation={"duration": 0.01}))  # fmt: skip


def test_runs_of_one_arm_share_one_nominal_model(built):
    plan = _plan("initial_error_scale=0.5,1,2,3")
    assert len(plan.tasks) == 4
    assert len(built["built"]) == 1  # was 4: the URDF parsed again for every run
    assert len(built["bound"]) == 4
    # each check gets its own copy (a controller may change the model it is given)
    assert len({id(m) for m in built["bound"]}) == 4


def test_a_run_whose_arm_differs_gets_its_own(built):
    _plan("armature=[0.1,0.1],[0.2,0.3]", "initial_error_scale=0.5,2")
    assert sorted(a.tolist() for a in built["built"]) == [[0.1, 0.1], [0.2, 0.3]]
    bound = [m.armature.tolist() for m in built["bound"]]
    assert bound == [[0.1, 0.1], [0.1, 0.1], [0.2, 0.3], [0.2, 0.3]]


def test_the_shared_model_is_the_one_a_run_builds(built):
    _plan("initial_error_scale=0.5,2")
    from tdefx_pin import load_robot
    from tdefx_pin.nominal import build_nominal_model

    fresh = build_nominal_model(load_robot(TWO_LINK))
    for model in built["bound"]:
        assert list(model.names) == list(fresh.names)
        assert np.array_equal(model.armature, fresh.armature)
        assert np.allclose(model.gravity.linear, fresh.gravity.linear)
        for a, b in zip(model.inertias, fresh.inertias, strict=True):
            assert np.array_equal(a.toDynamicParameters(), b.toDynamicParameters())


def test_a_changed_model_does_not_reach_the_next_check(monkeypatch):
    """A controller that changes the model it was given (its business) cannot change the
    model the next run's check binds."""
    masses = []
    real_bind = ModelBasedController.bind_nominal_model

    def bind(self, model):
        masses.append(model.inertias[1].mass)
        model.inertias[1].mass *= 10.0  # a plugin's own edit
        real_bind(self, model)

    monkeypatch.setattr(ModelBasedController, "bind_nominal_model", bind)
    _plan("initial_error_scale=0.5,1,2")
    assert masses == [masses[0]] * 3


def test_a_bad_model_error_is_still_refused_naming_its_run():
    with pytest.raises(ConfigError, match=r"run r0001 \(model_error=-1\.5\)"):
        _plan("model_error=0,-1.5")


# The plant's check of every run (RK4's stability on the start pose and the sampled poses):
# before, the modes of the same sampled poses were computed again for every run (~80 % of a
# 300-run --dry-run). Now once per pose, rates and arm; only the start pose is new per run.


def _eigvals_calls(monkeypatch, *axes: str) -> int:
    calls = [0]
    real = np.linalg.eigvals

    def counted(a):
        calls[0] += 1
        return real(a)

    monkeypatch.setattr(np.linalg, "eigvals", counted)
    _plan(*axes)
    monkeypatch.setattr(np.linalg, "eigvals", real)
    return calls[0]


def test_the_sampled_poses_modes_are_computed_once_per_plan(monkeypatch):
    one = _eigvals_calls(monkeypatch, "initial_error_scale=0.5")
    four = _eigvals_calls(monkeypatch, "initial_error_scale=0.5,1,2,3")
    assert one > 100  # the start pose and the sampled poses
    assert four == one + 3  # was 4 * one: each further run adds only its own start pose


def test_reused_modes_are_the_modes_computed_afresh():
    from tdefx_pin import load_robot
    from tdefx_pin.arm_defaults import sample_poses
    from tdefx_pin.integrity import linear_modes, reused_pose_modes
    from tdefx_pin.references import reference_from_config

    robot = load_robot(TWO_LINK)
    poses = sample_poses(robot, reference_from_config({}, robot.nv), 1.0)
    rates = [(np.array([0.5, 0.2]), np.zeros(2)), (np.array([3.0, 1.0]), np.array([10.0, 0.0]))]
    fresh = [linear_modes(robot.model, poses, d, k) for d, k in rates]
    with reused_pose_modes():
        for _ in range(2):  # the second round is all reused
            again = [linear_modes(robot.model, poses, d, k) for d, k in rates]
            assert all(np.array_equal(a, b) for a, b in zip(again, fresh, strict=True))


def test_a_run_whose_damping_differs_is_still_refused_naming_it():
    """Runs r0000 and r0001 fill the reused modes on the same poses with viscous = 10."""
    with pytest.raises(ConfigError, match=r"run r0002 \(viscous=1000000\.0, "
                       r"initial_error_scale=1\.0\): the plant's damping"):  # fmt: skip
        _plan("viscous=10,1e6", "initial_error_scale=1,2")
