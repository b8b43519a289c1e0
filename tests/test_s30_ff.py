"""Review 30 (fixer ff): a refused plot leaves no figure, 0-d array parameters, one write-fault
rule, one source of a panel's unit, refused removals counted apart.
"""

from __future__ import annotations

import errno
import os

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError, ParameterError
from tdefx_pin.parameters import ParamSpec
from tdefx_pin.run_dir import is_write_fault
from tdefx_pin.sweep import SweepSpec, parse_axis, run_sweep
from tdefx_pin.sweep import output as output_mod
from tdefx_pin.sweep import runner as runner_mod
from tdefx_pin.sweep.output import SweepWriteError

from .conftest import TWO_LINK
from .test_frames import MIXED, run_arm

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


# --- R1: the sweep's setup writes follow the one rule of a write fault (EIO is one) -----------


def _failing(code: int):
    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    return fail


def _two_runs() -> SweepSpec:
    return SweepSpec(TWO_LINK, [parse_axis("initial_error_scale=0.5,1")],
                     simulation={"duration": 0.01})  # fmt: skip


def test_an_io_error_before_the_first_run_is_a_fault(tmp_path, monkeypatch):
    monkeypatch.setattr(runner_mod, "own_dir", _failing(errno.EIO))
    with pytest.raises(SweepWriteError) as err:
        run_sweep(_two_runs(), tmp_path / "s", backend="serial")
    assert str(err.value) == (
        f"cannot write {tmp_path / 's' / 'runs'} (Input/output error (EIO)) before the first "
        "run; fix that, then run the same command again"
    )
    assert is_write_fault(OSError(errno.EIO, "x"))  # the rule the sweep now follows


def test_an_io_error_opening_summary_csv_is_a_fault(tmp_path, monkeypatch):
    monkeypatch.setattr(output_mod, "open_no_follow", _failing(errno.EIO))
    with pytest.raises(SweepWriteError, match=r"summary.csv: Input/output error \(EIO\); fix "
                       r"that, then call run_sweep again with resume=True"):  # fmt: skip
        run_sweep(_two_runs(), tmp_path / "s", backend="serial")


def test_a_refused_permission_before_the_first_run_is_bad_input_with_its_code(
    tmp_path, monkeypatch
):
    monkeypatch.setattr(runner_mod, "own_dir", _failing(errno.EACCES))
    with pytest.raises(ConfigError) as err:
        run_sweep(_two_runs(), tmp_path / "s", backend="serial")
    assert not isinstance(err.value, SweepWriteError)
    assert "runs: Permission denied (EACCES); choose a writable folder (out=)" in str(err.value)


def test_a_full_disk_before_the_first_run_still_asks_for_space(tmp_path, monkeypatch):
    monkeypatch.setattr(runner_mod, "own_dir", _failing(errno.ENOSPC))
    tail = r"before the first run; free some space, then run the same command again$"
    with pytest.raises(SweepWriteError, match=r"runs \(No space left on device\) " + tail):
        run_sweep(_two_runs(), tmp_path / "s", backend="serial")


# --- R5: a panel's unit has one source, read by the axis label and the overlay check ----------

_LABELS = {  # (panel, joint kind) -> the y label drawn (unchanged by the refactor)
    ("q", "rad"): "position q [rad]",
    ("q", "m"): "position q [m]",
    ("error", "rad"): "tracking error ε [rad]",
    ("error", "m"): "tracking error ε [m]",
    ("u", "rad"): "torque u [N·m]",
    ("u", "m"): "force u [N]",
    ("tde", "rad"): r"$\Psi$, $\hat{\Psi}$ [rad/s²]",
    ("tde", "m"): r"$\Psi$, $\hat{\Psi}$ [m/s²]",
    ("s", "rad"): "sliding variable S",
    ("s", "m"): "sliding variable S",
}


def test_each_axis_label_carries_the_unit_the_overlay_check_compares(tmp_path):
    pytest.importorskip("matplotlib")
    from tdefx_pin.plotting import _SHOWS_ATTR

    path = tmp_path / "mixed.urdf"
    path.write_text(MIXED.format(first="revolute"))  # shoulder (rad, N·m), slider (m, N)
    robot = tp.load_robot(path)  # a law that gives S, so the s row is drawn
    law = tp.make_controller("tdefxfsmc", robot=robot)
    mixed = tp.simulate(robot, law, "nominal", duration=0.05, log_every=5)
    kinds = ("rad", "m")
    with tp.plotting.headless_figures():
        plot = mixed.plot(panels=("q", "error", "u", "tde", "s"))
        two = tp.plotting.plot_comparison({"a": mixed, "b": mixed}, panels=("tde",))
    for (_, c), axis in np.ndenumerate(plot.axes):
        panel, _name, unit = getattr(axis, _SHOWS_ATTR)
        assert axis.get_ylabel() == _LABELS[panel, kinds[c]]
        assert axis.get_ylabel().endswith(f" [{unit}]") if unit else "[" not in axis.get_ylabel()
    assert [ax.get_ylabel() for ax in two.axes[0]] == [
        r"TDE error $|\Psi - \hat{\Psi}|$ [rad/s²]",
        r"TDE error $|\Psi - \hat{\Psi}|$ [m/s²]",
    ]


# --- R4: the robustness page counts a refused removal apart from the sweeps that ran ----------


def test_refused_removals_are_not_counted_as_sweeps_that_ran():
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "robustness_study.py"
    spec = importlib.util.spec_from_file_location("robustness_study_ff", path)
    rs = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = rs  # dataclasses look their module up
    spec.loader.exec_module(rs)
    ok = {"variant": "", "status": "ok"}
    real = rs.CellResult("panda", "tdc", "real", commands=["all", "-a", "-b", "-c"], runs=[
        ok, {**ok, "variant": "a"}, rs.refused_run("b", "use substeps=212"),
        {**ok, "variant": "c"}])  # fmt: skip
    grid = rs.CellResult("ur5", "tdc", "dt", commands=["grid", "bisect"], runs=[ok] * 7)
    assert rs.run_counts([real, grid]) == "10 runs in 5 sweeps, 1 removal refused before running"
    both = rs.CellResult("xarm7", "tdc", "real", commands=["all", "-a", "-b"], runs=[
        ok, rs.refused_run("a", "no"), rs.refused_run("b", "no")])  # fmt: skip
    assert rs.run_counts([both]) == "1 run in 1 sweep, 2 removals refused before running"
    assert rs.run_counts([grid]) == "7 runs in 2 sweeps"  # none refused: no clause
