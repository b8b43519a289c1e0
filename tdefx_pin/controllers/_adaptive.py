"""The adaptive switching gain ρ̂ shared by the reconstructed AFxSMC and AFtFoSMC laws.

ρ̂ grows with the sliding variable and leaks back with σ (σ = 0 is the textbook law)::

    dρ̂/dt = η (|s| − σ ρ̂),   ρ̂ ≥ 0,   ρ̂(0) = rho0

integrated by explicit Euler over the control period, after it is used (the kernel helper
:func:`tdefx_pin.laws._math.adapt`). This module holds the parameter declarations and reads
ρ̂ out of a law buffer.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..laws import load
from ..parameters import ParamSpec

__all__ = ["ADAPTIVE_PARAMS", "adaptive_gain"]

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


def adaptive_gain(buf: NDArray[np.float64], law: str) -> NDArray[np.float64]:
    """ρ̂ per joint [rad/s²] (a copy) from the buffer of law module ``law`` (``afxsmc``, ...)."""
    module = load(law)
    n = int(buf[0])
    start = module.HEADER + module.RHO * n
    return buf[start : start + n].copy()
