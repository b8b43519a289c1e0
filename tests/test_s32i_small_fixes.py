"""Small fixes of an outside review (fixer s32i): what a message says and which names are public.

- An unchecked ``--rerun-urdf`` URDF is ``RerunUrdf.warning`` (shown even with ``--quiet``),
  not a notice the command line picked out by matching its text.
- An integer setting repeats at most the start of a huge value in its one-line error.
- A linspace count or ``--samples`` above the sweep's run limit is told that limit, not 2**63-1.
- ``overrides.ascii_int``, a second integer reader nothing used, is gone.
- ``spec.build.robot_mismatch`` is public (in ``__all__``) and says the fix in the caller's words.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import tdefx_pin as tp
import tdefx_pin.overrides as overrides
import tdefx_pin.spec.build as build
from tdefx_pin.cli import main
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.settings import read_integer
from tdefx_pin.spec.arm import robot_spec_of
from tdefx_pin.sweep import parse_axis
from tdefx_pin.sweep.cli import main as sweep_main
from tdefx_pin.sweep.spec import MAX_RUNS
from tdefx_pin.wording import command_line_wording

ROOT = Path(__file__).resolve().parents[1]
TWO_LINK = ROOT / "robots" / "two_link.urdf"


def test_an_unchecked_rerun_urdf_is_warned_under_quiet(tmp_path, capsys):
    (tmp_path / "arm").mkdir()
    shutil.copyfile(TWO_LINK, tmp_path / "arm" / "arm.urdf")
    result = tp.simulate(tp.load_robot(tmp_path / "arm" / "arm.urdf"), tp.TDEFxFSMC(),
                         duration=0.002)  # fmt: skip
    summary = json.loads(json.dumps(result.summary))
    summary.pop("inputs")  # an old summary: nothing to check the URDF against
    (tmp_path / "arm").rename(tmp_path / "moved")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "summary.json").write_text(json.dumps(summary))
    capsys.readouterr()
    main(["--rerun", str(tmp_path / "run"), "--rerun-urdf", str(tmp_path / "moved" / "arm.urdf"),
          "--quiet"])  # fmt: skip
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "not checked" in ln]
    assert len(lines) == 1 and lines[0].startswith("tdefx-sim: warning: "), lines


def test_a_huge_integer_is_cut_in_the_message():
    digits = "7" * 5000
    with pytest.raises(ConfigError) as err:
        read_integer("--seed", digits, 0, 2**63 - 1)
    text = str(err.value)
    assert len(text) < 200 and "5000 characters" in text and text.count("7") < 100, text[:300]
    for bad in ("1_" * 3000 + "x", "x" * 5000):  # the malformed-text lines are cut too
        with pytest.raises(ConfigError) as err:
            read_integer("--seed", bad, 0, 2**63 - 1)
        assert len(str(err.value)) < 250, str(err.value)[:300]
    with pytest.raises(ConfigError, match=r"<= 10, got 11$"):  # a short value stays whole
        read_integer("n", "11", 0, 10)


@pytest.mark.parametrize("count", [str(2**63), str(MAX_RUNS + 1)])
def test_a_linspace_count_above_the_run_limit_names_that_limit(count):
    with pytest.raises(ConfigError) as err:
        parse_axis(f"kd=linspace:1:2:{count}")
    text = str(err.value)
    assert f"{count} points is more than a sweep may have ({MAX_RUNS} runs)" in text, text
    assert "9223372036854775807" not in text
    assert len(parse_axis(f"kd=linspace:1:2:{MAX_RUNS}").values) == MAX_RUNS


@pytest.mark.parametrize("count", [str(2**63), str(MAX_RUNS + 1)])
def test_samples_above_the_run_limit_names_that_limit(count, tmp_path, capsys):
    capsys.readouterr()
    code = sweep_main([str(TWO_LINK), "--vary", "kd=30,40", "--samples", count,
                       "--out", str(tmp_path / "s"), "--dry-run"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and f"{MAX_RUNS} runs" in err and "9223372036854775807" not in err, err


def test_ascii_int_is_gone():
    assert not hasattr(overrides, "ascii_int") and "ascii_int" not in overrides.__all__


def test_robot_mismatch_is_public_and_worded_for_its_caller():
    assert "robot_mismatch" in build.__all__
    given = robot_spec_of(tp.load_robot(TWO_LINK))
    other = type(given)(**{**given.__dict__, "gravity": 1.0})
    python = build.robot_mismatch(given, other)
    assert "robot.gravity is" in python and "load_spec_robot(spec)" in python
    assert "--rerun-urdf" not in python
    with command_line_wording():
        cli = build.robot_mismatch(given, other)
    assert "--rerun-urdf PATH" in cli and "load_spec_robot" not in cli
