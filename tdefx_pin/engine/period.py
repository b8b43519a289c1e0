"""One control period of the true plant on the engine's kernels, for :meth:`Plant.step`.

The same period as the control loop (:func:`.scheme.rk4_period`: the same kernels of
:mod:`.rk4`, :mod:`.geometry`, :mod:`.friction` with the same Pinocchio calls between them,
stage 1's ABA in the WORLD convention, then M⁻¹ from its forward pass for the joint friction's
stick–slip decision), on a workspace holding only
the plant's rows, its friction block and its elastic joints' block (the motors' θ, θ̇): so
stepping a :class:`~tdefx_pin.plant.Plant` by hand integrates exactly what a run integrates,
URDF ``<dynamics damping friction>``, the ``friction`` scenario and elastic joints included.
The friction block (each stuck joint's holding torque, the stop and breakaway counters) and
the motors' state live on the plant between periods, as they live in a run's workspace
between steps; :meth:`Plant.reset` starts them afresh.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import friction, rk4
from . import workspace as ws
from .friction import pack_friction
from .jit import kernel
from .runner import joint_geometry
from .scheme import Stages, pin_dynamics, rk4_period

__all__ = ["friction_block", "plant_period"]

# The kernels this module calls from Python, as entry kernels (numba builds their Python
# wrapper, and caches them on disk). A call of the inner kernels themselves from Python would
# compile their twins, which are not cached, in every process: ~4 CPU s per process
# (:mod:`.inner`). Each takes the path of every engine part (the path arguments' defaults).


@kernel(entry=True)
def begin_step(f: Any, v: Any) -> None:
    """:func:`.friction.begin_step`."""
    friction.begin_step(f, v)


@kernel(entry=True)
def decide(f: Any, minv: Any, a: Any) -> None:
    """:func:`.friction.decide`."""
    friction.decide(f, minv, a)


@kernel(entry=True)
def plant_torque(w: Any, qrow: int, vrow: int) -> None:
    """:func:`.rk4.plant_torque`."""
    rk4.plant_torque(w, qrow, vrow)


@kernel(entry=True)
def stage1(w: Any, a: Any) -> None:
    """:func:`.rk4.stage1`."""
    rk4.stage1(w, a)


@kernel(entry=True)
def stage2(w: Any, a: Any) -> None:
    """:func:`.rk4.stage2`."""
    rk4.stage2(w, a)


@kernel(entry=True)
def stage3(w: Any, a: Any) -> None:
    """:func:`.rk4.stage3`."""
    rk4.stage3(w, a)


@kernel(entry=True)
def restart(w: Any, a4: Any, q_next: Any) -> None:
    """:func:`.rk4.restart`."""
    rk4.restart(w, a4, q_next)


@kernel(entry=True)
def substage1(w: Any, a: Any) -> None:
    """:func:`.rk4.substage1`."""
    rk4.substage1(w, a)


@kernel(entry=True)
def commit(w: Any, a4: Any, q_next: Any) -> int:
    """:func:`.rk4.commit`."""
    return rk4.commit(w, a4, q_next)


def friction_block(plant: Any) -> NDArray[np.float64]:
    """The plant's joint friction block (:func:`.friction.pack_friction`), or an empty array."""
    if not plant.has_friction:
        return np.zeros(0)
    return pack_friction(plant.model.nv, **plant.friction_terms())


def _workspace(plant: Any, h: float, fb: NDArray[np.float64]) -> NDArray[np.float64]:
    n, nq, sc = plant.model.nv, plant.model.nq, plant.scenario
    base, eb = ws.size(n, nq, 1), plant.elastic_state()
    w = np.zeros(base + len(fb) + len(eb))
    if len(fb):
        w[base : base + len(fb)], w[ws.FRICTION] = fb, base
    if len(eb):
        w[base + len(fb) :], w[ws.ELASTIC] = eb, base + len(fb)
    kind, jq = joint_geometry(plant.model)
    w[ws.N], w[ws.NQ], w[ws.H], w[ws.DT_RK] = n, nq, h, h / plant.substeps
    w[ws.CHUNK] = 1  # the layout of ws.size(n, nq, 1): the energy balance after it
    w[ws.MAX_VELOCITY], w[ws.ACTIVE] = np.inf, 1.0 if sc.active else 0.0
    for r, value in ((ws.VISC, sc.viscous), (ws.AMP, sc.position_amp),
                     (ws.FREQ, sc.position_freq), (ws.DIST, sc.disturbance_amp),
                     (ws.JKIND, kind), (ws.JQ, jq)):  # fmt: skip
        w[ws.rows_slice(n, r)] = value
    return w


def plant_period(plant: Any, u: NDArray[np.float64], t: float, h: float) -> NDArray[np.float64]:
    """Advance ``plant`` by one control period ``h`` [s] holding the applied torque ``u`` [N·m].

    Returns:
        The true acceleration at the start of the period (nv) [rad/s²], with the stuck
        joints' held at zero as in a run.
    """
    model, data = plant.dynamics_at(t)
    n, nq = model.nv, model.nq
    w = _workspace(plant, h, plant.friction_state())
    f0 = int(w[ws.FRICTION])
    q, qs = w[ws.qrow_slice(n, nq, ws.Q)], w[ws.qrow_slice(n, nq, ws.QS)]
    v, vs, tau, dq = (w[ws.rows_slice(n, r)] for r in (ws.V, ws.VS, ws.TAU, ws.DQ))
    q[:], v[:], w[ws.rows_slice(n, ws.UAPP)] = plant.q, plant.v, u
    if f0:
        begin_step(w[f0:], v)  # as loop.act_step: each joint's friction mode for this step
    plant_torque(w, ws.qbase(n) + ws.Q * nq, ws.HEADER + ws.V * n)

    def first(w: NDArray[np.float64], a: NDArray[np.float64], _: int) -> None:
        if f0:  # as score.stage1_and_score: M⁻¹ from stage 1's (WORLD) forward pass
            decide(w[f0:], plant.minverse(model, data), a)
        stage1(w, a)

    stages = Stages(w, first, stage2, stage3, restart, substage1, plant.substeps - 1)
    dynamics = pin_dynamics(model, data, (q, v, tau), (qs, vs, tau), dq, plant.aba)
    a4, q_next = rk4_period(dynamics, stages)(0)
    commit(w, a4, q_next)
    e0 = int(w[ws.ELASTIC])
    plant.reset(q.copy(), v.copy(), w[f0 : e0 if e0 else len(w)].copy() if f0 else None,
                w[e0:].copy() if e0 else None)  # fmt: skip
    return w[ws.rows_slice(n, ws.A1)].copy()
