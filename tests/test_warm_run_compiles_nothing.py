"""A run on a filled kernel cache compiles nothing, on every engine path (outside test s30).

The compile notice says "first run on this machine" when numba compiles. A run of elastic
joints said it on every run, warm or not: Python code of the package (the elastic block's
``pack``) called the inner kernel ``elastic.row``, so every process compiled that kernel's
twin (about 1.3 CPU s; twins are not cached, :mod:`tdefx_pin.engine.inner`). Checked here on
a run whose path takes every optional part of the engine at once (joint friction, elastic
joints, both drive stages, a sensor delay): a second process on the cache the first filled
has no numba compile event at all.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdefx_pin.engine.jit import compiled

from .conftest import ROOT

pytestmark = [
    pytest.mark.skipif(not compiled(), reason="plain Python compiles nothing"),
    pytest.mark.slow,
]  # each compiles the kernels of a path from an empty cache

#: Records in ``compiled`` the kernels numba compiles in the process from here on.
_COMPILES = """
from numba.core import event
compiled = []
class Compiles(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Compiles())
"""

#: Runs the CLI job argv[1] (JSON) into argv[2]; prints the kernels numba compiled and the status.
_RUN = (
    _COMPILES
    + """
import json, sys
from tdefx_pin import cli
assert cli.main([*json.loads(sys.argv[1]), "--quiet", "--out", sys.argv[2]]) == 0
with open(sys.argv[2] + "/summary.json") as f:
    print(json.dumps({"status": json.load(f)["status"], "compiled": compiled}))
"""
)

#: Every optional part of the engine on one path.
_EVERY_PART = [
    "two_link", "--scenario", "friction", "--duration", "0.05",
    "--set", "joint_stiffness=1e4", "--set", "motor_inertia=0.05",
    "--set", "current_bandwidth=300", "--set", "torque_rate_limit=1e5", "--set", "sensor_delay=1",
]  # fmt: skip


def _run(cache: Path, out: Path) -> dict[str, object]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    proc = subprocess.run(
        [sys.executable, "-c", _RUN, json.dumps(_EVERY_PART), str(out)], env=env, cwd=ROOT,
        capture_output=True, text=True, timeout=900, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return dict(json.loads(proc.stdout.splitlines()[-1]))


def test_a_warm_run_of_every_engine_part_compiles_nothing(tmp_path: Path) -> None:
    cold = _run(tmp_path / "cache", tmp_path / "a")
    assert cold["status"] == "ok"
    assert "log_row" in cold["compiled"]  # the first process did compile the path
    warm = _run(tmp_path / "cache", tmp_path / "b")
    assert warm == {"status": "ok", "compiled": []}


#: Steps a two_link Plant with friction and elastic joints by hand; prints what numba compiled.
_STEP = (
    _COMPILES
    + """
import json
import numpy as np
import tdefx_pin as tp
from tdefx_pin.plant import Plant
from tdefx_pin.scenarios import make_scenario
robot = tp.load_robot("two_link")
params = {"joint_stiffness": 3000.0, "motor_inertia": 0.2}
plant = Plant(robot.model, make_scenario("friction", 2, params), substeps=2)
plant.reset(np.zeros(2), np.zeros(2))
for k in range(3):
    plant.step(np.array([3.0, -1.0]), k * 1e-3, 1e-3)
print(json.dumps({"q": plant.q.tolist(), "compiled": compiled}))
"""
)


def test_stepping_a_plant_by_hand_compiles_nothing_on_a_warm_cache(tmp_path: Path) -> None:
    """Plant.step called the inner kernels from Python: their twins, ~4 CPU s per process."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    runs = []
    for _ in range(2):
        proc = subprocess.run([sys.executable, "-c", _STEP], env=env, cwd=ROOT,
                              capture_output=True, text=True, timeout=900, check=False)  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-3000:]
        runs.append(json.loads(proc.stdout.splitlines()[-1]))
    assert runs[0]["compiled"] and runs[1]["compiled"] == []
    assert runs[1]["q"] == runs[0]["q"] and np.all(np.isfinite(runs[0]["q"]))
