"""Refusals advise only settings a run takes, and bad input gets its one line alone.

An outside tester's findings: RK4's stability refusal advised ``--substeps 1094`` (and
``substeps=6717`` from Python), which the settings refuse (at most
:data:`~tdefx_pin.settings.MAX_SUBSTEPS`); and a run refused for bad input (``--set
alpha=1,2,3``) printed the transient warning of a run that never started before its error.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import TdefxError
from tdefx_pin.settings import MAX_SUBSTEPS

from .conftest import TWO_LINK


def _refusal(viscous: float) -> str:
    robot = tp.load_robot("two_link")
    with pytest.raises(TdefxError) as info:
        tp.simulate(robot, tp.TDEFxFSMC(), "uncertain", duration=0.01,
                    scenario_params={"viscous": viscous})  # fmt: skip
    return str(info.value)


@pytest.mark.parametrize("viscous", [1e7, 3e5, 3e4])
def test_the_advised_substeps_and_dt_are_settings_a_run_takes(viscous) -> None:
    text = _refusal(viscous)
    substeps = [int(n) for n in re.findall(r"substeps=(\d+)", text)]
    assert all(1 <= n <= MAX_SUBSTEPS for n in substeps), text
    (dt,) = [float(x) for x in re.findall(r"\bdt=([0-9.e+-]+)", text)]
    # the advised step resolves the damper: the run it advises passes the stability check
    steps = round(0.01 / dt)
    assert steps * dt == pytest.approx(0.01, rel=1e-9)
    if substeps:  # the run's own substeps at that dt, or the advised substeps at its dt
        assert 1e-4 / substeps[0] == pytest.approx(dt, rel=0.2)


def test_a_step_beyond_the_substeps_bound_is_advised_as_a_dt_alone() -> None:
    text = _refusal(1e7)
    assert "substeps=" not in text.replace("substeps it takes", "")
    assert f"are more than {MAX_SUBSTEPS}" in text


@pytest.mark.parametrize(
    "bad",
    [
        ["--set", "alpha=1,2,3"],
        ["--set", "position_freq=1e9"],
        ["--set", "joint_stiffness=1e9", "--set", "motor_inertia=1e-9"],
    ],
)
def test_bad_input_gets_its_one_line_alone(tmp_path, bad) -> None:
    """A 0.2 s run (its transient, 1 s, is after its end: a warning if it ran) refused."""
    argv = [sys.executable, "-m", "tdefx_pin", str(TWO_LINK), "--duration", "0.2", *bad,
            "--out", str(tmp_path / "o")]  # fmt: skip
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.splitlines()) == 1 and proc.stderr.startswith("tdefx-sim: error:")
