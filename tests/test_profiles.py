"""The shipped real-arm profiles: sourced, declared, layered under every other setting, recorded."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tdefx_pin.arm_defaults import check_alpha
from tdefx_pin.cli import main
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.profiles import list_profiles, load_profile
from tdefx_pin.robot import ROBOT_PARAMS
from tdefx_pin.scenarios import SCENARIO_PARAMS, SCENARIOS
from tdefx_pin.settings import SimulationSettings
from tdefx_pin.spec import RunSpec, load_run_robot, load_spec_robot, resolve_spec

DECLARED = {
    "robot": {p.name: p for p in ROBOT_PARAMS},
    "scenario": {p.name: p for p in SCENARIO_PARAMS},
    "simulation": dict.fromkeys(SimulationSettings.__dataclass_fields__),
}


@pytest.fixture(scope="module")
def panda():
    return load_run_robot("panda")


def test_every_shipped_value_is_declared_sourced_and_valid():
    profiles = list_profiles()
    assert {p.robot for p in profiles} >= {"kinova", "panda", "ur5", "xarm7"}
    for p in profiles:
        assert p.name and p.description and set(p.components) <= set(SCENARIOS)
        for section, table in p.sections.items():
            for key, value in table.items():
                assert key in DECLARED[section], (p.robot, section, key)
                source = p.sources[f"{section}.{key}"]
                assert len(source) > 20, (p.robot, key, source)  # says where, or why assumed
                spec = DECLARED[section][key]
                if spec is not None:
                    spec.validate(value, "profile")  # in range


@pytest.mark.parametrize("arm", ["kinova", "panda", "ur5", "xarm7"])
def test_each_profile_resolves_on_its_arm_and_is_recorded(arm):
    robot = load_run_robot(arm)
    spec = resolve_spec(robot, profile="real", sets={"duration": 0.1})
    prof = load_profile("real", arm)
    record = spec.to_dict()["profile"]
    assert record["name"] == "real" and record["robot"] == arm
    for key, entry in record["values"].items():
        section, name = key.split(".")
        assert entry["source"] == prof.sources[key]
        if section == "scenario":
            got = spec.scenario_params.get(name)
            if got is not None:  # a parameter of a component the run has
                np.testing.assert_allclose(np.asarray(got, float),
                                           np.asarray(entry["value"], float))  # fmt: skip
        elif section == "simulation":
            assert getattr(spec.simulation, name) == entry["value"]
        else:
            arm_model = load_spec_robot(spec)
            want = np.broadcast_to(np.asarray(entry["value"], float), (robot.nv,))
            np.testing.assert_allclose(arm_model.model.armature, want)
    for component in prof.components:
        assert component in spec.scenario.split(",")
    assert RunSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec


def test_set_and_config_override_the_profile(panda):
    spec = resolve_spec(panda, profile="real", sets={"current_bandwidth": 250.0, "dt": 1e-4,
                                                    "armature": 0.3})  # fmt: skip
    assert spec.scenario_params["current_bandwidth"] == 250.0
    assert spec.simulation.dt == 1e-4
    assert set(spec.robot.armature[:7]) == {0.3}
    cfg = resolve_spec(panda, profile="real", config={"scenario": {"torque_rate_limit": 10.0}})
    assert cfg.scenario_params["torque_rate_limit"] == 10.0
    assert cfg.scenario_params["current_bandwidth"] == 77.596  # the profile's, not overridden


def test_no_profile_records_none(panda):
    assert "profile" not in resolve_spec(panda).to_dict()


@pytest.mark.parametrize(("name", "arm", "needle"), [
    ("real", "two_link", "profile 'real' is for kinova, panda, ur5, xarm7, not 'two_link'"),
    ("panda_real", "ur5", "profile 'panda_real' is for panda, not 'ur5'"),
    ("ideal", "panda", "unknown profile 'ideal'. Valid choices:"),
])  # fmt: skip
def test_unknown_or_foreign_profiles_are_refused(name, arm, needle):
    with pytest.raises(ConfigError, match=needle.replace("(", r"\(")):
        load_profile(name, arm)


def test_the_profiled_pandas_margin_is_ten_times_the_bare_urdfs(panda):
    """Reflected rotor inertia conditions M(q): the proposal's ρ margin grows ≥ 10×."""
    margins = {}
    for prof in (None, "real"):
        spec = resolve_spec(panda, profile=prof)
        arm = load_spec_robot(spec)
        stab = check_alpha(arm, np.asarray(spec.controller_params["alpha"]),
                           list(spec.model_sample.poses))  # fmt: skip
        margins[prof] = stab.margin
    assert 0 < margins[None] and margins["real"] >= 10 * margins[None], margins


def test_list_profiles_prints_one_line_each(capsys):
    assert main(["--list-profiles"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(list_profiles())
    assert any(line.startswith("panda --profile real: ") for line in lines)


def test_a_sweep_plan_layers_the_profile_in_every_run():
    from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep

    spec = SweepSpec(robot="panda", axes=[parse_axis("torque_rate_limit=0,1000")],
                     simulation={"duration": 0.1}, profile="real")  # fmt: skip
    plan = plan_sweep(spec)
    for task, level in zip(plan.tasks, (0.0, 1000.0), strict=True):
        assert task.spec["profile"]["name"] == "real"
        assert task.spec["simulation"]["dt"] == 1e-3  # the profile's
        assert task.spec["scenario"]["params"]["torque_rate_limit"] == level  # --vary wins
    assert plan.identity()["profile"] == "real"
    bare = plan_sweep(SweepSpec(robot="panda", simulation={"duration": 0.1}))
    assert "profile" not in bare.identity()  # sweeps made before profiles resume as before
