from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

import tdefx_pin as tp

ROOT = Path(__file__).resolve().parents[1]
TWO_LINK = ROOT / "robots" / "two_link.urdf"

# The property tests run on shared and loaded machines: no per-example deadline and no
# too_slow health check (a slow example is not a bug), and a failure prints the blob that
# reproduces it. Built on the profile Hypothesis chose (its "ci" one, derandomized, when CI is
# set), so the README's test command draws fresh examples for users and fixed ones in CI.
settings.register_profile(
    "tdefx",
    parent=settings.get_profile(settings.get_current_profile_name()),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    print_blob=True,
)
settings.load_profile("tdefx")


@pytest.fixture(scope="session")
def two_link() -> tp.Robot:
    return tp.load_robot(TWO_LINK)


@pytest.fixture(scope="session")
def paper_run(two_link: tp.Robot) -> tp.SimulationResult:
    """The paper's uncertain run, shortened to 2 s (the error settles in about 1 s)."""
    robot = tp.load_robot(TWO_LINK)
    ctrl = tp.make_controller("tdefxfsmc")
    return tp.simulate(robot, ctrl, "uncertain", duration=2.0)
