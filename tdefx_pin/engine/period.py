"""One control period of the true plant on the engine's kernels, for :meth:`Plant.step`.

The same kernels as the control loop (:mod:`.rk4`, :mod:`.geometry`) with the same Pinocchio
calls between them, on a workspace holding only the plant's rows: so stepping a
:class:`~tdefx_pin.plant.Plant` by hand integrates exactly what a run integrates.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from . import workspace as ws
from .rk4 import commit, plant_torque, restart, stage1, stage2, stage3, substage1
from .runner import joint_geometry

__all__ = ["plant_period"]


def _workspace(plant: Any, h: float) -> NDArray[np.float64]:
    n, nq, sc = plant.model.nv, plant.model.nq, plant.scenario
    w = np.zeros(ws.size(n, nq, 1))
    kind, jq = joint_geometry(plant.model)
    w[ws.N], w[ws.NQ], w[ws.H], w[ws.DT_RK] = n, nq, h, h / plant.substeps
    w[ws.MAX_VELOCITY], w[ws.ACTIVE] = np.inf, 1.0 if sc.active else 0.0
    for r, value in ((ws.VISC, sc.viscous), (ws.AMP, sc.position_amp),
                     (ws.FREQ, sc.position_freq), (ws.DIST, sc.disturbance_amp),
                     (ws.JKIND, kind), (ws.JQ, jq)):  # fmt: skip
        w[ws.rows_slice(n, r)] = value
    return w


def plant_period(plant: Any, u: NDArray[np.float64], t: float, h: float) -> NDArray[np.float64]:
    """Advance ``plant`` by one control period ``h`` [s] holding the applied torque ``u``.

    Returns:
        The true acceleration at the start of the period (nv) [rad/s²].
    """
    model, data = plant.dynamics_at(t)
    n, nq = model.nv, model.nq
    w = _workspace(plant, h)
    q, qs = w[ws.qrow_slice(n, nq, ws.Q)], w[ws.qrow_slice(n, nq, ws.QS)]
    v, vs, tau, dq = (w[ws.rows_slice(n, r)] for r in (ws.V, ws.VS, ws.TAU, ws.DQ))
    q[:], v[:], w[ws.rows_slice(n, ws.UAPP)] = plant.q, plant.v, u
    plant_torque(w, ws.qbase(n) + ws.Q * nq, ws.HEADER + ws.V * n)
    a4 = q_next = np.zeros(n)
    for s in range(plant.substeps):
        if s:
            restart(w, a4, q_next)
        (substage1 if s else stage1)(w, pin.aba(model, data, q, v, tau))
        stage2(w, pin.aba(model, data, qs, vs, tau))
        stage3(w, pin.aba(model, data, qs, vs, tau))
        q_next = pin.integrate(model, q, dq)
        a4 = pin.aba(model, data, qs, vs, tau)
    commit(w, a4, q_next)
    plant.reset(q.copy(), v.copy())
    return w[ws.rows_slice(n, ws.A1)].copy()
