"""The one-line notice that a run really compiles the engine's kernels, and its logger.

A leaf module (the standard library only): the command-line launcher (:mod:`tdefx_pin.launch`)
reads it before anything heavy is imported, the simulator and the sweep's workers log through it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

__all__ = [
    "COMPILE_LOGGER",
    "COMPILE_NOTICE",
    "FIRST_RUN_COMPILE_CPU_S",
    "first_notice",
    "said_once",
]

#: The logger of the notice (:func:`tdefx_pin.engine.jit.notice_compiles` says when to log).
COMPILE_LOGGER = "tdefx_pin.compile"

#: The first run's compile of the paper's run [CPU s]: the cold main job's CPU less the warm
#: one's, measured by ``scripts/startup_time.py`` (docs/guide/performance.md), which says
#: when this figure is off by more than a quarter; the README quotes it.
FIRST_RUN_COMPILE_CPU_S = 12

#: Said (a WARNING of logger :data:`COMPILE_LOGGER`) when numba really compiles a kernel of a
#: run, never when every kernel loads from its cache: logging's last-resort handler shows it
#: in a script or notebook with no logging set up; ``logging.getLogger("tdefx_pin")
#: .setLevel("ERROR")`` silences it. ``tdefx-sim`` prints it as its own line.
COMPILE_NOTICE = (
    "compiling the engine's kernels for this run's path (first run on this machine or after "
    f"an update; about {FIRST_RUN_COMPILE_CPU_S} CPU s for the paper's run, cached for later runs)"
)

#: Inside :func:`said_once`: the notices said there yet (by key).
_SAID: ContextVar[list[str] | None] = ContextVar("tdefx_pin_compile_notice_said", default=None)


@contextmanager
def said_once() -> Iterator[None]:
    """Within the block each notice is said at most once (``compare()``: one line for its runs)."""
    token = _SAID.set([])
    try:
        yield
    finally:
        _SAID.reset(token)


def first_notice(key: str = "compile") -> bool:
    """Whether to say notice ``key`` now: always outside :func:`said_once`, once inside it.

    ``key`` names the notice: the compile notice, or another a run says of its settings
    (``"log_every"``: only t = 0 is logged), which every run of a comparison shares.
    """
    said = _SAID.get()
    if said is None:
        return True
    if key in said:
        return False
    said.append(key)
    return True
