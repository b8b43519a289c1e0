"""Session 29 outside tester's findings on issue 22 (notes outside29, one test group each)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tdefx_pin as tp


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close("all")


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


# --- F13: run_sweep(backend="process") from a script without a __main__ guard ----------------

_UNGUARDED = """
import sys
from pathlib import Path
import tdefx_pin as tp
from tdefx_pin.sweep import SweepSpec, parse_axis, run_sweep
try:
    report = run_sweep(SweepSpec("two_link", [parse_axis("initial_error_scale=0.5,1")],
                                 simulation={"duration": 0.02}), sys.argv[1], workers=2,
                       backend=sys.argv[2])
    print("REPORT", report.status, report.counts)
except tp.ConfigError as exc:
    print("REFUSED", exc)
"""


@pytest.mark.parametrize("backend", ["process", "dask"])
def test_a_script_without_a_main_guard_is_refused_with_one_line(tmp_path, backend):
    if backend == "dask":
        pytest.importorskip("dask.distributed")
    script = tmp_path / "noguard.py"
    script.write_text(_UNGUARDED)
    done = subprocess.run([sys.executable, str(script), str(tmp_path / "out"), backend],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("REFUSED"), done.stdout  # once, no REPORT
    assert 'if __name__ == "__main__":' in lines[0]
    assert "Traceback" not in done.stderr and "died" not in done.stderr, done.stderr


# --- F1: a worker the stop reaches while it prepares a run exits quietly ---------------------


def stopped_while_preparing(task):
    """Runs in a pool worker: what run_spec raises when SIGTERM lands in its preparation."""
    from tdefx_pin.stop import TerminatedCall

    try:
        raise TerminatedCall(15)
    except TerminatedCall as stop:
        raise tp.RunInterrupted("run terminated (SIGTERM) while it was being prepared",
                                None) from stop  # fmt: skip


def test_a_stopped_worker_prints_no_traceback(capfd):
    from tdefx_pin.sweep.backends import ProcessBackend
    from tdefx_pin.sweep.worker import RunTask

    with ProcessBackend(1, task_fn=stopped_while_preparing) as be:
        outcomes = list(be.run([RunTask("r0000", {})]))
    assert [o.status for o in outcomes] == ["crashed"]  # a worker that left holding a task
    err = capfd.readouterr().err
    assert "Traceback" not in err and "RunInterrupted" not in err, err


@pytest.fixture(scope="module")
def short_run():
    return tp.simulate(tp.load_robot("two_link"), tp.TDC(), duration=0.05)


# --- F3: plot(t_max=...) is checked at the call ----------------------------------------------


@pytest.mark.parametrize("t_max", ["1", -1, 0, 0.0, float("nan"), float("inf"), True, [1.0]])
def test_a_bad_t_max_is_one_parameter_error(short_run, t_max):
    pytest.importorskip("matplotlib")
    with pytest.raises(tp.ParameterError, match=r"plot\(\) takes t_max as a number of seconds > 0"):
        short_run.plot(t_max=t_max)


def test_a_good_t_max_sets_the_time_axis(short_run):
    pytest.importorskip("matplotlib")
    plot = short_run.plot(panels=("q",), t_max=np.float64(0.03))
    assert all(ax.get_xlim() == (0.0, 0.03) for ax in np.ravel(plot.axes))


# --- F2: view() checks ee_frame= and its flags at the call ----------------------------------


def test_view_refuses_an_unknown_ee_frame_at_the_call(short_run):
    frame = r"unknown end-effector frame 'tool'\. Valid choices: .*tip"
    with pytest.raises(tp.ConfigError, match=frame):
        short_run.view(ee_frame="tool")
    assert short_run.view(ee_frame="tip").viewer.options.ee_frame == "tip"  # a real frame


@pytest.mark.parametrize("option", ["loop", "ghost", "traces"])
def test_view_takes_its_flags_as_booleans(short_run, option):
    with pytest.raises(tp.ConfigError, match=rf"view\(\) takes {option} as True or False"):
        short_run.view(**{option: "no"})


def test_view_takes_ee_frame_as_text(short_run):
    with pytest.raises(tp.ConfigError, match="takes ee_frame as a frame name"):
        short_run.view(ee_frame=3)


# --- F9: messages reached from Python name the keyword, not the command line's flag ---------


def _no_flag(message: str) -> None:
    assert "--" not in message, message


def test_save_html_errors_name_the_path_not_html(short_run, tmp_path):
    view = short_run.view()
    (tmp_path / "adir").mkdir()
    (tmp_path / "real.html").write_text("x")
    (tmp_path / "alink.html").symlink_to(tmp_path / "real.html")
    bad = [tmp_path / "adir", tmp_path / "alink.html", tmp_path / "nofolder" / "x.html"]
    if Path("/dev/null").exists():
        bad.append(Path("/dev/null"))
    for path in bad:
        with pytest.raises(tp.ConfigError) as err:
            view.save_html(path)
        assert str(err.value).startswith("save_html() path "), err.value
        _no_flag(str(err.value))
    assert (tmp_path / "real.html").read_text() == "x"  # never written through the link


def test_save_html_names_the_flag_on_the_command_line(tmp_path):
    from tdefx_pin.viewer import check_html_path
    from tdefx_pin.wording import command_line_wording

    with command_line_wording(), pytest.raises(tp.ConfigError, match=r"^--html .* is a directory"):
        check_html_path(tmp_path)


def test_an_unanswered_meshcat_server_names_serves_keyword():
    pytest.importorskip("zmq")
    from tdefx_pin.exceptions import ViewerError
    from tdefx_pin.viewer.server import MeshcatConnection

    connection = MeshcatConnection("tcp://127.0.0.1:1", timeout=0.2)
    with pytest.raises(ViewerError, match=r"call serve\(\) without zmq_url="):
        connection.web_url()


def test_a_bad_worker_count_and_a_missing_dask_name_the_keywords(monkeypatch):
    from tdefx_pin.sweep.backends import DaskBackend, ProcessBackend

    with pytest.raises(tp.ConfigError, match=r"^workers= must be >= 1, got -1"):
        ProcessBackend(-1)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # as if not installed
    with pytest.raises(tp.ConfigError, match=r'^backend="dask" needs dask\.distributed'):
        DaskBackend(1)


def test_a_folder_of_two_comparisons_says_how_to_fix_it_in_python(tmp_path):
    robot = tp.load_robot("two_link")
    one = tp.compare(robot, [tp.TDC(), tp.CTC()], duration=0.01)
    two = tp.compare(robot, [tp.TDC(), tp.CTC()], duration=0.02)
    one.save(tmp_path / "one")
    two.save(tmp_path / "two")
    (tmp_path / "one" / "compare.csv").write_bytes((tmp_path / "two" / "compare.csv").read_bytes())
    with pytest.raises(tp.ConfigError, match="holds files of two comparisons") as err:
        tp.Comparison.load(tmp_path / "one")
    assert "save() replaces the folder whole" in str(err.value)
    _no_flag(str(err.value))


def test_a_result_whose_arrays_changed_says_how_to_rerun_it_in_python(short_run, tmp_path):
    from .catalogue.trust_files import double_the_saved_torques

    short_run.save(tmp_path / "o")
    double_the_saved_torques(tmp_path / "o" / "timeseries.npz")
    with pytest.raises(tp.ConfigError, match="changed after the run") as err:
        tp.SimulationResult.load(tmp_path / "o")
    assert "tp.run_spec(tp.RunSpec.from_dict(summary['spec']))" in str(err.value)
    _no_flag(str(err.value))


def test_an_idle_motor_inertia_points_at_load_robots_armature(caplog):
    robot = tp.load_robot("two_link")
    tp.simulate(robot, tp.TDC(), duration=0.01, scenario_params={"motor_inertia": 0.3})
    idle = [r.getMessage() for r in caplog.records if "motor_inertia is set" in r.getMessage()]
    assert idle and "load_robot(..., armature=[...])" in idle[0], idle
    _no_flag(idle[0])


# --- F4: a wrong metric name says "Did you mean" (and is still a KeyError) ------------------


def test_a_misspelt_metric_is_an_unknown_key_error_with_the_close_match(short_run):
    with pytest.raises(tp.UnknownKeyError) as err:
        short_run.metrics["rms_eror"]
    assert isinstance(err.value, KeyError) and isinstance(err.value, tp.TdefxError)
    assert str(err.value).startswith("unknown metric 'rms_eror'. Did you mean 'rms_error'")
    assert short_run.metrics.get("rms_eror") is None  # dict habits unchanged
    assert short_run.metrics is short_run.summary["metrics"]  # the summary's own dict
    assert short_run.metrics["rms_error"] == short_run.summary["metrics"]["rms_error"]


def test_a_reloaded_result_has_the_same_metrics_mapping(short_run, tmp_path):
    short_run.save(tmp_path / "o")
    again = tp.SimulationResult.load(tmp_path / "o")
    assert again.metrics == short_run.metrics
    with pytest.raises(KeyError, match="Did you mean 'settling_time'"):
        again.metrics["setling_time"]


def test_available_robots_takes_arms_only_as_a_boolean():
    with pytest.raises(tp.ConfigError, match="takes arms_only as True or False"):
        tp.available_robots(arms_only="yes")


def test_simulate_given_a_controller_class_says_to_build_it():
    with pytest.raises(tp.ConfigError, match=r"build it first, TDC\(\)"):
        tp.simulate(tp.load_robot("two_link"), tp.TDC, duration=0.01)


# --- F10: a singular mass matrix offers the lock that tdefx-sim --list names ----------------

_FINGERS = ["bravo_finger1_joint", "bravo_finger2_joint"]


def test_a_massless_gripper_offers_lock_with_its_massless_joints():
    from tdefx_pin.wording import command_line_wording

    with pytest.raises(tp.RobotLoadError, match="mass matrix is singular") as err:
        tp.load_robot("bravo7_gripper")
    assert f"lock them with lock={_FINGERS!r} (load_robot)" in str(err.value)
    with command_line_wording(), pytest.raises(tp.RobotLoadError) as cli:
        tp.load_robot("bravo7_gripper")
    assert f"--lock {','.join(_FINGERS)}" in str(cli.value)
    assert tp.load_robot("bravo7_gripper", lock=_FINGERS).nv == 6  # the offered fix loads


# --- F8: a stop after the last run does not promise a resume that has nothing to do ----------


def test_a_stop_after_the_last_run_says_nothing_is_left(tmp_path):
    from tdefx_pin.sweep import SweepSpec, parse_axis, run_sweep

    def stop_at_the_end(p):
        if p.total and p.done == p.total:
            raise KeyboardInterrupt

    spec = SweepSpec("two_link", [parse_axis("initial_error_scale=0.5,1")],
                     simulation={"duration": 0.01})  # fmt: skip
    with pytest.raises(tp.RunInterrupted) as stop:
        run_sweep(spec, tmp_path / "o", backend="serial", progress=stop_at_the_end)
    report = stop.value.result
    assert report.complete and report.counts == {"ok": 2}
    assert report.status == "ok"  # the sweep is whole: the report it earned (outside test 31 F8)
    assert "after 2 of 2 runs" in str(stop.value)
    assert "nothing is left to resume" in str(stop.value) and "finishes it" not in str(stop.value)


def test_the_sweep_commands_stop_line_after_the_last_run(tmp_path):
    from tdefx_pin.sweep.cli import stopped_line
    from tdefx_pin.sweep.runner import SweepReport

    (tmp_path / "summary.csv").write_text("run_id\n")
    done = SweepReport(tmp_path, 2, 0, {"ok": 2}, 1.0, "serial", "interrupted")
    line = stopped_line(tp.RunInterrupted("x", done), tmp_path, "after 1.0 s")
    assert "every run is recorded" in line and "--resume" not in line, line
    half = SweepReport(tmp_path, 2, 0, {"ok": 1}, 1.0, "serial", "interrupted")
    assert "--resume to finish" in stopped_line(tp.RunInterrupted("x", half), tmp_path, "")


# --- F5: a robot whose default run is untrusted is listed with the substeps it needs --------


def test_tiago_is_listed_like_z1_and_xarm7():
    from tdefx_pin.robot import robot_statuses

    record = {name: rest for name, *rest in robot_statuses()[0]}
    for name in ("tiago", "z1", "xarm7"):
        status, flags, note = record[name]
        assert status == "needs" and flags.startswith("--substeps ") and "untrusted" in note
        assert name not in tp.available_robots()


@pytest.mark.slow
def test_tiagos_record_is_what_its_default_run_gives():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import check_robots  # from scripts/, as tests/test_check_robots.py imports it

    from tdefx_pin.robot import robot_statuses

    record = {name: tuple(rest) for name, *rest in robot_statuses()[0]}
    assert check_robots.check("tiago", duration=0.02) == record["tiago"]


# --- F11: the inset's title does not sit on its y offset text ("1e-5") ------------------------


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_the_inset_title_clears_the_offset_text():
    pytest.importorskip("matplotlib")
    run = tp.simulate(tp.load_robot("two_link"), tp.TDEFxFSMC(), duration=2.0, log_every=20)
    small = {**run.arrays, "error": run.arrays["error"] * 1e-3}  # late errors ~1e-6: "1e-6"
    plt = pytest.importorskip("matplotlib.pyplot")
    _, axes = plt.subplots(1, 2, figsize=(4.5, 2.5), dpi=70)  # narrow insets, as on 3+ joints
    plot = tp.SimulationResult(small, run.summary).plot(panels=("error",), ax=axes)
    plot.figure.canvas.draw()
    renderer = plot.figure.canvas.get_renderer()
    checked = 0
    for host, inset in zip(np.ravel(plot.axes), np.ravel(plot.insets), strict=True):
        offset = inset.yaxis.get_offset_text()
        titles = [t for t in (inset.title, inset._left_title, inset._right_title) if t.get_text()]
        assert titles, "the inset says its window"
        if not offset.get_text():
            continue
        checked += 1
        top = inset.get_window_extent(renderer).y1
        for title in titles:
            box = title.get_window_extent(renderer)
            assert not _overlap(box, offset.get_window_extent(renderer)), title.get_text()
            assert not _overlap(box, host.title.get_window_extent(renderer)), title.get_text()
            assert box.y0 - top < 6, "the window's label is pushed up, away from its inset"
    assert checked, "no inset with an offset text: the case does not test the collision"


# --- F12: the python blocks of the Python API guide run in order as one script ---------------


def _undefined_names(blocks: list[str]) -> list[tuple[int, str]]:
    """Names a block reads that neither it nor an earlier block defines (nor Python does)."""
    import ast
    import builtins

    defined = set(dir(builtins))
    missing = []
    for i, block in enumerate(blocks):
        tree = ast.parse(block)
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                defined |= {(a.asname or a.name).split(".")[0] for a in node.names}
            elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                defined.add(node.name)
            elif isinstance(node, ast.arg):
                defined.add(node.arg)
            elif isinstance(node, ast.ExceptHandler) and node.name:
                defined.add(node.name)
            elif isinstance(node, ast.Name) and not isinstance(node.ctx, ast.Load):
                defined.add(node.id)
        loads = [
            n for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)
        ]
        missing += [(i + 1, n.id) for n in loads if n.id not in defined]
    return missing


def test_the_python_api_guide_defines_every_name_it_uses():
    text = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "python_api.md").read_text()
    blocks = re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)
    assert len(blocks) >= 5
    assert _undefined_names(blocks) == []
    assert _undefined_names(["x = 1", "paper.plot()"]) == [(2, "paper")]  # the check can fail
