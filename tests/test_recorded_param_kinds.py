"""A run records each scenario value in its own kind: counts as integers, a side as its word.

``summary.json``'s ``parameters.scenario`` held ``sensor_delay`` 3.0, ``fault_joint`` 2.0,
``encoder_counts`` 4096.0 and ``measure_side`` 1.0 (for "motor"): the validated floats, though
the docs promise whole numbers and a word, and refuse a fraction.
"""

from __future__ import annotations

import json

import tdefx_pin as tp
from tdefx_pin.scenarios import recorded_params


def test_counts_switches_and_the_side_are_recorded_in_their_kinds(tmp_path) -> None:
    robot = tp.load_robot("two_link", armature=0.0)
    params = {"sensor_delay": 3, "fault_joint": 2, "encoder_counts": 4096,
              "joint_stiffness": 1e4, "motor_inertia": 0.5, "measure_side": "motor"}  # fmt: skip
    res = tp.simulate(robot, tp.TDC(alpha=0.5), "uncertain,fault", duration=0.002,
                      transient=0.0, scenario_params=params)  # fmt: skip
    res.save(tmp_path / "o")
    saved = json.loads((tmp_path / "o" / "summary.json").read_text())
    counted = ("sensor_delay", "fault_joint", "encoder_counts", "tde_delay", "measure_side")
    for scen in (res.summary["parameters"]["scenario"], saved["parameters"]["scenario"]):
        kinds = {k: (scen[k], type(scen[k]).__name__) for k in counted}
        assert kinds == {"sensor_delay": (3, "int"), "fault_joint": (2, "int"),
                         "encoder_counts": (4096, "int"), "tde_delay": (1, "int"),
                         "measure_side": ("motor", "str")}  # fmt: skip
        assert isinstance(scen["tde_aligned"], bool) and isinstance(scen["fault_loss"], float)


def test_recorded_params_keeps_every_other_value_as_it_is() -> None:
    given = {"sensor_delay": 2.0, "measure_side": 0.0, "viscous": (1.5, 1.3), "fault_loss": 1.0,
             "tde_aligned": 1.0, "noise_q": 2e-4}  # fmt: skip
    assert recorded_params(given) == {"sensor_delay": 2, "measure_side": "link",
                                      "viscous": [1.5, 1.3], "fault_loss": 1.0,
                                      "tde_aligned": True, "noise_q": 2e-4}  # fmt: skip
