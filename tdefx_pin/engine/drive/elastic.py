"""Elastic joints with backlash: Spong's flexible-joint model, the last stage of the drive chain.

Continuous definition, per joint i with stiffness K > 0 [N·m/rad], motor inertia B > 0
[kg·m², reflected to the joint side] and backlash b ∈ [0, π) [rad] (on a prismatic joint K
[N/m], B [kg], b ∈ [0, 0.1) [m]: tdefx_pin.scenarios.MAX_BACKLASH) (K = 0: that joint is
rigid, as without this stage)::

    state      x = (q, q̇, θ, θ̇)           link (the arm's q, q̇) and motor (θ, θ̇) coordinates
    input      τ_a                         the applied torque of the drive chain (``u``)
    link       M(q) q̈ + C(q, q̇) q̇ + g(q) + f̃ + d̃ + τ_f = τ_s
    motor      B θ̈ + τ_s = τ_a
    spring     δ = θ − q,  τ_s = K (|δ| − b) sign δ  for |δ| > b,  0 for |δ| ≤ b
    output     τ_s (logged ``tau_spring``), θ, θ̇ (``q_motor``, ``dq_motor``)

The motor states are integrated in the same RK4 stages as q, q̇ (:mod:`tdefx_pin.engine.rk4`:
the stages carry (θ, θ̇) beside (q, q̇); τ_s is evaluated at each stage's (θ, q)), so the
single run, :meth:`tdefx_pin.plant.Plant.step` and the batch backend integrate the same
system. A run starts with the spring relaxed: θ(0) = q(0), θ̇(0) = q̇(0). On a continuous
joint δ is wrapped to (−π, π]. The stored energy is
``½ Σ B θ̇² + Σ ½ K (|δ| − b)²₊`` (:func:`stored_energy`), so the total
E = ½ q̇ᵀMq̇ + V + that changes by ∫ θ̇·τ_a − q̇·(f̃ + d̃ + τ_f) dt: the input work minus the
losses (:func:`motor_power` books the drive's part; tdefx_pin.integrity checks the balance).

Ψ and its truth are on the **sensors'** side (docs/theory.md, elastic joints). With link-side
sensors (the default) q̈ is the link's and the torque the law pairs with it the drives'
reported torque; the spring's τ_s − u_applied is part of the lumped term.
``measure_side = motor`` makes the sensors read θ, θ̇ (and θ̈) instead of q, q̇, q̈, and on such
a joint the scored Ψ, the logged ``psi`` and the ``tde_*`` metrics use the motor's truth
θ̈ − ᾱ⁻¹ u_reported (:func:`tdefx_pin.engine.truth.psi_acceleration`). The RNEA residual
stays the link's check of the plant (RNEA + f̃ + d̃ + τ_f against τ_s), the TDE condition the
rigid arm's with the motor side's beside it; the scored tracking error stays the link's.

Block layout (:func:`pack`), rows of n::

    [N, MOTOR_SIDE, 0, 0 | K | B | b | ON | CIRC | TH | DTH | THS | DTHS | ACCT | ACCD | TS
     | MA | TS1 | MA1]

TH, DTH the motor state; THS, DTHS the state of the RK4 stage in progress; ACCT, ACCD its
accumulated derivatives; TS, MA the stage's τ_s and θ̈; TS1, MA1 those at the step's start.
On a rigid joint (ON = 0) TS is u_applied, and TH, DTH, MA1 copy the link's (:func:`sync`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...exceptions import ConfigError
from .. import workspace as ws
from ..geometry import joint_coordinate
from ..jit import kernel

__all__ = ["motor_power", "pack", "spring", "stage", "stored_energy", "sync"]

N, MOTOR_SIDE = 0, 1
HEADER = 4
K, B, BL, ON, CIRC, TH, DTH, THS, DTHS, ACCT, ACCD, TS, MA, TS1, MA1 = range(15)
ROWS = 15


def offset(n: int, r: int) -> int:
    """Offset of row ``r`` in a block of ``n`` joints: plain Python, for the package's Python."""
    return HEADER + r * n


#: :func:`offset` as a kernel, for the kernels. Python calls ``offset`` itself: a call of the
#: kernel from Python would compile its twin in every process (:mod:`tdefx_pin.engine.inner`).
row = kernel(offset)


def pack(stiffness: NDArray[np.float64], inertia: NDArray[np.float64],
         backlash: NDArray[np.float64], motor_side: bool, circle: NDArray[np.float64],
         x0: NDArray[np.float64], v0: NDArray[np.float64],
         limit: NDArray[np.float64] | None = None) -> NDArray[np.float64]:  # fmt: skip
    """A fresh elastic stage: per-joint K [N·m/rad], B [kg·m²], b [rad], relaxed at (x0, v0).

    ``circle``: 1 for a continuous joint (δ wrapped), else 0; x0 the link's joint coordinates;
    ``limit``: the bound b must stay below per joint (its kind's, rad or m); default π.

    Raises:
        ConfigError: Negative or non-finite values, B = 0 where K > 0, b not below ``limit``.
    """
    k, m, bl = (np.asarray(a, dtype=float) for a in (stiffness, inertia, backlash))
    n = len(k)
    for name, a in (("joint_stiffness", k), ("motor_inertia", m), ("backlash", bl)):
        if a.shape != (n,) or not np.all(np.isfinite(a)) or np.any(a < 0):
            raise ConfigError(f"{name} must be {n} finite values >= 0, got {_one_line(a)}")
    if np.any((k > 0) & (m <= 0)):
        raise ConfigError("motor_inertia must be > 0 [kg m^2] on every joint with "
                          f"joint_stiffness > 0, got {_one_line(m)}")  # fmt: skip
    bound = np.full(n, math.pi) if limit is None else np.asarray(limit, dtype=float)
    if np.any(bl >= bound):
        raise ConfigError(f"backlash must be below {_one_line(bound)} [rad, m on a prismatic "
                          f"joint] per joint, got {_one_line(bl)}")  # fmt: skip
    b = np.zeros(HEADER + ROWS * n)
    b[N], b[MOTOR_SIDE] = n, 1.0 if motor_side else 0.0
    for r, value in ((K, k), (B, m), (BL, bl), (ON, (k > 0).astype(float)), (CIRC, circle),
                     (TH, x0), (DTH, v0), (THS, x0), (DTHS, v0)):  # fmt: skip
        b[offset(n, r) : offset(n, r + 1)] = value
    return b


def _one_line(values: NDArray[np.float64]) -> str:
    """``values`` on one line for an error, each exactly (an array's repr wraps for n >= 7)."""
    return "[" + ", ".join(repr(float(x)) for x in np.ravel(values)) + "]"


@kernel
def spring_torque(k: float, backlash: float, delta: float) -> float:
    """τ_s = K (|δ| − b) sign δ outside the dead band |δ| ≤ b, else 0 [N·m]."""
    d = abs(delta) - backlash
    if d <= 0.0:
        return 0.0
    return k * d if delta > 0.0 else -(k * d)


@kernel
def spring(w: NDArray[np.float64], e0: int, qrow: int) -> None:
    """TS, MA of the stage state THS, DTHS against the link configuration ``w[qrow:]``.

    TS is the link's input torque (u_applied on a rigid joint); MA = (u_applied − τ_s)/B.
    """
    n = int(w[e0 + N])
    kind, jq, u = ws.at(w, ws.JKIND), ws.at(w, ws.JQ), ws.at(w, ws.UAPP)
    for i in range(n):
        if w[e0 + row(n, ON) + i] == 0.0:
            w[e0 + row(n, TS) + i] = w[u + i]
            w[e0 + row(n, MA) + i] = 0.0
            continue
        delta = w[e0 + row(n, THS) + i] - joint_coordinate(w, kind, jq, qrow, i)
        if w[e0 + row(n, CIRC) + i] != 0.0:
            delta = math.atan2(math.sin(delta), math.cos(delta))
        ts = spring_torque(w[e0 + row(n, K) + i], w[e0 + row(n, BL) + i], delta)
        w[e0 + row(n, TS) + i] = ts
        w[e0 + row(n, MA) + i] = (w[u + i] - ts) / w[e0 + row(n, B) + i]


@kernel
def motor_power(w: NDArray[np.float64], e0: int, vrow: int) -> float:
    """Σ θ̇ u_applied − q̇ τ_s of the stage in progress over the elastic joints [W].

    The link's own power q̇·τ (rk4.work) counts q̇ τ_s; the motor's θ̇ (u_applied − τ_s) and the
    spring's τ_s (θ̇ − q̇) (its energy is in E) add θ̇ u_applied − q̇ τ_s; ``w[vrow:]`` is the
    stage's link velocity.
    """
    n, u = int(w[e0 + N]), ws.at(w, ws.UAPP)
    p = 0.0
    for i in range(n):
        if w[e0 + row(n, ON) + i] != 0.0:
            p += w[e0 + row(n, DTHS) + i] * w[u + i] - w[vrow + i] * w[e0 + row(n, TS) + i]
    return p


@kernel
def stage(b: NDArray[np.float64], i: int, h: float) -> None:
    """The motor's part of RK4 stage ``i`` (1, 2, 3; 0: stage 1 of a later substep), as rk4.stage.

    Accumulates the stage's derivative (θ̇_s, θ̈_s) and sets up the next stage's state
    θ_s = θ + c θ̇_s, θ̇_s = θ̇ + c θ̈_s (c = h/2, h at stage 3); stage 1 records TS1, MA1.
    """
    n = int(b[N])
    c = h if i == 3 else 0.5 * h
    first = i <= 1
    for j in range(n):
        if i == 1:  # every joint: a rigid one's TS is its u_applied
            b[row(n, TS1) + j] = b[row(n, TS) + j]
            b[row(n, MA1) + j] = b[row(n, MA) + j]
        if b[row(n, ON) + j] == 0.0:
            continue
        dth, ma = b[row(n, DTHS) + j], b[row(n, MA) + j]
        if first:
            b[row(n, ACCT) + j] = dth
            b[row(n, ACCD) + j] = ma
        else:
            b[row(n, ACCT) + j] += 2.0 * dth
            b[row(n, ACCD) + j] += 2.0 * ma
        b[row(n, THS) + j] = b[row(n, TH) + j] + c * dth
        b[row(n, DTHS) + j] = b[row(n, DTH) + j] + c * ma
        if i == 3:
            b[row(n, ACCT) + j] += b[row(n, DTHS) + j]


@kernel
def commit(b: NDArray[np.float64], h: float, bound: float) -> bool:
    """End the step: θ ← θ + h/6 Σθ̇, θ̇ ← θ̇ + h/6 Σθ̈ (stage 4's MA); True if |θ̇| > bound."""
    n = int(b[N])
    bad = False
    for j in range(n):
        if b[row(n, ON) + j] == 0.0:
            continue
        th = b[row(n, TH) + j] + (h / 6.0) * b[row(n, ACCT) + j]
        dth = b[row(n, DTH) + j] + (h / 6.0) * (b[row(n, ACCD) + j] + b[row(n, MA) + j])
        b[row(n, TH) + j], b[row(n, THS) + j] = th, th
        b[row(n, DTH) + j], b[row(n, DTHS) + j] = dth, dth
        bad = bad or not abs(dth) <= bound or not math.isfinite(th)
    return bad


@kernel
def sync(w: NDArray[np.float64], e0: int) -> None:
    """Rigid joints' TH, DTH, MA1 = the link's THETA, V, A1 (what a motor-side sensor reads)."""
    n = int(w[e0 + N])
    th, v, a1 = ws.at(w, ws.THETA), ws.at(w, ws.V), ws.at(w, ws.A1)
    for i in range(n):
        if w[e0 + row(n, ON) + i] == 0.0:
            w[e0 + row(n, TH) + i] = w[th + i]
            w[e0 + row(n, DTH) + i] = w[v + i]
            w[e0 + row(n, MA1) + i] = w[a1 + i]


def stored_energy(b: NDArray[np.float64], x: NDArray[np.float64]) -> tuple[float, float]:
    """(½ Σ B θ̇², Σ ½ K (|δ| − b)²₊) [J] of the elastic joints, link joint coordinates ``x``."""
    n = int(b[N])
    rows = {r: np.asarray(b[offset(n, r) : offset(n, r + 1)])
            for r in (K, B, BL, ON, CIRC, TH, DTH)}  # fmt: skip
    on = rows[ON] != 0
    delta = rows[TH] - np.asarray(x)
    delta = np.where(rows[CIRC] != 0, np.arctan2(np.sin(delta), np.cos(delta)), delta)
    stretch = np.maximum(np.abs(delta) - rows[BL], 0.0)
    kinetic = 0.5 * float(np.sum(np.where(on, rows[B] * rows[DTH] ** 2, 0.0)))
    return kinetic, 0.5 * float(np.sum(np.where(on, rows[K] * stretch**2, 0.0)))


def motor_rows(b: NDArray[np.float64], r: int) -> NDArray[np.float64]:
    """Row ``r`` (e.g. TH, DTH, TS1) of the block, a view."""
    n = int(b[N])
    return b[offset(n, r) : offset(n, r + 1)]
