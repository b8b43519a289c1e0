"""Review 30 (fixer ff): a refused plot leaves no figure, 0-d array parameters, one write-fault
rule, one source of a panel's unit, refused removals counted apart.
"""

from __future__ import annotations

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ParameterError

from .test_frames import run_arm

# --- R2: a refused two-arm comparison leaves no pyplot figure open ----------------------------


def test_a_refused_comparison_opens_no_figure(two_link, tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    one = tp.simulate(two_link, tp.TDC(), duration=0.05, log_every=5)
    mixed = run_arm(tmp_path)  # shoulder, slider: not joint1, joint2
    before = plt.get_fignums()
    with pytest.raises(ParameterError, match="the results do not show the same joints"):
        tp.plotting.plot_comparison({"a": one, "b": mixed}, panels=("error",))
    assert plt.get_fignums() == before  # no empty figure left behind
