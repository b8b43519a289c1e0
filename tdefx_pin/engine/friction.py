"""Joint friction of the true plant with stick–slip: kernels of the engine's RK4 step.

Per joint i the friction torque τ_f,i [N·m] enters the plant as
``M q̈ + C q̇ + g + f̃ + d̃ + τ_f = u``, i.e. ABA sees ``u − f̃ − d̃ − τ_f``. With the URDF's
``<dynamics damping friction>`` (``b_u``, ``F_u``) and the ``friction`` scenario's
``viscous_friction`` ``b``, ``coulomb`` ``F_c``, ``stribeck`` ``F_s`` and ``stribeck_velocity``
``v_s``::

    sliding (q̇_i ≠ 0):  τ_f,i = (b_u + b) q̇_i + (F_u + F_c + F_s exp(−(q̇_i / v_s)²)) sign(q̇_i)
    stuck   (q̇_i = 0):  τ_f,i = whatever holds q̈_i = 0, as long as |τ_f,i| ≤ F_u + F_c + F_s

A joint with ``F_u + F_c + F_s = 0`` has viscous friction only, which is smooth: it is never
stuck and never stopped. The others ("Coulomb joints") follow a stick–slip state machine whose
mode (stuck, sliding +, sliding −) is fixed over one control step, so that the right-hand side
RK4 integrates is smooth inside the step:

1. **Step start** (:func:`begin_step`, then :func:`stage_torque` and ABA of stage 1, then
   :func:`decide`): a Coulomb joint at rest (q̇_i = 0 exactly) is a candidate for the stuck
   set S. ABA is linear in the torque, ``q̈ = M⁻¹(τ − h(q, q̇))``, so with M⁻¹ at the step's q
   (which the loop computes for the TDE condition anyway) the torque that holds S at rest
   follows from the stage-1 acceleration without another ABA: ``Δτ_S = −(M⁻¹_SS)⁻¹ q̈_S``
   and ``q̈ ← q̈ + M⁻¹_{:,S} Δτ_S``. The holding friction is τ_f,S = τ̂_S − Δτ_S (τ̂: the
   friction the ABA input already carried). If every |τ_f,i| is within its static friction
   the set sticks; otherwise the joint with the largest excess breaks away in the direction
   of its holding torque with the static friction F_u + F_c + F_s (the kinetic law's value at
   q̇ = 0), the acceleration is updated the same way (linear in τ), and the test repeats on the
   rest of S (at most n rounds). The joint that breaks away accelerates in that direction: its
   acceleration is the Schur complement of M⁻¹_SS (positive) times the excess.
2. **Stages 2–4** (:func:`stage_torque` before each ABA, :func:`hold` after it): sliding
   joints use the sign fixed at the step start (smooth in q̇ inside the step); stuck joints
   enter the ABA with the last holding estimate and their acceleration is corrected to exactly
   0 through the step-start M⁻¹. The estimate is refreshed each stage, so the correction is
   the change of the holding torque between stages, O(h), and the error of using M⁻¹(q_k)
   instead of M⁻¹ at the stage configuration is O(h²) on the moving joints' acceleration
   (only while some joint is stuck). Stuck joints keep q̇_i = 0 and q_i exactly.
3. **Commit** (:func:`project`): a sliding Coulomb joint whose velocity at the end of the
   step is zero or of the opposite sign has stopped inside the step. Its velocity (together
   with the stuck joints', which are 0) is set to zero by the impulse consistent with the
   inertia coupling, ``Δq̇ = −M⁻¹_{:,C} (M⁻¹_CC)⁻¹ q̇_C`` over the set C of stopped and stuck
   joints (for one joint, ``Δq̇ = −M⁻¹_{:,i} q̇_i / M⁻¹_ii``): the M-orthogonal projection of
   q̇ on {q̇_C = 0}, which never increases the kinetic energy. The next step start decides if
   the joint stays stuck or breaks away (the other way).

So a joint stops within one control step of the exact stop time, friction never injects
energy (τ_f,i q̇_i ≥ 0 at every stage-1 state, the logged one), and a joint at rest under a
torque within its static friction does not move at all.

With RK4 substeps (``substeps`` > 1) every substep is such a step, with the M⁻¹ of the
control step's start (the engine computes M⁻¹ once per control step): the holding torque of
a later substep is then exact to O(h) instead of to rounding; stuck joints still keep q̈ = 0.
The counters of the summary (:func:`diagnostics`) do not depend on the substeps: the stuck
joint-steps are counted once per control step, at its start (:func:`decide`); stops and
breakaways are events, counted once each whenever they happen.

Buffer (:func:`pack_friction`): ``fb[0] = n``, then scalars, then rows of n values, the step's
M⁻¹ (copied by :func:`decide`, read by :func:`hold` and :func:`project`) and a scratch matrix
for the small SPD solves (no allocation in the kernels). ``M⁻¹`` is read from its upper
triangle only (``pin.computeMinverse`` need not fill the lower one).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .jit import kernel

__all__ = [
    "FRICTION_ROWS",
    "STRIBECK_SLOPE",
    "begin_step",
    "decide",
    "diagnostics",
    "friction_log",
    "hold",
    "impulse_work",
    "logged_torque",
    "pack_friction",
    "project",
    "redecide",
    "sliding_torque",
    "stage_torque",
    "store_minv",
    "stribeck_slope",
]

# Scalar slots.
N, ACTIVE, COULOMBIC, STOPS, STUCK_STEPS, BREAKAWAYS = 0, 1, 2, 3, 4, 5
IMPULSE_WORK = 6  # Σ of the stop impulses' kinetic energy change [J] (<= 0, energy balance)
HEADER = 8

# Rows of n values.
VISC, COUL, STRIB, VSTRIB, STATIC, DIR, TAUF, LOG, IDX, RHS, SOL = range(11)
FRICTION_ROWS = 11


#: max over v of |d/dv exp(−(v/v_s)²)| · v_s = √2 e^(−1/2) ≈ 0.8578, at |v| = v_s/√2.
STRIBECK_SLOPE = math.sqrt(2.0) * math.exp(-0.5)


def stribeck_slope(stribeck: NDArray[np.float64],
                   stribeck_velocity: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
    """Per joint the steepest slope of the Stribeck term, max |∂τ_s/∂q̇| [N·m·s/rad; N·s/m].

    The sliding law's velocity-dependent Coulomb part ``τ_s = F_s exp(−(q̇/v_s)²) sign(q̇)``
    (:func:`sliding_torque`) has ``∂τ_s/∂q̇ = −2 F_s |q̇| / v_s² · exp(−(q̇/v_s)²)`` on either
    side of q̇ = 0: never positive (a negative damping, the physical instability of the
    Stribeck region), steepest at |q̇| = v_s/√2, where it is −:data:`STRIBECK_SLOPE` F_s / v_s.
    ``stribeck`` F_s [N·m], ``stribeck_velocity`` v_s [rad/s] (any value where F_s = 0: 0); on a
    prismatic joint F_s [N], v_s [m/s], the slope [N·s/m] (:func:`tdefx_pin.frames.joint_units`).
    """
    f_s = np.asarray(stribeck, dtype=float)
    v_s = np.asarray(stribeck_velocity, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = STRIBECK_SLOPE * f_s / v_s
    return np.where(f_s > 0.0, slope, 0.0)


@kernel
def _row(fb: NDArray[np.float64], r: int) -> int:
    return HEADER + r * int(fb[N])


def pack_friction(
    n: int,
    damping: NDArray[np.float64],
    coulomb: NDArray[np.float64],
    stribeck: NDArray[np.float64],
    stribeck_velocity: NDArray[np.float64],
    viscous: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The friction buffer of one run, fresh (every joint's mode set at the first step).

    Args:
        n: Joints (nv).
        damping: Viscous friction b_u + b per joint [N·m·s/rad] (URDF damping + scenario).
        coulomb: Coulomb friction F_u + F_c per joint [N·m] (URDF friction + scenario).
        stribeck: Stribeck excess F_s per joint [N·m].
        stribeck_velocity: v_s per joint [rad/s] (> 0 where F_s > 0).
        viscous: Further viscous friction per joint [N·m·s/rad], added to ``damping``.

    Raises:
        ValueError: A value that is negative or not finite, or ``v_s ≤ 0`` where ``F_s > 0``.
    """
    cols = [np.broadcast_to(np.asarray(x, dtype=float), (n,)) for x in
            (damping, coulomb, stribeck, stribeck_velocity, viscous)]  # fmt: skip
    for name, x in zip(("damping", "coulomb", "stribeck", "stribeck_velocity", "viscous"), cols,
                       strict=True):  # fmt: skip
        if not np.all(np.isfinite(x)) or np.any(x < 0):
            raise ValueError(f"friction {name} must be finite and >= 0, got {x.tolist()}")
    damp, coul, strib, vs, visc = cols
    if np.any((strib > 0) & (vs <= 0)):
        raise ValueError(f"stribeck_velocity must be > 0 where stribeck > 0, got {vs.tolist()}")
    fb = np.zeros(HEADER + FRICTION_ROWS * n + 2 * n * n)
    fb[N] = n
    rows = {VISC: damp + visc, COUL: coul, STRIB: strib, VSTRIB: np.where(vs > 0, vs, 1.0),
            STATIC: coul + strib}  # fmt: skip
    for r, value in rows.items():
        fb[HEADER + r * n : HEADER + (r + 1) * n] = value
    fb[COULOMBIC] = 1.0 if np.any(coul + strib > 0) else 0.0
    fb[ACTIVE] = 1.0 if fb[COULOMBIC] or np.any(damp + visc > 0) else 0.0
    return fb


def friction_log(fb: NDArray[np.float64]) -> NDArray[np.float64]:
    """View of the stage-1 friction torque of the current step [N·m] (the logged τ_friction)."""
    n = int(fb[N])
    return fb[HEADER + LOG * n : HEADER + (LOG + 1) * n]


def impulse_work(fb: NDArray[np.float64]) -> float:
    """The stop impulses' total change of the kinetic energy so far [J] (<= 0)."""
    return float(fb[IMPULSE_WORK]) if len(fb) else 0.0


def diagnostics(fb: NDArray[np.float64]) -> dict[str, Any]:
    """Counts for the summary: stops inside a step, breakaways, joint-steps spent stuck.

    A joint-step stuck is a joint held at rest at a control step's start (after that start's
    stick-or-slip decision): a count of control steps, independent of the RK4 substeps. A
    joint that stops inside a step counts from the next step on.
    """
    return {
        "friction_stops": int(fb[STOPS]),
        "friction_breakaways": int(fb[BREAKAWAYS]),
        "friction_stuck_joint_steps": int(fb[STUCK_STEPS]),
    }


@kernel
def logged_torque(fb: NDArray[np.float64], i: int) -> float:
    """τ_f,i at the current step's start [N·m] (the logged ``tau_friction``)."""
    return fb[HEADER + LOG * int(fb[N]) + i]


@kernel
def sliding_torque(fb: NDArray[np.float64], i: int, v: float, d: float) -> float:
    """τ_f,i of joint ``i`` sliding in direction ``d`` (±1) at velocity ``v`` [rad/s] [N·m].

    ``(b_u + b) v + d (F_u + F_c + F_s exp(−(v / v_s)²))``; at ``v = 0`` the Coulomb part is
    the static friction ``d (F_u + F_c + F_s)``.
    """
    n = int(fb[N])
    out = fb[HEADER + VISC * n + i] * v
    coul, strib = fb[HEADER + COUL * n + i], fb[HEADER + STRIB * n + i]
    if strib > 0.0:
        r = v / fb[HEADER + VSTRIB * n + i]
        coul += strib * math.exp(-r * r)
    return out + d * coul


@kernel
def begin_step(fb: NDArray[np.float64], v: NDArray[np.float64]) -> None:
    """Set each Coulomb joint's mode from q̇ at the step start: sign(q̇_i), or 0 (at rest)."""
    n = int(fb[N])
    d, static = _row(fb, DIR), _row(fb, STATIC)
    for i in range(n):
        if fb[static + i] > 0.0:
            fb[d + i] = 1.0 if v[i] > 0.0 else (-1.0 if v[i] < 0.0 else 0.0)
        else:
            fb[d + i] = 1.0


@kernel
def stage_torque(fb: NDArray[np.float64], v: NDArray[np.float64], tau: NDArray[np.float64]) -> None:
    """Subtract each joint's friction at stage velocity ``v`` from the ABA torque ``tau``.

    Sliding joints: :func:`sliding_torque` in the step's direction; stuck joints (mode 0):
    the current holding estimate. Writes the torque used into the TAUF row.
    """
    n = int(fb[N])
    d, tauf = _row(fb, DIR), _row(fb, TAUF)
    for i in range(n):
        if fb[d + i] != 0.0:
            fb[tauf + i] = sliding_torque(fb, i, v[i], fb[d + i])
        tau[i] -= fb[tauf + i]


@kernel
def _minv(fb: NDArray[np.float64], i: int, j: int) -> float:
    """M⁻¹_ij of the step (stored by :func:`store_minv`)."""
    n = int(fb[N])
    return fb[HEADER + FRICTION_ROWS * n + i * n + j]


@kernel
def store_minv(fb: NDArray[np.float64], minv: NDArray[np.float64]) -> None:
    """Copy the step's M⁻¹ from the upper triangle of ``minv`` (both triangles stored)."""
    n = int(fb[N])
    base = HEADER + FRICTION_ROWS * n
    for i in range(n):
        for j in range(i, n):
            fb[base + i * n + j] = minv[i, j]
            fb[base + j * n + i] = minv[i, j]


@kernel
def _solve(fb: NDArray[np.float64], m: int) -> None:
    """SOL[:m] = (M⁻¹_CC)⁻¹ RHS[:m] for C = IDX[:m], by Cholesky in the scratch matrix."""
    n = int(fb[N])
    idx, rhs, sol = _row(fb, IDX), _row(fb, RHS), _row(fb, SOL)
    mat = HEADER + FRICTION_ROWS * n + n * n
    for a in range(m):
        for b in range(a + 1):
            s = _minv(fb, int(fb[idx + a]), int(fb[idx + b]))
            for c in range(b):
                s -= fb[mat + a * n + c] * fb[mat + b * n + c]
            fb[mat + a * n + b] = math.sqrt(s) if a == b else s / fb[mat + b * n + b]
    for a in range(m):  # L y = rhs
        s = fb[rhs + a]
        for c in range(a):
            s -= fb[mat + a * n + c] * fb[sol + c]
        fb[sol + a] = s / fb[mat + a * n + a]
    for a in range(m - 1, -1, -1):  # Lᵀ x = y
        s = fb[sol + a]
        for c in range(a + 1, m):
            s -= fb[mat + c * n + a] * fb[sol + c]
        fb[sol + a] = s / fb[mat + a * n + a]


@kernel
def _stuck_set(fb: NDArray[np.float64]) -> int:
    """Write the Coulomb joints of mode 0 into IDX; return how many."""
    n = int(fb[N])
    d, static, idx = _row(fb, DIR), _row(fb, STATIC), _row(fb, IDX)
    m = 0
    for i in range(n):
        if fb[d + i] == 0.0 and fb[static + i] > 0.0:
            fb[idx + m] = i
            m += 1
    return m


@kernel
def _hold_set(fb: NDArray[np.float64], a: NDArray[np.float64], m: int) -> None:
    """Hold IDX[:m] at rest: a += M⁻¹_{:,S} Δτ_S with Δτ_S = −(M⁻¹_SS)⁻¹ a_S; τ_f,S −= Δτ_S."""
    n = int(fb[N])
    idx, rhs, sol, tauf = _row(fb, IDX), _row(fb, RHS), _row(fb, SOL), _row(fb, TAUF)
    for c in range(m):
        fb[rhs + c] = a[int(fb[idx + c])]
    _solve(fb, m)  # SOL = −Δτ_S
    for j in range(n):
        s = 0.0
        for c in range(m):
            s += _minv(fb, j, int(fb[idx + c])) * fb[sol + c]
        a[j] -= s
    for c in range(m):
        i = int(fb[idx + c])
        fb[tauf + i] += fb[sol + c]
        a[i] = 0.0


@kernel
def decide(fb: NDArray[np.float64], minv: NDArray[np.float64], a: NDArray[np.float64]) -> None:
    """Stick or slip at the control step's start; correct stage 1's ABA ``a`` in place.

    ``minv``: M⁻¹ at the step's q (upper triangle read, stored for the step's :func:`hold`
    and :func:`project`); ``a``: ABA's q̈ under the torque :func:`stage_torque` gave.
    Releases the Coulomb joint at rest with the largest excess of its holding torque over its
    static friction until the rest can be held, then holds them (module docstring, step 1).
    Writes the stage-1 friction torque of every joint into the LOG row, and counts the joints
    held (STUCK_STEPS: joint·control-steps stuck at the step's start, whatever the substeps).
    """
    store_minv(fb, minv)
    redecide(fb, a)
    fb[STUCK_STEPS] += _stuck_set(fb)
    n = int(fb[N])
    tauf, log = _row(fb, TAUF), _row(fb, LOG)
    for i in range(n):
        fb[log + i] = fb[tauf + i]


@kernel
def redecide(fb: NDArray[np.float64], a: NDArray[np.float64]) -> None:
    """:func:`decide` with the stored M⁻¹, without logging or counting (a later substep's start).

    Its breakaways count (an event, once whenever it happens); the joints it holds do not:
    stuck joint-steps are per control step (:func:`decide`).
    """
    n = int(fb[N])
    d, static, idx = _row(fb, DIR), _row(fb, STATIC), _row(fb, IDX)
    rhs, sol, tauf = _row(fb, RHS), _row(fb, SOL), _row(fb, TAUF)
    for _ in range(n):
        m = _stuck_set(fb)
        if m == 0:
            break
        for c in range(m):
            fb[rhs + c] = a[int(fb[idx + c])]
        _solve(fb, m)
        worst, excess, sign = -1, 0.0, 0.0
        for c in range(m):
            i = int(fb[idx + c])
            need = fb[tauf + i] + fb[sol + c]  # holding friction of joint i
            over = abs(need) - fb[static + i]
            if over > excess:
                worst, excess, sign = i, over, 1.0 if need > 0.0 else -1.0
        if worst < 0:
            _hold_set(fb, a, m)
            break
        new = sign * fb[static + worst]  # breaks away with the static friction
        change = fb[tauf + worst] - new  # plant torque change: −(τ_new − τ_old)
        for j in range(n):
            a[j] += _minv(fb, j, worst) * change
        fb[tauf + worst] = new
        fb[d + worst] = sign
        fb[BREAKAWAYS] += 1


@kernel
def hold(fb: NDArray[np.float64], a: NDArray[np.float64]) -> None:
    """Stages 2–4: correct ABA's ``a`` so that stuck joints keep q̈ = 0 (M⁻¹ of the step)."""
    m = _stuck_set(fb)
    if m > 0:
        _hold_set(fb, a, m)


@kernel
def project(fb: NDArray[np.float64], v: NDArray[np.float64]) -> int:
    """Commit: stop the sliding Coulomb joints whose q̇ reached or crossed zero in the step.

    ``v`` is the step's new velocity, changed in place by the impulse
    ``Δq̇ = −M⁻¹_{:,C} (M⁻¹_CC)⁻¹ q̇_C`` over C = stopped ∪ stuck joints (module docstring,
    step 3), with the step's M⁻¹. Returns the number of joints stopped. The impulse's change
    of the kinetic energy, −½ q̇_Cᵀ (M⁻¹_CC)⁻¹ q̇_C ≤ 0, is added to IMPULSE_WORK (the plant's
    energy balance counts it as friction's work).
    """
    n = int(fb[N])
    d, static, idx, rhs, sol = (_row(fb, DIR), _row(fb, STATIC), _row(fb, IDX), _row(fb, RHS),
                                _row(fb, SOL))  # fmt: skip
    stopped, m = 0, 0
    for i in range(n):
        if fb[static + i] > 0.0:
            if fb[d + i] != 0.0 and v[i] * fb[d + i] <= 0.0:
                stopped += 1
                fb[d + i] = 0.0
            if fb[d + i] == 0.0:
                fb[idx + m] = i
                fb[rhs + m] = v[i]
                m += 1
    if stopped == 0:
        return 0
    _solve(fb, m)
    for j in range(n):
        s = 0.0
        for c in range(m):
            s += _minv(fb, j, int(fb[idx + c])) * fb[sol + c]
        v[j] -= s
    drop = 0.0  # the impulse p_C = −SOL changes ½ q̇ᵀM q̇ by p_C·q̇_C + ½ p_Cᵀ M⁻¹_CC p_C
    for c in range(m):
        drop += fb[rhs + c] * fb[sol + c]
        v[int(fb[idx + c])] = 0.0
    fb[IMPULSE_WORK] -= 0.5 * drop  # = −½ q̇_Cᵀ (M⁻¹_CC)⁻¹ q̇_C
    fb[STOPS] += stopped
    return stopped
