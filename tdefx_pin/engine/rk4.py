"""The plant's arithmetic in the kernels: the torque ABA sees, RK4 stages, the end of a step.

The Pinocchio calls (``pin.aba`` per stage, ``pin.integrate`` for the step's configuration
update) are made by :mod:`.loop`, between these kernels. One control period h is one RK4 step
(or ``substeps`` of them) with the applied torque held (zero-order hold)::

    a1 = ABA(q, v, τ(q, v))            v2 = v + h/2 a1,  q2 = q ⊕ h/2 v
    a2 = ABA(q2, v2, τ(q2, v2))        v3 = v + h/2 a2,  q3 = q ⊕ h/2 v2
    a3 = ABA(q3, v3, τ(q3, v3))        v4 = v + h a3,    q4 = q ⊕ h v3
    a4 = ABA(q4, v4, τ(q4, v4))
    q ← q ⊕ h/6 (v + 2 v2 + 2 v3 + v4),   v ← v + h/6 (a1 + 2 a2 + 2 a3 + a4)

with τ = u_applied − f̃ − d̃ − τ_f (:func:`plant_torque`; with elastic joints, τ_s − f̃ − d̃ −
τ_f, the motors' θ, θ̇ stepped beside q, v by :mod:`.drive.elastic` in the same stages) and
⊕ = ``pin.integrate``
(:func:`tdefx_pin.engine.geometry.advance_configuration` for the stages). With joint friction
(:mod:`.friction`) the stuck joints' stage accelerations are corrected to zero (``hold``) and
the commit stops the joints whose velocity reached zero (``project``).

``with_friction`` and ``with_elastic`` are the kernels' path arguments (:mod:`.jit`):
:data:`~.jit.WITH` (the default) or :data:`~.jit.WITHOUT` for a run without joint friction or
elastic joints, whose kernels are then not compiled.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from . import workspace as ws
from .drive import elastic
from .friction import begin_step, hold, project, redecide, stage_torque
from .geometry import advance_configuration, joint_coordinate
from .jit import WITH, kernel

__all__ = [
    "commit",
    "plant_torque",
    "restart",
    "stage",
    "stage2",
    "stage3",
    "stage23",
    "substage1",
    "uncertainty",
    "work",
]

#: commit() results (0: fine).
VELOCITY_DIVERGED, CONFIGURATION_DIVERGED = 2, 3


@kernel
def uncertainty(w: NDArray[np.float64], qrow: int, vrow: int, out: int) -> None:
    """``w[out + i]`` = f̃_i + d̃_i = b_i q̇_i + a_i sin(w_i θ_i) + c_i sin(q̇_i) [N·m] (theory §1).

    For every joint i at the configuration ``w[qrow:]`` (θ its joint coordinates) and the
    velocity ``w[vrow:]``; b, a, w, c are the rows VISC, AMP, FREQ, DIST.
    """
    n = int(w[ws.N])
    kind, jq = ws.at(w, ws.JKIND), ws.at(w, ws.JQ)
    b, a, f, c = ws.at(w, ws.VISC), ws.at(w, ws.AMP), ws.at(w, ws.FREQ), ws.at(w, ws.DIST)
    for i in range(n):
        theta, dq = joint_coordinate(w, kind, jq, qrow, i), w[vrow + i]
        w[out + i] = w[b + i] * dq + w[a + i] * math.sin(w[f + i] * theta) + w[c + i] * math.sin(dq)


@kernel
def plant_torque(w: NDArray[np.float64], qrow: int, vrow: int, with_friction: bool | None = WITH,
                 with_elastic: bool | None = WITH) -> None:  # fmt: skip
    """TAU = u_applied − f̃ − d̃ − τ_f at the configuration ``w[qrow:]``, velocity ``w[vrow:]``.

    With elastic joints (:mod:`.drive.elastic`) the link's input is the spring torque τ_s of
    the stage's (θ, q) instead of u_applied (which drives the motor).
    """
    n, u, tau = int(w[ws.N]), ws.at(w, ws.UAPP), ws.at(w, ws.TAU)
    e0 = int(w[ws.ELASTIC])
    if with_elastic is not None and e0 != 0:
        elastic.spring(w, e0, qrow)
        u = e0 + elastic.row(n, elastic.TS)
    if w[ws.ACTIVE] == 0.0:
        for i in range(n):
            w[tau + i] = w[u + i]
    else:
        uncertainty(w, qrow, vrow, tau)
        for i in range(n):
            w[tau + i] = w[u + i] - w[tau + i]
    f0 = int(w[ws.FRICTION])
    if with_friction is not None and f0 != 0:
        stage_torque(w[f0:], w[vrow : vrow + n], w[tau : tau + n])


@kernel
def work(w: NDArray[np.float64], vrow: int, weight: float,
         with_elastic: bool | None = WITH) -> None:  # fmt: skip
    """Add ``weight`` × h/6 × q̇·τ of one RK4 stage to WORK, × |q̇·τ| to WORK_GROSS [J].

    τ = TAU, the torque the stage's ABA sees (u_applied − f̃ − d̃ − τ_f), at the stage velocity
    ``w[vrow:]``; gravity and the Coriolis terms do no net work, so over a run
    E(T) − E(0) = Σ of these (RK4's own quadrature of ∫ q̇·τ dt, weights 1, 2, 2, 1) plus the
    friction stops' impulses, to the integration error (docs/theory.md, energy balance).
    With elastic joints τ holds the spring torque τ_s and :func:`.drive.elastic.motor_power`
    adds θ̇ u_applied − q̇ τ_s (the motors' and the springs' power; their energy is in E).
    """
    n, tau = int(w[ws.N]), ws.at(w, ws.TAU)
    p = 0.0
    for j in range(n):
        p += w[vrow + j] * w[tau + j]
    c, e = weight * w[ws.DT_RK] / 6.0, ws.energy_at(w)
    e0 = int(w[ws.ELASTIC])
    if with_elastic is not None and e0 != 0:
        pm = elastic.motor_power(w, e0, vrow)
        w[e + ws.WORK] += c * (p + pm)
        w[e + ws.WORK_GROSS] += c * (abs(p) + abs(pm))
        return
    w[e + ws.WORK] += c * p
    w[e + ws.WORK_GROSS] += c * abs(p)


@kernel
def stage(w: NDArray[np.float64], a: NDArray[np.float64], i: int, with_friction: bool | None = WITH,
          with_elastic: bool | None = WITH) -> None:  # fmt: skip
    """Take ABA's acceleration of RK4 stage ``i`` (1, 2, 3); set up stage ``i + 1``.

    Stage 1 records the step's true acceleration a1 (row A1); ``i = 0`` is stage 1 of a later
    substep, which does not. Both set ``w[STAGE]`` to 2: the stage :func:`stage23` takes next.

    Accumulates ``a1 + 2 a2 + 2 a3`` and ``v + 2 v2 + 2 v3 + v4`` in that order; stage 3 also
    writes the configuration increment DQ = h/6 (v + 2 v2 + 2 v3 + v4) for ``pin.integrate``.
    """
    n, h = int(w[ws.N]), w[ws.DT_RK]
    v, vs = ws.at(w, ws.V), ws.at(w, ws.VS)
    accq, accv, a1, dq = ws.at(w, ws.ACCQ), ws.at(w, ws.ACCV), ws.at(w, ws.A1), ws.at(w, ws.DQ)
    c = h if i == 3 else 0.5 * h
    first = i <= 1  # stage 1; i = 0: stage 1 of a later substep (keeps the step's a1)
    if first:
        w[ws.STAGE] = 2.0  # the stage stage23 takes next
    work(w, v if first else vs, 1.0 if first else 2.0, with_elastic)  # TAU: this stage's torque
    f0 = int(w[ws.FRICTION])
    # stage 1 of the control step: friction.decide (score.py)
    if with_friction is not None and f0 != 0 and i != 1:
        if i == 0:
            redecide(w[f0:], a)
        else:
            hold(w[f0:], a)
    advance_configuration(w, ws.qat(w, ws.Q), v if first else vs, c, ws.qat(w, ws.QS))
    for j in range(n):
        if first:
            if i == 1:
                w[a1 + j] = a[j]
            w[accv + j] = a[j]
            w[accq + j] = w[v + j]
        else:
            w[accv + j] += 2.0 * a[j]
            w[accq + j] += 2.0 * w[vs + j]
        w[vs + j] = w[v + j] + c * a[j]
        if i == 3:
            w[accq + j] += w[vs + j]
            w[dq + j] = (h / 6.0) * w[accq + j]
    e0 = int(w[ws.ELASTIC])
    if with_elastic is not None and e0 != 0:  # the motors' stage, before the next spring torque
        elastic.stage(w[e0:], i, h)
    plant_torque(w, ws.qat(w, ws.QS), vs, with_friction, with_elastic)


@kernel
def stage1(w: NDArray[np.float64], a: NDArray[np.float64]) -> None:
    """:func:`stage` 1 alone (the loop's is fused with scoring: ``score.stage1_and_score``)."""
    stage(w, a, np.int64(1))


@kernel
def substage1(w: NDArray[np.float64], a: NDArray[np.float64], with_friction: bool | None = WITH,
              with_elastic: bool | None = WITH) -> None:  # fmt: skip
    """:func:`stage` 1 of a substep after the first (``substeps`` > 1)."""
    stage(w, a, np.int64(0), with_friction, with_elastic)


@kernel
def restart(
    w: NDArray[np.float64],
    a4: NDArray[np.float64],
    q_next: NDArray[np.float64],
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
) -> None:
    """End a substep (:func:`commit`, checks left to the step's end); τ at the new state."""
    commit(w, a4, q_next, with_friction, with_elastic)
    f0 = int(w[ws.FRICTION])
    if with_friction is not None and f0 != 0:
        n, v = int(w[ws.N]), ws.at(w, ws.V)
        begin_step(w[f0:], w[v : v + n])
    plant_torque(w, ws.qat(w, ws.Q), ws.at(w, ws.V), with_friction, with_elastic)


@kernel
def stage2(w: NDArray[np.float64], a: NDArray[np.float64], with_friction: bool | None = WITH,
           with_elastic: bool | None = WITH) -> None:  # fmt: skip
    """:func:`stage` 2 (one function per stage: an int argument costs a few % per call)."""
    stage(w, a, np.int64(2), with_friction, with_elastic)


@kernel
def stage3(w: NDArray[np.float64], a: NDArray[np.float64], with_friction: bool | None = WITH,
           with_elastic: bool | None = WITH) -> None:  # fmt: skip
    """:func:`stage` 3."""
    stage(w, a, np.int64(3), with_friction, with_elastic)


@kernel
def stage23(w: NDArray[np.float64], a: NDArray[np.float64], with_friction: bool | None = WITH,
            with_elastic: bool | None = WITH) -> None:  # fmt: skip
    """:func:`stage` 2 or 3, whichever comes next (``w[STAGE]``: 2 after a stage 1, then 3).

    The loop's one entry kernel for both stages, so a first run compiles the stage's call tree
    into one entry, not two (about 0.3 CPU s); the stage number is read from the workspace,
    not passed (an int argument costs a few % per call).
    """
    i = 3 if w[ws.STAGE] == 3.0 else 2  # never another stage, whatever the slot holds
    w[ws.STAGE] = 5.0 - i
    stage(w, a, i, with_friction, with_elastic)


@kernel
def commit(
    w: NDArray[np.float64],
    a4: NDArray[np.float64],
    q_next: NDArray[np.float64],
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
) -> int:
    """End the step: v ← v + h/6 (a1 + 2 a2 + 2 a3 + a4), q ← ``q_next`` (pin.integrate).

    Returns VELOCITY_DIVERGED if |v| exceeds the bound or is not finite, else
    CONFIGURATION_DIVERGED if q is not finite, else 0 (checked in that order).
    """
    n, nq, h, bound = int(w[ws.N]), int(w[ws.NQ]), w[ws.DT_RK], w[ws.MAX_VELOCITY]
    q, v, accv = ws.qat(w, ws.Q), ws.at(w, ws.V), ws.at(w, ws.ACCV)
    f0 = int(w[ws.FRICTION])
    if with_friction is not None and f0 != 0:
        hold(w[f0:], a4)
    work(w, ws.at(w, ws.VS), 1.0, with_elastic)  # stage 4: TAU, VS are still its torque, velocity
    for j in range(n):
        w[v + j] = w[v + j] + (h / 6.0) * (w[accv + j] + a4[j])
    if with_friction is not None and f0 != 0:
        project(w[f0:], w[v : v + n])
    bad = False
    e0 = int(w[ws.ELASTIC])
    if with_elastic is not None and e0 != 0:
        bad = elastic.commit(w[e0:], h, bound)
    for j in range(n):
        bad = bad or not abs(w[v + j]) <= bound
    for j in range(nq):
        w[q + j] = q_next[j]
    if bad:
        return VELOCITY_DIVERGED
    for j in range(nq):
        if not math.isfinite(w[q + j]):
            return CONFIGURATION_DIVERGED
    return 0
