"""Messages a Python call gets name the call's arguments; plot(ax=...) says what it takes;
tdefx-sweep --quiet leaves out its routine note.

Before: ``load_robot`` of a floating-base or missing robot said "(tdefx-sim --list shows
them)", ``SimulationResult.save`` and ``run_sweep``/``load_sweep`` said "--out",
``resolve_spec(profile=...)`` said "--profile" and "tdefx-sim --list-profiles", also from
Python; ``plot(ax="x")`` said "ax has 1 Axes but the figure needs ... 8"; ``tdefx-sweep
--backend batch --quiet`` printed "WARNING ... runs not batched".
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import tdefx_pin as tp
from tdefx_pin import run_dir
from tdefx_pin.engine.jit import compiled
from tdefx_pin.exceptions import ConfigError, ParameterError, RobotLoadError
from tdefx_pin.sweep import SweepSpec, load_sweep, parse_axis, run_sweep
from tdefx_pin.wording import command_line_wording

from .catalogue.sweeps import set_summary_cell
from .conftest import TWO_LINK

#: What a Python caller cannot type (a file "written by tdefx-sweep" still names its writer).
_CLI_ONLY = ("tdefx-sim --", "--out", "--list", "--profile", "--resume")


def _python_words(text: str) -> None:
    assert not [w for w in _CLI_ONLY if w in text], text


def test_a_missing_urdf_names_available_robots(tmp_path):
    with pytest.raises(RobotLoadError) as err:
        tp.load_robot(tmp_path / "nope.urdf")
    _python_words(str(err.value))
    assert "tdefx_pin.available_robots() lists them" in str(err.value)
    with command_line_wording(), pytest.raises(RobotLoadError) as cli:
        tp.load_robot(tmp_path / "nope.urdf")
    assert "(tdefx-sim --list shows them)" in str(cli.value)


def test_a_profile_of_another_arm_names_the_keyword_and_list_profiles():
    robot = tp.load_robot(TWO_LINK)
    for name in ("real", "nonesuch"):
        with pytest.raises(ConfigError) as err:
            tp.resolve_spec(robot, profile=name)
        _python_words(str(err.value))
        assert "see tdefx_pin.profiles.list_profiles()" in str(err.value)
    with command_line_wording(), pytest.raises(ConfigError) as cli:
        tp.resolve_spec(robot, profile="real")
    assert "drop --profile (see tdefx-sim --list-profiles)" in str(cli.value)


@pytest.fixture(scope="module")
def paper_run():
    return tp.simulate(tp.load_robot(TWO_LINK), tp.TDC(), duration=0.005)


def test_a_result_that_cannot_be_saved_names_the_directory(paper_run, tmp_path, monkeypatch):
    def failing(path):
        raise OSError(13, "Permission denied")

    monkeypatch.setattr(run_dir, "_fsync_dir", failing)
    with pytest.raises(tp.TdefxError) as err:
        paper_run.save(tmp_path / "o")
    _python_words(str(err.value))
    assert str(err.value).endswith("choose a writable directory")


def test_a_sweep_folder_in_use_names_out_and_resume(tmp_path):
    spec = SweepSpec(str(TWO_LINK), [parse_axis("initial_error_scale=0.5,1")],
                     simulation={"duration": 0.005})  # fmt: skip
    out = tmp_path / "sw"
    run_sweep(spec, out, backend="serial")
    with pytest.raises(ConfigError) as err:
        run_sweep(spec, out, backend="serial")
    _python_words(str(err.value))
    assert "pass resume=True to continue it or choose another folder" in str(err.value)
    (out / "summary.csv").write_bytes(b"\xff\xfe not text")
    with pytest.raises(ConfigError) as bad:
        load_sweep(out)
    _python_words(str(bad.value))


@pytest.mark.parametrize("ax", ["x", [1, 2], 3.0])
def test_plot_into_something_that_is_not_axes_says_what_ax_takes(paper_run, ax):
    pytest.importorskip("matplotlib")
    with pytest.raises(ParameterError, match=r"^ax= \(or axes=\) takes matplotlib Axes, one "
                       r"or an array of them .* not (str 'x'|int 1|float 3.0)$"):  # fmt: skip
        paper_run.plot(ax=ax)


def test_plot_into_too_few_axes_still_counts_them(paper_run):
    plt = pytest.importorskip("matplotlib.pyplot")
    fig, axes = plt.subplots(2, 2)
    with pytest.raises(ParameterError, match="ax has 4 Axes but the figure needs 4 panel rows"):
        paper_run.plot(ax=axes)
    plt.close(fig)


def _sweep(tmp_path, *extra: str) -> subprocess.CompletedProcess[str]:
    args = [str(TWO_LINK), "--vary", "initial_error_scale=0.5,1", "--duration", "0.005",
            "--out", str(tmp_path / "sw"), *extra]  # fmt: skip
    return subprocess.run([sys.executable, "-m", "tdefx_pin.sweep.cli", *args],
                          capture_output=True, text=True, timeout=300, check=False,
                          env={**os.environ, "COLUMNS": "200"})  # fmt: skip


@pytest.mark.parametrize("quiet", [False, True])
def test_the_not_batched_note_is_routine_under_quiet(tmp_path, quiet):
    proc = _sweep(tmp_path, "--set", "substeps=2", "--backend", "batch",
                  *(["--quiet"] if quiet else []))  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    why = "substeps > 1" if compiled() else "the kernels run as plain Python"  # the first reason
    note = f"2 runs not batched ({why}"
    assert (note in proc.stderr) is not quiet, proc.stderr
    assert ("on the process backend" in proc.stderr) is not quiet


def test_quiet_still_shows_a_real_warning(tmp_path):
    assert _sweep(tmp_path, "--backend", "serial", "--quiet").returncode == 0
    set_summary_cell(tmp_path / "sw", "r0001", "initial_error_scale", "7.0")
    proc = _sweep(tmp_path, "--backend", "batch", "--quiet", "--resume")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "dropped the rows of 1 run (r0001)" in proc.stderr, proc.stderr
