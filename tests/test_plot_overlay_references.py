"""Overlays draw each result's own reference when it differs from the ones already drawn.

An outside tester found that ``plot(ax=...)`` overlays drew only the first result's
reference: a second run's q was shown against a reference it never tracked, and the title
named only the first arm.
"""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp

pytest.importorskip("matplotlib")

DURATION = 0.2


@pytest.fixture(scope="module")
def two_link_run() -> tp.SimulationResult:
    """TDC on the two-link arm, its default (exponential) reference."""
    return tp.simulate(tp.load_robot("two_link"), tp.TDC(), duration=DURATION)


@pytest.fixture(scope="module")
def pendulum_run() -> tp.SimulationResult:
    """TDC on the double pendulum: the same joint names, another reference."""
    return tp.simulate(tp.load_robot("double_pendulum"), tp.TDC(), duration=DURATION)


@pytest.fixture(scope="module")
def sinusoid_run() -> tp.SimulationResult:
    """TDC on the two-link arm tracking a sinusoid."""
    robot = tp.load_robot("two_link")
    return tp.simulate(robot, tp.TDC(), duration=DURATION, reference="sinusoid")


def _lines(ax: object) -> dict[str, object]:
    """The lines of ``ax`` by label."""
    return {str(line.get_label()): line for line in ax.lines}  # type: ignore[attr-defined]


def _references(ax: object) -> list[str]:
    """Labels of the reference lines on ``ax``, in the order drawn."""
    return [name for name in _lines(ax) if name.startswith("reference")]


def _overlay(
    first: tp.SimulationResult, second: tp.SimulationResult, joints: list[str]
) -> tp.plotting.ResultPlot:
    """``second`` plotted into the q panels of ``first``'s plot (a figure of ours)."""
    plot = first.plot(panels=("q",), joints=joints)
    second.plot(panels=("q",), joints=joints, ax=plot.axes)
    return plot


def _assert_reference(line: object, result: tp.SimulationResult, j: int) -> None:
    """``line`` draws ``result``'s reference of joint ``j`` against its time."""
    np.testing.assert_allclose(line.get_xdata(), result.arrays["t"])  # type: ignore[attr-defined]
    np.testing.assert_allclose(line.get_ydata(), result.arrays["q_ref"][:, j])  # type: ignore[attr-defined]


@pytest.mark.parametrize("second_name", ["pendulum_run", "sinusoid_run"])
def test_a_second_reference_gets_its_own_line(
    request: pytest.FixtureRequest, two_link_run: tp.SimulationResult, second_name: str
) -> None:
    """(a) two arms, (b) one arm, two references: each reference drawn, named by its run."""
    second = request.getfixturevalue(second_name)
    assert np.abs(two_link_run.arrays["q_ref"] - second.arrays["q_ref"]).max() > 1e-3
    plot = _overlay(two_link_run, second, ["joint1", "joint2"])
    for c, ax in enumerate(plot.axes[0]):
        lines = _lines(ax)
        assert list(lines) == ["reference", "tdc", "reference (tdc (2))", "tdc (2)"]
        _assert_reference(lines["reference"], two_link_run, c)
        _assert_reference(lines["reference (tdc (2))"], second, c)
        np.testing.assert_allclose(lines["tdc (2)"].get_ydata(), second.arrays["q"][:, c])
        assert lines["reference (tdc (2))"].get_color() == lines["tdc (2)"].get_color()
    legend = [t.get_text() for t in plot.legend.get_texts()]
    assert legend == ["reference", "tdc", "reference (tdc (2))", "tdc (2)"]


def test_the_title_names_both_arms(
    two_link_run: tp.SimulationResult, pendulum_run: tp.SimulationResult
) -> None:
    """The figure's title does not claim one robot for runs of two arms."""
    plot = _overlay(two_link_run, pendulum_run, ["joint1"])
    title = plot.figure.get_suptitle()
    assert "two_link" in title and "double_pendulum" in title
    alone = two_link_run.plot(panels=("q",), joints=["joint1"]).figure.get_suptitle()
    assert alone.startswith("two_link:") and "double_pendulum" not in alone


def test_a_comparison_of_two_arms_draws_both_references(
    two_link_run: tp.SimulationResult, pendulum_run: tp.SimulationResult
) -> None:
    """One plot_comparison call of runs with different references draws each of them."""
    plot = tp.plotting.plot_comparison(
        {"arm": two_link_run, "pendulum": pendulum_run}, joints=["joint1"], panels=("q",)
    )
    lines = _lines(plot.axes[0, 0])
    assert _references(plot.axes[0, 0]) == ["reference", "reference (pendulum)"]
    _assert_reference(lines["reference"], two_link_run, 0)
    _assert_reference(lines["reference (pendulum)"], pendulum_run, 0)
    title = plot.figure.get_suptitle()
    assert "two_link" in title and "double_pendulum" in title


def test_a_shared_reference_is_drawn_once(two_link_run: tp.SimulationResult) -> None:
    """(c) one arm, one reference, two laws: exactly one reference line, as before."""
    other = tp.simulate(tp.load_robot("two_link"), tp.make_controller("tdefxfsmc"),
                        duration=DURATION)  # fmt: skip
    np.testing.assert_allclose(other.arrays["q_ref"], two_link_run.arrays["q_ref"])
    plot = _overlay(two_link_run, other, ["joint1", "joint2"])
    for c, ax in enumerate(plot.axes[0]):
        assert list(_lines(ax)) == ["reference", "tdc", "tdefxfsmc"]
        _assert_reference(_lines(ax)["reference"], two_link_run, c)
    assert [t.get_text() for t in plot.legend.get_texts()] == ["reference", "tdc", "tdefxfsmc"]
    assert plot.figure.get_suptitle().startswith("two_link:")


def test_a_longer_run_of_the_same_reference_extends_the_line(
    two_link_run: tp.SimulationResult,
) -> None:
    """A run of the same reference that lasts longer lengthens the one reference line."""
    longer = tp.simulate(tp.load_robot("two_link"), tp.TDC(), duration=2 * DURATION)
    plot = _overlay(two_link_run, longer, ["joint1"])
    ax = plot.axes[0, 0]
    assert _references(ax) == ["reference"]
    _assert_reference(_lines(ax)["reference"], longer, 0)
