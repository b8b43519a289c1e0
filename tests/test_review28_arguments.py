"""Arguments the review found reaching a raw error: poses= as an iterator or empty, compare's
``progress=`` of something not callable."""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError


@pytest.fixture(scope="module")
def robot() -> tp.Robot:
    return tp.load_robot("two_link")


def test_poses_as_an_iterator_are_read_once(robot: tp.Robot) -> None:
    poses = [np.zeros(2), np.full(2, 0.5)]
    listed = tp.simulate(robot, tp.TDEFxFSMC(), "nominal", duration=0.01, poses=poses)
    once = tp.simulate(robot, tp.TDEFxFSMC(), "nominal", duration=0.01, poses=iter(poses))
    assert once.summary["tde_stability"] == listed.summary["tde_stability"]
    assert np.array_equal(once.arrays["u"], listed.arrays["u"])


@pytest.mark.parametrize("poses", [[], np.zeros((0, 2))])
def test_empty_poses_are_one_line(robot: tp.Robot, poses: object) -> None:
    with pytest.raises(ConfigError, match="poses= is empty"):
        tp.simulate(robot, tp.TDEFxFSMC(), "nominal", duration=0.01, poses=poses)


def test_compare_refuses_a_progress_that_is_not_callable(robot: tp.Robot) -> None:
    with pytest.raises(ConfigError, match=r"compare\(\) takes progress as a callable"):
        tp.compare(robot, [tp.TDC(), tp.CTC()], "nominal", duration=0.01, progress=5)


def test_run_spec_refuses_a_progress_that_is_not_callable() -> None:
    spec = tp.resolve_spec("two_link", controller="tdc")
    with pytest.raises(ConfigError, match=r"run_spec\(\) takes progress as a callable"):
        tp.run_spec(spec, progress=5)  # type: ignore[arg-type]
