"""The drives between controller and plant as engine kernels: saturation and actuator faults.

The drives of :mod:`tdefx_pin.actuation` (whose module docstring defines the
three torques): per control step, :func:`actuate` turns the commanded torque into the reported
one, ``clip(u_cmd, ±limit)`` under saturation (else ``u_cmd`` itself), and that into the
applied one, ``B(t) u_reported`` with ``B(t)_ii`` = :func:`effectiveness` (``1 − λ`` on the
faulty joint from the first ``t_k >= fault_time − 1e-9``, else 1). It also counts, per joint,
the control steps in which the limit clipped the command and the peak ``|u_cmd|``.

Everything lives in one float64 array laid out by :func:`pack_actuators`::

    [N, HAS_LIMIT, FAULT_JOINT (−1: none), FAULT_LOSS, FAULT_TIME, 0 ...
     | limit (n) | saturated steps (n) | peak |u_cmd| (n)]
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ConfigError
from .jit import kernel

if TYPE_CHECKING:
    import pinocchio as pin

    from ..scenarios import Scenario

__all__ = ["actuate", "diagnostics", "effectiveness", "pack_actuators", "pack_scenario"]

# Header slots.
N, HAS_LIMIT, FAULT_JOINT, FAULT_LOSS, FAULT_TIME = 0, 1, 2, 3, 4
HEADER = 8
LIMIT, SATURATED, PEAK = 0, 1, 2  # vector rows after the header (n each)

#: Tolerance on event times [s] (the fault starts at the first t_k >= fault_time - _TIME_TOL).
_TIME_TOL = 1e-9


def pack_actuators(
    n: int,
    limit: NDArray[np.float64] | None = None,
    fault_joint: int = -1,
    fault_loss: float = 0.0,
    fault_time: float = 0.0,
) -> NDArray[np.float64]:
    """Fresh drives (no step counted yet) in one float64 array.

    Args:
        n: Joints (nv).
        limit: |u| limit per joint [N·m] (already resolved, all > 0), or None: no saturation.
        fault_joint: 0-based joint whose actuator loses effectiveness, or −1: no fault.
        fault_loss: λ in [0, 1]: that joint applies (1 − λ) of its reported torque.
        fault_time: When the fault starts [s].

    Raises:
        ConfigError: For a limit of the wrong length or not > 0, or a fault joint out of range.
    """
    ab = np.zeros(HEADER + 3 * n)
    ab[N] = n
    if limit is not None:
        lim = np.asarray(limit, dtype=float)
        if lim.shape != (n,) or not np.all(lim > 0):
            raise ConfigError(f"torque limit must be {n} values > 0 [N m], got {limit!r}")
        ab[HAS_LIMIT] = 1.0
        ab[HEADER + LIMIT * n : HEADER + (LIMIT + 1) * n] = lim
    if not -1 <= fault_joint < n:
        raise ConfigError(f"fault joint {fault_joint} is not a joint index in 0..{n - 1}")
    if not 0.0 <= fault_loss <= 1.0:
        raise ConfigError(f"fault loss must be in [0, 1], got {fault_loss!r}")
    ab[FAULT_JOINT], ab[FAULT_LOSS], ab[FAULT_TIME] = fault_joint, fault_loss, fault_time
    return ab


def pack_scenario(
    scenario: Scenario, model: pin.Model, joint_names: list[str]
) -> NDArray[np.float64]:
    """:func:`pack_actuators` for a scenario's ``saturation`` and ``fault`` on ``model``.

    Zeros in the scenario's torque limit stand for the URDF effort limits
    (:func:`tdefx_pin.actuation.resolve_torque_limit`, which raises ConfigError if missing).
    """
    from ..actuation import resolve_torque_limit

    limit = None
    if scenario.torque_limit is not None:
        limit = resolve_torque_limit(scenario.torque_limit, model, joint_names)
    fault = scenario.fault
    if fault is None:
        return pack_actuators(model.nv, limit)
    return pack_actuators(model.nv, limit, fault.joint, fault.loss, fault.time)


@kernel
def effectiveness(ab: NDArray[np.float64], t: float, i: int) -> float:
    """``B(t)_ii``: the fraction of joint ``i``'s reported torque that acts at ``t`` [s]."""
    if i == int(ab[FAULT_JOINT]) and t >= ab[FAULT_TIME] - _TIME_TOL:
        return 1.0 - ab[FAULT_LOSS]
    return 1.0


@kernel
def actuate(
    ab: NDArray[np.float64],
    t: float,
    u_cmd: NDArray[np.float64],
    u_rep: NDArray[np.float64],
    u_app: NDArray[np.float64],
) -> None:
    """Commanded → reported (clip) → applied (× effectiveness) at control instant ``t`` [s].

    Writes ``u_rep`` and ``u_app`` (n each, [N·m]); counts the clipped steps and the peak
    ``|u_cmd|`` in ``ab``.
    """
    n = int(ab[N])
    limit, sat, peak = HEADER + LIMIT * n, HEADER + SATURATED * n, HEADER + PEAK * n
    clip = ab[HAS_LIMIT] != 0.0
    for i in range(n):
        u = u_cmd[i]
        ab[peak + i] = max(ab[peak + i], abs(u))
        r = u
        if clip:
            r = min(max(u, -ab[limit + i]), ab[limit + i])
            if r != u:
                ab[sat + i] += 1.0
        u_rep[i] = r
        u_app[i] = r * effectiveness(ab, t, i)


def diagnostics(ab: NDArray[np.float64]) -> dict[str, Any]:
    """Per joint: control steps in which the limit clipped the command, peak |u_cmd|, limit."""
    n = int(ab[N])
    rows = {r: ab[HEADER + r * n : HEADER + (r + 1) * n] for r in (LIMIT, SATURATED, PEAK)}
    return {
        "saturated_steps": [int(v) for v in rows[SATURATED]],
        "max_abs_torque_commanded": [float(v) for v in rows[PEAK]],
        "torque_limit": [float(v) for v in rows[LIMIT]] if ab[HAS_LIMIT] != 0.0 else None,
    }
