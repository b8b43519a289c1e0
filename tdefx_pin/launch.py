"""Start-up of ``tdefx-sim`` and ``tdefx-sweep``: a stop signal is answered from the first instant.

Importing the numerical stack (numpy, Pinocchio, numba) takes a second or more, several on a
loaded machine. The console scripts (and ``python -m tdefx_pin``, ``python -m tdefx_pin.sweep``)
enter here: SIGINT, SIGTERM and SIGHUP get a handler before the program's modules are imported,
so a stop during start-up ends the program with exit 3 and one line (nothing was written yet)
instead of Python's default (killed by the signal without a word). The handler only notes the
signal while the modules load (an exception raised inside a C extension's import would
surface as a broken ``ImportError``); the program stops once its modules are imported, before
``main`` runs; from then on until ``main`` has its own handlers, a signal stops it at once. A
second signal of the same kind during the imports ends the process at once. The program's
``main`` installs its own handlers as it starts. Only the interpreter's own start-up, before
any of the package's code runs (tens of milliseconds; about 0.2 s measured on a loaded
machine with an editable install, whose import hook is slow), is not covered.

This module imports only the standard library and the package's light modules (the package's
``__init__`` imports nothing heavy, see :mod:`tdefx_pin._lazy`).

Test hook: ``TDEFX_PIN_PAUSE=start-up:FILE`` (see :func:`tdefx_pin.run_dir.pause_point`) waits
with the handlers installed, before the program's modules are imported.
"""

from __future__ import annotations

import importlib
import logging
import os
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from .compile_notice import COMPILE_LOGGER
from .stop import request_stop, swallowed_stops_unsaid

__all__ = [
    "STOP_SIGNALS",
    "CompileNotice",
    "StartupStop",
    "forget_caught_interrupts",
    "launch",
    "sim",
    "stop_reason",
    "sweep",
]

EXIT_STOPPED = 3

#: The signals that stop a run or a sweep (SIGHUP: the terminal closed; where the OS has it).
STOP_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


def stop_reason(signum: int) -> str:
    """How a stop by ``signum`` is said: ``interrupted``, ``terminated (SIGTERM)``, ..."""
    if signum == signal.SIGINT:
        return "interrupted"
    if signum == signal.SIGTERM:
        return "terminated (SIGTERM)"
    return f"interrupted ({signal.Signals(signum).name})"


class StartupStop(KeyboardInterrupt):
    """A stop signal that arrived while the program was starting."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


#: The stop signals received during start-up.
_RECEIVED: list[int] = []
#: Whether the imports are done (a signal then raises at once).
_IMPORTED = [False]


def _on_stop(signum: int, frame: Any) -> None:
    """Note the signal (acted on once the imports are done); a second one ends the process."""
    request_stop()
    if _IMPORTED[0]:
        raise StartupStop(signum)
    _RECEIVED.append(signum)
    signal.signal(signum, signal.SIG_DFL)


def _check_stop() -> None:
    if _RECEIVED:
        raise StartupStop(_RECEIVED[0])


def _say(line: str) -> None:
    """Print ``line`` on stderr; a terminal that hung up (SIGHUP) cannot take it: no matter."""
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


class CompileNotice(logging.Handler):
    """Prints the engine's compile notice once, as ``<program>: compiling ...`` on stderr.

    The notice is a WARNING of logger :data:`COMPILE_LOGGER`, logged only when numba really
    compiles (never when every kernel loads from its cache); a sweep's process pool hands its
    workers' notices to the sweep's process (:mod:`tdefx_pin.sweep.backends`). While
    installed, that logger takes WARNING whatever the package's level (``tdefx-sweep`` sets
    the package's loggers to ERROR), ERROR under ``quiet`` (none), and passes its records
    nowhere else (no second ``WARNING tdefx_pin.compile: ...`` line). A TTY's or a pipe's
    stderr alike.

    Args:
        program: ``tdefx-sim`` or ``tdefx-sweep``, the line's first word.
        quiet: ``--quiet``: no line.
    """

    def __init__(self, program: str, quiet: bool = False) -> None:
        super().__init__(logging.WARNING)
        self.program = program
        self.quiet = quiet
        self.said = False
        self._before: tuple[int, bool] | None = None

    def emit(self, record: logging.LogRecord) -> None:
        """The first notice as this program's line; the later ones (other runs) not."""
        if not self.said:
            self.said = True
            _say(f"{self.program}: {record.getMessage()}")

    def install(self) -> None:
        """Answer the notice with this line until :meth:`remove`."""
        logger = logging.getLogger(COMPILE_LOGGER)
        self._before = (logger.level, logger.propagate)
        logger.setLevel(logging.ERROR if self.quiet else logging.WARNING)
        logger.addHandler(self)
        logger.propagate = False

    def remove(self) -> None:
        """Give the logger back as it was (``main`` may run in-process, e.g. in tests)."""
        logger = logging.getLogger(COMPILE_LOGGER)
        logger.removeHandler(self)
        if self._before is not None:
            logger.setLevel(self._before[0])
            logger.propagate = self._before[1]
            self._before = None


def launch(program: str, module: str, argv: Sequence[str] | None = None) -> int:
    """Install the start-up handlers, import ``module`` and return ``module.main(argv)``.

    Returns:
        The program's exit code; 3 if a stop signal arrived before its own handlers took over.
    """
    main_thread = threading.current_thread() is threading.main_thread()
    _RECEIVED.clear()
    _IMPORTED[0] = False
    previous = {s: signal.signal(s, _on_stop) for s in STOP_SIGNALS} if main_thread else {}
    with swallowed_stops_unsaid():  # a stop swallowed in a numba compile: no traceback
        try:
            if os.environ.get("TDEFX_PIN_PAUSE"):  # the test hook (run_dir is not light)
                from .run_dir import pause_point

                pause_point("start-up")
            _check_stop()
            main = importlib.import_module(module).main
            _IMPORTED[0] = True
            _check_stop()
            return int(main(argv))
        except StartupStop as exc:
            _say(f"{program}: {stop_reason(exc.signum)} during start-up; nothing was written")
            return EXIT_STOPPED
        finally:
            _IMPORTED[0] = False
            for signum, handler in previous.items():
                signal.signal(signum, handler)
            forget_caught_interrupts()


def forget_caught_interrupts() -> None:
    """Clear CPython's note of an interrupt that left code run from a string, then was caught.

    A stop handler raises ``KeyboardInterrupt`` wherever the main thread is. When it lands in
    code that ``exec``/``eval`` runs from a string (numpy and numba import modules that way,
    ``exec("from m import *")``), CPython notes an unhandled interrupt as the exception leaves
    that code, even though the program catches it further up; under ``python -m tdefx_pin``
    (and ``python -m tdefx_pin.sweep``) the interpreter then ends itself by SIGINT as it exits
    (exit -2 after the program printed its line and returned 3). CPython clears the note each
    time it starts running a string, so running an empty one here leaves the exit code the
    program's. An interrupt that really escapes (raised after this) is noted again. The
    programs' ``main`` functions call it too as they return, for ``python -m
    tdefx_pin.sweep.cli`` and other ways in that bypass :func:`launch` (a Ctrl-C during a
    batch sweep under load ended so, exit -2 after its line).
    """
    exec("pass", {})


def sim() -> int:
    """Entry point of ``tdefx-sim``."""
    return launch("tdefx-sim", "tdefx_pin.cli")


def sweep() -> int:
    """Entry point of ``tdefx-sweep``."""
    return launch("tdefx-sweep", "tdefx_pin.sweep.cli")
