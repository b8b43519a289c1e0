"""The one-line notice that a run really compiles the engine's kernels, and its logger.

A leaf module (the standard library only): the command-line launcher (:mod:`tdefx_pin.launch`)
reads it before anything heavy is imported, the simulator and the sweep's workers log through it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

__all__ = [
    "BATCH_COMPILE_CPU_S",
    "BATCH_COMPILE_NOTICE",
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
FIRST_RUN_COMPILE_CPU_S = 7

#: Said (a WARNING of logger :data:`COMPILE_LOGGER`) when numba really compiles a kernel of a
#: run, never when every kernel loads from its cache: logging's last-resort handler shows it
#: in a script or notebook with no logging set up; ``logging.getLogger("tdefx_pin")
#: .setLevel("ERROR")`` silences it. ``tdefx-sim`` prints it as its own line.
COMPILE_NOTICE = (
    "compiling the engine's kernels for this run's path (first run on this machine or after "
    f"an update; about {FIRST_RUN_COMPILE_CPU_S} CPU s for the paper's run, cached for later runs)"
)

#: The first batch sweep's compile [CPU s]: ``tdefx-sweep two_link --vary
#: initial_error_scale=0.5,1 --duration 0.3 --backend batch`` with an empty
#: ``NUMBA_CACHE_DIR`` less the same sweep on the cache it filled (user + system CPU of the
#: process and its children), by ``python scripts/startup_time.py --batch``, which measures it
#: again and says when this figure is off by more than a quarter: 12.1 − 1.6 = 10.4 CPU s
#: (median of 2, 2026-12-25, the team's 2-core x86_64 Linux machine under a load of about 1,
#: Python 3.11.7, numba 0.68.1, builtin calls typed once: 12.4 before; 31.5 when the batch
#: compiled every built-in law and every optional part). It is the lock-step kernels
#: (``batch_step``, ``batch_stage1``–``3``, ``batch_log``) for the batch's path (its runs'
#: law, the optional parts they use; see :func:`tdefx_pin.engine.batch.batch_entries`) and
#: the inner kernels they share with a run.
BATCH_COMPILE_CPU_S = 10

#: The compile notice of the batch backend (:mod:`tdefx_pin.sweep.batch`): what it compiles
#: is not what one run does, nor is its cost.
BATCH_COMPILE_NOTICE = (
    "compiling the engine's kernels for the batch backend: its lock-step kernels, for the "
    "batch's law and the parts its runs use (first batch sweep of them on this machine or "
    "after an update; about "
    f"{BATCH_COMPILE_CPU_S} CPU s for a two_link sweep, cached for later sweeps)"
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
