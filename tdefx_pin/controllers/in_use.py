"""One run at a time per controller object: a second concurrent run with it is refused.

A controller object holds the state of the run it is in (its buffers, its fractional
operators, its last output), and a Python call runs the very object it was given. Two
``simulate()`` calls at once with one object (threads of a notebook's
``ThreadPoolExecutor.map``) would interleave their steps in that state: both runs' arrays
come out wrong, each still reporting status ``ok``. :func:`running` holds the object for
the call and refuses a second holder with one line saying what to do instead.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

from ..exceptions import ConfigError
from .base import Controller
from .registry import controller_label

__all__ = ["running"]

_HELD: set[int] = set()  # id() of the controller objects in a run now
_LOCK = threading.Lock()


@contextmanager
def running(controller: Controller | None) -> Iterator[None]:
    """Hold ``controller`` for one run (None: a run that builds its own object).

    Raises:
        ConfigError: The object is in another run right now (another thread, or the run
            calling itself).
    """
    if controller is None:
        yield
        return
    key = id(controller)
    with _LOCK:
        if key in _HELD:
            name = controller_label(controller)
            raise ConfigError(
                f"this {name} controller object is already in a run (another thread's call); "
                f"a run keeps its state in the object, so give each concurrent run its own: "
                f"tdefx_pin.make_controller({name!r}, ...) or {type(controller).__name__}(...) "
                "per call"
            )
        _HELD.add(key)
    try:
        yield
    finally:
        with _LOCK:
            _HELD.discard(key)
