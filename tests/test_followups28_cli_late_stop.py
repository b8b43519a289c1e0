"""A stop signal in tdefx-sim's clean-up, after the run was written, is one line and exit 3.

Before: a SIGTERM that landed in ``main``'s ``finally`` (releasing ``--out``, giving back the
handlers) raised ``KeyboardInterrupt`` out of ``main``: a traceback and exit 130, although
the run's files were complete. A small driver imports ``tdefx_pin.cli``, makes a step of the
clean-up (or the writer) raise a real SIGTERM, and runs ``main``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tdefx_pin as tp

from .conftest import ROOT

_DRIVER = """
import signal, sys
import tdefx_pin.cli as cli
import tdefx_pin.result as result
from tests.test_followups28_cli_late_stop import signal_in_clean_up
where = sys.argv.pop(1)
if where == "clean-up":
    signal_in_clean_up(cli)
elif where == "writer":
    real_write = result.SimulationResult.write_files
    def write(self, folder):
        signal.raise_signal(signal.SIGTERM)
        real_write(self, folder)
    result.SimulationResult.write_files = write
sys.exit(cli.main(sys.argv[1:]))
"""


def signal_in_clean_up(cli: Any) -> None:
    """Make ``cli``'s second release of ``--out`` (main's own, in its clean-up after the
    answer) raise a real SIGTERM first."""
    real_release, calls = cli._release_out, []

    def release() -> None:
        calls.append(1)
        if len(calls) == 2:
            signal.raise_signal(signal.SIGTERM)
        real_release()

    cli._release_out = release


def _tdefx_sim(where: str, out: Path) -> subprocess.CompletedProcess[str]:
    args = ["two_link", "--duration", "0.05", "--set", "transient=0", "--out", str(out)]
    return subprocess.run([sys.executable, "-c", textwrap.dedent(_DRIVER), where, *args],
                          capture_output=True, text=True, timeout=300, check=False, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})  # fmt: skip


def _complete(out: Path) -> None:
    """Both files, their digests agreeing, the whole 0.05 s run."""
    loaded = tp.SimulationResult.load(out)  # checks the run_digest of the arrays read
    assert loaded.status == "ok"
    assert abs(loaded.summary["simulated_time"] - 0.05) < 1e-9
    assert np.all(np.isfinite(loaded.arrays["error"]))


def test_sigterm_in_the_clean_up_is_one_line_and_exit_3(tmp_path):
    proc = _tdefx_sim("clean-up", tmp_path / "o")
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert proc.returncode == 3, proc.stderr[-2000:]  # was 130 with a traceback
    assert proc.stderr.strip().splitlines() == [
        "tdefx-sim: terminated (SIGTERM) after the run finished; what it wrote is complete"
    ], proc.stderr  # fmt: skip
    assert "results written to" in proc.stdout
    _complete(tmp_path / "o")


def test_sigterm_while_writing_keeps_the_files_whole(tmp_path):
    proc = _tdefx_sim("writer", tmp_path / "o")
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert proc.returncode == 3, proc.stderr[-2000:]
    assert proc.stderr.strip().splitlines()[-1] == "tdefx-sim: terminated (SIGTERM)"
    _complete(tmp_path / "o")


@pytest.mark.parametrize("late", [False, True])
def test_main_gives_back_the_handlers_and_leaves_no_stop_behind(tmp_path, monkeypatch, late):
    """In-process: after main, the handlers are the caller's again and no stop is pending
    (a later simulate() in the same process runs to the end)."""
    import tdefx_pin.cli as cli
    from tdefx_pin.stop import stop_requested

    if late:
        monkeypatch.setattr(cli, "_release_out", cli._release_out)  # given back after the test
        signal_in_clean_up(cli)
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)}
    code = cli.main(["two_link", "--duration", "0.01", "--out", str(tmp_path / "o"), "--quiet"])
    assert code == (3 if late else 0)
    assert {s: signal.getsignal(s) for s in before} == before
    assert not stop_requested()
    assert tp.simulate(tp.load_robot("two_link"), tp.TDC(), duration=0.01).status == "ok"
