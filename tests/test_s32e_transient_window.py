"""A run that ends before ``transient`` says so, and its after-transient window is not inverted.

An outside tester's report: ``duration = 0.5`` with the default ``transient = 1`` gave every
``*_after_transient`` metric null and ``transient_window_s = [1.0, 0.4999]`` (its start after
its end) without a word. One warning now names the setting (``transient=`` in Python,
``--set transient=`` on the command line) and the window's end is null when no step reaches it.
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys

import numpy as np

import tdefx_pin as tp
from tdefx_pin.report import format_summary

from .conftest import TWO_LINK

AFTER = "after the run's last control step (t = 0.4999 s): no step is scored after the transient"


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING
            and "transient" in r.getMessage()]  # fmt: skip


def test_python_warns_once_naming_the_keyword_and_the_window_has_no_end(caplog):
    with caplog.at_level(logging.WARNING):
        res = tp.simulate(tp.load_robot("two_link"), tp.TDEFxFSMC(), duration=0.5)
    said = _warnings(caplog)
    assert len(said) == 1, said
    assert AFTER in said[0] and "transient=0.25 (simulate)" in said[0]
    m = res.metrics
    assert m["transient_window_s"] == [1.0, None]
    assert m["rms_error_after_transient"] == [None, None]
    assert m["tde_rms_error_after_transient"] == [None, None]
    assert res.status == "ok"


def test_no_warning_when_a_step_reaches_the_transient(caplog):
    """The last step t = 0.4999 s at transient = 0.4999: the window holds that one step."""
    with caplog.at_level(logging.WARNING):
        res = tp.simulate(tp.load_robot("two_link"), tp.TDEFxFSMC(), duration=0.5,
                          transient=0.4999)  # fmt: skip
    assert _warnings(caplog) == []
    m = res.metrics
    assert m["transient_window_s"] == [0.4999, 0.4999]
    assert all(np.isfinite(m["rms_error_after_transient"]))


def test_the_cli_says_it_in_one_stderr_line_naming_the_flag(tmp_path):
    """The real command line (a process of its own: its stderr as a user sees it)."""
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "tdefx_pin", str(TWO_LINK), "--duration", "0.5",
                           "--out", str(out)], capture_output=True, text=True, timeout=600,
                          check=True)  # fmt: skip
    err = done.stderr
    assert "transient" not in done.stdout.replace("t >= 1 s", "")
    lines = [line for line in err.splitlines() if "transient" in line]
    assert len(lines) == 1, err
    assert AFTER in lines[0] and "--set transient=0.25" in lines[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["metrics"]["transient_window_s"] == [1.0, None]
    # the run folder with a null window end loads and reports
    again = tp.SimulationResult.load(out)
    assert again.metrics["transient_window_s"] == [1.0, None]
    assert "RMS error, t >= 1 s" in format_summary(again)
