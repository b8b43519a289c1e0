"""The drives between controller and plant as engine kernels: the drive chain.

The drives of :mod:`tdefx_pin.actuation` (whose module docstring defines the
three torques): per control step, :func:`actuate` runs the chain ::

    u_cmd → rate limit (drive/rate_limit.py) → clip(·, ±limit) = u_reported
          → current loop (drive/current_loop.py) → × B(t) = u (applied)

The rate limit (``torque_rate_limit``) and the current loop (``current_bandwidth``) are off by
default (skipped); clipping acts under saturation (else the value passes); ``B(t)_ii`` =
:func:`effectiveness` (``1 − λ`` on the faulty joint from the first ``t_k >= fault_time −
1e-9``, else 1). ``u_reported`` is the setpoint the drive holds and reports back (the
controller's u_prev); ``u`` is the torque the plant gets, held over the period. It also counts,
per joint, the control steps in which the limit clipped the (rate-limited) command and the
peak ``|u_cmd|``.

Everything lives in one float64 array laid out by :func:`pack_actuators`::

    [N, HAS_LIMIT, FAULT_JOINT (−1: none), FAULT_LOSS, FAULT_TIME, RATE, LAG, 0
     | limit (n) | saturated steps (n) | peak |u_cmd| (n) | rate-limit block | current-loop block]

RATE and LAG are the offsets of the stages' blocks in it (0: the stage is off).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ConfigError
from .drive import current_loop, rate_limit
from .jit import WITH, kernel
from .scalar import clamp, raise_to

if TYPE_CHECKING:
    import pinocchio as pin

    from ..scenarios import Scenario

__all__ = [
    "DRIVE_STAGES",
    "actuate",
    "diagnostics",
    "effectiveness",
    "pack_actuators",
    "pack_scenario",
    "stage_values",
]

# Header slots.
N, HAS_LIMIT, FAULT_JOINT, FAULT_LOSS, FAULT_TIME, RATE, LAG = 0, 1, 2, 3, 4, 5, 6
HEADER = 8
LIMIT, SATURATED, PEAK = 0, 1, 2  # vector rows after the header (n each)

#: The drive-chain stages with a block of their own, in chain order: (header slot of the
#: block's offset, the scenario parameter that sets it per joint (0: off), the module whose
#: ``pack(values, h)`` makes the block). :func:`pack_actuators` and :func:`stage_values`
#: iterate it; :func:`actuate` steps each stage whose slot is set.
DRIVE_STAGES: tuple[tuple[int, str, ModuleType], ...] = (
    (RATE, "torque_rate_limit", rate_limit),
    (LAG, "current_bandwidth", current_loop),
)

#: Tolerance on event times [s] (the fault starts at the first t_k >= fault_time - _TIME_TOL).
_TIME_TOL = 1e-9


def pack_actuators(
    n: int,
    limit: NDArray[np.float64] | None = None,
    fault_joint: int = -1,
    fault_loss: float = 0.0,
    fault_time: float = 0.0,
    stages: Mapping[str, NDArray[np.float64] | None] | None = None,
    h: float = 0.0,
) -> NDArray[np.float64]:
    """Fresh drives (no step counted yet) in one float64 array.

    Args:
        n: Joints (nv).
        limit: |u| limit per joint [N·m] (already resolved, all > 0), or None: no saturation.
        fault_joint: 0-based joint whose actuator loses effectiveness, or −1: no fault.
        fault_loss: λ in [0, 1]: that joint applies (1 − λ) of its reported torque.
        fault_time: When the fault starts [s].
        stages: The values per joint of the :data:`DRIVE_STAGES` by parameter name (e.g.
            ``torque_rate_limit`` R [N·m/s], ``current_bandwidth`` f_c [Hz]; 0: that joint
            ideal), None or absent: the stage is off (:func:`stage_values` of a scenario).
        h: Control period [s] (used by the stages).

    Raises:
        ConfigError: For a limit of the wrong length or not > 0, or a fault joint out of range.
    """
    blocks = _stage_blocks(n, stages or {}, h)
    ab = np.zeros(HEADER + 3 * n + sum(len(b) for _, b in blocks))
    at = HEADER + 3 * n
    for slot, block in blocks:
        ab[slot] = at
        ab[at : at + len(block)] = block
        at += len(block)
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
    scenario: Scenario, model: pin.Model, joint_names: list[str], h: float = 0.0
) -> NDArray[np.float64]:
    """:func:`pack_actuators` for a scenario's drive chain on ``model`` at control period h [s].

    Zeros in the scenario's torque limit stand for the URDF effort limits
    (:func:`tdefx_pin.actuation.resolve_torque_limit`, which raises ConfigError if missing).
    """
    from ..actuation import resolve_torque_limit

    limit = None
    if scenario.torque_limit is not None:
        limit = resolve_torque_limit(scenario.torque_limit, model, joint_names)
    fault = scenario.fault
    if fault is None:
        return pack_actuators(model.nv, limit, stages=stage_values(scenario), h=h)
    return pack_actuators(model.nv, limit, fault.joint, fault.loss, fault.time,
                          stage_values(scenario), h)  # fmt: skip


def stage_values(scenario: Scenario) -> dict[str, NDArray[np.float64] | None]:
    """The scenario's value per joint of each of the :data:`DRIVE_STAGES` (None: off)."""
    return {name: getattr(scenario, name) for _, name, _ in DRIVE_STAGES}


def _stage_blocks(
    n: int, stages: Mapping[str, NDArray[np.float64] | None], h: float
) -> list[tuple[int, NDArray[np.float64]]]:
    """``(header slot, block)`` of each drive-chain stage that is on (any joint's value ≠ 0)."""
    out = []
    for slot, name, module in DRIVE_STAGES:
        values = stages.get(name)
        if values is None or not np.any(np.asarray(values) != 0):
            continue
        v = np.asarray(values, dtype=float)
        if v.shape != (n,):
            raise ConfigError(f"{name} must be {n} values, got {values!r}")
        out.append((slot, module.pack(v, h)))
    return out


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
    with_stages: bool | None = WITH,
) -> None:
    """Commanded → (rate limit) → reported (clip) → (current loop) → applied (× B) at ``t`` [s].

    Writes ``u_rep`` and ``u_app`` (n each, [N·m]); counts the clipped steps and the peak
    ``|u_cmd|`` in ``ab``. ``with_stages``: the path argument of the drive stages
    (:data:`~.jit.WITHOUT`: the run has none, and their kernels are not compiled).
    """
    n = int(ab[N])
    limit, sat, peak = HEADER + LIMIT * n, HEADER + SATURATED * n, HEADER + PEAK * n
    clip = ab[HAS_LIMIT] != 0.0
    rate, lag = int(ab[RATE]), int(ab[LAG])
    if with_stages is not None and rate != 0:
        rate_limit.step(ab[rate:], u_cmd, u_rep)
    else:
        for i in range(n):
            u_rep[i] = u_cmd[i]
    for i in range(n):
        raise_to(ab, peak + i, abs(u_cmd[i]))
        u = u_rep[i]
        r = u
        if clip:
            r = clamp(u, -ab[limit + i], ab[limit + i])
            if r != u:
                ab[sat + i] += 1.0
        u_rep[i] = r
    if with_stages is not None and lag != 0:
        current_loop.step(ab[lag:], u_rep, u_app)
    else:
        for i in range(n):
            u_app[i] = u_rep[i]
    # × B(t), the fault's effectiveness: the last step of the chain
    for i in range(n):
        u_app[i] = u_app[i] * effectiveness(ab, t, i)


def diagnostics(ab: NDArray[np.float64]) -> dict[str, Any]:
    """Per joint: control steps in which the limit clipped the command, peak |u_cmd|, limit."""
    n = int(ab[N])
    rows = {r: ab[HEADER + r * n : HEADER + (r + 1) * n] for r in (LIMIT, SATURATED, PEAK)}
    return {
        "saturated_steps": [int(v) for v in rows[SATURATED]],
        "max_abs_torque_commanded": [float(v) for v in rows[PEAK]],
        "torque_limit": [float(v) for v in rows[LIMIT]] if ab[HAS_LIMIT] != 0.0 else None,
    }
