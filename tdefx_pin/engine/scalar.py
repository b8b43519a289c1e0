"""Python's ``max`` and ``min`` on a kernel's scalars, without numba's own ``max``/``min``.

numba compiles the builtins ``max`` and ``min`` as code libraries of their own, one per
argument types and each emitted to machine code on its own (about 0.07 CPU s apiece on a
first run, against a few ms for a kernel of the package: :mod:`.inner`); these two kernels
keep Python's rule exactly, so a kernel that needs a running maximum or a clamp calls them:

- ``max(a, b)`` is ``b if b > a else a`` (a NaN ``b`` leaves ``a``; a NaN ``a`` stays);
- ``min(a, b)`` is ``b if b < a else a``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .jit import kernel

__all__ = ["clamp", "raise_to"]


@kernel
def raise_to(a: NDArray[np.float64], j: int, x: float) -> None:
    """``a[j] = max(a[j], x)``: a running maximum (a NaN ``x`` leaves ``a[j]`` as it was)."""
    if x > a[j]:
        a[j] = x


@kernel
def clamp(x: float, low: float, high: float) -> float:
    """``min(max(x, low), high)``: ``x`` held to [``low``, ``high``] (a NaN ``x`` stays NaN)."""
    y = low if low > x else x
    return high if high < y else y
