"""Outside check 30 (fixer fa): overlays that would relabel curves, units in reprs, declarations.

- An overlay (``plot(..., ax=earlier.axes)``) whose panel, joint name or unit differs from what
  the Axes show is refused (before, the earlier run's rad error was drawn under "torque u [N·m]",
  and two_link's joint1 was titled as the mixed arm's slide, in m).
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.cli import main as sim_main
from tdefx_pin.exceptions import ParameterError
from tdefx_pin.parameters import ParamSpec

from .conftest import TWO_LINK
from .test_frames import MIXED, run_arm

# --- 1: an overlay must show the same panels and joints ---------------------------------------


def _state(axes):
    return [(ax.get_title(), ax.get_ylabel(), [ln.get_label() for ln in ax.lines])
            for ax in np.ravel(axes)]  # fmt: skip


@pytest.fixture(scope="module")
def short_run(two_link):
    return tp.simulate(two_link, tp.TDC(), duration=0.05, log_every=5)


def test_an_overlay_of_another_panel_is_refused(short_run):
    pytest.importorskip("matplotlib")
    with tp.plotting.headless_figures():
        first = short_run.plot(panels=("error",), joints=["joint1"])
        before = _state(first.axes)
        with pytest.raises(ParameterError) as err:
            short_run.plot(panels=("u",), joints=["joint1"], ax=first.axes, label="u?")
    assert str(err.value) == (
        "ax= holds panel 'error' of joint1 [rad]; this plot draws panel 'u' of joint1 [N·m]: "
        "overlay with the same panels= and joints= as the plot that drew them (joints of the "
        "same names and units), or draw into new Axes (no ax=)"
    )
    assert _state(first.axes) == before  # nothing drawn, nothing relabelled


def test_an_overlay_of_another_joint_is_refused(short_run):
    pytest.importorskip("matplotlib")
    with tp.plotting.headless_figures():
        first = short_run.plot(panels=("error",), joints=["joint1"])
        with pytest.raises(ParameterError, match=r"holds panel 'error' of joint1 \[rad\]; this "
                           r"plot draws panel 'error' of joint2 \[rad\]"):  # fmt: skip
            short_run.plot(panels=("error",), joints=["joint2"], ax=first.axes)
    assert first.axes[0, 0].get_title() == "joint1 (j1)"


def test_an_overlay_of_another_arms_joints_is_refused(short_run, tmp_path):
    pytest.importorskip("matplotlib")
    mixed = run_arm(tmp_path)  # shoulder (revolute), slider (prismatic)
    with tp.plotting.headless_figures():
        first = short_run.plot(panels=("error", "u"), joints=[0, 1])
        before = _state(first.axes)
        with pytest.raises(ParameterError, match=r"holds panel 'error' of joint1 \[rad\]; "
                           r"this plot draws panel 'error' of shoulder \[rad\]"):  # fmt: skip
            mixed.plot(panels=("error", "u"), ax=first.axes)
        # a comparison built by hand of two arms whose joints differ
        with pytest.raises(ParameterError, match=r"'a' draws panel 'error' of joint1 \[rad\], "
                           r"'b' panel 'error' of shoulder \[rad\]"):  # fmt: skip
            tp.plotting.plot_comparison({"a": short_run, "b": mixed}, panels=("error",))
    assert _state(first.axes) == before


def test_the_unit_of_a_joint_of_the_same_name_counts(tmp_path):
    pytest.importorskip("matplotlib")
    revolute = run_arm(tmp_path, "revolute")
    prismatic = run_arm(tmp_path, "prismatic")  # shoulder slides: m and N, not rad and N·m
    with tp.plotting.headless_figures():
        first = revolute.plot(panels=("u",), joints=["shoulder"])
        with pytest.raises(ParameterError, match=r"holds panel 'u' of shoulder \[N·m\]; this "
                           r"plot draws panel 'u' of shoulder \[N\]"):  # fmt: skip
            prismatic.plot(panels=("u",), joints=["shoulder"], ax=first.axes)


def test_two_arms_with_the_same_joint_names_and_units_overlay(tmp_path):
    pytest.importorskip("matplotlib")
    revolute = run_arm(tmp_path, "revolute")
    continuous = run_arm(tmp_path, "continuous")  # the same names, rad and N·m too
    with tp.plotting.headless_figures():
        first = revolute.plot(panels=("q", "error", "u", "tde", "s"))
        again = continuous.plot(panels=("q", "error", "u", "tde", "s"), ax=first.axes,
                                label="continuous")  # fmt: skip
        third = revolute.plot(panels=("q", "error", "u", "tde", "s"), ax=first.axes)
    assert again.figure is first.figure and third.figure is first.figure
    u_lines = first.lines[2, 1]
    assert [ln.get_label() for ln in u_lines] == ["tdc", "continuous", "tdc (2)"]
    np.testing.assert_array_equal(u_lines[1].get_ydata(), continuous.arrays["u"][:, 1])
    assert first.axes[2, 1].get_ylabel() == "force u [N]"
    assert [ax.get_title() for ax in first.axes[0]] == ["shoulder (j1)", "slider (j2)"]


# --- 2: the reprs give the units of each joint kind -------------------------------------------


def test_the_reprs_of_a_mixed_arm_give_each_kinds_unit(tmp_path):
    robot_path = tmp_path / "arm.urdf"
    robot_path.write_text(MIXED.format(first="continuous"))  # shoulder continuous, slider prismatic
    robot = tp.load_robot(robot_path)
    cmp = tp.compare(robot, [tp.make_controller(n, robot=robot) for n in ("tdc", "ctc")],
                     "nominal", duration=0.05, log_every=5)  # fmt: skip
    umax = cmp.results["tdc"].metrics["max_abs_torque"]
    line = repr(cmp).splitlines()[1]
    assert line.startswith("  tdc: status ok, RMS error after transient [rad; m on slider] ")
    assert line.endswith(f", max |u| [N m; N on slider] {umax[0]:.4g}, {umax[1]:.4g}")
    page = cmp.results["tdc"]._repr_html_()
    head = "<th>metric</th><th>revolute</th><th>prismatic</th><th>shoulder</th><th>slider</th>"
    assert head in page and "per joint" not in page
    assert f"<td>max |u|</td><td>N m</td><td>N</td><td>{umax[0]:.4g}</td>" in page
    assert "<td>settling time</td><td>s</td><td>s</td>" in page
    assert "the prismatic column for the prismatic joints slider" in page


def test_the_reprs_of_a_one_kind_arm_give_its_unit(short_run):
    cmp = tp.Comparison({"tdc": short_run})
    assert "RMS error after transient [rad] " in repr(cmp) and ", max |u| [N m] " in repr(cmp)
    page = short_run._repr_html_()
    assert "<th>metric</th><th>unit</th><th>joint1</th>" in page
    assert "<td>max |u|</td><td>N m</td>" in page and "prismatic" not in page


# --- 3: a ParamSpec whose default its own range refuses is refused where it is declared --------


def test_a_default_outside_its_own_range_is_refused_at_declaration():
    with pytest.raises(ParameterError) as err:
        ParamSpec("t0", 0.0, 0.0, None, unit="s", doc="start")
    assert str(err.value) == (
        "ParamSpec 't0': its default 0 is outside its own valid range > 0 s, so every run "
        "that does not set t0 would fail; declare a default inside the range (or widen the range)"
    )
    with pytest.raises(ParameterError, match=r"'a': its default 1.5 is outside .* \(0, 1\)"):
        ParamSpec("a", (0.5, 1.5), 0.0, 1.0, per_joint=True)
    with pytest.raises(ParameterError, match=r"'k': its default \(1.0, 2.0\) is not one number"):
        ParamSpec("k", (1.0, 2.0), 0.0, None)  # a list default without per_joint=True
    with pytest.raises(ParameterError, match=r"'k': its default nan is not a finite number"):
        ParamSpec("k", float("nan"))
    # the closed ends and the defaults of every declaration in the package still pass
    assert ParamSpec("t0", 0.0, 0.0, None, lower_open=False).default == 0.0
    assert ParamSpec("g", [0.5, 1.0], 0.0, 1.0, per_joint=True, upper_open=False).per_joint


_PLUGIN = textwrap.dedent(
    """
    import numpy as np
    import tdefx_pin as tp
    from tdefx_pin.parameters import ParamSpec

    class ConstU(tp.Controller):
        name = "constu"
        PARAMS = (ParamSpec("t0", 0.0, 0.0, None, unit="s", doc="start"),)

        def reset(self, n_dof, dt, horizon):
            self.n = n_dof

        def compute(self, meas, ref):
            return tp.ControlOutput(u=np.zeros(self.n))
    """
)


def test_a_plugin_with_such_a_declaration_is_refused_in_one_line(tmp_path, capsys):
    plugin = tmp_path / "constu.py"
    plugin.write_text(_PLUGIN)
    code = sim_main([str(TWO_LINK), "--controller", f"{plugin}:ConstU", "--duration", "0.01",
                     "--out", str(tmp_path / "o")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "ParamSpec 't0': its default 0 is outside its own valid range > 0 s" in err
    assert "Traceback" not in err and not (tmp_path / "o").exists()


# --- 4: [controller] name = ... is refused as a key, and says how the law is chosen ----------


@pytest.mark.parametrize(("value", "law"), [('"tdc"', "tdc"), ("3", "NAME"), ('"x"', "x")])
def test_a_config_key_that_guesses_at_the_law_names_controller(tmp_path, capsys, value, law):
    cfg = tmp_path / "c1.toml"
    cfg.write_text(f"[controller]\nname = {value}\n")
    code = sim_main([str(TWO_LINK), "--config", str(cfg), "--duration", "0.01",
                     "--out", str(tmp_path / "o")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err == (
        f"tdefx-sim: error: c1.toml: [controller] has no key 'name': the law is chosen with "
        f"--controller {law}; [controller] holds the law's parameters (e.g. alpha = 0.5)\n"
    )


def test_the_same_key_in_python_names_the_controller_argument():
    for value, shown in (("tdc", "'tdc'"), (3, "NAME")):
        with pytest.raises(tp.ConfigError) as err:
            tp.resolve_spec(TWO_LINK, config={"controller": {"name": value}})
        assert str(err.value) == (
            f"[controller] has no key 'name': the law is chosen with the controller argument: "
            f"simulate(robot, tp.make_controller({shown})) or resolve_spec(robot, "
            f"controller={shown}); [controller] holds the law's parameters (e.g. alpha = 0.5)"
        )
    with pytest.raises(tp.ConfigError, match=r"has no key 'law': the law is chosen with the "):
        tp.resolve_spec(TWO_LINK, config={"controller": {"law": "ctc"}})
    # a misspelt parameter keeps its "Did you mean"
    with pytest.raises(tp.ConfigError, match=r"unknown controller parameter 'alpah'\. Did you"):
        tp.resolve_spec(TWO_LINK, config={"controller": {"alpah": 0.5}})


# --- 5: log_every not below the run's steps logs only t = 0: said once ----------------------


def _only_t0(records):
    return [r.getMessage() for r in records if "only t = 0 is logged" in r.getMessage()]


def test_a_log_every_beyond_the_runs_steps_is_warned_once(two_link, caplog):
    caplog.set_level("WARNING", logger="tdefx_pin")
    res = tp.simulate(two_link, tp.TDC(), duration=0.01, log_every=100)  # 100 steps: 1 row
    assert list(res.arrays["t"]) == [0.0]
    assert _only_t0(caplog.records) == [
        "log_every = 100 is not below the run's 100 control steps: only t = 0 is logged, and a "
        "plot() or view() of it has one frame (the metrics are scored on every control step "
        "all the same); to log the motion, give a smaller one, e.g. log_every=1"
    ]
    caplog.clear()
    res = tp.simulate(two_link, tp.TDC(), duration=0.01, log_every=99)  # t = 0 and 0.0099
    assert len(res.arrays["t"]) == 2 and _only_t0(caplog.records) == []
    caplog.clear()
    tp.compare(two_link, [tp.TDC(), tp.CTC()], duration=0.01, log_every=1000)
    assert len(_only_t0(caplog.records)) == 1  # once for the comparison, not once per law


def test_the_command_line_says_it_with_its_flags(tmp_path, caplog):
    caplog.set_level("WARNING", logger="tdefx_pin")
    code = sim_main([str(TWO_LINK), "--log-every", "1000", "--duration", "0.01", "--compare",
                     "--controllers", "tdc,ctc", "--out", str(tmp_path / "o")])  # fmt: skip
    (said,) = _only_t0(caplog.records)  # once, for both laws
    assert code == 0
    assert said.startswith(
        "log_every = 1000 is not below the run's 100 control steps: only t = 0 is logged, and "
        "a --plot or --html of it has one frame"
    )
    assert said.endswith("e.g. --log-every 1")
