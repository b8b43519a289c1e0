"""A plot of a many-joint arm stays readable: the first joints by default, a bounded width."""

from __future__ import annotations

import logging

import pytest

import tdefx_pin as tp
from tdefx_pin import plotting

from .catalogue.robot_trees import deep_chain

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def wide(tmp_path_factory: pytest.TempPathFactory) -> tp.SimulationResult:
    urdf = tmp_path_factory.mktemp("arm") / "chain12.urdf"
    urdf.write_bytes(deep_chain(12))
    robot = tp.load_robot(urdf)
    return tp.simulate(robot, tp.TDC(), "nominal", duration=0.01)


def test_a_wide_arm_shows_its_first_joints_and_says_so(
    wide: tp.SimulationResult, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="tdefx_pin.plotting"):
        plot = wide.plot()
    grid = plot.axes
    assert grid.shape[1] == plotting.MAX_DEFAULT_JOINTS
    assert "plotting the first 8 of the 12 joints; joints= chooses others" in caplog.text
    width, _ = plot.figure.get_size_inches()
    assert width <= plotting.MAX_WIDTH + 1e-9
    rest = wide.plot(joints=range(8, 12))  # the others, by index
    assert rest.axes.shape[1] == 4
    assert rest.figure.get_size_inches()[0] == pytest.approx(5.2 * 4 + 0.6)  # as before


def test_an_arm_within_the_limit_is_drawn_whole(paper_run: tp.SimulationResult) -> None:
    plot = paper_run.plot()
    assert plot.axes.shape[1] == 2
    assert plot.figure.get_size_inches()[0] == pytest.approx(5.2 * 2 + 0.6)


def test_the_command_line_names_no_python_keyword_alone(
    wide: tp.SimulationResult, caplog: pytest.LogCaptureFixture
) -> None:
    from tdefx_pin.wording import command_line_wording

    with caplog.at_level(logging.WARNING, logger="tdefx_pin.plotting"), command_line_wording():
        wide.plot()
    assert "in Python, SimulationResult.load(DIR).plot(joints=range(8, 12)) draws others" in (
        caplog.text
    )
