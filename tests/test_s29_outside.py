"""Session 29 outside tester's findings on issue 22 (notes outside29, one test group each)."""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp

# --- F0: the q panel of a continuous joint plots its angle [rad], not sin θ -------------------


@pytest.fixture(scope="module")
def continuous_run():
    robot = tp.load_robot("double_pendulum_continuous")
    return tp.simulate(robot, tp.TDC(), duration=0.05, initial={"q": [2.5, -2.8]})


def test_a_continuous_joint_plots_its_angle_as_xarray_reports_it(continuous_run):
    pytest.importorskip("matplotlib")
    pytest.importorskip("xarray")
    plot = continuous_run.plot(panels=("q",))
    ds = continuous_run.to_xarray()
    for j, ax in enumerate(np.ravel(plot.axes)):
        assert ax.get_ylabel() == "position q [rad]"
        lines = {str(line.get_label()): line for line in ax.lines}
        name = next(k for k in lines if k != "reference")
        np.testing.assert_array_equal(lines[name].get_ydata(), ds.q.isel(joint=j).values)
        np.testing.assert_array_equal(lines["reference"].get_ydata(),
                                      ds.q_ref.isel(joint=j).values)  # fmt: skip
    first = np.ravel(plot.axes)[0]
    assert first.lines[1].get_ydata()[0] == pytest.approx(2.5)  # not sin(2.5) = 0.598
