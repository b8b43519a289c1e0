"""CTC law kernel: computed torque, the PD acceleration command, written once.

The equations are in :class:`tdefx_pin.controllers.CTC`'s docstring::

    a_cmd = q̈_d − K_D ε̇ − K_P ε,    u = M₀(q) a_cmd + C₀(q, q̇) q̇ + g₀(q)

The kernel gives a_cmd (``KIND = ACCELERATION``); u is the RNEA of the nominal model at the
measured q, q̇, done by the engine (or by the controller's ``compute``).

Buffer: ``[n, 0, 0, 0, K_P (n), K_D (n)]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..engine.jit import kernel
from ..parameters import Value
from . import ACCELERATION
from ._math import joint_vectors, layout

__all__ = ["KIND", "PROVIDES_PSI_HAT", "PROVIDES_S", "diagnostics", "law", "pack"]

NAME = "ctc"
KIND = ACCELERATION
PROVIDES_PSI_HAT = False
PROVIDES_S = False

HEADER = 4
_KP, _KD = 0, 1  # vector rows after HEADER


def pack(params: Mapping[str, Value], n: int, dt: float, horizon: int) -> NDArray[np.float64]:
    """K_P, K_D per joint (the law has no state).

    Raises:
        ParameterError: If a gain has a number of values other than 1 or n.
    """
    return layout(n, HEADER, {}, joint_vectors(params, ("kp", "kd"), n, NAME), 0)[0]


@kernel
def law(buf: NDArray[np.float64], meas: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """One step: ``a_cmd = q̈_d − K_D ε̇ − K_P ε``.

    Args:
        buf: The packed gains.
        meas: [ε, ε̇, q̈(t − z), u(t − z), q̈_d] (5 n).
        out: Written: [a_cmd, 0, 0] (3 n).
    """
    n = int(buf[0])
    kp, kd = HEADER + _KP * n, HEADER + _KD * n
    for i in range(n):
        out[i] = meas[4 * n + i] - buf[kd + i] * meas[n + i] - buf[kp + i] * meas[i]
        out[n + i] = 0.0
        out[2 * n + i] = 0.0


def diagnostics(buf: NDArray[np.float64]) -> dict[str, Any]:
    """Nothing to report."""
    return {}
