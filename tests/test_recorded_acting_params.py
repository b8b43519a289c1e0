"""``summary.json``'s ``parameters.scenario`` records the values that acted, no others.

An outside tester's finding: a ``nominal`` run recorded the paper's f̃/d̃ coefficients, a
payload mass, a noise level and friction torques, none of which acted (its q_meas was q, its
friction torque zero, its energy balance closed on ∫q̇·u alone), though the docs say the run
"records the values used" and "what acted". The record follows the scenario's parts: checked
here against the plant's own logged terms, an independent witness of what acted.
"""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.scenarios import SENSOR_PARAMS

F_D = {"viscous", "position_amp", "position_freq", "disturbance_amp"}
FRICTION = {"coulomb", "stribeck", "viscous_friction", "stribeck_velocity"}
EXTRAS = {"payload_mass", "payload_time", "noise_q", "noise_dq", "fault_joint", "fault_loss",
          "fault_time", "torque_limit"}  # fmt: skip


@pytest.fixture(scope="module")
def robot() -> tp.Robot:
    return tp.load_robot("two_link")


def _recorded(robot: tp.Robot, scenario: str) -> tuple[dict, tp.SimulationResult]:
    res = tp.simulate(robot, tp.TDEFxFSMC(), scenario, duration=0.05, log_every=1,
                      transient=0.0)  # fmt: skip
    return res.summary["parameters"]["scenario"], res


@pytest.mark.parametrize(
    ("scenario", "present", "absent"),
    [
        ("nominal", set(), F_D | FRICTION | EXTRAS),
        ("friction", FRICTION, F_D | EXTRAS),
        ("uncertain", F_D, FRICTION | EXTRAS),
        ("uncertain,noise,friction", F_D | FRICTION | {"noise_q", "noise_dq"},
         EXTRAS - {"noise_q", "noise_dq"}),
    ],
)  # fmt: skip
def test_the_record_holds_the_parts_of_the_scenario(robot, scenario, present, absent) -> None:
    params, _ = _recorded(robot, scenario)
    assert present <= set(params), sorted(present - set(params))
    assert not absent & set(params), sorted(absent & set(params))
    assert {p.name for p in SENSOR_PARAMS} <= set(params)  # sensing acts in every scenario


def test_what_the_record_leaves_out_did_not_act(robot) -> None:
    """Nominal: no f̃/d̃ (RNEA(q, q̇, q̈) is u), no friction, no noise (q_meas is q)."""
    _, res = _recorded(robot, "nominal")
    a = res.arrays
    np.testing.assert_array_equal(a["q_meas"], a["q"])
    assert res.summary["metrics"]["rnea_residual"] < 1e-9
    assert not np.any(a.get("tau_friction", np.zeros(1)))
