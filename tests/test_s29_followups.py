"""Follow-ups of issue 22's review (session 29): compare's units, tdefx-sweep's compile notice,
compare's reference message, the exit code of a stop caught in code run from a string."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


# -- a stop that lands in code exec() runs from a string: exit 3, not death by SIGINT ------


@pytest.mark.parametrize("signame", ["SIGHUP", "SIGTERM", "SIGINT"])
def test_a_stop_caught_after_it_left_exec_code_keeps_the_programs_exit_code(tmp_path, signame):
    """``python -m tdefx_pin`` died by SIGINT (exit -2) after it printed its line, returned 3.

    CPython notes an unhandled KeyboardInterrupt when one leaves code that exec/eval runs
    from a string (numpy and numba import modules that way), even if it is caught further up,
    and ``python -m`` then ends by SIGINT. A stop handler of the CLIs raises it wherever the
    main thread is, so a SIGHUP ~1 s into tdefx-sim sometimes landed there.
    """
    (tmp_path / "fake_cli.py").write_text(textwrap.dedent(f"""\
        import signal, sys

        def _stop(signum, frame):
            raise KeyboardInterrupt

        def main(argv):
            signal.signal(signal.{signame}, _stop)
            try:  # as numba's `exec("from m import *")` while the stop lands
                exec("import signal; signal.raise_signal(signal.{signame})")
            except KeyboardInterrupt:
                print("fake: interrupted", file=sys.stderr)
                return 3
            return 0
        """))  # fmt: skip
    (tmp_path / "fake_main.py").write_text(
        "import sys\nfrom tdefx_pin.launch import launch\nsys.exit(launch('fake', 'fake_cli'))\n"
    )
    proc = subprocess.run([sys.executable, "-m", "fake_main"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, check=False)  # fmt: skip
    assert (proc.returncode, proc.stderr) == (3, "fake: interrupted\n")


def test_an_interrupt_that_escapes_main_still_ends_the_process_by_sigint(tmp_path):
    """The note is cleared only for what the program caught: an uncaught Ctrl-C stays one."""
    (tmp_path / "fake_cli.py").write_text("def main(argv):\n    raise KeyboardInterrupt\n")
    (tmp_path / "fake_main.py").write_text(
        "import sys\nfrom tdefx_pin.launch import launch\nsys.exit(launch('fake', 'fake_cli'))\n"
    )
    proc = subprocess.run([sys.executable, "-m", "fake_main"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, check=False)  # fmt: skip
    assert proc.returncode == -2 and "KeyboardInterrupt" in proc.stderr


# A stop that lands in the first code tdefx-sim runs from a string once its own handlers are
# in (numba's import runs `exec("from m import *")`): the moment of the flaky SIGHUP, on cue.
_LAND_IN_EXEC = """\
import builtins, os, signal

_exec = builtins.exec


def _exec_with_a_stop(source, *args, **kwargs):
    handler = signal.getsignal(signal.SIGHUP)
    if isinstance(source, str) and getattr(handler, "__module__", "") == "tdefx_pin.cli":
        builtins.exec = _exec  # once
        open(os.environ["LANDED"], "w").write(source)
        source = "import os, signal; os.kill(os.getpid(), signal.SIGHUP)\\n" + source
    return _exec(source, *args, **kwargs)


builtins.exec = _exec_with_a_stop
"""


def test_a_sighup_in_code_run_from_a_string_stops_tdefx_sim_with_exit_3(tmp_path):
    """The flaky test's SIGHUP (exit -2 in 2 of 10 runs), made to land where it did."""
    hooks = tmp_path / "hooks"
    hooks.mkdir()
    (hooks / "sitecustomize.py").write_text(_LAND_IN_EXEC)
    landed = tmp_path / "landed.txt"
    path = [str(hooks), *filter(None, [os.environ.get("PYTHONPATH")])]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(path), "LANDED": str(landed)}
    proc = subprocess.run(
        [sys.executable, "-m", "tdefx_pin", str(REPO / "robots" / "two_link.urdf"),
         "--duration", "30", "--out", str(tmp_path / "o")],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert landed.exists(), "no code ran from a string after tdefx-sim's handlers: no test"
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.splitlines()[-1:] == ["tdefx-sim: interrupted (SIGHUP)"], proc.stderr


# -- compare's wrong arguments are said as compare's -----------------------------------------


class _OwnReference:
    def sample(self, t: float):
        return t


@pytest.mark.parametrize(
    ("kwargs", "accepted"),
    [
        ({"reference": object()}, "takes reference as a kind ('exponential', 'sinusoid') or "
                                  "tdefx_pin.ExponentialReference(...)"),
        ({"reference": 5}, "takes reference as a kind"),
        ({"reference": [0.1, 0.2]}, "takes reference as a kind"),
        ({"reference": _OwnReference()}, "a reference of your own is not supported"),
        ({"scenario": 5}, "takes a scenario name (e.g. 'uncertain') or a Scenario"),
        ({"settings": "fast"}, "takes settings as tdefx_pin.SimulationSettings"),
        ({"initial": 3}, "takes initial as a dict"),
        ({"scenario_params": [1]}, "takes scenario_params as a dict"),
    ],
)  # fmt: skip
def test_compare_names_itself_and_what_fits_for_a_wrong_argument(two_link, kwargs, accepted):
    """compare(reference=object()) said "simulate() takes reference ..."."""
    import tdefx_pin as tp
    from tdefx_pin.exceptions import ConfigError

    ctrls = [tp.make_controller(n, robot=two_link) for n in ("tdc", "ctc")]
    with pytest.raises(ConfigError) as err:
        tp.compare(two_link, ctrls, duration=0.01, **kwargs)
    text = str(err.value)
    assert text.startswith("compare() takes ") and accepted in text, text
    assert "simulate()" not in text


def test_compare_names_itself_for_a_robot_name(two_link):
    import tdefx_pin as tp
    from tdefx_pin.exceptions import ConfigError

    ctrls = [tp.make_controller(n, robot=two_link) for n in ("tdc", "ctc")]
    with pytest.raises(ConfigError, match=r"^compare\(\) takes a Robot .*load_robot\('two_link'\)"):
        tp.compare("two_link", ctrls, duration=0.01)


# -- tdefx-sweep says a real compile in one line, as tdefx-sim does --------------------------


def _sweep_argv(out: Path, *extra: str) -> list[str]:
    return [str(REPO / "robots" / "two_link.urdf"), "--vary", "initial_error_scale=0.5,2",
            "--duration", "0.01", "--out", str(out), *extra]  # fmt: skip


@pytest.mark.parametrize(("backend", "quiet"), [("serial", False), ("serial", True),
                                                ("batch", False)])  # fmt: skip
def test_tdefx_sweep_says_a_compile_once_unless_quiet(tmp_path, backend, quiet):
    """tdefx-sweep set the package's loggers to ERROR: a compile was never said."""
    from tdefx_pin.compile_notice import BATCH_COMPILE_NOTICE
    from tdefx_pin.engine.jit import compiled
    from tdefx_pin.simulator import COMPILE_NOTICE

    from .test_nb28_compile_notice import stderr_lines_of

    if not compiled():
        pytest.skip("plain Python compiles nothing")
    argv = _sweep_argv(tmp_path / "o", "--backend", backend, *(["--quiet"] if quiet else []))
    notice = BATCH_COMPILE_NOTICE if backend == "batch" else COMPILE_NOTICE  # its own cost
    expected = [] if quiet else [f"tdefx-sweep: {notice}"]  # one line for two runs
    assert stderr_lines_of("tdefx_pin.sweep.cli", argv) == expected


def test_tdefx_sweep_on_an_empty_cache_says_it_once_for_its_workers_and_then_never(tmp_path):
    """The real thing: two worker processes compile at once; one line, on stderr; a warm cache
    says nothing."""
    from tdefx_pin.engine.jit import compiled
    from tdefx_pin.simulator import COMPILE_NOTICE

    if not compiled():
        pytest.skip("plain Python compiles nothing")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "TDEFX_PIN_FAST": "1"}
    runs = []
    for out in ("cold", "warm"):
        argv = _sweep_argv(tmp_path / out, "--backend", "process", "--workers", "2")
        cmd = [sys.executable, "-m", "tdefx_pin.sweep", *argv]
        runs.append(subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900,
                                   check=False))  # fmt: skip
    cold, warm = runs
    assert cold.returncode == 0, cold.stderr[-2000:]
    assert cold.stderr.splitlines() == [f"tdefx-sweep: {COMPILE_NOTICE}"]
    assert warm.returncode == 0 and warm.stderr == "", warm.stderr[-2000:]


# -- compare on an arm with revolute and prismatic joints: one unit string per column -------


@pytest.fixture(scope="module")
def mixed_comparison(tmp_path_factory):
    import tdefx_pin as tp

    from .test_nb28_sweep_units import MIXED  # joints: revolute, prismatic, revolute

    pytest.importorskip("pandas")
    urdf = tmp_path_factory.mktemp("mixed") / "mixed3.urdf"
    urdf.write_text(MIXED)
    robot = tp.load_robot(urdf)
    ctrls = [tp.make_controller(n, robot=robot) for n in ("tdc", "ctc")]
    return tp.compare(robot, ctrls, "nominal", duration=0.02)


def test_compare_frame_of_a_mixed_arm_has_one_column_per_kind(mixed_comparison):
    """Comparison.to_dataframe() labelled its columns 'rad|m', 'N m|N', 'rad|m/s^2'."""
    from tdefx_pin.metric_table import compare_metrics, kind_dependent

    pd = pytest.importorskip("pandas")
    df = mixed_comparison.to_dataframe()
    units, notes = df.attrs["units"], df.attrs["notes"]
    assert all("|" not in u for u in units.values()), units
    dependent = [m.name for m in compare_metrics() if kind_dependent(m)]
    assert {"rms_error", "max_abs_torque", "tde_rms_error"} <= set(dependent)
    for name in dependent:
        assert (
            df[name].isna().all() and name not in units and "revolute and prismatic" in notes[name]
        )
        for (controller, joint), row in df.iterrows():
            result = mixed_comparison.results[controller]
            j = result.summary["joint_names"].index(joint)
            value = result.metrics[name][j]
            mine, other = (
                ("prismatic", "revolute") if joint == "slider" else ("revolute", "prismatic")
            )
            got = row[f"{name}_{mine}"]
            assert pd.isna(got) if value is None else got == value, (name, joint)
            assert pd.isna(row[f"{name}_{other}"])  # not this kind's row
    assert (units["rms_error_revolute"], units["rms_error_prismatic"]) == ("rad", "m")
    assert (units["max_abs_torque_revolute"], units["max_abs_torque_prismatic"]) == ("N m", "N")
    assert (units["tde_rms_error_revolute"], units["tde_rms_error_prismatic"]) == (
        "rad/s^2",
        "m/s^2",
    )
    assert units["settling_time"] == "s" and "settling_time" not in notes
    cols = list(df.columns)
    assert cols.index("rms_error_revolute") == cols.index("rms_error") + 1  # beside it


def test_compare_frame_of_a_single_kind_arm_keeps_the_csv_columns(two_link):
    import tdefx_pin as tp
    from tdefx_pin.metric_table import compare_metrics

    pytest.importorskip("pandas")
    ctrls = [tp.make_controller(n, robot=two_link) for n in ("tdc", "ctc")]
    df = tp.compare(two_link, ctrls, "uncertain", duration=0.02).to_dataframe()
    assert list(df.columns) == ["status", *(m.name for m in compare_metrics())]
    assert "notes" not in df.attrs and df.attrs["units"]["tde_rms_error"] == "rad/s^2"


def test_compare_table_of_a_mixed_arm_prints_one_unit_line_per_kind(mixed_comparison):
    """The printed compare table said '[rad|m]', '[N m|N]', '[rad|m/s^2]'."""
    from tdefx_pin.compare import format_comparison

    text = format_comparison(mixed_comparison)
    lines = text.splitlines()
    assert "rad|m" not in text and "N m|N" not in text
    at = next(i for i, ln in enumerate(lines) if ln.startswith("controller"))
    revolute, prismatic = lines[at + 1].split(), lines[at + 2].split()
    assert revolute[:4] == ["revolute", "[rad]", "[rad]", "[rad]"]
    assert prismatic[:4] == ["prismatic", "[m]", "[m]", "[m]"]
    assert "[rad/s^2]" in revolute and "[m/s^2]" in prismatic and "[N]" in prismatic
    assert "prismatic joints slider" in lines[-1] or any("joints slider" in ln for ln in lines)


def test_the_report_of_a_mixed_arm_has_one_unit_column_per_kind(tmp_path):
    """tdefx-sim's report printed 'rad|m', 'N m|N' and 'rad|m/s^2' (revolute part: rad)."""
    import tdefx_pin as tp
    from tdefx_pin.metric_table import report_metrics, unit_in
    from tdefx_pin.report import format_summary

    from .test_nb28_sweep_units import MIXED

    urdf = tmp_path / "mixed3.urdf"
    urdf.write_text(MIXED)
    robot = tp.load_robot(urdf)
    text = format_summary(tp.simulate(robot, tp.make_controller("tdc", robot=robot), "nominal",
                                      duration=0.02))  # fmt: skip
    assert "rad|m" not in text and "N m|N" not in text
    lines = text.splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.startswith("metric"))
    head = lines[at]
    assert head.split()[1:] == ["revolute", "prismatic", "shoulder", "slider", "wrist"]
    rev, pri = head.index("revolute"), head.index("prismatic")
    metrics = report_metrics()
    for metric, row in zip(metrics, lines[at + 1 : at + 1 + len(metrics)], strict=True):
        units = [row[rev:pri].strip(), row[pri : pri + (pri - rev)].strip()]
        assert units == [unit_in(metric.unit, "rad", "N m"), unit_in(metric.unit, "m", "N")], row
    assert "prismatic joints slider" in text
