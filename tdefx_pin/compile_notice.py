"""The one-line notice that a run really compiles the engine's kernels, and its logger.

A leaf module (no imports): the command-line launcher (:mod:`tdefx_pin.launch`) reads it
before anything heavy is imported, the simulator and the sweep's workers log through it.
"""

from __future__ import annotations

__all__ = ["COMPILE_LOGGER", "COMPILE_NOTICE", "FIRST_RUN_COMPILE_CPU_S"]

#: The logger of the notice (:func:`tdefx_pin.engine.jit.notice_compiles` says when to log).
COMPILE_LOGGER = "tdefx_pin.compile"

#: The first run's compile of the paper's run [CPU s]: the cold main job's CPU less the warm
#: one's, measured by ``scripts/startup_time.py`` (docs/guide/performance.md), which says
#: when this figure is off by more than a quarter; the README quotes it.
FIRST_RUN_COMPILE_CPU_S = 10

#: Said (a WARNING of logger :data:`COMPILE_LOGGER`) when numba really compiles a kernel of a
#: run, never when every kernel loads from its cache: logging's last-resort handler shows it
#: in a script or notebook with no logging set up; ``logging.getLogger("tdefx_pin")
#: .setLevel("ERROR")`` silences it. ``tdefx-sim`` prints it as its own line.
COMPILE_NOTICE = (
    "compiling the engine's kernels for this run's path (first run on this machine or after "
    f"an update; about {FIRST_RUN_COMPILE_CPU_S} CPU s for the paper's run, cached for later runs)"
)
