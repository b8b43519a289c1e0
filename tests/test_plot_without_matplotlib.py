"""Without matplotlib, a plot is one TdefxError line naming the install command."""

from __future__ import annotations

import sys

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import MissingExtraError


def test_a_plot_without_matplotlib_names_the_extra(
    paper_run: tp.SimulationResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib fails
    with pytest.raises(MissingExtraError, match=r"pip install 'tdefx-pin\[plot\]'") as err:
        paper_run.plot()
    assert isinstance(err.value, tp.TdefxError) and isinstance(err.value, ImportError)
