"""The worker plugin of the local Dask cluster (imported only with ``--backend dask``).

A closed terminal sends SIGHUP, and Ctrl-C SIGINT, to the whole foreground process group, the
local cluster's worker processes too. The sweep answers both (it stops, keeps the rows written
and closes its cluster); a worker killed by SIGHUP first would turn the run it held into a
``crashed`` row, and one that SIGINT reached printed a ~30-line traceback of its event loop.
So the workers ignore both, as the process pool's idle workers do
(:func:`tdefx_pin.sweep.backends._worker_main`), and end when the sweep closes the cluster (a
run a Dask worker holds runs in a thread of it, which SIGINT could not stop anyway).
Workers of an existing cluster (``--scheduler``) are the user's processes, started from their
own terminal or service: their signal handling is left as it is.
"""

from __future__ import annotations

import logging
import signal
import threading
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["IgnoreTerminalStops"]

log = logging.getLogger(__name__)


class IgnoreTerminalStops(WorkerPlugin):
    """Set SIGHUP and SIGINT to ignored in each worker process (also in one the nanny restarts)."""

    name = "tdefx-ignore-sighup-sigint"
    idempotent = True

    def setup(self, worker: Any) -> None:
        """Runs in the worker's event loop, the main thread of its process."""
        if threading.current_thread() is not threading.main_thread():
            log.debug("dask worker %s: not in its main thread; SIGHUP, SIGINT left as is", worker)
            return
        if hasattr(signal, "SIGHUP"):
            signal.signal(signal.SIGHUP, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the event loop's handler raised there
