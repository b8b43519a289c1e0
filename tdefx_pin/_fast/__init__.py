"""Optional compiled kernels (numba) for the hot paths, and the switch that selects them.

Everything here is an accelerator for code that exists, readable and in plain numpy,
elsewhere in the package; that code stays the reference the kernels are tested against:

- :mod:`._soe`: one step of the sum-of-exponentials Grünwald–Letnikov operator
  (reference: :meth:`tdefx_pin.fractional.FractionalOperator.step`).
- :mod:`._tdefxfsmc`: one step of the TDEFxFSMC law, (2.5)–(2.14), over a packed state
  (reference: :meth:`tdefx_pin.controllers.TDEFxFSMC.compute`).
- :mod:`._rk4`: the plant's RK4 stage arithmetic and the paper's f̃ + d̃
  (reference: :meth:`tdefx_pin.plant.Plant.step`).
- :mod:`._score`: one step of the run's metrics accumulator
  (reference: :func:`tdefx_pin.metrics.score_step`).
- :mod:`._loop`: the simulator's control loop with those kernels and the Pinocchio calls
  (reference: the loop in :func:`tdefx_pin.simulate`).

numba is optional (``pip install 'tdefx-pin[fast]'``) and imported only when a kernel is first
needed. Without it, or with the environment variable ``TDEFX_PIN_FAST=0``, every caller uses the
numpy code and gets the same numbers up to rounding. Kernels are compiled with ``cache=True``,
so only the first run on a machine pays the compile time (see ``scripts/bench.py``). numba's
cache checks only the source file of the function itself, not of the kernels it calls from
other files; so the first import here drops the cached kernels whenever any kernel source (or
the metrics accumulator layout they compile in) changed (:func:`_drop_stale_cache`).
"""

from __future__ import annotations

import hashlib
import importlib
import logging
import os
from pathlib import Path
from types import ModuleType

__all__ = ["ENV_VAR", "kernels"]

log = logging.getLogger(__name__)

#: Set to ``0`` (or ``off``, ``false``, ``no``) to use the numpy code even if numba is installed.
ENV_VAR = "TDEFX_PIN_FAST"

_failed: dict[str, str] = {}
_checked_cache: list[bool] = []


def _disabled_by_env() -> bool:
    return os.environ.get(ENV_VAR, "1").strip().lower() in {"0", "off", "false", "no"}


def _drop_stale_cache() -> None:
    """Delete numba's cache files here if any ``*.py`` here changed since they were written."""
    here = Path(__file__).parent
    cache = here / "__pycache__"
    digest = hashlib.sha256()
    # the kernels also compile in the accumulator layout of tdefx_pin/metrics.py
    for src in [*sorted(here.glob("*.py")), here.parent / "metrics.py"]:
        digest.update(src.name.encode() + src.read_bytes())
    stamp = cache / "kernels.sha256"
    try:
        if stamp.exists() and stamp.read_text() == digest.hexdigest():
            return
        for old in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
            old.unlink()
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:  # read-only install: numba uses its own cache folder, rebuilt on upgrade
        pass


def kernels(name: str) -> ModuleType | None:
    """Return the compiled kernel module ``tdefx_pin._fast.<name>``, or None for numpy.

    None when numba is not installed, when ``TDEFX_PIN_FAST=0``, or when the module failed to
    import (logged once as a warning; the numpy code is used instead).
    """
    if _disabled_by_env():
        return None
    if name in _failed:
        return None
    if not _checked_cache:
        _checked_cache.append(True)
        _drop_stale_cache()
    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ImportError as exc:
        _failed[name] = str(exc)
        if getattr(exc, "name", None) == "numba":
            log.debug("numba is not installed; using numpy (pip install 'tdefx-pin[fast]')")
        else:  # e.g. a numba that does not support the installed numpy
            log.warning("compiled kernels %s unavailable (%s); using numpy", name, exc)
        return None
