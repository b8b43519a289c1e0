"""The joint-space mass matrix M(q) and its inverse as full symmetric matrices.

Pinocchio's CRBA and ``computeMinverse`` fill only the upper triangle; every caller here
wants the whole matrix (rotor armature included).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

__all__ = ["inverse_mass_matrix", "mass_matrix"]


def _symmetric(upper: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.triu(upper) + np.triu(upper, 1).T


def mass_matrix(model: pin.Model, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """M(q) [kg·m²] by CRBA, symmetric."""
    return _symmetric(pin.crba(model, data, q))


def inverse_mass_matrix(
    model: pin.Model, data: pin.Data, q: NDArray[np.float64]
) -> NDArray[np.float64]:
    """M(q)⁻¹ by Pinocchio's ``computeMinverse``, symmetric."""
    return _symmetric(pin.computeMinverse(model, data, q))
