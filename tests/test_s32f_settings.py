"""Session 32f: settings read once and refused alike across layers and both tools.

The outside tester's list: a sweep's ``--config``/sidecar seed ignored without a word; a flag
and ``--set`` of one setting where the flag won silently; ``tdefx-sweep``'s integers read by
``int()`` (Arabic-Indic digits taken, no int64 ceiling, ``1e3`` refused); underscores Python
refuses in a literal accepted by the integer reader; a fraction above ``substeps``' range
called "more than 1000"; limit messages that rounded the value to the limit.
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import pytest

from tdefx_pin.exceptions import ConfigError, unknown_choice
from tdefx_pin.settings import MAX_SEED, integer_setting
from tdefx_pin.spec import resolve_spec
from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep
from tdefx_pin.sweep.cli import main as sweep_main
from tdefx_pin.sweep.spec import run_seed

ROBOTS = Path(__file__).resolve().parent.parent / "robots"
TWO_LINK = ROBOTS / "two_link.urdf"


# --- 1. a sweep's --config / sidecar seed ------------------------------------------------------


def test_a_sweeps_config_seed_is_refused_as_set_seed_is(tmp_path, capsys):
    config = tmp_path / "cs.toml"
    config.write_text("[simulation]\nseed = 7\n")
    argv = [str(TWO_LINK), "--duration", "0.01", "--out", str(tmp_path / "o"), "--config",
            str(config), "--dry-run"]  # fmt: skip
    assert sweep_main(argv) == 2
    err = capsys.readouterr().err
    assert "derives every run's seed from --seed; --config sets [simulation] seed = 7" in err
    with pytest.raises(ConfigError, match=r"config= sets \['simulation'\]\['seed'\] = 7"):
        SweepSpec(robot=str(TWO_LINK), axes=[], config={"simulation": {"seed": 7}})


def test_a_sidecar_seed_is_warned_about_and_no_run_uses_it(tmp_path, caplog):
    shutil.copy(TWO_LINK, tmp_path / "two_link.urdf")
    text = (ROBOTS / "two_link.toml").read_text()
    assert "\n[simulation]\n" in text
    (tmp_path / "two_link.toml").write_text(text.replace("\n[simulation]\n",
                                                         "\n[simulation]\nseed = 7\n"))  # fmt: skip
    spec = SweepSpec(robot=str(tmp_path / "two_link.urdf"), axes=[parse_axis("kd=30,40")],
                     controller="tdc", simulation={"duration": 0.01}, seed=3)  # fmt: skip
    with caplog.at_level(logging.WARNING, logger="tdefx_pin.sweep.runner"):
        plan = plan_sweep(spec)
    said = [r.getMessage() for r in caplog.records if "seed = 7" in r.getMessage()]
    assert said and "no run uses it" in said[0], caplog.text
    seeds = [json.loads(json.dumps(t.spec))["simulation"]["seed"] for t in plan.tasks]
    assert seeds == [run_seed(3, 0), run_seed(3, 1)]
    assert 7 not in seeds


# --- 2. a flag and --set of one setting -------------------------------------------------------


@pytest.mark.parametrize(
    ("flags", "sets", "message"),
    [({"seed": "5"}, ["seed=6"], "--seed 5 and --set seed=6 give seed two values"),
     ({"log_every": "3"}, ["log_every=2"], "--log-every 3 and --set log_every=2"),
     ({"substeps": "2"}, ["substeps=3"], "--substeps 2 and --set substeps=3"),
     ({"duration": 0.01}, ["duration=0.02"], "--duration 0.01 and --set duration=0.02"),
     ({"dt": 1e-4}, ["dt=2e-4"], "--dt 0.0001 and --set dt=2e-4"),
     ({"acceleration": "fd"}, ["acceleration=exact"], "--acceleration fd and --set")],
)  # fmt: skip
def test_a_flag_and_set_with_two_values_are_refused_in_either_order(flags, sets, message, capsys):
    from tdefx_pin.cli import main as sim_main

    key = next(iter(flags))
    flag = [f"--{key.replace('_', '-')}", str(flags[key])]
    base = [str(TWO_LINK), "--controller", "tdc"]
    if key != "duration":
        base += ["--duration", "0.01"]
    for argv in ([*base, "--set", sets[0], *flag], [*base, *flag, "--set", sets[0]]):
        assert sim_main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0] and "give it once" in err[0], err


def test_a_flag_and_set_with_one_value_agree():
    spec = resolve_spec(str(TWO_LINK), controller="tdc", sets=["seed=5", "duration=2e-2"],
                        flags={"seed": "5.0", "duration": 0.02})  # fmt: skip
    assert spec.simulation.seed == 5 and spec.simulation.duration == 0.02


def test_the_sweep_refuses_a_common_flag_and_set_with_two_values(tmp_path, capsys):
    argv = [str(TWO_LINK), "--duration", "0.01", "--set", "duration=0.02", "--out",
            str(tmp_path / "o"), "--dry-run"]  # fmt: skip
    assert sweep_main(argv) == 2
    assert "--duration 0.01 and --set duration=0.02 give duration two values" in \
        capsys.readouterr().err  # fmt: skip


# --- 3. tdefx-sweep's integers -------------------------------------------------------------------


def _dry(tmp_path: Path, *args: str) -> tuple[int, str, str]:
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    argv = [str(TWO_LINK), "--duration", "0.01", "--out", str(tmp_path / "o"), "--dry-run", *args]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = sweep_main(argv)
    return code, out.getvalue(), err.getvalue()


def test_the_sweeps_seed_is_read_as_tdefx_sims(tmp_path):
    code, out, _ = _dry(tmp_path, "--seed", "1e3")
    assert code == 0 and f"seed={run_seed(1000, 0)}" in out
    assert _dry(tmp_path, "--seed", "1_000")[1] == out
    code, out, _ = _dry(tmp_path, "--seed", str(MAX_SEED))
    assert code == 0 and f"seed={run_seed(MAX_SEED, 0)}" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [(("--seed", "١٢"), "--seed = '١٢' is not an integer (ASCII digits)"),
     (("--samples", "٢"), "--samples = '٢' is not an integer (ASCII digits)"),
     (("--workers", "٢"), "--workers = '٢' is not an integer (ASCII digits)"),
     (("--seed", "99999999999999999999999999"),
      f"--seed must be an integer >= 0 and <= {MAX_SEED}, got 99999999999999999999999999"),
     (("--seed", str(MAX_SEED + 1)), f"--seed must be an integer >= 0 and <= {MAX_SEED}"),
     (("--samples", "2.5"), "--samples must be an integer >= 1"),
     (("--samples", "0"), "--samples must be an integer >= 1"),
     (("--vary", "duration=linspace:0.01:0.02:١"),
      "--vary duration: the number of points = '١' is not an integer (ASCII digits)"),
     (("--vary", "duration=linspace:0.01:0.02:2.5"),
      "--vary duration: the number of points must be an integer >= 2"),
     (("--vary", "duration=linspace:0.0١:0.02:2"), "is not a number (ASCII digits)")],
)  # fmt: skip
def test_the_sweeps_integers_are_refused_as_tdefx_sims(tmp_path, args, message):
    code, out, err = _dry(tmp_path, *args)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and message in lines[0], (out, err)


def test_samples_written_as_an_exponent_counts_runs(tmp_path):
    code, out, _ = _dry(tmp_path, "--samples", "2e0")
    assert code == 0 and out.strip().splitlines()[-1] == "2 runs"


def test_python_sweep_seed_has_the_int64_ceiling():
    with pytest.raises(ConfigError, match="what an int64 holds"):
        SweepSpec(robot=str(TWO_LINK), axes=[], seed=MAX_SEED + 1)


# --- 4. underscores, as Python's literals ------------------------------------------------------

UNDERSCORES = ["1__0", "_10", "10_", "1_e3", "1e3_", "1e_3", "1_.0", "1._0", "+_1", "1_0",
               "1_000", "1e1_0", "1_0.0_0", "1_0e0"]  # fmt: skip


@pytest.mark.parametrize("text", UNDERSCORES)
def test_an_underscore_is_read_as_python_reads_a_float_literal(text):
    try:
        expected: float | None = float(text)
    except ValueError:
        expected = None
    try:
        got: int | None = integer_setting("seed", text)
    except ConfigError as exc:
        assert expected is None, f"{text!r} refused: {exc}"
        assert "underscore goes between two digits" in str(exc)
        return
    assert expected is not None and got == expected, text


def test_a_varied_log_every_with_a_stray_underscore_is_refused(tmp_path):
    code, _, err = _dry(tmp_path, "--vary", "log_every=_1,2")
    assert code == 2 and "got '_1': an underscore goes between two digits only" in err


# --- 5. integrality before the range -------------------------------------------------------------


@pytest.mark.parametrize("value", ["1000.5", 1000.5, "1500.5"])
def test_a_fraction_above_the_substeps_range_is_called_a_fraction(value):
    with pytest.raises(ConfigError) as info:
        integer_setting("substeps", value)
    assert "must be an integer >= 1 and <= 1000" in str(info.value)
    assert "more than" not in str(info.value)
    with pytest.raises(ConfigError, match="plant steps per control period is more than 1000"):
        integer_setting("substeps", "1001")


def test_read_integer_says_what_it_reads():
    from tdefx_pin.settings import read_integer

    assert read_integer("--workers", "4", 1, 10) == 4
    with pytest.raises(ConfigError, match=r"^--workers must be an integer >= 1 and <= 10, got 11$"):
        read_integer("--workers", "11", 1, 10)


# --- 7. a case-insensitive "Did you mean" --------------------------------------------------------


def test_a_name_in_another_case_is_suggested():
    assert "Did you mean 'panda'?" in unknown_choice("robot", "PANDA", ["panda", "ur5"])
    assert "Did you mean 'ur5'?" in unknown_choice("robot", "UR5", ["panda", "ur5"])
    assert "Did you mean" not in unknown_choice("robot", "QQQQ", ["panda", "ur5"])
