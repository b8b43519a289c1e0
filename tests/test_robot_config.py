"""The Robot carries no configuration; a run builds its reference, poses and ᾱ proposal once.

Issue 12 item 1. The sidecar's run settings are read by :mod:`tdefx_pin.spec` alone; the
sampled poses of the TDE model check (``arm_defaults.sample_poses``) serve the ᾱ proposal and
the stability check of the same run, counted here by wrapping the functions that build them.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin import arm_defaults, references
from tdefx_pin.cli import main as sim_main
from tdefx_pin.packaged import packaged_robot
from tdefx_pin.spec import RunSpec, resolve_spec, robot_sidecar, run_spec
from tdefx_pin.sweep.cli import main as sweep_main
from tdefx_pin.toml_files import read_toml

from .conftest import TWO_LINK

#: A packaged arm whose sidecar gives no ᾱ: every TDE law gets a proposed one.
NO_ALPHA = "planar_3link"


@pytest.fixture
def built(monkeypatch):
    """Counts of the calls that build a reference or sample poses, by function name."""
    seen: Counter[str] = Counter()

    def count(module, name):
        real = getattr(module, name)

        def wrapper(*args, **kwargs):
            seen[name] += 1
            return real(*args, **kwargs)

        # every module that imported the function by name, not only its own
        for other in [m for k, m in sys.modules.items() if k.startswith("tdefx_pin")]:
            if getattr(other, name, None) is real:
                monkeypatch.setattr(other, name, wrapper)

    for name in ("sample_poses", "propose_alpha", "robot_motion"):
        count(arm_defaults, name)
    count(references, "reference_from_config")  # a reference rebuilt from its table
    return seen


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


# -- the Robot and the sidecar ------------------------------------------------------------------


def test_the_robot_holds_the_arm_and_its_files_not_run_settings(two_link):
    fields = {f.name for f in dataclasses.fields(tp.Robot)}
    assert fields == {"name", "source", "urdf_path", "model", "sidecar", "q_home", "locked",
                      "full_model", "loaded_fingerprint", "sidecar_contents"}  # fmt: skip
    assert two_link.sidecar == TWO_LINK.with_suffix(".toml").resolve()
    sections = read_toml(two_link.sidecar)
    sections.pop("robot")
    assert robot_sidecar(two_link) == sections  # every run setting, read by spec.py
    assert tp.load_robot("ur5").sidecar is None and robot_sidecar(tp.load_robot("ur5")) == {}


def test_the_sidecar_sections_are_a_fresh_copy(two_link):
    robot_sidecar(two_link)["initial"]["q"][0] = 99.0
    assert robot_sidecar(two_link)["initial"]["q"] == [2.1, 0.3]


def test_sidecar_lists_follow_the_locked_joints(tmp_path):
    urdf = tmp_path / "arm.urdf"
    shutil.copy(packaged_robot(NO_ALPHA), urdf)
    urdf.with_suffix(".toml").write_text(
        "[robot]\narmature = [0.05, 0.06, 0.07]\n"
        "[initial]\nq = [0.1, 0.2, 0.3]\n[controller]\nalpha = [1.0, 2.0, 3.0]\n"
    )
    robot = tp.load_robot(urdf, lock=["joint2"])
    assert robot.model.armature.tolist() == [0.05, 0.07]  # [robot]: applied before locking
    sidecar = robot_sidecar(robot)
    assert sidecar["initial"]["q"] == [0.1, 0.3] and sidecar["controller"]["alpha"] == [1.0, 3.0]
    res = tp.simulate(robot, tp.make_controller("tdefxfsmc", robot=robot), duration=1e-3)
    assert res.summary["parameters"]["initial"]["q"] == pytest.approx([0.1, 0.3])
    assert res.summary["parameters"]["controller"]["alpha"] == [1.0, 3.0]


def test_simulate_without_a_spec_runs_what_the_spec_resolves(two_link):
    """The API's defaults are the package's under the sidecar, as resolve_spec layers them."""
    api = tp.simulate(two_link, tp.make_controller("tdefxfsmc", robot=two_link), duration=0.02)
    spec = run_spec(resolve_spec(two_link, flags={"duration": 0.02}), two_link)
    assert api.arrays.keys() == spec.arrays.keys()
    for key in api.arrays:
        np.testing.assert_array_equal(api.arrays[key], spec.arrays[key], err_msg=key)
    for key in ("controller", "simulation", "initial", "reference", "robot"):
        assert api.summary["parameters"][key] == spec.summary["parameters"][key], key
    assert api.summary["tde_stability"] == spec.summary["tde_stability"]


# -- the reference, the poses and the ᾱ proposal: built once per run ----------------------------


def test_a_tdefx_sim_run_builds_its_reference_and_poses_once(built, tmp_path):
    out = tmp_path / "o"
    assert sim_main([NO_ALPHA, "--duration", "0.02", "--quiet", "--out", str(out)]) == 0
    assert _summary(out)["tde_stability"]["alpha_source"] == "proposed"
    assert built["sample_poses"] == 1  # the proposal and the stability check share them
    assert built["propose_alpha"] == 1
    assert built["robot_motion"] == 1 and built["reference_from_config"] == 0


def test_a_comparison_samples_the_poses_once_for_all_its_runs(built, tmp_path):
    out = tmp_path / "o"
    argv = [NO_ALPHA, "--controllers", "tdefxfsmc,tdc,tde-nftsmc", "--duration", "0.02",
            "--quiet", "--out", str(out)]  # fmt: skip
    assert sim_main(argv) == 0
    sources = [_summary(out / n)["tde_stability"]["alpha_source"] for n in ("tdc", "tdefxfsmc")]
    assert sources == ["proposed", "proposed"]
    assert built["sample_poses"] == 1 and built["propose_alpha"] == 1
    assert built["robot_motion"] == 3 and built["reference_from_config"] == 0  # one per run


def test_a_simulate_call_samples_once():
    robot = tp.load_robot(NO_ALPHA)
    ctrl = tp.make_controller("tdc", alpha=0.05)
    counted = Counter()
    real = arm_defaults.sample_poses

    def wrapper(*args, **kwargs):
        counted["sample_poses"] += 1
        return real(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        for module in [m for k, m in sys.modules.items() if k.startswith("tdefx_pin")]:
            if getattr(module, "sample_poses", None) is real:
                mp.setattr(module, "sample_poses", wrapper)
        res = tp.simulate(robot, ctrl, duration=0.01)
    assert counted["sample_poses"] == 1 and res.summary["tde_stability"]["poses"] == 128


def test_a_spec_read_back_builds_its_reference_and_poses_once_with_the_same_run(built):
    robot = tp.load_robot(NO_ALPHA)
    spec = resolve_spec(robot, flags={"duration": 0.02})
    carried = run_spec(spec, robot)
    assert built["sample_poses"] == 1 and built["reference_from_config"] == 0
    built.clear()
    again = RunSpec.from_dict(json.loads(json.dumps(spec.to_dict())))
    assert again.model_sample is None and again == spec
    fresh = run_spec(again, robot)
    assert built["sample_poses"] == 1 and built["reference_from_config"] == 1
    assert built["robot_motion"] == 0 and built["propose_alpha"] == 0  # ᾱ is in the spec
    assert fresh.summary["tde_stability"] == carried.summary["tde_stability"]
    for key in carried.arrays:
        np.testing.assert_array_equal(carried.arrays[key], fresh.arrays[key], err_msg=key)


def test_carried_poses_of_another_duration_are_not_used(built):
    robot = tp.load_robot(NO_ALPHA)
    spec = resolve_spec(robot, controller="tdc", sets={"alpha": "0.05"}, flags={"duration": 10})
    short = dataclasses.replace(spec, simulation=spec.simulation.updated(duration=0.01))
    built.clear()
    res = run_spec(short, robot)
    assert built["sample_poses"] == 1  # the carried ones span 10 s: sampled again for 0.01 s
    ref = references.reference_from_config(short.to_dict()["reference"], robot.nv)
    poses = arm_defaults.sample_poses(robot, ref, 0.01)
    check = arm_defaults.check_alpha(robot, np.full(robot.nv, 0.05), poses)
    assert res.summary["tde_stability"]["sampled_condition_max"] == check.condition_max


def test_a_sweep_samples_once_per_run_and_once_to_plan(built, tmp_path):
    argv = [NO_ALPHA, "--duration", "0.01", "--vary", "initial_error_scale=1,2",
            "--backend", "serial", "--out", str(tmp_path / "sw"), "--quiet"]  # fmt: skip
    assert sweep_main(argv) == 0
    assert built["sample_poses"] == 1 + 2 and built["propose_alpha"] == 1


# -- sweeps of plugin controllers -----------------------------------------------------------------


PLUGIN = """
import numpy as np
import tdefx_pin as tp
from tdefx_pin.parameters import ParamSpec


class PD(tp.Controller):
    name = "pd"
    PARAMS = (ParamSpec("kp", 100.0, 0.0, None), ParamSpec("kd", 20.0, 0.0, None))

    def reset(self, n_dof, dt, horizon):
        pass

    def compute(self, meas, ref):
        return tp.ControlOutput(u=-self.params["kp"] * meas.error - self.params["kd"] * meas.derror)
"""


@pytest.mark.parametrize("backend", ["process", "dask"])
def test_a_sweep_runs_a_plugin_named_as_module_or_relative_file(backend, tmp_path, monkeypatch):
    """Workers import the plugin themselves: by module name, and by the file's absolute path."""
    if backend == "dask":
        pytest.importorskip("dask.distributed")
    (tmp_path / "tdefx_pd_plugin.py").write_text(PLUGIN)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    for plugin in ("tdefx_pd_plugin:PD", "tdefx_pd_plugin.py:PD"):
        out = tmp_path / plugin.replace(":", "_")
        argv = [str(TWO_LINK), "--controller", plugin, "--duration", "0.01", "--vary",
                "kp=100,200", "--backend", backend, "--workers", "2", "--out", str(out),
                "--quiet"]  # fmt: skip
        assert sweep_main(argv) == 0
        summaries = [_summary(r) for r in sorted((out / "runs").iterdir())]
        assert [s["status"] for s in summaries] == ["ok", "ok"]
        assert [s["parameters"]["controller"]["kp"] for s in summaries] == [100.0, 200.0]
        errors = [s["metrics"]["rms_error"] for s in summaries]
        assert errors[0] != errors[1]  # each run ran its own gain
