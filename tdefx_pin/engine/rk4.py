"""Compiled plant arithmetic of the fast loop: f̃ + d̃, RK4 stages, the end of a step.

The reference is :meth:`tdefx_pin.plant.Plant.step` with one substep; the Pinocchio calls
(``pin.aba`` per stage, ``pin.integrate`` for the configuration update) stay in :mod:`._loop`,
between these kernels. Every sum is evaluated in the order the numpy code writes it, so the
two differ only where numpy's SIMD ``sin`` and libm's ``sin`` round differently.

Stage configurations: ``Plant.step`` forms them with ``pin.integrate(model, q, c v)``; here
they are ``q + c v``. The fast loop is used only when every joint is a 1-DOF joint with
nq = nv = 1 (revolute or prismatic, ``_loop.unsupported``), whose configuration space is a
vector space: there ``pin.integrate(q, v)`` is exactly the floating-point sum ``q + v``, so
the two agree bit for bit. The step's final configuration still comes from ``pin.integrate``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import workspace as ws
from .jit import kernel

__all__ = [
    "commit",
    "stage",
    "stage1",
    "stage2",
    "stage3",
    "torque_minus_uncertainty",
    "uncertainty",
]

#: commit() results (0: fine).
VELOCITY_DIVERGED, CONFIGURATION_DIVERGED = 2, 3


@kernel
def uncertainty(w: NDArray[np.float64], q: float, dq: float, i: int) -> float:
    """f̃_i + d̃_i = b_i q̇_i + a_i sin(w_i q_i) + c_i sin(q̇_i) (Scenario.uncertainty)."""
    b, a = w[ws.at(w, ws.VISC) + i], w[ws.at(w, ws.AMP) + i]
    f, c = w[ws.at(w, ws.FREQ) + i], w[ws.at(w, ws.DIST) + i]
    return b * dq + a * np.sin(f * q) + c * np.sin(dq)


@kernel
def torque_minus_uncertainty(w: NDArray[np.float64], rq: int, rv: int) -> None:
    """TAU = u − f̃ − d̃ at (q, q̇) = rows (rq, rv): the torque ABA sees (Plant.acceleration)."""
    n, u, tau, q, v = int(w[ws.N]), ws.at(w, ws.U), ws.at(w, ws.TAU), ws.at(w, rq), ws.at(w, rv)
    active = w[ws.ACTIVE] != 0.0
    for i in range(n):
        w[tau + i] = w[u + i] - uncertainty(w, w[q + i], w[v + i], i) if active else w[u + i]


@kernel(inline=True)
def stage(w: NDArray[np.float64], a: NDArray[np.float64], i: int) -> None:
    """Take ABA's acceleration of RK4 stage ``i`` (1, 2, 3); set up stage ``i + 1``.

    Accumulates ``a1 + 2 a2 + 2 a3`` and ``v + 2 v2 + 2 v3 + v4`` in that order; stage 3 also
    writes the configuration increment DQ = h/6 (v + 2 v2 + 2 v3 + v4) for ``pin.integrate``.
    """
    n, h = int(w[ws.N]), w[ws.H]
    q, v, qs, vs = ws.at(w, ws.Q), ws.at(w, ws.V), ws.at(w, ws.QS), ws.at(w, ws.VS)
    accq, accv, a1, dq = ws.at(w, ws.ACCQ), ws.at(w, ws.ACCV), ws.at(w, ws.A1), ws.at(w, ws.DQ)
    c = h if i == 3 else 0.5 * h
    for j in range(n):
        if i == 1:
            w[a1 + j] = a[j]
            w[accv + j] = a[j]
            vi = w[v + j]
            w[accq + j] = vi
        else:
            w[accv + j] += 2.0 * a[j]
            vi = w[vs + j]
            w[accq + j] += 2.0 * vi
        w[qs + j] = w[q + j] + c * vi  # Plant.step: pin.integrate(model, q, c * v_i)
        w[vs + j] = w[v + j] + c * a[j]
        if i == 3:
            w[accq + j] += w[vs + j]
            w[dq + j] = (h / 6.0) * w[accq + j]
    torque_minus_uncertainty(w, ws.QS, ws.VS)


@kernel
def stage1(w: NDArray[np.float64], a: NDArray[np.float64]) -> None:
    """:func:`stage` 1 (one function per stage: an int argument costs a few % per call)."""
    stage(w, a, 1)


@kernel
def stage2(w: NDArray[np.float64], a: NDArray[np.float64]) -> None:
    """:func:`stage` 2."""
    stage(w, a, 2)


@kernel
def stage3(w: NDArray[np.float64], a: NDArray[np.float64]) -> None:
    """:func:`stage` 3."""
    stage(w, a, 3)


@kernel
def commit(w: NDArray[np.float64], a4: NDArray[np.float64], q_next: NDArray[np.float64]) -> int:
    """End the step: v ← v + h/6 (a1 + 2 a2 + 2 a3 + a4), q ← ``q_next`` (pin.integrate).

    Returns VELOCITY_DIVERGED if |v| exceeds the bound or is not finite, else
    CONFIGURATION_DIVERGED if q is not finite, else 0 (the simulator's checks, in its order).
    """
    n, h, bound = int(w[ws.N]), w[ws.H], w[ws.MAX_VELOCITY]
    q, v, accv = ws.at(w, ws.Q), ws.at(w, ws.V), ws.at(w, ws.ACCV)
    bad = False
    for j in range(n):
        w[v + j] = w[v + j] + (h / 6.0) * (w[accv + j] + a4[j])
        bad = bad or not abs(w[v + j]) <= bound
        w[q + j] = q_next[j]
    if bad:
        return VELOCITY_DIVERGED
    for j in range(n):
        if not np.isfinite(w[q + j]):
            return CONFIGURATION_DIVERGED
    return 0
