"""One control period of the plant: the RK4 scheme's sequence, written once.

A control period h is one RK4 step (or ``substeps`` of them) with the applied torque held
(zero-order hold; the stages' arithmetic is :mod:`.rk4`'s). Its sequence of forward-dynamics
calls, stage kernels and configuration update is :func:`rk4_period`, and every integrator of
the package runs it:

- :meth:`tdefx_pin.engine.runner.Engine.run` (a run's hot loop): ``pin.aba`` on the run's
  row views, the stage-1 kernel fused with scoring and the logged row;
- :func:`tdefx_pin.engine.period.plant_period` (:meth:`tdefx_pin.plant.Plant.step`):
  ``pin.aba`` on a plant-only workspace, stage 1 with the friction's stick–slip decision;
- :class:`tdefx_pin.engine.batch.BatchLoop` (many runs in lock-step): ``pin.abaInParallel``
  on the gathered rows and the ``batch_*`` kernels over all running runs.

What differs between them is only *which* calls fill the sequence (:class:`Dynamics`,
:class:`Stages`); a change to the scheme (a stage, its forward dynamics, the order, the
substeps) is made here once. The period ends with the last stage's acceleration a4 and the
next configuration; the commit (v ← v + h/6 Σ, q ← q_next, the divergence checks) is the
caller's: the loops fuse it into the next step's first kernel, ``Plant.step`` calls it.

The forward dynamics come as a function and its argument tuples (``aba(*at_start)``), not as
closures: a call through a tuple costs what the direct call costs, so the hot loop keeps its
speed (scripts/bench.py).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import pinocchio as pin

__all__ = ["Dynamics", "Stages", "pin_dynamics", "rk4_period"]


class Dynamics(NamedTuple):
    """The forward-dynamics and configuration-update calls of one caller's period.

    Attributes:
        aba: The forward dynamics (``pin.aba``, ``pin.abaInParallel``); its result (or, for
            a batched call that writes in place, whatever it returns) goes to the next stage.
        at_start: Its arguments at the step's state (q, v, τ), stage 1 of the period: with
            ``pin.Convention.WORLD`` for ``pin.aba``, so that ``pin.computeMinverse`` can
            reuse its forward pass (the TDE condition, the friction's decision).
        at_stage: Its arguments at the stage state (q_s, v_s, τ), stages 2–4.
        at_substep: Its arguments at the state of a later substep's start (substeps > 1).
        integrate: The configuration update (``pin.integrate``), called after stage 3.
        increment: Its arguments: (model, q, DQ), DQ = h/6 (v + 2 v2 + 2 v3 + v4).
    """

    aba: Callable[..., Any]
    at_start: tuple[Any, ...]
    at_stage: tuple[Any, ...]
    at_substep: tuple[Any, ...]
    integrate: Callable[..., Any]
    increment: tuple[Any, ...]


class Stages(NamedTuple):
    """The stage kernels of one caller's period and the state they advance.

    Attributes:
        w: What the kernels advance, their first argument: a run's workspace (a plant-only
            one for ``Plant.step``), or a batch's arrays.
        first: ``first(w, a1, k)``: stage 1 of control step ``k`` with the caller's work at
            the step's state (scoring, the logged row, the friction's decision).
        second: ``second(w, a2)``: stage 2 (:func:`.rk4.stage2`; a run's loop passes
            :func:`.rk4.stage23` as both ``second`` and ``third``).
        third: ``third(w, a3)``: stage 3 (:func:`.rk4.stage3`); it writes DQ for the
            configuration update.
        restart: ``restart(w, a4, q_next)``: end a substep, start the next
            (:func:`.rk4.restart`).
        substage1: ``substage1(w, a1)``: stage 1 of a later substep (:func:`.rk4.substage1`).
        extra: Substeps after the first (``substeps`` − 1).
    """

    w: Any
    first: Callable[[Any, Any, int], Any]
    second: Callable[[Any, Any], Any]
    third: Callable[[Any, Any], Any]
    restart: Callable[[Any, Any, Any], Any]
    substage1: Callable[[Any, Any], Any]
    extra: int


def rk4_period(dynamics: Dynamics, stages: Stages) -> Callable[[int], tuple[Any, Any]]:
    """The control period of these calls: ``period(k) -> (a4, q_next)``, up to its commit.

    ``period(k)`` runs control period ``k`` (docs/theory.md, the plant)::

        a1 = ABA(q, v, τ)  [WORLD]   first(w, a1, k)   v2, q2 = v + h/2 a1, q ⊕ h/2 v
        per substep:
          a2 = ABA(q2, v2, τ)        second(w, a2)     v3, q3 = v + h/2 a2, q ⊕ h/2 v2
          a3 = ABA(q3, v3, τ)        third(w, a3)      v4, q4 = v + h a3, q ⊕ h v3
          q_next = integrate(q, DQ)  a4 = ABA(q4, v4, τ)
          before a later substep: restart(w, a4, q_next), a1 = ABA(q, v, τ), substage1(w, a1)

    and returns the last substep's a4 and q_next for the commit. The calls are bound once
    here (a closure over them: no lookups per period), so a caller makes a new period when
    they change (a payload's model, a batch's running runs).
    """
    aba, at_start, at_stage, at_substep, integrate, increment = dynamics
    w, first, second, third, restart, substage1, extra = stages

    def period(k: int) -> tuple[Any, Any]:
        first(w, aba(*at_start), k)
        done = 0
        while True:
            second(w, aba(*at_stage))
            third(w, aba(*at_stage))
            q_next = integrate(*increment)
            a4 = aba(*at_stage)
            if done == extra:
                return a4, q_next
            done += 1
            restart(w, a4, q_next)
            substage1(w, aba(*at_substep))

    return period


def pin_dynamics(model: pin.Model, data: pin.Data, state: tuple[Any, Any, Any],
                 stage: tuple[Any, Any, Any], dq: Any,
                 aba: Callable[..., Any] = pin.aba) -> Dynamics:  # fmt: skip
    """:class:`Dynamics` of one workspace: ``pin.aba`` and ``pin.integrate`` on its row views.

    Args:
        model: The model in force (a payload switches it).
        data: Its Data.
        state: The views (q, v, τ) of the step's state: stage 1 (WORLD) and a substep's start.
        stage: The views (q_s, v_s, τ) of the stage state.
        dq: The view of the configuration increment DQ.
        aba: The forward dynamics with ``pin.aba``'s signature: the plant's
            (:attr:`tdefx_pin.plant.Plant.aba`, its mimic-joint form for a model with mimic
            joints).
    """
    return Dynamics(aba, (model, data, *state, pin.Convention.WORLD), (model, data, *stage),
                    (model, data, *state), pin.integrate, (model, state[0], dq))  # fmt: skip
