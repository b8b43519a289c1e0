"""What the controller sees: the sensor and its timing as one engine kernel (:func:`sense`).

The sensor works in tangent joint coordinates θ (nv values: q itself for revolute and
prismatic joints, ``atan2(sin, cos)`` for a continuous joint). Per control step k, in order:

1. **Reading** (what the drives measure at t_k): θ_m = θ + n_q and q̇_m = q̇ + n_q̇ with this
   step's noise draws (zeros without noise; noise is added in the tangent space, as
   ``pin.integrate`` does). With ``encoder_counts`` c > 0 the angle of every revolute or
   continuous joint is quantised to the grid Δ = 2π/c, θ_m ← Δ ⌊θ_m/Δ + ½⌋ (round to the
   nearest count; prismatic joints are untouched), and its velocity is the drive's estimate,
   the backward difference (θ_m,k − θ_m,k−1)/h of the quantised angles (0 at k = 0, no
   history; wrapped to (−π, π] on continuous joints; n_q̇ does not apply, no velocity is
   sensed).
2. **Acceleration**: q̈_m = (q̇_m,k − q̇_m,k−1)/h (``"fd"``, the backward difference of the
   measured velocity) or the plant's true q̈ at the start of step k − 1 (``"exact"``); 0 at
   k = 0. Optionally low-passed, y_k = y_{k−1} + β (x_k − y_{k−1}) with β = 1 − exp(−2π f_c h),
   started at the first difference sample (k = 1, no start-up lag from zero).
3. **Latency** ``sensor_delay`` d (control periods): the controller at step k gets the reading
   (θ_m, q̇_m, q̈_m) of step k − d; before that exists (k < d) the reading of step 0. The
   error is formed against the *current* reference: ε = θ_m(k − d) ⊖ θ_d(k),
   ε̇ = q̇_m(k − d) − q̇_d(k), with ⊖ the difference wrapped to (−π, π] on continuous joints.
4. **TDE delay** ``tde_delay`` z ≥ 1: the law's time-delayed pair is the q̈ the controller saw at
   step k − z + 1 (the reading of step k − z + 1 − d: in ``"fd"`` the mean acceleration over
   period k − z − d) and the torque that produced it: with ``tde_aligned`` (default) the torque
   the drives reported at step k − z − d, the same instant as the q̈; with ``tde_aligned`` off
   the torque reported at step k − z (the naive pairing, which mixes a q̈ d periods old with
   the latest torque). Zeros before step 0. With d = 0 both pairings are the same.

Defaults (d = 0, z = 1, c = 0, no filter) are the package's sensor before these options, exactly.

Everything the sensor keeps lives in one float64 array laid out by :func:`pack_sensor`::

    [header (HEADER) | wrap, angular, θ_m prev, q̇_m prev, low-pass state (n each)
     | readings ring: d + 1 slots of (θ_m, q̇_m, q̈_m) | TDE ring: z slots of (q̈, u)
     | reported-torque ring: d + 1 slots of u (the aligned pairing)]
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ConfigError
from ..measurement import ACCELERATION_SOURCES  # declared once, with the Measurement it feeds
from ..scenarios import MAX_DELAY_PERIODS, MAX_ENCODER_COUNTS
from .jit import kernel

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = [
    "ACCELERATION_SOURCES",
    "OUT_ROWS",
    "SensorInput",
    "draw_noise",
    "joint_masks",
    "pack_sensor",
    "sense",
]

# Header slots.
N, H, FD, BETA, FILTERED, DELAY, TDE, COUNTS, GRID, ALIGNED = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9
HEADER = 10
# Vector rows after the header (each n long).
WRAP, ANGULAR, THETA_PREV, DQ_PREV, LOWPASS = 0, 1, 2, 3, 4
ROWS = 5
#: Rows of the output block: ε, ε̇, q̈(t − z), u(t − z), q̈_d, θ_m, q̇_m (each n long).
OUT_ROWS = 7

TWO_PI = 2.0 * math.pi


class SensorInput(NamedTuple):
    """What the sensor reads at control step k: one named layout of its inputs (views).

    Declared once, as :data:`tdefx_pin.engine.truth.LOG_COLUMNS` declares the log; numba takes
    it as one argument of :func:`sense` (a named tuple of arrays: no copies, no reference
    counting). Each field is nv long unless said.

    Attributes:
        theta: True joint coordinates at t_k (tangent) [rad or m].
        v: True velocity at t_k.
        a_prev: True q̈ at the start of step k − 1 (used by ``"exact"``; any values at k = 0).
        u_prev: Torque the drives reported at step k − 1 (zeros at k = 0) [N·m]; with
            ``tde_aligned`` and d > 0 the sensor keeps d + 1 of them to pair each q̈ with the
            torque of its own instant.
        reference: 3 nv: the reference θ_d, q̇_d, q̈_d at t_k (q̈_d is passed to the law), as
            a step's entries of the workspace's reference chunk.
        noise: 2 nv: this step's noise on θ, then on q̇, already scaled by σ (zeros without
            noise), as a step's entries of the workspace's noise chunk.
    """

    theta: NDArray[np.float64]
    v: NDArray[np.float64]
    a_prev: NDArray[np.float64]
    u_prev: NDArray[np.float64]
    reference: NDArray[np.float64]
    noise: NDArray[np.float64]


def _whole(value: float, name: str, low: float, high: float, unit: str) -> int:
    """``value`` as an int in ``low..high``, or a ConfigError naming ``name``."""
    v = float(value)
    if not (math.isfinite(v) and v == int(v) and low <= v <= high):
        raise ConfigError(
            f"{name} must be a whole number in {low:g}..{high:g} [{unit}], got {value!r}"
        )
    return int(v)


def pack_sensor(
    n: int,
    h: float,
    *,
    acceleration: str = "fd",
    accel_filter_hz: float = 0.0,
    sensor_delay: int = 0,
    tde_delay: int = 1,
    encoder_counts: float = 0,
    wrap: NDArray[np.float64] | None = None,
    angular: NDArray[np.float64] | None = None,
    tde_aligned: bool = True,
) -> NDArray[np.float64]:
    """A fresh sensor (no reading yet) in one float64 array; see the module docstring.

    Args:
        n: Joints (nv).
        h: Control period [s].
        acceleration: ``"fd"`` (backward difference of the measured q̇) or ``"exact"``.
        accel_filter_hz: Cut-off f_c of the low-pass on q̈ [Hz]; 0 = off.
        sensor_delay: Latency d of the readings [control periods], >= 0.
        tde_delay: Age z of TDE's q̈ and u [control periods], >= 1.
        encoder_counts: Counts per revolution c of the angle encoders; 0 = exact angles.
        wrap: 1 for joints whose error and encoder difference wrap to (−π, π] (continuous
            joints), else 0; default none (see :func:`joint_masks`).
        angular: 1 for joints the encoder quantises (revolute and continuous), 0 for prismatic
            ones; default all.
        tde_aligned: Pair TDE's q̈ with the torque reported at its own instant (k − z − d)
            rather than at k − z; no difference with d = 0.

    Raises:
        ConfigError: For an unknown acceleration source or a value out of range.
    """
    if acceleration not in ACCELERATION_SOURCES:
        raise ConfigError(
            f"unknown acceleration source {acceleration!r}. "
            f"Valid choices: {', '.join(ACCELERATION_SOURCES)}"
        )
    if not (math.isfinite(accel_filter_hz) and accel_filter_hz >= 0):
        raise ConfigError(f"accel_filter_hz must be >= 0 [Hz], got {accel_filter_hz!r}")
    d = _whole(sensor_delay, "sensor_delay", 0, MAX_DELAY_PERIODS, "control periods")
    z = _whole(tde_delay, "tde_delay", 1, MAX_DELAY_PERIODS, "control periods")
    c = _whole(encoder_counts, "encoder_counts", 0, MAX_ENCODER_COUNTS, "counts/rev")
    sb = np.zeros(HEADER + ROWS * n + 3 * n * (d + 1) + 2 * n * z + n * (d + 1))
    sb[N], sb[H], sb[FD] = n, h, 1.0 if acceleration == "fd" else 0.0
    sb[BETA] = 1.0 - math.exp(-2.0 * math.pi * accel_filter_hz * h)
    sb[FILTERED] = 1.0 if accel_filter_hz > 0 else 0.0
    sb[DELAY], sb[TDE], sb[COUNTS] = d, z, c
    sb[GRID] = TWO_PI / c if c > 0 else 0.0
    sb[ALIGNED] = 1.0 if tde_aligned else 0.0
    sb[HEADER + WRAP * n : HEADER + (WRAP + 1) * n] = 0.0 if wrap is None else wrap
    sb[HEADER + ANGULAR * n : HEADER + (ANGULAR + 1) * n] = 1.0 if angular is None else angular
    return sb


def joint_masks(model: pin.Model) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(wrap, angular)`` per velocity index of ``model`` for :func:`pack_sensor`.

    ``wrap`` marks continuous joints (nq = 2, nv = 1: the unbounded revolute ``RUB*``),
    ``angular`` every revolute or continuous joint (prismatic joints are 0).
    """
    wrap, angular = np.zeros(model.nv), np.zeros(model.nv)
    for joint in model.joints[1:]:  # (a mimic joint, nv = 0, marks nothing)
        name = joint.shortname()
        i = joint.idx_v
        if name.startswith(("JointModelRUB", "JointModelRevoluteUnbounded")):
            wrap[i : i + joint.nv] = 1.0
        if name.startswith("JointModelR"):  # RX, RY, RZ, RUB*, Revolute(Unbounded)Unaligned
            angular[i : i + joint.nv] = 1.0
    return wrap, angular


def draw_noise(
    rng: np.random.Generator,
    sigma_q: NDArray[np.float64],
    sigma_dq: NDArray[np.float64],
    steps: int,
) -> NDArray[np.float64]:
    """This many steps of noise, ``(steps, 2, n)``: [k, 0] on θ, [k, 1] on q̇, scaled by σ.

    The draws are those of one step at a time (q then q̇ per step from one
    ``Generator``), so consecutive chunks continue one stream.
    """
    n = len(sigma_q)
    out = rng.standard_normal((steps, 2, n))
    out[:, 0] = sigma_q * out[:, 0]
    out[:, 1] = sigma_dq * out[:, 1]
    return out


@kernel
def wrap_angle(x: float) -> float:
    """``x`` wrapped to (−π, π] [rad]; exact (x itself) inside it."""
    if -math.pi < x <= math.pi:
        return x
    return x + TWO_PI * math.floor((math.pi - x) / TWO_PI)


@kernel
def _read(sb: NDArray[np.float64], k: int, seen: SensorInput) -> None:
    """Step 1–2: this step's reading into its slot of the readings ring; update the memory."""
    n, h, d = int(sb[N]), sb[H], int(sb[DELAY])
    theta, v, a_prev, noise = seen.theta, seen.v, seen.a_prev, seen.noise
    base = HEADER
    wrap, ang, th_prev = base + WRAP * n, base + ANGULAR * n, base + THETA_PREV * n
    dq_prev, lp = base + DQ_PREV * n, base + LOWPASS * n
    slot = HEADER + ROWS * n + 3 * n * (k % (d + 1))
    grid, fd, filtered = sb[GRID], sb[FD] != 0.0, sb[FILTERED] != 0.0
    for i in range(n):
        x = theta[i] + noise[i]
        if grid > 0.0 and sb[ang + i] != 0.0:
            x = grid * math.floor(x / grid + 0.5)
            if k == 0:
                dq = 0.0
            elif sb[wrap + i] != 0.0:
                dq = wrap_angle(x - sb[th_prev + i]) / h
            else:
                dq = (x - sb[th_prev + i]) / h
        else:
            dq = v[i] + noise[n + i]
        if k == 0:
            a = 0.0
        else:
            a = (dq - sb[dq_prev + i]) / h if fd else a_prev[i]
            if filtered:
                if k > 1:
                    a = sb[lp + i] + sb[BETA] * (a - sb[lp + i])
                sb[lp + i] = a
        sb[th_prev + i], sb[dq_prev + i] = x, dq
        sb[slot + i], sb[slot + n + i], sb[slot + 2 * n + i] = x, dq, a


@kernel
def sense(sb: NDArray[np.float64], k: int, seen: SensorInput, out: NDArray[np.float64]) -> None:
    """The measurement of control step ``k`` (call for k = 0, 1, 2, ... in order).

    Args:
        sb: The sensor (:func:`pack_sensor`), advanced in place.
        k: Control step.
        seen: What the sensor reads at t_k (:class:`SensorInput`).
        out: 7n: [ε, ε̇, q̈(t − z), u(t − z), q̈_d, θ_m, q̇_m] of the reading delivered at step k;
            the first 5n are a law's measurement block.
    """
    _read(sb, k, seen)
    u_prev, ref = seen.u_prev, seen.reference
    n, d, z = int(sb[N]), int(sb[DELAY]), int(sb[TDE])
    wrap = HEADER + WRAP * n
    rings = HEADER + ROWS * n
    shown = rings + 3 * n * ((k - d if k > d else 0) % (d + 1))  # the reading delivered now
    tde = rings + 3 * n * (d + 1)
    put = tde + 2 * n * (k % z)
    get = tde + 2 * n * ((k - z + 1 if k + 1 > z else 0) % z)
    for i in range(n):
        sb[put + i] = sb[shown + 2 * n + i]  # the q̈ the controller sees now
        sb[put + n + i] = u_prev[i]
    if d > 0 and sb[ALIGNED] != 0.0:  # the torque of the q̈'s own instant, u_rep(k − 1 − d)
        urs = tde + 2 * n * z
        own = urs + n * (k % (d + 1))
        old = urs + n * ((k - d) % (d + 1))
        for i in range(n):
            sb[own + i] = u_prev[i]
            sb[put + n + i] = sb[old + i] if k >= d else 0.0
    for i in range(n):
        x, dq = sb[shown + i], sb[shown + n + i]
        e = x - ref[i]
        out[i] = wrap_angle(e) if sb[wrap + i] != 0.0 else e
        out[n + i] = dq - ref[n + i]
        out[2 * n + i] = sb[get + i]
        out[3 * n + i] = sb[get + n + i]
        out[4 * n + i] = ref[2 * n + i]
        out[5 * n + i] = x
        out[6 * n + i] = dq
