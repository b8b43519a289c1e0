"""Review 30 (fixer ff): a refused plot leaves no figure, 0-d array parameters, one write-fault
rule, one source of a panel's unit, refused removals counted apart.
"""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ParameterError
from tdefx_pin.parameters import ParamSpec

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


# --- R6: a 0-d numpy array is a number ---------------------------------------------------------


def test_a_zero_d_array_default_is_its_float():
    spec = ParamSpec("x", np.array(0.5), 0.0, 1.0, unit="s", doc="a time")
    assert spec.default == 0.5 and type(spec.default) is float
    with pytest.raises(ParameterError, match=r"ParamSpec 'x': its default 2 is outside its own"):
        ParamSpec("x", np.array(2.0), 0.0, 1.0)
    with pytest.raises(ParameterError, match=r"ParamSpec 'x': its default .* is not a number"):
        ParamSpec("x", np.array("a"), 0.0, 1.0)


def test_a_zero_d_array_value_is_its_float():
    one = ParamSpec("x", 0.5, 0.0, 1.0)
    assert one.validate(np.array(0.25), "law") == 0.25
    assert type(one.validate(np.array(0.25), "law")) is float
    many = ParamSpec("y", (0.5, 0.5), 0.0, 1.0, per_joint=True)
    assert many.validate(np.array(0.25), "law") == 0.25
    with pytest.raises(ParameterError, match=r"law parameter 'x' = 3 is outside its valid range"):
        one.validate(np.array(3.0), "law")
    with pytest.raises(ParameterError, match=r"law parameter 'x' must be a number, got True"):
        one.validate(np.array(True), "law")
    assert one.validate(np.array("0.75"), "law") == 0.75  # a text, read as a string is
