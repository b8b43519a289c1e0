"""Plots follow the matplotlib / python-control habits (issue 22 item 3, outside test F7).

Without ``ax=`` a plot's figure is made through pyplot, so ``r.plot(); plt.savefig(...)``
saves it and ``plt.show()`` / a notebook's inline backend see it; ``tdefx-sim --plot`` stays
headless (no pyplot, no GUI backend). After an overlay the earlier handle's legend and lines
are the figure's live ones and the title names no single law.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import tdefx_pin as tp

from .conftest import TWO_LINK

plt = pytest.importorskip("matplotlib.pyplot")


@pytest.fixture(scope="module")
def runs():
    robot = tp.load_robot(TWO_LINK)
    return (tp.simulate(robot, tp.TDEFxFSMC(), duration=0.05),
            tp.simulate(robot, tp.TDC(), duration=0.05))  # fmt: skip


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_the_savefig_habit_saves_the_plot(runs, tmp_path):
    plt.close("all")
    drawn = runs[0].plot()
    assert plt.gcf() is drawn.figure  # plt.savefig()/plt.show() act on the plot's figure
    assert drawn.figure.number in plt.get_fignums()
    plt.savefig(tmp_path / "habit.png")
    assert len(plt.gcf().axes) >= 8  # 4 panels x 2 joints (and their insets), not blank


def test_a_comparison_plot_is_a_pyplot_figure_too(runs):
    drawn = tp.Comparison({"tdefxfsmc": runs[0], "tdc": runs[1]}).plot()
    assert plt.gcf() is drawn.figure


def test_an_overlay_updates_the_first_handle(runs):
    first = runs[0].plot(panels="error")
    second = runs[1].plot(panels="error", ax=first.axes)
    assert first.legend is second.legend  # one live legend, not the removed one
    assert first.legend in first.figure.legends
    assert [t.get_text() for t in first.legend.get_texts()] == ["tdefxfsmc", "tdc"]
    assert {str(line.get_label()) for line in first.lines[0, 1]} == {"tdefxfsmc", "tdc"}
    title = first.figure._suptitle.get_text()
    assert "two_link" in title and "tdefxfsmc" not in title and "tdc" not in title


def test_a_given_title_is_kept_through_an_overlay(runs):
    first = tp.plotting.plot_comparison({"a": runs[0]}, panels="error", title="mine")
    runs[1].plot(panels="error", ax=first.axes)
    assert first.figure._suptitle.get_text() == "mine"


def test_headless_figures_stay_outside_pyplot(runs, tmp_path):
    before = plt.get_fignums()
    with tp.plotting.headless_figures():
        drawn = runs[0].plot(panels="error")
    assert plt.get_fignums() == before and not hasattr(drawn.figure, "number")
    assert drawn._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"  # shows itself in a notebook
    assert runs[0].plot(panels="error").figure.number in plt.get_fignums()  # block ended


def test_the_cli_plot_never_imports_pyplot(tmp_path):
    """--plot with no display: a bare Figure written to the file, pyplot never imported."""
    code = (
        "import sys\nfrom tdefx_pin.cli import main\n"
        "rc = main(sys.argv[1:])\n"
        "print(rc, 'matplotlib.pyplot' in sys.modules)\n"
    )
    out = tmp_path / "fig.png"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MPLBACKEND")}
    proc = subprocess.run(
        [sys.executable, "-c", code, str(TWO_LINK), "--duration", "0.02", "--quiet",
         "--plot", str(out), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=300, env=env, check=False,
    )  # fmt: skip
    assert proc.stdout.split() == ["0", "False"], proc.stderr[-2000:]
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
