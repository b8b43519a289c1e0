"""A stop request that survives a swallowed KeyboardInterrupt.

The CLI turns SIGINT and SIGTERM into ``KeyboardInterrupt`` so a run stops and keeps what it
computed. Python drops an exception raised by a signal handler while a destructor or a
garbage-collection callback runs ("Exception ignored in ..."), so the handlers also set this
flag, and the control loops check it now and then: a stop is never lost, only delayed to the
next check (at most one chunk of steps).
"""

from __future__ import annotations

import threading

__all__ = ["clear_stop", "request_stop", "stop_requested"]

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
