"""Can the plant's integration be trusted? Checks before a run and the energy balance after it.

Before a run (:func:`check_before_run`, called once the plant is built):

- **RK4's stability.** The plant is integrated by explicit RK4 with step h_rk = dt / substeps
  (:mod:`tdefx_pin.engine.rk4`). Viscous joint friction (URDF ``damping``, the ``friction``
  scenario's ``viscous_friction``), the uncertain scenario's ``viscous`` b and ``disturbance``
  c (d̃ = c sin q̇ damps like c q̇ near rest) and its position term a sin(w θ) (a stiffness up
  to a·w) make the linearised plant ``ẋ = J x`` with
  ``J = [[0, I], [−M⁻¹K, −M⁻¹B]]`` (B, K diagonal). RK4 multiplies each mode by
  ``R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`` per step, z = h_rk μ for each eigenvalue μ of J; a
  mode with |R(z)| > 1 grows every step however strongly it is damped: a passive damper then
  pumps energy into the arm (for a pure damper b on inertia m: unstable beyond
  h_rk·b/m = 2.785). μ is largest where M(q) is smallest (a stretched arm), so the check runs
  on the poses the TDE condition uses (along the reference, random in-limit poses) and the
  initial pose. Where some pose has |R| > 1 the run is refused (:class:`PlantStabilityError`,
  naming the ``--substeps`` that fits); above h_rk·|μ| = 0.3, where RK4 no longer resolves
  the mode to ~1e-4 (and the energy balance below would flag the run), it warns; where that
  mode oscillates (h_rk·|Im μ| > 0.3, an elastic joint's spring) RK4 damps it itself, which
  the energy balance cannot see, so the run is ``untrusted`` (:class:`Unresolved`).
- **The Stribeck curve.** Joint friction's ``F_s exp(−(q̇/v_s)²) sign(q̇)`` has a slope
  ∂τ/∂q̇ down to −0.858 F_s/v_s [N·m·s/rad] (:func:`tdefx_pin.engine.friction.stribeck_slope`):
  a negative damping, the stick–slip instability the true plant has too. Its modes count in
  the accuracy check (:func:`stribeck_modes`), never in the refusal: a sharp curve (small
  v_s) that the step does not resolve makes the run ``untrusted``, naming the Stribeck term.
- **Delays.** ``sensor_delay`` and ``tde_delay`` (and with ``tde_aligned`` their sum, the
  step of TDE's first measured pair) must be shorter than the run: a run whose controller
  never sees a reading (or TDE never a measured pair) is refused; a delay longer than half
  the run warns (most of the run's metrics would describe a blind controller).

After a run (:func:`energy_balance`): the energy E = ½ q̇ᵀM(q)q̇ + V(q) (with elastic joints
plus the motors' ½ Σ B θ̇² and the springs' ½ Σ K (|δ| − b)²₊) changes only by the work of the
non-conservative generalized force τ = u_applied − f̃ − d̃ − τ_f the plant applies (with elastic
joints: θ̇·u_applied − q̇·(f̃ + d̃ + τ_f), every drive stage acting before u_applied; gravity
and the Coriolis terms do no net work), plus the friction stops' impulses and the energy of a
payload attached at its switch. The engine sums that work with RK4's own stage weights
(:func:`tdefx_pin.engine.rk4.work`); the residual ``E(T) − E(0) − W`` is the integration's
error. Its relative value, |residual| divided by the energy that flowed (∫|q̇·τ| dt + the
kinetic energies at both ends + |ΔV|), above :data:`ENERGY_TOLERANCE` marks the run
``untrusted`` with a warning naming the likely cause.
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
import math
from collections.abc import Iterator, Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ._mass import mass_matrix
from .exceptions import ConfigError
from .frames import joint_units
from .model_digest import model_key
from .wording import command_line, label, setting_hint

__all__ = [
    "ENERGY_TOLERANCE",
    "FORCING_PHASE_LIMIT",
    "RK4_DAMPING_LIMIT",
    "SCENARIO_ROWS_CHANGED",
    "DelayError",
    "PlantStabilityError",
    "Unresolved",
    "backlash_caveat",
    "check_before_run",
    "check_delays",
    "check_stability",
    "energy",
    "energy_balance",
    "fitting_substeps",
    "forcing_cause",
    "forcing_phase",
    "forcing_substeps",
    "linear_modes",
    "motor_side_condition",
    "needs_poses",
    "rk4_growth",
    "stribeck_modes",
    "stribeck_rates",
    "unresolved_cause",
    "untrusted_advice",
    "verdict",
]

log = logging.getLogger(__name__)

#: Relative energy-balance residual above which a run is ``untrusted``: RK4 at the step it
#: can resolve leaves ~1e-12 .. 1e-8 (docs/guide/outputs.md); a plant at its stability
#: limit, 1e-2 and more.
ENERGY_TOLERANCE = 1e-4
#: The cause of a run untrusted because its plant's scenario rows changed while it ran
#: (``summary["untrusted_cause"]``; :meth:`tdefx_pin.engine.runner.Engine.outcome`).
SCENARIO_ROWS_CHANGED = (
    "the plant's scenario rows changed during the run: something outside the engine wrote them"
)
#: h·b/m where RK4's amplification of a pure damper reaches −1 (the real stability limit).
RK4_DAMPING_LIMIT = 2.785293563405282
#: h_rk·|μ| above which RK4 resolves a mode to worse than ~1e-4 (the energy balance's
#: relative residual of a damped joint is ≈ 0.011 (h_rk·b/m)⁴: 1e-4 at 0.31): warned.
RK4_ACCURACY_LIMIT = 0.3
#: h·ω where RK4's amplification of an undamped oscillator of frequency ω reaches 1 (2√2).
RK4_SPRING_LIMIT = 2.0 * math.sqrt(2.0)
_MAX_SUBSTEPS = 100_000
#: Phase advance w·max|q̇|·h_rk [rad] per RK4 sub-step of a position-periodic forcing
#: a·sin(w θ) above which the run is ``untrusted`` (:func:`forcing_phase`). RK4 samples the
#: forcing four times per sub-step; beyond about one radian between samples it no longer
#: follows it. Calibrated on ``two_link --duration 1 --set position_amp=20`` against 64
#: substeps (docs/guide/outputs.md).
FORCING_PHASE_LIMIT = 1.0


class PlantStabilityError(ConfigError):
    """The plant's damping or stiffness is beyond RK4's stability at this step."""


class DelayError(ConfigError):
    """A sensor or TDE delay at least as long as the run."""


class Unresolved(NamedTuple):
    """A mode RK4 runs stably but does not resolve at the plant's step (the check warned).

    ``h_mu``: h_rk·|μ| of the fastest mode (> :data:`RK4_ACCURACY_LIMIT`); ``substeps``: the
    substeps that resolve it (None: more than 100000); ``h_omega``: h_rk·max |Im μ|, the
    fastest oscillation's. Above :data:`RK4_ACCURACY_LIMIT` the run is ``untrusted``
    (:attr:`marks_untrusted`) whatever its energy balance: RK4 damps an oscillation itself
    (|R(2.72 i)| ≈ 0.76 per step), which the balance cannot see (a closed loop that would
    grow stays small); and a damped (real) mode, driven near its steady state by the
    controller, leaves the balance closed to ~5e-5 while the metrics are off: two_link
    ``viscous=4000`` / ``5000`` (h_rk·|μ| = 0.76 / 0.95): TDE RMS error −10 % / −27 % against
    the converged substeps; ``ur5 --profile real`` at 1 substep (h_rk·|μ| = 1.65): torque total
    variation +9.8 %, TDE RMS error after the transient −2.5 % (docs/guide/outputs.md).
    """

    h_mu: float
    substeps: int | None
    h_omega: float = 0.0
    #: The steepest Stribeck slope 0.858 F_s/v_s [N·m·s/rad; N·s/m on a prismatic joint,
    #: ``stribeck_unit``] when the fastest unresolved mode
    #: is the friction's Stribeck curve (:func:`stribeck_modes`), else 0.
    stribeck_slope: float = 0.0
    #: Its joint (1-based; 0 when ``stribeck_slope`` is 0).
    stribeck_joint: int = 0
    #: That joint's viscous damping [N·m·s/rad] when neither the viscous modes nor the Stribeck
    #: slope's alone are too fast for the step but their sum's are (the cause names both
    #: terms; ``h_mu`` is the sum's), else None.
    stribeck_viscous: float | None = None
    #: That joint's coordinate unit (``"rad"``, ``"m"`` on a prismatic joint: N·s/m).
    stribeck_unit: str = "rad"

    @property
    def oscillates(self) -> bool:
        """Whether the unresolved mode is an oscillation (h_rk·ω above the limit)."""
        return self.h_omega > RK4_ACCURACY_LIMIT

    @property
    def marks_untrusted(self) -> bool:
        """Whether the run is ``untrusted`` whatever its energy balance (any unresolved mode)."""
        return self.h_mu > RK4_ACCURACY_LIMIT


def rk4_growth(z: NDArray[np.complex128]) -> float:
    """Max |R(z)| of RK4's amplification ``1 + z + z²/2 + z³/6 + z⁴/24`` over ``z``."""
    with np.errstate(over="ignore", invalid="ignore"):  # an absurd rate: inf or nan, unstable
        r = np.abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0))))
    if not r.size:
        return 0.0
    return float(np.max(r)) if np.all(np.isfinite(r)) else math.inf


def linear_modes(model: pin.Model, poses: Sequence[NDArray[np.float64]],
                 damping: NDArray[np.float64],
                 stiffness: NDArray[np.float64]) -> NDArray[np.complex128]:  # fmt: skip
    """The eigenvalues μ [1/s] of the linearised plant J over ``poses``, all together.

    J = [[0, I], [−M⁻¹K, −M⁻¹B]] at each pose, with the per-joint ``damping`` B
    [N·m·s/rad] and ``stiffness`` K [N·m/rad] on the diagonal (what RK4's stability and
    accuracy are judged on).
    """
    n, data, reused = model.nv, model.createData(), _POSE_MODES.get()
    arm = model_key(model) if reused is not None else ""  # each run's plant: its own copy
    rates = (
        np.asarray(damping, dtype=float).tobytes(),
        np.asarray(stiffness, dtype=float).tobytes(),
    )
    out = []
    for q in poses:
        key = (arm, np.asarray(q, dtype=float).tobytes(), *rates)
        if reused is not None and key in reused:
            out.append(reused[key])
            continue
        minv = np.linalg.inv(mass_matrix(model, data, q))
        jac = np.zeros((2 * n, 2 * n))
        jac[:n, n:] = np.eye(n)
        jac[n:, :n] = -minv * stiffness[None, :]
        jac[n:, n:] = -minv * damping[None, :]
        out.append(np.linalg.eigvals(jac))
        if reused is not None:
            reused[key] = out[-1]
    return np.concatenate(out) if out else np.zeros(0, dtype=complex)


#: The modes :func:`linear_modes` computed inside :func:`reused_pose_modes`, by model (its
#: content, :func:`~tdefx_pin.plant.model_key`), pose and rates (None outside it).
_POSE_MODES: contextvars.ContextVar[dict[tuple[Any, ...], Any] | None] = contextvars.ContextVar(
    "tdefx_pin_pose_modes", default=None
)


@contextlib.contextmanager
def reused_pose_modes() -> Iterator[None]:
    """Inside the block, :func:`linear_modes` computes the modes of each pose once.

    For a sweep's plan, which checks every run on the same sampled poses (only the start pose
    differs): a pose's modes depend on the model, the pose and the damping and stiffness
    alone (the model by its content: each run's plant holds its own copy), so the verdict is
    the one computed afresh, bit for bit.
    """
    token = _POSE_MODES.set({})
    try:
        yield
    finally:
        _POSE_MODES.reset(token)


def _fitting_substeps(mu: NDArray[np.complex128], dt: float, scale: float) -> int | None:
    """The fewest substeps s that resolve the modes ``mu`` (None: more than 100000).

    Resolved: max |R(scale·dt/s·μ)| <= 1, and the fastest oscillation within the verdict's own
    bound, dt/s·max |Im μ| <= :data:`RK4_ACCURACY_LIMIT` (:attr:`Unresolved.marks_untrusted`;
    the scaled stability region alone reaches 0.305 on the imaginary axis, so a run at the
    advised substeps could be marked untrusted and told the substeps it already had).
    """
    swing = float(np.max(np.abs(mu.imag))) if mu.size else 0.0
    s = 1
    while s <= _MAX_SUBSTEPS:
        if rk4_growth(scale * dt / s * mu) <= 1.0 and dt / s * swing <= RK4_ACCURACY_LIMIT:
            return s
        s = s + 1 if s < 16 else math.ceil(s * 1.1)
    return None


def plant_rates(plant: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per joint: the damping [N·m·s/rad] and stiffness [N·m/rad] the plant's terms add."""
    sc, n = plant.scenario, plant.model.nv
    damping, stiffness = np.zeros(n), np.zeros(n)
    if plant.has_friction:
        terms = plant.friction_terms()
        damping += terms["damping"] + terms["viscous"]
    if sc.active:
        damping += np.abs(sc.viscous) + np.abs(sc.disturbance_amp)
        stiffness += np.abs(sc.position_amp * sc.position_freq)
    return damping, stiffness


def stribeck_rates(plant: Any) -> NDArray[np.float64]:
    """Per joint the steepest negative damping of the friction's Stribeck term [N·m·s/rad].

    max |∂τ_s/∂q̇| = 0.858 F_s/v_s (:func:`tdefx_pin.engine.friction.stribeck_slope`), 0 on
    a joint without a Stribeck term.
    """
    if not plant.has_friction:
        return np.zeros(plant.model.nv)
    from .engine.friction import stribeck_slope  # the curve's module (loads the kernels)

    terms = plant.friction_terms()
    return stribeck_slope(terms["stribeck"], terms["stribeck_velocity"])


def stribeck_modes(model: pin.Model, poses: Sequence[NDArray[np.float64]],
                   damping: NDArray[np.float64], stiffness: NDArray[np.float64],
                   slope: NDArray[np.float64]) -> NDArray[np.complex128]:  # fmt: skip
    """Modes [1/s] whose size bounds the plant's while a joint crosses its Stribeck region.

    There the local damping of joint i is ``b_i − s_i g_i`` with ``s_i`` the steepest Stribeck
    ``slope`` [N·m·s/rad], g_i ∈ [0, 1] depending on q̇_i, and ``b_i`` the viscous ``damping``
    [N·m·s/rad] of :func:`plant_rates`. Its size is at most ``b_i + s_i`` (``b_i`` is a bound
    of magnitudes: the disturbance's c cos q̇ and a negative scenario ``viscous`` may take
    either sign), and for SPD M⁻¹ and any diagonal D with |D| <= D⁺ the eigenvalues of M⁻¹D,
    real, are at most those of M⁻¹D⁺ in size. So the modes of J with the damping ``b + s``
    (:func:`linear_modes`, ``stiffness`` K [N·m/rad]) bound the rate h_rk·|μ| that RK4 must
    resolve. They are damped modes of the same size as the true, growing ones (μ ≈ +s/m for
    one joint), and they serve the accuracy check and the substeps that fit only, never the
    refusal: the Stribeck term only lowers the damping, so no mode of the plant is more damped
    than the viscous one :func:`check_stability` refuses on, and on the growing mode
    (real z = h_rk μ > 0) RK4's R(z) < e^z: it under-resolves the true growth, it never adds
    any. Without a Stribeck term: no modes.
    """
    if not np.any(slope > 0):
        return np.zeros(0, dtype=complex)
    return linear_modes(model, poses, damping + slope, stiffness)


def needs_poses(plant: Any) -> bool:
    """Whether :func:`check_stability` has anything to check (some damping or stiffness).

    A Stribeck term counts: its slope is a (negative) damping (:func:`stribeck_rates`).
    """
    damping, stiffness = plant_rates(plant)
    return bool(np.any(damping > 0) or np.any(stiffness > 0) or _elastic(plant) is not None
                or np.any(stribeck_rates(plant) > 0))  # fmt: skip


def _elastic(plant: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """(K [N·m/rad], B [kg·m²]) of the plant's elastic joints, or None (rigid joints)."""
    k = getattr(plant.scenario, "joint_stiffness", None)
    return None if k is None else (k, plant.scenario.motor_inertia)


def elastic_modes(model: pin.Model, poses: Sequence[NDArray[np.float64]],
                  stiffness: NDArray[np.float64],
                  inertia: NDArray[np.float64]) -> NDArray[np.complex128]:  # fmt: skip
    """±i ω of the arm's spring modes over ``poses`` [1/s]: the coupled link–motor problem.

    With x = (q, θ) of the elastic joints, M_x = diag(M(q), B) and the springs' stiffness
    K_x = [[S K Sᵀ, −S K], [−K Sᵀ, K]] (S picks the elastic joints), the modes solve
    K_x φ = ω² M_x φ: ω² are the eigenvalues of L⁻¹ K_x L⁻ᵀ with M_x = L Lᵀ. Coupling through
    M(q) makes the fastest ω exceed every joint's own √(K (1/J + 1/B)) with J = 1/(M⁻¹)_ii;
    on one joint ω = √(K (1/M + 1/B)) exactly, the spring between the two inertias.
    """
    data, on = model.createData(), np.flatnonzero(stiffness > 0)
    n, m = model.nv, len(on)
    k, select = np.diag(stiffness[on]), np.eye(n)[:, on]
    k_x = np.block([[select @ k @ select.T, -select @ k], [-k @ select.T, k]])
    out = []
    for q in poses:
        m_x = np.zeros((n + m, n + m))
        m_x[:n, :n], m_x[n:, n:] = mass_matrix(model, data, q), np.diag(inertia[on])
        try:
            lower_inv = np.linalg.inv(np.linalg.cholesky(m_x))
            omega2 = np.linalg.eigvalsh(lower_inv @ k_x @ lower_inv.T)
        except np.linalg.LinAlgError:  # values beyond floating point (K 1e300, B 1e-300)
            omega2 = np.array([np.inf])
        if np.all(np.isfinite(omega2)):
            omega = np.sqrt(omega2[omega2 > 1e-12 * omega2[-1]])  # rigid modes: 0 (rounded)
        else:
            omega = np.array([np.inf])
        out.append(np.concatenate([1j * omega, -1j * omega]))
    return np.concatenate(out) if out else np.zeros(0, dtype=complex)


def check_stability(plant: Any, dt: float, poses: Any) -> Unresolved | None:
    """Refuse (or warn about) damping/stiffness beyond RK4's stability at h_rk = dt / substeps.

    ``poses``: the configurations to check, or a function returning them (called only when
    some damping or stiffness acts). A Stribeck term's slope counts in the accuracy check
    (:func:`stribeck_modes`), not in the refusal.

    Returns:
        The fastest mode's h_rk·|μ| and the substeps it needs (h_rk·|μ| <= 0.3,
        :data:`RK4_ACCURACY_LIMIT`) when the plant's own are too few for that (it warned; the
        run is then ``untrusted``, :func:`unresolved_cause`), else None.

    Raises:
        PlantStabilityError: Some pose has a mode RK4 amplifies (|R(h_rk μ)| > 1).
    """
    if not needs_poses(plant):
        return None
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # absurd values: inf
        return _check_stability(plant, dt, poses() if callable(poses) else poses)


def _check_stability(plant: Any, dt: float, poses: Any) -> Unresolved | None:
    damping, stiffness = plant_rates(plant)
    damped = linear_modes(plant.model, poses, damping, stiffness)
    mu, elastic = damped, _elastic(plant)
    if elastic is not None:  # the springs' relative modes (drive/elastic.py)
        springs = elastic_modes(plant.model, poses, *elastic)
        _refuse_unstable_springs(springs, dt, plant.substeps)
        mu = np.concatenate([damped, springs])
    slope = stribeck_rates(plant)
    sliding = stribeck_modes(plant.model, poses, damping, stiffness, slope)
    substeps = plant.substeps
    h, rate = dt / substeps, float(np.max(np.abs(mu))) if mu.size else 0.0
    stribeck_rate = float(np.max(np.abs(sliding))) if sliding.size else 0.0
    if h * max(rate, stribeck_rate) <= RK4_ACCURACY_LIMIT:
        return None
    every = np.concatenate([mu, sliding])
    fit = _fitting_substeps(every, dt, RK4_DAMPING_LIMIT / RK4_ACCURACY_LIMIT)
    fix = _substeps_fix(fit, dt, substeps) if fit is not None else (
        "a smaller damping or stiffness")  # fmt: skip
    what = (
        f"the plant's damping/stiffness{' (joint_stiffness included)' if elastic else ''} "
        f"(fastest mode {rate:.4g} 1/s on the sampled poses, "
        f"h_rk·|μ| = {h * rate:.3g} at dt/substeps = {h:.3g} s)"
    )
    if rk4_growth(h * damped) > 1.0:  # (|R| of a spring's ±iω is 1 to rounding: checked above)
        raise PlantStabilityError(
            f"{what} is beyond RK4's stability (|R| > 1; {RK4_DAMPING_LIMIT:.3f} for a damper): "
            f"the passive terms would pump energy into the arm; use {fix}"
        )
    swing = h * float(np.max(np.abs(mu.imag))) if mu.size else 0.0
    alone = _stribeck_is_the_cause(plant, poses, slope, rate)
    if alone or h * rate <= RK4_ACCURACY_LIMIT:  # the Stribeck slope, or its sum with the rest
        joint = int(np.argmax(slope))
        found = Unresolved(h * stribeck_rate, fit, swing, float(slope[joint]), joint + 1,
                           None if alone else float(damping[joint]),
                           joint_units(plant.model)[joint])  # fmt: skip
        log.warning("%s; %s fits", _stribeck_unresolved(found, h), fix)
        return found
    judged = ("its oscillation is damped by RK4 itself, which the energy balance cannot see: "
              "the run will be marked untrusted" if swing > RK4_ACCURACY_LIMIT
              else "the metrics are not resolved (the energy balance may still close): the "
                   "run will be marked untrusted")  # fmt: skip
    log.warning("%s is above %g, where RK4 no longer resolves it to ~1e-4: %s; %s fits", what,
                RK4_ACCURACY_LIMIT, judged, fix)  # fmt: skip
    return Unresolved(h * rate, fit, swing)


def _stribeck_is_the_cause(plant: Any, poses: Any, slope: NDArray[np.float64],
                           rate: float) -> bool:  # fmt: skip
    """Whether the Stribeck slopes alone make modes faster than the plant's other ``rate`` [1/s].

    Then the run's cause names the Stribeck term; otherwise the viscous/stiff mode's cause
    stands when that mode alone is too fast (a Stribeck term far below a large viscous friction
    is not what the step misses), and the sum of both terms is the cause when only it is.
    """
    if not np.any(slope > 0):
        return False
    own = linear_modes(plant.model, poses, slope, np.zeros_like(slope))
    return float(np.max(np.abs(own))) > rate


def _stribeck_unresolved(found: Unresolved, h: float) -> str:
    """The words of a Stribeck curve RK4 does not resolve at ``h`` = dt/substeps [s].

    With ``found.stribeck_viscous`` set, neither the curve nor the viscous damping alone is too
    fast for the step, their sum is: the words name both.
    """
    from .engine.friction import STRIBECK_SLOPE

    unit = "N·s/m" if found.stribeck_unit == "m" else "N·m·s/rad"
    joint, slope = found.stribeck_joint, found.stribeck_slope
    if found.stribeck_viscous is not None:
        what = (f"the friction's Stribeck term on joint {joint} together with the viscous "
                f"damping is too fast for the plant's step (each alone is resolved): its slope "
                f"up to {STRIBECK_SLOPE:.3f}·stribeck/stribeck_velocity = {slope:.4g} {unit} "
                f"beside the viscous {found.stribeck_viscous:.4g} {unit}")  # fmt: skip
    else:
        what = (f"the friction's Stribeck term on joint {joint} is too sharp for the plant's "
                f"step: its slope up to {STRIBECK_SLOPE:.3f}·stribeck/stribeck_velocity = "
                f"{slope:.4g} {unit}")  # fmt: skip
    return (
        f"{what} (a negative damping where |dq| ~ stribeck_velocity) gives h_rk·|μ| = "
        f"{found.h_mu:.3g} > {RK4_ACCURACY_LIMIT:g} at dt/substeps = {h:.3g} s: RK4 does not "
        f"resolve the curve, so the stick–slip and the metrics are not resolved (the energy "
        f"balance may still close)"
    )


def unresolved_cause(unresolved: Unresolved, substeps: int, dt: float) -> str:
    """Why a run whose energy balance closed is still ``untrusted``: a mode RK4 did not resolve.

    RK4 damps an oscillatory mode beyond h_rk·ω = 0.3 numerically (|R(2.72 i)| ≈ 0.76
    per step), so the energy balance cannot see a mode the true plant would grow; a damped
    mode beyond h_rk·|μ| = 0.3 leaves the metrics off by percents with the balance closed
    (:attr:`Unresolved.marks_untrusted`); a Stribeck curve sharper than the step
    (:func:`stribeck_modes`) is named as such. ``substeps`` and ``dt`` [s] are the run's.
    """
    fit = unresolved.substeps
    fix = ("a smaller damping or stiffness" if fit is None
           else _substeps_fix(fit, dt, substeps))  # fmt: skip
    if unresolved.stribeck_slope > 0.0:
        what = _stribeck_unresolved(unresolved, dt / substeps)
        return f"{what}; use {fix} (or a larger stribeck_velocity)"
    if not unresolved.oscillates:
        return (
            f"the plant's fastest damped mode is beyond RK4's accuracy at dt/substeps = "
            f"{dt / substeps:.3g} s (h_rk·|μ| = {unresolved.h_mu:.3g} > {RK4_ACCURACY_LIMIT:g}): "
            f"the metrics are not resolved (percents off) although the energy balance closes; "
            f"use {fix}"
        )
    return (
        f"the plant's fastest oscillation is beyond RK4's accuracy at dt/substeps = "
        f"{dt / substeps:.3g} s (h_rk·ω = {unresolved.h_omega:.3g} > {RK4_ACCURACY_LIMIT:g}): "
        f"RK4 damps it numerically, which the energy balance cannot see; use {fix}"
    )


def forcing_phase(freq: NDArray[np.float64], amp: NDArray[np.float64],
                  speed: NDArray[np.float64], h: float) -> tuple[float, int]:  # fmt: skip
    """The largest phase advance per RK4 sub-step of the position-periodic forcing a·sin(w θ).

    Args:
        freq: w per joint [1/rad].
        amp: a per joint [N·m] (a joint with a = 0 has no forcing).
        speed: max|q̇| per joint over the run [rad/s] (:func:`tdefx_pin.metrics.max_speed`).
        h: The RK4 step h_rk = dt / substeps [s].

    Returns:
        max_j |w_j|·max|q̇_j|·h [rad] over the forced joints (0 when none is forced), and that
        joint's index (−1 when none).
    """
    phase = np.where(np.asarray(amp) != 0.0, np.abs(freq) * np.asarray(speed) * h, 0.0)
    if phase.size == 0 or not np.any(phase > 0.0):
        return 0.0, -1
    joint = int(np.argmax(phase))
    return float(phase[joint]), joint


def forcing_substeps(phase: float, substeps: int) -> int:
    """The substeps that bring a measured ``phase`` [rad] per sub-step to the limit (10 % margin).

    The phase per sub-step falls as h_rk: ``substeps`` × 1.1 × phase / limit, always more than
    the run's ``substeps``, at most 100000.
    """
    need = math.ceil(1.1 * substeps * phase / FORCING_PHASE_LIMIT)
    return min(max(need, substeps + 1), _MAX_SUBSTEPS)


def forcing_cause(phase: float, joint: int, substeps: int, dt: float) -> str:
    """Why a run with a position-periodic forcing faster than its RK4 step is ``untrusted``.

    ``phase`` [rad] and ``joint`` (0-based) as :func:`forcing_phase` gives them; ``substeps``
    and ``dt`` [s] are the run's.
    """
    fit = forcing_substeps(phase, substeps)
    return (
        f"the position-periodic disturbance a sin(w q) on joint {joint + 1} advances its phase "
        f"by w·max|dq|·dt/substeps = {phase:.3g} rad per RK4 step (> {FORCING_PHASE_LIMIT:g}): "
        f"RK4 does not follow it and the metrics are off; use {_substeps_fix(fit, dt, substeps)}"
    )


def backlash_caveat(stiffness: NDArray[np.float64] | None,
                    backlash: NDArray[np.float64] | None) -> str | None:  # fmt: skip
    """The caveat of a run with a dead band on an elastic joint (``summary["convergence_caveat"]``).

    RK4 steps over the kink of τ_s = K(|δ| − b)₊ sign δ without locating it, so there it
    converges at about first order, not h⁴, and the energy balance (which closes to ~1e-7)
    does not check the convergence: on two_link (K = 67000, B = 0.5, motor side, b = 0.01)
    2 substeps leave q 2.7e-2 rad and the torque total variation 13 % off 256 substeps, status
    ``ok`` (docs/guide/outputs.md). None without backlash on an elastic joint.
    """
    if stiffness is None or backlash is None:
        return None
    lashed = [
        i + 1
        for i, (k, b) in enumerate(zip(stiffness, backlash, strict=True))
        if k > 0.0 and b > 0.0
    ]
    if not lashed:
        return None
    return (
        f"backlash on joints {lashed}: RK4 steps over the dead band's kinks, where it converges "
        "at about first order; the energy balance does not check the convergence there, so "
        "compare the metrics with a run at several times the substeps"
    )


def _substeps_fix(fit: int, dt: float, substeps: int) -> str:
    """``--substeps 12 ([simulation] substeps = 12) or --dt 8.33333e-06`` as the user types it.

    ``fit`` substeps per period at the run's ``dt`` [s], or a ``dt`` the period ``dt`` divides
    into a whole number m = ⌈fit / substeps⌉ of, with the run's ``substeps``: the same RK4 step
    or a finer one, and the run's duration stays a whole number of periods (printed to 12
    digits: 6 could miss the duration check's 1e-6, e.g. 1.66667e-05 for m = 6). On the
    command line the flags (and the settings file's key); from Python the keyword arguments of
    ``simulate``. Where ``fit`` is more than a run may take (:data:`~tdefx_pin.settings.
    MAX_SUBSTEPS`), the finer ``dt`` alone.
    """
    from .settings import MAX_STEPS, MAX_SUBSTEPS

    finer = dt / math.ceil(fit / substeps)
    shorter = setting_hint("dt", f"{finer:.12g}")
    if fit > MAX_SUBSTEPS:  # refused as a setting: advise only what a run takes
        return (f"{shorter} (the {fit} substeps it takes at this dt are more than "
                f"{MAX_SUBSTEPS}; a run of at most {MAX_STEPS * finer:.3g} s there: "
                f"{MAX_STEPS:.0e} control steps), or a smaller damping or stiffness")  # fmt: skip
    table = f" ([simulation] substeps = {fit})" if command_line() else ""
    return f"{setting_hint('substeps', fit)}{table} or {shorter}"


def _refuse_unstable_springs(springs: NDArray[np.complex128], dt: float, substeps: int) -> None:
    """Refuse elastic joints whose relative mode RK4 amplifies (h_rk ω > 2√2).

    Raises:
        PlantStabilityError: Naming the ``--substeps`` that resolves the mode (h_rk ω <= 0.3).
    """
    h = dt / substeps
    omega = float(np.max(np.abs(springs))) if springs.size else 0.0
    if h * omega <= RK4_SPRING_LIMIT:  # |R(iy)| <= 1 exactly for y <= 2√2
        return
    fit = _fitting_substeps(springs, dt, RK4_DAMPING_LIMIT / RK4_ACCURACY_LIMIT)
    fix = _substeps_fix(fit, dt, substeps) if fit is not None else (
        "a smaller joint_stiffness, a larger motor_inertia")  # fmt: skip
    raise PlantStabilityError(
        f"joint_stiffness: the springs' fastest mode ω = {omega:.4g} rad/s (link and motor "
        f"inertias coupled, on the sampled poses) is beyond RK4's stability at dt/substeps = "
        f"{h:.3g} s (h_rk ω = {h * omega:.3g} > 2√2 = 2.83); use {fix}"
    )


def check_delays(scenario: Any, steps: int, dt: float) -> None:
    """Refuse a delay >= the run's steps; warn above half of them.

    The delays are ``sensor_delay`` (z), ``tde_delay`` (d) and, with ``tde_aligned`` (TDE
    pairs the reading of step k − z with the torque of step k − z − d), their sum z + d: the
    first measured pair TDE gets is at step z + d.

    Raises:
        DelayError: The controller would never see a reading (or TDE a measured pair).
    """
    z, d = int(scenario.sensor_delay), int(scenario.tde_delay)
    delays = [
        ("sensor_delay", z, "the controller would only ever see the initial reading"),
        ("tde_delay", d, "TDE would never see a measured q̈ and u (zeros before step 0)"),
    ]
    if getattr(scenario, "tde_aligned", False) and z > 0:
        blind = (
            "with tde_aligned TDE pairs the reading of step k - sensor_delay with the "
            "torque of step k - sensor_delay - tde_delay: it would never see a measured pair"
        )
        delays.append(("sensor_delay + tde_delay", z + d, blind))  # fmt: skip
    for key, value, blind in delays:
        if value >= steps:
            raise DelayError(
                f"{key} = {value} control periods is not shorter than the run ({steps} steps of "
                f"{dt:g} s): {blind}; {_delay_fix(key, steps)}"
            )
    warned = [(key, value) for key, value, _ in delays if value > steps // 2]
    for key, value in warned:
        if key == "tde_delay" and len(warned) == 3:
            continue  # the sum's warning says it
        log.warning(
            "%s = %d control periods is more than half the run (%d steps): most of the "
            "metrics describe a controller without %s", key, value, steps,
            "a fresh reading" if key == "sensor_delay" else "its delayed estimate",
        )  # fmt: skip


def _delay_fix(key: str, steps: int) -> str:
    """How to make a delay ``key`` fit a run of ``steps``.

    At most half of them if its smallest value fits there (``tde_delay`` >= 1), else more
    steps: a longer run or a shorter control period.
    """
    from .scenarios import SENSOR_PARAMS

    smallest = sum(int(p.lower or 0) for p in SENSOR_PARAMS if p.name in key.split(" + "))
    longer = f"a longer {label('--duration', 'duration')}"
    if steps // 2 < smallest:
        return f"give {longer} or a shorter {label('--dt', 'dt')} (more steps)"
    return f"give {key} <= {steps // 2} (half the run) or {longer}"


def check_before_run(robot: Any, plant: Any, scenario: Any, settings: Any, reference: Any,
                     poses: Sequence[NDArray[np.float64]] | None = None,
                     ) -> Unresolved | None:  # fmt: skip
    """:func:`check_delays`, then :func:`check_stability` at the plant's q and ``poses``.

    ``poses``: those of the TDE condition; None: :func:`tdefx_pin.arm_defaults.sample_poses`
    (seed 0), sampled only if some damping or stiffness acts.

    Returns:
        What :func:`check_stability` returns: the fastest mode's h_rk·|μ| and the substeps
        it needs, if more than the plant has (the run's verdict after it), else None.
    """
    from .arm_defaults import sample_poses

    check_delays(scenario, int(settings.steps), float(settings.dt))

    def poses_to_check() -> list[NDArray[np.float64]]:
        some = sample_poses(robot, reference, settings.duration) if poses is None else poses
        return [plant.q, *some]

    fit = check_stability(plant, float(settings.dt), poses_to_check)
    warn_elastic_setup(plant)
    return fit


def warn_elastic_setup(plant: Any) -> None:
    """Log what an elastic arm's run cannot say: its rotor inertia counted twice, its TDE check.

    The rotor of an elastic joint is its motor's inertia B (``motor_inertia``); ``armature`` on
    the same joint adds a second inertia on the link side. The TDE check of a run
    (``tde_stability``, ``tde_condition_max``) and the ᾱ proposal are the rigid arm's, M(q):
    with the sensors on the link, q̈ has no instant path from the torque (the spring passes it
    on only through θ − q), so TDE's premise fails whatever ᾱ; with the sensors on the motor
    the instant inertia is B, and |1 − ᾱ_i/B_i| < 1 (0 < ᾱ_i < 2 B_i) is the condition.
    """
    elastic = _elastic(plant)
    if elastic is None:
        return
    on = np.flatnonzero(elastic[0] > 0)
    twice = [int(i) + 1 for i in on if plant.model.armature[i] > 0]
    if twice:
        log.warning("joint(s) %s have both armature and motor_inertia: with elastic joints the "
                    "rotor is motor_inertia B; armature adds a second, link-side inertia (give "
                    "armature = 0 unless that is meant)", twice)  # fmt: skip
    side = getattr(plant.scenario, "measure_side", "link")
    log.warning(
        "elastic joints: the TDE check and the alpha proposal are the rigid arm's M(q); %s",
        "the sensors read the link, whose acceleration the torque reaches only through the "
        "spring, so TDE's condition cannot hold (measure_side = motor reads the motor)"
        if side == "link" else "the sensors read the motor, whose instant inertia is B: "
        "|1 - alpha_i / B_i| < 1 (0 < alpha_i < 2 B_i) is the condition")  # fmt: skip


def motor_side_condition(scenario: Any, alpha: NDArray[np.float64]) -> dict[str, Any] | None:
    """The TDE condition of an elastic arm read on the motor side, or None (it does not apply).

    With ``measure_side = motor`` the instant inertia an elastic joint's torque meets is its
    motor's B, so TDE's condition is |1 − ᾱ_i/B_i| < 1, i.e. 0 < ᾱ_i < 2 B_i
    (docs/guide/arms.md, "Real-arm profiles"); ᾱ_i = B_i meets it with |1 − ᾱ_i/B_i| = 0.
    None: rigid joints, or link-side sensors (whose premise fails whatever ᾱ).

    Returns:
        ``joints`` (1-based, the elastic ones), ``upper`` (2 B_i [kg·m²]), ``holds``,
        ``failing`` (1-based, the elastic joints whose ᾱ_i breaks it), ``alpha_from_b``
        (B_i on the elastic joints, the given ᾱ elsewhere).
    """
    k = getattr(scenario, "joint_stiffness", None)
    if k is None or getattr(scenario, "measure_side", "link") != "motor":
        return None
    on = np.flatnonzero(k > 0)
    b = np.asarray(scenario.motor_inertia, dtype=float)[on]
    a = np.asarray(alpha, dtype=float)[on]
    proposal = np.array(alpha, dtype=float)
    proposal[on] = b
    meets = (a > 0) & (a < 2.0 * b)
    return {"joints": [int(i) + 1 for i in on], "upper": (2.0 * b).tolist(),
            "holds": bool(np.all(meets)), "failing": [int(i) + 1 for i in on[~meets]],
            "alpha_from_b": proposal.tolist()}  # fmt: skip


def energy(model: pin.Model, data: pin.Data, q: NDArray[np.float64],
           v: NDArray[np.float64]) -> float:  # fmt: skip
    """E = ½ q̇ᵀ M(q) q̇ + V(q) [J] (M with the armature, as ABA; V of the model's gravity)."""
    from .mimic import potential_energy

    m = mass_matrix(model, data, q)
    return 0.5 * float(v @ m @ v) + potential_energy(model, data, q)


def energy_balance(e0: float, e1: float, work: float, gross: float, kinetic: float,
                   potential_change: float) -> dict[str, float | None]:  # fmt: skip
    """The summary's ``energy_balance_residual`` [J] and ``…_relative`` of one run.

    Args:
        e0: Energy at the start [J].
        e1: Energy at the end [J] (a payload's jump is folded into ``work``).
        work: ∫ q̇·τ dt plus the stops' impulses and the payload's energy at its switch [J].
        gross: ∫ |q̇·τ| dt [J].
        kinetic: Kinetic energy at the start plus at the end [J].
        potential_change: |V(T) − V(0)| [J].
    """
    residual = e1 - e0 - work
    if not math.isfinite(residual):
        return {"energy_balance_residual": None, "energy_balance_residual_relative": None}
    scale = gross + kinetic + abs(potential_change)
    relative = abs(residual) / scale if scale > 0 else 0.0 if residual == 0 else math.inf
    return {"energy_balance_residual": abs(residual),
            "energy_balance_residual_relative": relative}  # fmt: skip


def verdict(balance: dict[str, float | None], substeps: int, dt: float) -> str | None:
    """The warning of an untrusted plant (relative residual above the tolerance), or None.

    The substeps to try are said once, after the run, by :func:`untrusted_advice` (which
    also knows what the pre-run check found). ``substeps`` and ``dt`` [s] are the run's.
    """
    rel = balance.get("energy_balance_residual_relative")
    if rel is None or rel <= ENERGY_TOLERANCE:
        return None
    return (
        f"the plant's integration cannot be trusted: its energy balance leaves a residual of "
        f"{balance['energy_balance_residual']:.3g} J, relative {rel:.3g} > {ENERGY_TOLERANCE:g} "
        f"(most likely a step dt/substeps = {dt / substeps:.3g} s too large for the damping or "
        f"stiffness)"
    )


def fitting_substeps(substeps: int, checked: int | None, relative: float | None) -> int:
    """The substeps to advise for a plant whose integration was not trusted (one formula).

    The most of: what the pre-run check found the fastest mode needs (``checked``: h_rk·|μ|
    <= :data:`RK4_ACCURACY_LIMIT`, or None) and what the measured ``relative`` residual asks
    (RK4's falls as h⁴: ``substeps`` × (relative / tolerance)^¼ with a 10 % margin); always
    more than the run's ``substeps``, at most 100000.
    """
    need = substeps + 1
    if relative is not None and relative > ENERGY_TOLERANCE:
        need = max(need, math.ceil(1.1 * substeps * (relative / ENERGY_TOLERANCE) ** 0.25))
    if checked is not None:
        need = max(need, checked)
    return min(need, _MAX_SUBSTEPS)


def untrusted_advice(substeps: int, dt: float, checked: int | None,
                     relative: float | None) -> str:  # fmt: skip
    """The one line after an untrusted run: the energy balance and the substeps that fit.

    Args:
        substeps: The run's plant steps per control period.
        dt: The control period [s].
        checked: The substeps the pre-run check advised (it warned), or None.
        relative: The energy balance's relative residual.
    """
    fit = fitting_substeps(substeps, checked, relative)
    why = ""
    if checked is not None:  # never fewer than the check advised; more only on evidence
        why = (" (as the pre-run check advised for the fastest mode)" if fit == checked else
               f" (more than the {checked} the pre-run check advised: the measured residual "
               "asks for more)")  # fmt: skip
    rel = "?" if relative is None else f"{relative:.3g}"
    # The run cannot tell a step-size residual from one of the model (a number beyond floating
    # point): it says what the step explains, so that a residual that stays is not chased with
    # ever more substeps.
    drop = (fit / substeps) ** 4
    return (
        f"the plant's energy balance does not close (relative {rel} > {ENERGY_TOLERANCE:g}): "
        f"try {_substeps_fix(fit, dt, substeps)}{why}; a residual of the step falls with it "
        f"(RK4's as h^4: about {drop:.3g}-fold there): if it stays the same, the step is not "
        "the cause (look for a model number or setting beyond floating point)"
    )
