"""A run compiles only the parts of the engine it uses (issue 22 item 6, the first run's cost).

The loop's entry kernels are compiled per run path (:func:`tdefx_pin.engine.loop.path_entries`):
a run without joint friction, elastic joints or drive stages never types nor compiles their
kernels, and only the run's own law is compiled. Observed in fresh processes on an empty
``NUMBA_CACHE_DIR`` through numba's ``numba:compile`` events; a second process on the filled
cache compiles nothing. Each specialisation gives the arrays of the general path bit for bit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.engine import loop
from tdefx_pin.engine.jit import WITH, WITHOUT, compiled, path_of
from tdefx_pin.laws import LAWS

from .compile_listener import COMPILE_LISTENER
from .conftest import ROOT

pytestmark = pytest.mark.skipif(not compiled(), reason="needs the compiled engine (numba)")

#: Runs the CLI jobs given as JSON argument lists; prints the qualified names numba compiled.
_COMPILED = (
    COMPILE_LISTENER
    + """
from tdefx_pin import cli
out = []
with event.install_listener("numba:compile", Seen()):
    for job in json.loads(sys.argv[1]):
        names.clear()
        assert cli.main([*job, "--quiet", "--out", tempfile.mkdtemp() + "/run"]) == 0
        out.append(sorted(set(names)))
print(json.dumps(out))
"""
)

_FRICTION = "tdefx_pin.engine.friction."
_DRIVES = "tdefx_pin.engine.drive."  # the stages and the elastic joints
_OTHER_LAWS = tuple(f"tdefx_pin.laws.{name}.law" for name in LAWS if name != "tdefxfsmc")


def _compiled_names(cache: Path, *jobs: list[str]) -> list[list[str]]:
    """The kernels numba compiled for each job, run one after another in one fresh process."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "TDEFX_PIN_FAST": "1"}
    args = [sys.executable, "-c", _COMPILED, json.dumps(list(jobs))]
    proc = subprocess.run(args, env=env, capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_run_compiles_only_its_path_and_a_second_process_nothing(tmp_path):
    main = ["two_link", "--duration", "0.01"]
    friction = [*main, "--scenario", "friction"]
    first, then = _compiled_names(tmp_path / "cache", main, friction)
    assert "tdefx_pin.laws.tdefxfsmc.law" in first  # the run's own law, and only it
    unused = [n for n in first if n.startswith((_FRICTION, _DRIVES, *_OTHER_LAWS))]
    assert unused == [], f"the main job compiled kernels of parts it does not use: {unused}"
    assert "tdefx_pin.engine.loop.switch_law" not in first  # the law by its literal number
    # no library of numba's own builtins (max, min: engine/scalar.py), and the run's end is
    # its step kernel's commit, not an entry kernel of its own
    assert [n for n in first if n.startswith("numba.") and ("ol_max" in n or "ol_min" in n)] == []
    assert [n for n in first if "commit" in n] == ["tdefx_pin.engine.rk4.commit"]
    # the friction run adds the friction kernels, and nothing of the main job again
    assert any(n.startswith(_FRICTION) for n in then)
    assert "tdefx_pin.laws.tdefxfsmc.law" not in then
    # a new process on the same cache loads every kernel: no compile at all
    again = _compiled_names(tmp_path / "cache", main, friction)
    assert again == [[], []]


def test_a_drive_chain_run_compiles_its_stages_and_another_law_only_that_law(tmp_path):
    drives = ["two_link", "--duration", "0.01", "--set", "torque_rate_limit=500,500",
              "--set", "current_bandwidth=300,300", "--controller", "tdc"]  # fmt: skip
    (names,) = _compiled_names(tmp_path / "cache", drives)
    assert "tdefx_pin.engine.drive.rate_limit.step" in names
    assert "tdefx_pin.engine.drive.current_loop.step" in names
    assert "tdefx_pin.laws.tdc.law" in names
    assert "tdefx_pin.laws.tdefxfsmc.law" not in names
    assert not any(n.startswith(_FRICTION) for n in names)


def test_path_arguments():
    assert path_of(True) is WITH and path_of(False) is WITHOUT is None
    w = np.zeros(64)
    assert loop.RunPath.of(w, 3) == loop.RunPath(3, False, False, False)


_ELASTIC_AND_STAGES = {
    "joint_stiffness": [200.0, 200.0],
    "motor_inertia": [0.01, 0.01],
    "backlash": [0.001, 0.0],
    "torque_rate_limit": [5000.0, 5000.0],
    "current_bandwidth": [500.0, 0.0],
}
_SCENARIOS = {
    "rigid": {},
    "friction": {"scenario": "uncertain,friction"},
    "elastic and drive stages": {"scenario_params": _ELASTIC_AND_STAGES},
}


@pytest.mark.parametrize("case", list(_SCENARIOS))
@pytest.mark.parametrize("law", ["tdefxfsmc", "ctc"])
def test_each_specialisation_gives_the_arrays_of_the_general_path(two_link, monkeypatch, case,
                                                                  law):  # fmt: skip
    """The run's own path against every part compiled in (``WITH``: the workspace decides)."""
    kw = {"duration": 0.01, "log_every": 1, **_SCENARIOS[case]}
    scenario = kw.pop("scenario", "uncertain")
    own = tp.simulate(two_link, tp.CONTROLLERS[law](), scenario, **kw)
    general = classmethod(lambda cls, w, number: cls(number, True, True, True))
    monkeypatch.setattr(loop.RunPath, "of", general)
    full = tp.simulate(two_link, tp.CONTROLLERS[law](), scenario, **kw)
    assert own.status == full.status == "ok"
    assert sorted(own.arrays) == sorted(full.arrays)
    for key, value in own.arrays.items():
        assert value.tobytes() == full.arrays[key].tobytes(), key
    timing = ("wall_time_s", "control_steps_per_s")
    assert own.metrics == {**full.metrics, **{k: own.metrics[k] for k in timing}}
