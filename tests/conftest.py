from __future__ import annotations

from pathlib import Path

import pytest

import tdefx_pin as tp

ROOT = Path(__file__).resolve().parents[1]
TWO_LINK = ROOT / "robots" / "two_link.urdf"


@pytest.fixture(scope="session")
def two_link() -> tp.Robot:
    return tp.load_robot(TWO_LINK)


@pytest.fixture(scope="session")
def paper_run(two_link: tp.Robot) -> tp.SimulationResult:
    """The paper's uncertain run, shortened to 2 s (the error settles in about 1 s)."""
    robot = tp.load_robot(TWO_LINK)
    ctrl = tp.make_controller("tdefxfsmc")
    return tp.simulate(robot, ctrl, "uncertain", duration=2.0)
