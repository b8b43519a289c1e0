"""The plant owns the truth (F6), stuck friction counted per control step (F2), and a
profile's per-period values when its period is overridden (F7).

F6: the plant integrates its own copy of the model, taken as the run starts, so a controller
(or callback) that holds the Robot and edits ``robot.model`` during the run cannot change the
truth, and ``model_edited_after_load`` names the edits the run actually used.
"""

from __future__ import annotations

import logging
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin.plant import Plant
from tdefx_pin.scenarios import make_scenario

from .conftest import TWO_LINK

DURATION = 0.05  # 500 control steps at the default dt = 1e-4 s


def _editing_law(robot: tp.Robot, at: int, undo: int | None) -> tp.TDEFxFSMC:
    """A TDEFxFSMC that triples gravity and the link masses of ``robot.model`` at step ``at``.

    With ``undo``, it puts the model back at that step; else it leaves the edit in place.
    """

    class Sneaky(tp.TDEFxFSMC):
        name: ClassVar[str] = "sneaky_s31f"

        def reset(self, n_dof: int, dt: float, horizon: int) -> None:
            super().reset(n_dof, dt, horizon)
            self.k, self.saved = 0, None

        def compute(self, meas: Any, ref: Any) -> Any:
            self.k += 1
            m = robot.model
            if self.k == at:
                self.saved = pin.Model(m)
                m.gravity = pin.Motion(3.0 * m.gravity.linear, m.gravity.angular)
                for i in range(1, m.njoints):
                    y = m.inertias[i]
                    m.inertias[i] = pin.Inertia(3.0 * y.mass, y.lever, 3.0 * y.inertia)
                m.damping[:] = 5.0
            if undo is not None and self.k == undo and self.saved is not None:
                m.gravity = self.saved.gravity
                for i in range(1, m.njoints):
                    m.inertias[i] = self.saved.inertias[i]
                m.damping[:] = self.saved.damping
            return super().compute(meas, ref)

    return Sneaky()


@pytest.fixture(scope="module")
def clean() -> tp.SimulationResult:
    return tp.simulate(tp.load_robot(TWO_LINK), tp.TDEFxFSMC(), duration=DURATION)


@pytest.mark.parametrize("undo", [None, 300, 201])
def test_an_edit_of_robot_model_during_the_run_does_not_reach_the_plant(
    clean: tp.SimulationResult, undo: int | None, caplog: pytest.LogCaptureFixture
) -> None:
    robot = tp.load_robot(TWO_LINK)
    with caplog.at_level(logging.WARNING, logger="tdefx_pin"):
        run = tp.simulate(robot, _editing_law(robot, 200, undo), duration=DURATION)
    for key in ("q", "dq", "u", "psi"):  # bit for bit the clean run: the truth never saw it
        assert np.array_equal(run.arrays[key], clean.arrays[key]), key
    timing = ("wall_time_s", "control_steps_per_s")
    assert {k: v for k, v in run.metrics.items() if k not in timing} == {
        k: v for k, v in clean.metrics.items() if k not in timing
    }
    assert run.status == "ok"
    assert "model_edited_after_load" not in run.summary  # the run used the loaded arm
    assert run.summary["parameters"]["robot"] == clean.summary["parameters"]["robot"]
    left = undo is None
    assert ("robot.model was changed during the run" in caplog.text) is left
    assert ("changed after load_robot" in caplog.text) is False
    if left:  # the edit stays in robot.model: the next run uses it, and records it
        later = tp.simulate(robot, tp.TDEFxFSMC(), duration=DURATION)
        assert later.summary["model_edited_after_load"] == ["link inertias", "joint damping"]
        assert not np.array_equal(later.arrays["q"], clean.arrays["q"])


def test_an_edit_before_the_run_is_used_and_recorded(clean: tp.SimulationResult) -> None:
    robot, twin = tp.load_robot(TWO_LINK), tp.load_robot(TWO_LINK)
    for arm in (robot, twin):
        y = arm.model.inertias[2]
        arm.model.inertias[2] = pin.Inertia(2.0 * y.mass, y.lever, 2.0 * y.inertia)
    run = tp.simulate(robot, tp.TDEFxFSMC(), duration=DURATION)
    assert run.summary["model_edited_after_load"] == ["link inertias"]
    assert not np.array_equal(run.arrays["q"], clean.arrays["q"])  # the edit ran...
    again = tp.simulate(twin, tp.TDEFxFSMC(), duration=DURATION)  # ...from the first step:
    assert np.array_equal(run.arrays["q"], again.arrays["q"])  # the same arm, the same run


def test_plant_step_integrates_its_own_copy(two_link: tp.Robot) -> None:
    model = pin.Model(two_link.model)
    ref, plant = (Plant(pin.Model(model), make_scenario("uncertain", 2)) for _ in range(2))
    q0, u = np.array([0.3, -0.2]), np.array([5.0, -1.0])
    ref.reset(q0, np.zeros(2))
    a_ref = ref.step(u, 0.0, 1e-3)
    plant = Plant(model, make_scenario("uncertain", 2))
    plant.reset(q0, np.zeros(2))
    model.gravity = pin.Motion.Zero()  # the caller's model, after the plant was built
    model.damping[:] = 100.0
    assert np.array_equal(plant.step(u, 0.0, 1e-3), a_ref)
    assert np.array_equal(plant.q, ref.q) and np.array_equal(plant.v, ref.v)


def test_runs_of_one_arm_share_a_batch_and_an_edited_arm_does_not() -> None:
    from tdefx_pin.engine.batch import batch_key
    from tdefx_pin.spec import resolve_spec
    from tdefx_pin.sweep.batch import prepare_engine

    robot = tp.load_robot(TWO_LINK)
    spec = resolve_spec(robot, controller="tdefxfsmc", flags={"duration": DURATION})
    (run_a, a), (run_b, b) = prepare_engine(spec, robot), prepare_engine(spec, robot)
    assert run_a.plant.model is not run_b.plant.model  # each plant its own copy
    assert run_a.plant.model is not robot.model
    assert batch_key(a) == batch_key(b)  # the same arm: one batch
    robot.model.damping[:] = 1.0
    _, c = prepare_engine(spec, robot)
    assert batch_key(c) != batch_key(a)


# F2: friction_stuck_joint_steps counts joint·control-steps, whatever the RK4 substeps.


def _held_at_step_starts(arrays: dict[str, Any]) -> int:
    """Joint-steps held at rest at a control step's start, counted from the log (every step).

    A row is a control step's start; a joint is held there when it is at rest (q̇ = 0
    exactly) and stays so (its stage-1 acceleration is exactly 0): a joint at rest that breaks
    away has q̈ ≠ 0.
    """
    return int(np.sum((arrays["dq"] == 0.0) & (arrays["ddq"] == 0.0)))


@pytest.fixture(scope="module")
def stuck_runs() -> dict[int, tp.SimulationResult]:
    """The tester's case: a stop, three breakaways, 19 joint-steps stuck."""
    robot = tp.load_robot(TWO_LINK)
    return {
        s: tp.simulate(robot, tp.TDEFxFSMC(), "uncertain,friction", substeps=s, duration=1.0,
                       scenario_params={"coulomb": 50.0, "stribeck": 30.0}, log_every=1)
        for s in (1, 2, 4)
    }  # fmt: skip


def test_stuck_joint_steps_do_not_depend_on_the_substeps(stuck_runs) -> None:
    keys = ("friction_stops", "friction_breakaways", "friction_stuck_joint_steps")
    counts = {s: [r.metrics[k] for k in keys] for s, r in stuck_runs.items()}
    assert counts[1][2] > 0 and counts[1][0] > 0  # the case sticks and slips
    assert counts[2] == counts[1] and counts[4] == counts[1], counts
    for s, run in stuck_runs.items():  # one row per control step: the count is the log's
        assert len(run.arrays["t"]) == run.summary["steps"]
        assert run.metrics["friction_stuck_joint_steps"] == _held_at_step_starts(run.arrays), s


_PLANT_STUCK = """
import json, numpy as np, tdefx_pin as tp
from tdefx_pin.plant import Plant
from tdefx_pin.scenarios import make_scenario
from tdefx_pin.engine import friction as fr
from tdefx_pin.engine.jit import compiled
robot = tp.load_robot("two_link", gravity=0.0)
sc = make_scenario("friction", 2, {"coulomb": [20.0, 8.0], "stribeck": [5.0, 2.0],
                                   "viscous_friction": 0.0})
out = {"compiled": compiled()}
for sub in (1, 2, 4):
    plant = Plant(robot.model, sc, sub)
    plant.reset(np.array([0.4, -0.3]), np.array([0.6, -0.8]))
    count = 0
    for k in range(150):  # both joints slide, stop, then stay held under a small torque
        v0 = plant.v.copy()
        a = plant.step(np.array([2.0, -1.0]), k * 1e-3, 1e-3)
        count += int(np.sum((v0 == 0.0) & (a == 0.0)))
    fb = plant.friction_state()
    out[sub] = [int(fb[fr.STUCK_STEPS]), count, int(fb[fr.STOPS])]
print(json.dumps(out))
"""


def test_plant_step_counts_stuck_control_steps_compiled_and_plain() -> None:
    import json
    import os
    import subprocess
    import sys

    from .conftest import ROOT

    for flag in ("0", "1"):
        env = {**os.environ, "TDEFX_PIN_FAST": flag, "PYTHONPATH": str(ROOT)}
        proc = subprocess.run([sys.executable, "-c", _PLANT_STUCK], env=env, text=True,
                              capture_output=True, timeout=600, check=True)  # fmt: skip
        out = json.loads(proc.stdout.strip().splitlines()[-1])
        assert out["compiled"] is (flag == "1")
        stuck, count, stops = out["1"]
        assert stops == 2 and stuck > 0  # both joints stopped and were held
        assert stuck == count  # the steps whose start held the joint, counted outside
        assert out["2"] == out["1"] and out["4"] == out["1"], out


# F7: a profile's latency is a duration of the arm's loop, kept when dt is overridden.


@pytest.fixture(scope="module")
def panda() -> tp.Robot:
    return tp.load_robot("panda")


def _delay_entry(spec: Any) -> dict[str, Any]:
    return dict(spec.profile["values"]["scenario.sensor_delay"])


def test_a_profile_latency_keeps_its_duration_at_another_dt(panda: tp.Robot) -> None:
    from tdefx_pin.profiles import load_profile
    from tdefx_pin.report import profile_line
    from tdefx_pin.spec import resolve_spec

    prof = load_profile("real", "panda")
    profile_dt = prof.sections["simulation"]["dt"]
    latency = prof.sections["scenario"]["sensor_delay"] * profile_dt  # 1 ms: libfranka's cycle
    at_own = resolve_spec(panda, profile="real")
    assert at_own.scenario_params["sensor_delay"] == 1
    assert "converted" not in _delay_entry(at_own) and "overridden" not in _delay_entry(at_own)
    for dt in (1e-4, 5e-4, 2.5e-4):
        spec = resolve_spec(panda, profile="real", flags={"dt": dt, "duration": 0.05})
        periods = spec.scenario_params["sensor_delay"]
        assert periods * dt == pytest.approx(latency, rel=1e-9)  # the same 1 ms latency
        entry = _delay_entry(spec)
        assert entry["value"] == 1 and entry["used"] == periods  # the source's value, and what ran
        assert "overridden" not in entry and f"{periods:g} periods" in entry["converted"]
        line = profile_line({"spec": spec.to_dict()})
        assert line is not None
        assert f"duration kept: scenario.sensor_delay (ran {periods:g})" in line
        assert "overridden by a later layer, not used: simulation.dt" in line
    # current_bandwidth is a rate in Hz (the lag is integrated exactly): not converted
    fast = resolve_spec(panda, profile="real", flags={"dt": 1e-4, "duration": 0.05})
    assert fast.scenario_params["current_bandwidth"] == at_own.scenario_params["current_bandwidth"]


def test_a_latency_given_by_a_later_layer_is_taken_as_given(panda: tp.Robot) -> None:
    from tdefx_pin.spec import resolve_spec

    spec = resolve_spec(panda, profile="real", flags={"dt": 1e-4, "duration": 0.05},
                        sets=["sensor_delay=3"])  # fmt: skip
    assert spec.scenario_params["sensor_delay"] == 3
    entry = _delay_entry(spec)
    assert entry["overridden"] is True and entry["used"] == 3 and "converted" not in entry


def test_periods_at_rounds_to_the_nearest_period_and_keeps_a_latency() -> None:
    from tdefx_pin.profiles import periods_at

    assert periods_at(1, 1e-3, 1e-3) == 1
    assert periods_at(1, 1e-3, 1e-4) == 10
    assert periods_at(2, 2e-3, 3e-3) == 1  # 4 ms at 3 ms: 1.33 -> 1
    assert periods_at(1, 1e-3, 4e-3) == 1  # shorter than a period: still one, not none
    assert periods_at(0, 1e-3, 1e-4) == 0  # no latency stays none
    assert periods_at(3, 1e-3, 2e-3) == 2  # 1.5 periods: halves up
