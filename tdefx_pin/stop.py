"""A stop request that survives a swallowed KeyboardInterrupt.

The CLI turns SIGINT and SIGTERM into ``KeyboardInterrupt`` so a run stops and keeps what it
computed. Python drops an exception raised by a signal handler while a destructor or a
garbage-collection callback runs ("Exception ignored in ..."), so the handlers also set this
flag, and the control loops check it now and then: a stop is never lost, only delayed to the
next check (at most one chunk of steps).
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any

__all__ = [
    "TerminatedCall",
    "clear_stop",
    "is_a_stop",
    "request_stop",
    "sigterm_stops_the_call",
    "stop_requested",
    "stops_swallowed_in_compiles",
    "swallowed_stops_unsaid",
]

_STOP = threading.Event()


def request_stop() -> None:
    """Ask every running control loop to stop as interrupted."""
    _STOP.set()


def stop_requested() -> bool:
    """Whether a stop was asked for."""
    return _STOP.is_set()


def clear_stop() -> None:
    """Forget an earlier request (the CLI does at start, e.g. for tests running main())."""
    _STOP.clear()


def is_a_stop(exc: BaseException | None) -> bool:
    """Whether ``exc`` is a stop, which a swallowed-exception hook may drop unsaid.

    A ``KeyboardInterrupt`` while the flag is set, or one that a stop handler raised for its
    signal (it carries ``signum``: the CLIs' SIGTERM and start-up stops) even if the flag was
    not seen set.
    """
    if not isinstance(exc, KeyboardInterrupt):
        return False
    return stop_requested() or isinstance(getattr(exc, "signum", None), int)


@contextlib.contextmanager
def swallowed_stops_unsaid() -> Iterator[None]:
    """While it holds, Python drops a stop it could not raise without printing it.

    A ``KeyboardInterrupt`` (the CLI's stop exceptions are all of that kind) raised by a signal
    handler while a ctypes callback runs (numba's compile calls one: LLVM's object cache) or a
    destructor cannot propagate; Python hands it to :data:`sys.unraisablehook`, whose default
    prints "Exception ignored ..." and a traceback on stderr, which breaks the one-line promise
    of a stopped program. The stop itself is not lost: the handler set the flag first
    (:func:`request_stop`), and the loops act on it. Any other unraisable exception, and a
    ``KeyboardInterrupt`` that is no stop (:func:`is_a_stop`), still goes to the previous hook.
    """
    previous = sys.unraisablehook

    def hook(unraisable: sys.UnraisableHookArgs) -> None:
        if is_a_stop(unraisable.exc_value):
            return
        previous(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = previous


@contextlib.contextmanager
def stops_swallowed_in_compiles() -> Iterator[None]:
    """Raise, when the block ends, a stop that Python swallowed while numba compiled in it.

    numba's compile runs Python inside ctypes callbacks (LLVM's object cache hands it each
    module's machine code). A ``KeyboardInterrupt`` raised there, by Ctrl-C's default handler
    or by a stop handler, cannot propagate: Python hands it to :data:`sys.unraisablehook` and
    the callback returns as if it had done its work. numba then fails later in the same
    compile (``RuntimeError: no compiled object yet`` when it caches the kernel), or finishes
    with the stop forgotten. Inside this block such a stop is kept (not printed) and raised
    when the block ends, instead of the failure it caused or as soon as the compile returns.
    A failure of the block while a stop was requested (:func:`stop_requested`: the command
    line's handlers set it before they raise) is that stop too. Other unraisable exceptions
    go to the previous hook. Only in the main thread, which alone runs signal handlers.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    swallowed: list[KeyboardInterrupt] = []
    previous = sys.unraisablehook

    def keep(unraisable: sys.UnraisableHookArgs) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            swallowed.append(unraisable.exc_value)
            return
        previous(unraisable)

    sys.unraisablehook = keep
    try:
        yield
    except Exception:
        if swallowed or stop_requested():
            raise (swallowed[0] if swallowed else KeyboardInterrupt()) from None
        raise
    finally:
        sys.unraisablehook = previous
    if swallowed:
        raise swallowed[0]


class TerminatedCall(KeyboardInterrupt):
    """SIGTERM stopped a library call (:func:`sigterm_stops_the_call`) as Ctrl-C does."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def sigterm_stops_the_call() -> Iterator[None]:
    """While the block runs, SIGTERM stops it as Ctrl-C does; the default is restored after.

    The library calls that run the control loop (``simulate``, ``run_spec``, ``compare``,
    ``run_sweep``) enter this so that SIGTERM raises ``RunInterrupted`` with what was computed
    instead of ending the process with nothing kept. It only acts where it takes nothing from
    the program: in the main thread (the only one that runs signal handlers) and while SIGTERM
    has its default action (``SIG_DFL``). A program's own handler (the CLIs', or the user's),
    an ignored SIGTERM and an outer call's handler are left as they are. A second SIGTERM in
    the same call ends the process (the default again); the stop flag the first one set is
    cleared when the block ends, so the next call starts afresh.
    """
    term = getattr(signal, "SIGTERM", None)
    if (
        term is None
        or threading.current_thread() is not threading.main_thread()
        or signal.getsignal(term) is not signal.SIG_DFL
    ):
        yield
        return
    received: list[int] = []

    def stop(signum: int, frame: Any) -> None:
        received.append(signum)
        request_stop()  # a KeyboardInterrupt a destructor swallows still stops the loop
        signal.signal(signum, signal.SIG_DFL)
        raise TerminatedCall(signum)

    signal.signal(term, stop)
    try:
        yield
    finally:
        if signal.getsignal(term) is stop:
            signal.signal(term, signal.SIG_DFL)
        if received:
            clear_stop()
