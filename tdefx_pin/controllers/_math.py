"""Element-wise helpers shared by the sliding-mode laws."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["sat", "sig"]


def sig(x: NDArray[np.float64], p: float) -> NDArray[np.float64]:
    """``|x|^p sign(x)``, element-wise (``sig(0) = 0``)."""
    return np.abs(x) ** p * np.sign(x)


def sat(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``clip(x, −1, 1)``, element-wise: the boundary-layer replacement of ``sign``."""
    return np.clip(x, -1.0, 1.0)
