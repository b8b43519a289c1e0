"""The built-in control laws as engine kernels: each written once, over float64 arrays.

A law module holds ``pack`` (gains and state laid out in one array) and ``law(buf, meas,
out)``, the law's step on the measurement block (see :mod:`tdefx_pin.engine.workspace`); the
:class:`~tdefx_pin.controllers.Controller` classes around them hold the parameters.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ACCELERATION", "TORQUE", "EngineLaw"]

#: ``out[0:n]`` of the law is the torque u [N·m].
TORQUE = 0
#: ``out[0:n]`` is an acceleration command a [rad/s²]; the engine applies
#: u = RNEA(nominal model, q_meas, q̇_meas, a) = M₀ a + C₀ q̇ + g₀.
ACCELERATION = 1


@dataclass
class EngineLaw:
    """What a controller hands the engine to run its law as a kernel.

    Attributes:
        kernel: ``law(buf, meas, out)``: a ``@kernel`` (or numba ``njit``) function.
        buf: Its packed gains and state (advanced in place by the engine).
        kind: :data:`TORQUE` or :data:`ACCELERATION`.
        provides_psi_hat: Whether ``out[n:2n]`` is an estimate Ψ̂.
        provides_s: Whether ``out[2n:3n]`` is a sliding variable.
        nominal: For :data:`ACCELERATION`: the nominal Pinocchio model of the inverse dynamics.
        diagnostics: ``diagnostics(buf) -> dict`` for the summary.
    """

    kernel: Callable[..., Any]
    buf: NDArray[np.float64]
    kind: int = TORQUE
    provides_psi_hat: bool = False
    provides_s: bool = False
    nominal: Any = None
    diagnostics: Callable[[NDArray[np.float64]], dict[str, Any]] = field(
        default=lambda buf: {}
    )
