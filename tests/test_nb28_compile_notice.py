"""The first (compiling) run says so in one line (issue 22 item 6, outside test F8).

The notice was ``log.info``: silent in a script or notebook with no logging set up, and in
``tdefx-sim`` whose stderr is not a terminal. Now it is a WARNING of ``tdefx_pin.compile``
(shown by logging's last-resort handler) and the CLI's own line, never on a cache load.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from tdefx_pin.engine.jit import compiled
from tdefx_pin.simulator import COMPILE_NOTICE

from .conftest import TWO_LINK

pytestmark = pytest.mark.skipif(not compiled(), reason="plain Python compiles nothing")

#: Runs ``make_engine`` inside a numba compile event, as a run on an empty cache does.
FAKE_COMPILE = """
import sys
from numba.core import event
import tdefx_pin.simulator as simulator
real = simulator.make_engine
def compiling_make_engine(run):
    with event.trigger_event("numba:compile", data={"dispatcher": None, "args": ()}):
        return real(run)
simulator.make_engine = compiling_make_engine
"""


def _python(code: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, env=env, check=False)  # fmt: skip


def test_a_compile_is_one_line_in_python_with_no_logging_set_up():
    run = (
        "import tdefx_pin as tp\n"
        "tp.simulate(tp.load_robot('two_link'), tp.TDC(), duration=0.01, transient=0)\n"
    )
    said = _python(FAKE_COMPILE + run)
    assert said.returncode == 0, said.stderr[-2000:]
    assert said.stderr.splitlines() == [COMPILE_NOTICE]  # last-resort handler: the message
    quiet = _python(FAKE_COMPILE + "import logging\n"
                    "logging.getLogger('tdefx_pin').setLevel('ERROR')\n" + run)  # fmt: skip
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr[-2000:]


def test_a_cached_run_says_nothing():
    run = (
        "import tdefx_pin as tp\n"
        "tp.simulate(tp.load_robot('two_link'), tp.TDC(), duration=0.01, transient=0)\n"
    )
    _python(run)  # fills the cache if this is the first run here
    again = _python(run)
    assert again.returncode == 0 and again.stderr == "", again.stderr[-2000:]


def stderr_lines_of(main_module: str, argv: list[str]) -> list[str]:
    """The stderr lines of ``main_module``'s ``main(argv)`` run with a faked compile per run."""
    code = FAKE_COMPILE + f"from {main_module} import main\nsys.exit(main(sys.argv[1:]))\n"
    said = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                          timeout=300, check=False)  # fmt: skip
    assert said.returncode == 0, said.stderr[-2000:]
    return said.stderr.splitlines()


@pytest.mark.parametrize("quiet", [False, True])
def test_the_cli_says_it_once_on_a_pipe_unless_quiet(tmp_path, quiet):
    argv = [str(TWO_LINK), "--duration", "0.01", "--set", "transient=0", "--controllers",
            "tdc,ctc", "--out", str(tmp_path / "o"), *(["--quiet"] if quiet else [])]  # fmt: skip
    expected = [] if quiet else [f"tdefx-sim: {COMPILE_NOTICE}"]  # one line for two runs
    assert stderr_lines_of("tdefx_pin.cli", argv) == expected


def test_compare_in_python_says_it_once_for_its_runs():
    """Logging's last-resort handler prints each WARNING: compare() says one for two laws."""
    code = FAKE_COMPILE + (
        "import tdefx_pin as tp\n"
        "robot = tp.load_robot('two_link')\n"
        "tp.compare(robot, [tp.TDC(), tp.CTC()], duration=0.01, transient=0)\n"
        "tp.simulate(robot, tp.TDC(), duration=0.01, transient=0)\n"  # a later call says it again
    )
    said = _python(code)
    assert said.returncode == 0, said.stderr[-2000:]
    assert said.stderr.splitlines() == [COMPILE_NOTICE, COMPILE_NOTICE]


def test_an_empty_cache_prints_the_notice_and_a_filled_one_does_not(tmp_path):
    """The real thing: tdefx-sim with stderr on a pipe, on an empty kernel cache, then again."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "TDEFX_PIN_FAST": "1"}
    argv = ["-m", "tdefx_pin", str(TWO_LINK), "--duration", "0.01", "--set", "transient=0"]
    first = subprocess.run([sys.executable, *argv], capture_output=True, text=True,
                           timeout=600, env=env, check=False)  # fmt: skip
    assert first.returncode == 0, first.stderr[-2000:]
    assert first.stderr.splitlines() == [f"tdefx-sim: {COMPILE_NOTICE}"]
    second = subprocess.run([sys.executable, *argv], capture_output=True, text=True,
                            timeout=600, env=env, check=False)  # fmt: skip
    assert second.returncode == 0 and second.stderr == "", second.stderr[-2000:]
