"""numba's disk cache of the kernels, kept from failing a run when it cannot be written.

numba saves each kernel it compiles to its disk cache (``cache=True``) as part of the compile;
a write fault there (a full disk, a file-size limit, a read-only or foreign cache folder)
raised out of the first run's compile as a traceback, though the cache only spares later
processes the compile. :class:`FaultTolerantCache` is numba's cache with that save made
optional: the kernel stays compiled for this process (numba adds it before saving it), one
warning says the cache was not written, and the run goes on; its own result files then meet
the fault, if it stays, with the run's usual line (exit 3, nothing half-written). Only the
write faults below are tolerated; any other error of numba's cache still raises.
"""

from __future__ import annotations

import errno
import logging
from typing import Any

from numba.core import compiler
from numba.core.caching import FunctionCache
from numba.core.registry import CPUDispatcher

__all__ = ["WARNED", "WRITE_FAULTS", "CachingDispatcher", "FaultTolerantCache", "dispatcher"]

log = logging.getLogger(__name__)

#: The errors of a cache write that are the machine's state, not numba's: tolerated.
WRITE_FAULTS = frozenset(
    {errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO}
)

#: Whether the warning was said in this process (once: every kernel would say it).
WARNED: list[bool] = []


class FaultTolerantCache(FunctionCache):
    """numba's function cache whose save of a compiled kernel may fail on a write fault."""

    def save_overload(self, sig: Any, data: Any) -> None:
        """Save as numba does; a write fault (:data:`WRITE_FAULTS`) is a warning, once."""
        try:
            super().save_overload(sig, data)
        except OSError as exc:
            if exc.errno not in WRITE_FAULTS:
                raise
            if not WARNED:
                WARNED.append(True)
                log.warning(
                    "numba's kernel cache cannot be written (%s): the kernels are compiled for "
                    "this process only, and the next run compiles them again",
                    exc.strerror or exc,
                )


class CachingDispatcher(CPUDispatcher):
    """numba's CPU dispatcher (``njit``'s) whose disk cache is a :class:`FaultTolerantCache`."""

    def enable_caching(self) -> None:
        """Numba's disk cache, a write fault of which does not fail the compile."""
        self._cache = FaultTolerantCache(self.py_func)


def dispatcher(fn: Any, options: dict[str, Any], cls: type[CPUDispatcher] = CachingDispatcher
               ) -> Any:  # fmt: skip
    """``numba.njit(**options)(fn)`` built as a ``cls`` (a :class:`CachingDispatcher`).

    As ``njit`` builds it: nopython, ``options`` but ``cache`` as its target options, and
    caching on if ``options["cache"]``; ``pipeline_class`` (numba's, or the link-only one of
    :mod:`.inner`) goes to the dispatcher.
    """
    targetoptions = {k: v for k, v in options.items() if k not in ("cache", "pipeline_class")}
    targetoptions["nopython"] = True
    pipeline = options.get("pipeline_class", compiler.Compiler)
    disp = cls(py_func=fn, locals={}, targetoptions=targetoptions, pipeline_class=pipeline)
    if options.get("cache"):
        disp.enable_caching()
    return disp
