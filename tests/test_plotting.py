"""The public plotting API: panels by name, drawing into the caller's Axes, labels with units."""

from __future__ import annotations

import numpy as np
import pytest

from tdefx_pin import plotting

matplotlib = pytest.importorskip("matplotlib")
from matplotlib.figure import Figure  # noqa: E402

from .test_frames import run_arm  # noqa: E402


def test_draws_into_user_axes(paper_run):
    fig = Figure()
    axes = fig.subplots(2, 2)
    out = paper_run.plot(panels=("error", "s"), axes=axes)
    assert out is fig
    assert len(fig.axes) >= 4  # the caller's four, plus the insets drawn into them
    for j in range(2):
        err_line = axes[0, j].lines[0]
        np.testing.assert_array_equal(err_line.get_ydata(), paper_run.arrays["error"][:, j])
        s_line = axes[1, j].lines[0]
        np.testing.assert_array_equal(s_line.get_ydata(), paper_run.arrays["s"][:, j])
    assert axes[1, 0].get_ylabel() == "sliding variable S"
    assert fig.get_suptitle() == ""  # the caller's figure keeps its own title


def test_axes_of_the_wrong_size_are_refused(paper_run):
    axes = Figure().subplots(1, 2)
    with pytest.raises(ValueError, match=r"needs 2 panel rows x 2 joint columns"):
        paper_run.plot(panels=("q", "u"), axes=axes)
    with pytest.raises(ValueError, match="unknown panel 'torque'"):
        plotting.plot_result(paper_run, panels=("torque",))


def test_default_figure_has_the_documented_rows(paper_run):
    fig = paper_run.plot()
    main = [ax for ax in fig.axes if ax.get_label() != "<inset>" and ax.get_ylabel()]
    labels = [ax.get_ylabel() for ax in main[:: len(paper_run.summary["joint_names"])]]
    assert len(labels) == len(plotting.DEFAULT_PANELS)
    assert labels[0] == "position q [rad]" and labels[2] == "torque u [N·m]"
    for panel in plotting.PANELS:  # the module docstring documents every panel
        assert f'``"{panel}"``' in plotting.__doc__


def test_prismatic_joint_is_labelled_in_metres_and_newtons(tmp_path):
    res = run_arm(tmp_path)
    fig = Figure()
    axes = fig.subplots(2, 2)
    res.plot(panels=("q", "u"), axes=axes)
    assert axes[0, 1].get_ylabel() == "position q [m]"
    assert axes[1, 1].get_ylabel() == "force u [N]"
    assert axes[1, 0].get_ylabel() == "torque u [N·m]"
