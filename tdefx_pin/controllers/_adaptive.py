"""The adaptive switching gain ρ̂ shared by the reconstructed AFxSMC and AFtFoSMC laws.

ρ̂ grows with the sliding variable and leaks back with σ (σ = 0 is the textbook law)::

    dρ̂/dt = η (|s| − σ ρ̂),   ρ̂ ≥ 0,   ρ̂(0) = rho0

integrated by explicit Euler over the control period, after it is used.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..parameters import ParamSpec, Value, per_joint

__all__ = ["ADAPTIVE_PARAMS", "GAIN_NAMES", "adapt", "gains_per_joint"]

#: Parameters of the adaptive gain and of the boundary layer it acts through.
ADAPTIVE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("eta", 20.0, 0.0, None, per_joint=True, doc="η > 0, adaptation rate of ρ̂"),
    ParamSpec("sigma", 0.0, 0.0, None, per_joint=True, lower_open=False,
              doc="σ >= 0, leakage of the adaptive law (0 = textbook)"),
    ParamSpec("phi", 0.05, 0.0, None, per_joint=True, unit="rad/s",
              doc="φ > 0, boundary layer of sat(s/φ)"),
    ParamSpec("rho0", 0.0, 0.0, None, per_joint=True, lower_open=False, unit="rad/s^2",
              doc="ρ̂(0) >= 0, initial adaptive gain"),
)  # fmt: skip


def adapt(
    rho_hat: NDArray[np.float64],
    s: NDArray[np.float64],
    eta: NDArray[np.float64],
    sigma: NDArray[np.float64],
    dt: float,
) -> NDArray[np.float64]:
    """One explicit-Euler step of dρ̂/dt = η (|s| − σ ρ̂), kept ≥ 0."""
    return np.maximum(rho_hat + dt * eta * (np.abs(s) - sigma * rho_hat), 0.0)


#: The per-joint gains both reconstructed adaptive laws broadcast in ``reset`` (in this order).
GAIN_NAMES = ("k1", "k2", "k3", "k4", "eta", "sigma", "phi", "rho0")


def gains_per_joint(
    params: dict[str, Value], n: int, owner: str
) -> tuple[NDArray[np.float64], ...]:
    """:data:`GAIN_NAMES` of ``params`` as n-vectors, in that order (a wrong length raises)."""
    return tuple(per_joint(params[name], n, name, owner) for name in GAIN_NAMES)
