"""Element-wise helpers shared by the sliding-mode laws."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["SIG_CEILING", "sat", "sig"]

#: Ceiling on |sig^p(x)|: with exponents > 1 a diverging state would overflow to inf; capped,
#: the run is stopped by the simulator's torque bound instead of being fed NaN/Inf.
SIG_CEILING = 1e100


def sig(x: NDArray[np.float64], p: float) -> NDArray[np.float64]:
    """``|x|^p sign(x)``, element-wise (``sig(0) = 0``), magnitude capped at ``SIG_CEILING``."""
    with np.errstate(over="ignore"):
        return np.minimum(np.abs(x) ** p, SIG_CEILING) * np.sign(x)


def sat(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``clip(x, −1, 1)``, element-wise: the boundary-layer replacement of ``sign``."""
    return np.clip(x, -1.0, 1.0)
