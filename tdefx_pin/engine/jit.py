"""The one decorator of every engine kernel: compiled by numba when it can be, plain otherwise.

Every kernel of the engine (laws, plant arithmetic, sensing, scoring) is written once, as a
function over float64 arrays and scalars in the subset of Python that numba compiles. With
numba installed (``pip install 'tdefx-pin[fast]'``) :func:`kernel` returns ``numba.njit`` of
it, cached on disk (``cache=True``), so only the first run on a machine pays the compile time.
Without numba, or with the environment variable ``TDEFX_PIN_FAST=0``, it returns the function
itself: the same source then runs as plain Python and gives the same numbers (up to the
rounding of ``math`` against numba's libm calls, ~1e-16 relative).

The choice is made once per process, when the first kernel module is imported
(:func:`compiled`).

Compiled kernels run without numba's reference counting of arrays (its ``_nrt`` option off)
unless they declare ``allocates=True``. Every slice a kernel takes or passes on is then a
plain view: with reference counting each one costs an atomic increment and decrement, and
the sensor's eleven views alone took 0.5 µs of a 2-DOF step (0.09 µs without). The rule
this sets: a kernel never creates an array (``np.empty``, ``np.zeros``, a copy); it works in
the arrays its caller passes.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["ENV_VAR", "compiled", "kernel"]

log = logging.getLogger(__name__)

#: Set to ``0`` (or ``off``, ``false``, ``no``) to run the kernels as plain Python.
ENV_VAR = "TDEFX_PIN_FAST"

F = TypeVar("F", bound=Callable[..., Any])
_mode: list[bool] = []


def _disabled_by_env() -> bool:
    return os.environ.get(ENV_VAR, "1").strip().lower() in {"0", "off", "false", "no"}


def compiled() -> bool:
    """Whether this process runs the kernels compiled (decided on the first call)."""
    if not _mode:
        if _disabled_by_env():
            _mode.append(False)
        else:
            try:
                import numba  # noqa: F401
            except ImportError:
                log.debug(
                    "numba is not installed; kernels run as plain Python "
                    "(pip install 'tdefx-pin[fast]' for the compiled engine)"
                )
                _mode.append(False)
            else:
                _mode.append(True)
    return _mode[0]


def _without_refcounts() -> dict[str, Any]:
    """The numba option that compiles a kernel without array reference counting, if any."""
    from numba.core import cpu

    return {"_nrt": False} if hasattr(cpu.CPUTargetOptions, "_nrt") else {}


def kernel(
    fn: F | None = None,
    *,
    inline: bool = False,
    fastmath: Any = None,
    plain: Callable[..., Any] | None = None,
    allocates: bool = False,
) -> Any:
    """Decorate an engine kernel: ``numba.njit(cache=True)`` of it, or the function itself.

    Args:
        fn: The kernel (when used as ``@kernel``).
        inline: Ask numba to inline the kernel into its compiled callers (``inline="always"``).
        fastmath: numba's ``fastmath`` flags (e.g. ``{"reassoc"}`` for a SIMD sum).
        plain: The body to run as plain Python instead of ``fn``: the same arithmetic as
            whole-array numpy operations, for the kernels whose scalar loops would be too slow
            uncompiled (the SOE step, :func:`tdefx_pin.engine.soe.advance`, and the symmetric
            eigenvalues of :func:`tdefx_pin.engine.truth.tde_condition`); tested equal.
        allocates: The kernel creates arrays, so it keeps numba's reference counting (slower
            views; see the module docstring). Call it from Python, not from another kernel.
    """

    def wrap(f: F) -> F:
        if not compiled():
            return plain if plain is not None else f  # type: ignore[return-value]
        import numba

        options: dict[str, Any] = {"cache": True}
        if inline:
            options["inline"] = "always"
        if fastmath is not None:
            options["fastmath"] = fastmath
        if not allocates:
            options.update(_without_refcounts())
        return numba.njit(**options)(f)

    return wrap if fn is None else wrap(fn)
