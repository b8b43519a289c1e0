"""The engine against the independent oracle loop, for every controller and scenario, in both modes.

``tests/oracle_loop.py`` is a literal numpy transcription of a control step (sensor, drives,
RK4 with pin.integrate, the RNEA truth); the engine must give the same logged rows and the same
metrics on the same prepared run. The plain mode (kernels as Python, ``TDEFX_PIN_FAST=0``) runs
in a subprocess, since the mode is chosen once per process, and must give the compiled mode's
numbers to rounding.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin import simulator
from tdefx_pin.engine.jit import compiled, kernel
from tdefx_pin.laws import ctc as ctc_law
from tdefx_pin.spec import CallLayer, resolve_call

from .oracle_loop import run_oracle

ROOT = Path(__file__).resolve().parents[1]
TWO_LINK = str(ROOT / "robots" / "two_link.urdf")
CONTROLLERS = tuple(tp.CONTROLLERS)  # every registered controller
SCENARIOS = ("nominal", "uncertain", "uncertain,payload,fault,noise,saturation")
#: Short runs that still cross the payload and fault times.
SHORT = {"duration": 0.03, "log_every": 1}
EVENTS = {"payload_time": 0.01, "fault_time": 0.02, "payload_mass": 0.3, "fault_loss": 0.4}


def engine_and_oracle(robot, name, scenario, **settings):
    params = EVENTS if "payload" in scenario else {}
    got = tp.simulate(robot, tp.make_controller(name, robot), scenario, scenario_params=params,
                      **settings)  # fmt: skip
    call = CallLayer(scenario, scenario_params=params, overrides=settings)
    spec = resolve_call(robot, tp.make_controller(name, robot), call)
    run = simulator.prepare_run(spec, robot)
    return got, run_oracle(run)


def assert_same(got, ref, rtol=1e-9):
    logs, steps = ref["logs"], ref["steps"]
    assert got.summary["steps"] == steps
    for key, expected in logs.items():
        actual = np.asarray(got.arrays[key])[:steps]
        scale = max(float(np.max(np.abs(expected))), 1.0)
        np.testing.assert_allclose(actual, expected, rtol=0, atol=rtol * scale, err_msg=key)
    m = got.summary["metrics"]
    for key in ("rms_error", "max_abs_error", "max_abs_torque", "torque_total_variation",
                "tde_rms_error", "tde_condition_max", "rnea_residual_max"):  # fmt: skip
        if m.get(key) is None or None in np.atleast_1d(np.array(m[key], dtype=object)):
            continue  # not defined for this law (no TDE): the summary says null
        np.testing.assert_allclose(m[key], ref["metrics"][key], rtol=1e-7, atol=1e-12, err_msg=key)
    assert_same_forcing_check(got, ref)


def assert_same_forcing_check(got, ref):
    """The engine's forcing-phase check (its max|q̇| row) against the oracle's, both ways."""
    from tdefx_pin.integrity import FORCING_PHASE_LIMIT

    record = got.summary.get("unresolved_forcing")
    if record is not None:
        assert record["phase"] == pytest.approx(ref["forcing_phase"], rel=1e-9)
        assert ref["forcing_phase"] > FORCING_PHASE_LIMIT
    elif got.status == "ok":
        assert ref["forcing_phase"] <= FORCING_PHASE_LIMIT


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_and_scenario_equals_the_oracle_loop(two_link, name, scenario):
    got, ref = engine_and_oracle(two_link, name, scenario, **SHORT)
    assert_same(got, ref)


@pytest.mark.parametrize("name", ["tdefxfsmc", "tdc"])
def test_continuous_joints_equal_the_oracle_loop(name):
    """kinova has continuous joints (nq = 2 per joint): stage configurations on the circle."""
    robot = tp.load_robot("kinova")
    assert robot.model.nq > robot.model.nv
    got, ref = engine_and_oracle(robot, name, "uncertain", duration=0.01, log_every=1)
    assert_same(got, ref)


def test_substeps_and_filtered_exact_acceleration_equal_the_oracle_loop(two_link):
    got, ref = engine_and_oracle(two_link, "tdefxfsmc", "uncertain", substeps=3,
                                 acceleration="exact", **SHORT)  # fmt: skip
    assert_same(got, ref)


def _plain_runs(tmp_path):
    """The engine's runs of the matrix in a plain-Python subprocess: {case: npz path}."""
    script = tmp_path / "plain.py"
    script.write_text(
        "import sys, json, numpy as np, tdefx_pin as tp\n"
        "from tdefx_pin.engine.jit import compiled\n"
        "assert not compiled()\n"
        f"robot = tp.load_robot({TWO_LINK!r})\n"
        f"for name in {CONTROLLERS!r}:\n"
        f"    r = tp.simulate(robot, tp.make_controller(name, robot), {SCENARIOS[2]!r},\n"
        f"                    scenario_params={EVENTS!r}, **{SHORT!r})\n"
        "    np.savez(sys.argv[1] + '/' + name + '.npz', **r.arrays)\n"
        "    json.dump(r.summary['metrics'], open(sys.argv[1] + '/' + name + '.json', 'w'))\n"
    )
    env = {**os.environ, "TDEFX_PIN_FAST": "0", "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, str(script), str(tmp_path)], check=True, env=env,
                   timeout=600)  # fmt: skip


@pytest.mark.skipif(not compiled(), reason="the compiled mode needs numba (tdefx-pin[fast])")
def test_plain_python_gives_the_compiled_numbers(two_link, tmp_path):
    _plain_runs(tmp_path)
    for name in CONTROLLERS:
        got = tp.simulate(two_link, tp.make_controller(name, two_link), SCENARIOS[2],
                          scenario_params=EVENTS, **SHORT)  # fmt: skip
        plain = np.load(tmp_path / f"{name}.npz")
        for key in plain.files:
            expected = plain[key]
            scale = max(float(np.max(np.abs(expected))), 1.0) if expected.size else 1.0
            # the residual is itself rounding (~1e-12 N m): compare it at its own scale
            tol = 1e-10 if key == "rnea_residual" else 1e-12 * scale
            np.testing.assert_allclose(got.arrays[key], expected, rtol=0, atol=tol,
                                       err_msg=f"{name}: {key}")  # fmt: skip
        metrics = json.loads((tmp_path / f"{name}.json").read_text())
        assert metrics["rms_error"] == pytest.approx(got.summary["metrics"]["rms_error"], rel=1e-10)


def test_a_plugin_kernel_that_raises_ends_the_run_as_failed_with_its_rows(two_link):
    """A plugin's own engine kernel raising at step 50 keeps the 50 steps done (log_every 1)."""
    from tdefx_pin.laws import TORQUE, EngineLaw

    calls = []

    def kernel(buf, meas, out):  # plain Python: the engine calls it from its loop
        calls.append(1)
        if len(calls) > 51:  # the warm-up call, then steps 0..49
            raise RuntimeError("boom")
        out[:] = 0.0

    class Raising(tp.Controller):
        name = "raising"

        def reset(self, n_dof, dt, horizon):
            pass

        def compute(self, meas, ref):
            return tp.ControlOutput(u=np.zeros(2))

        def engine_law(self):
            return EngineLaw(kernel, np.array([2.0]), TORQUE, False, False, lambda buf: {})

    res = tp.simulate(two_link, Raising(), "nominal", duration=0.01, log_every=1)
    assert res.status == "failed" and "boom" in res.summary["failure"]["cause"]
    assert len(res.arrays["t"]) == 50


def test_a_python_law_that_stops_giving_psi_hat_logs_nan_not_the_last_value(two_link):
    """A step without an estimate is NaN in the log and left out of the TDE metrics."""
    from tdefx_pin import ControlOutput

    class Sometimes(tp.TDC):
        def compute(self, meas, ref):
            out = super().compute(meas, ref)
            k = round(meas.t / 1e-4)
            return ControlOutput(u=out.u, psi_hat=np.full(2, 7.0) if k < 5 else None)

    res = tp.simulate(two_link, Sometimes(), "nominal", duration=0.001, log_every=1)
    psi_hat = res.arrays["psi_hat"]
    assert np.all(psi_hat[:5] == 7.0) and np.all(np.isnan(psi_hat[5:]))


@kernel
def _ctc_as_plugin(buf, meas, out):
    """ctc's kernel under another name: the engine runs it as a plugin's (a Python call)."""
    ctc_law.law(buf, meas, out)


def test_a_plugin_acceleration_kernel_runs_like_the_built_in_law(two_link):
    """A plugin's acceleration kernel goes through the split step (law from Python, nominal
    RNEA, actuation), the built-in through the hot loop's inline path: the same run."""
    ref = tp.simulate(two_link, tp.make_controller("ctc", robot=two_link), "uncertain",
                      duration=0.02, log_every=1)  # fmt: skip
    plugin = tp.make_controller("ctc", robot=two_link)
    own = plugin.engine_law
    plugin.engine_law = lambda: dataclasses.replace(own(), kernel=_ctc_as_plugin)
    got = tp.simulate(two_link, plugin, "uncertain", duration=0.02, log_every=1)
    assert got.status == ref.status == "ok"
    for key in ("q", "dq", "u", "u_cmd"):
        np.testing.assert_array_equal(got.arrays[key], ref.arrays[key], err_msg=key)
