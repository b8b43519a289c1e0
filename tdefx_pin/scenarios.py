"""Scenarios: what the plant, the drives and the sensors add to the rigid-body arm.

A scenario is one name or a comma-separated composition of names (``--scenario
uncertain,noise``); each name adds one effect to the rigid-body plant, so ``payload`` alone is
the rigid-body arm plus the payload, and ``uncertain,payload`` is the paper's plant plus it.
``nominal`` adds nothing (rigid-body dynamics only) and stands alone. The controller is never
told which scenario runs.

``uncertain`` is the paper's (2.1) ``M q̈ + C q̇ + g + f̃ + d̃ = u`` with, per joint i
(theory §1)::

    f̃_i = b_i q̇_i + a_i sin(w_i q_i)      (uncertainty)          [N·m]
    d̃_i = c_i sin(q̇_i)                    (external disturbance)  [N·m]

with the paper's coefficients :data:`PAPER_COEFFICIENTS` (for n > 2 joints the two joint
patterns repeat). That table is the package's one copy of them: the scenario defaults and
:func:`tdefx_pin.arm_defaults.scaled_scenario_params` both read it.

Beyond the paper (every parameter is a :class:`~tdefx_pin.parameters.ParamSpec`, ``--set``):

- ``payload``: a point mass ``payload_mass`` attached to the last link (at the last frame
  fixed to the last joint, e.g. the tool frame) from the first control instant
  t_k ≥ ``payload_time`` on; q and q̇ are continuous at the switch (the mass is picked up
  moving with the tool). The plant, its RNEA truth and the TDE condition use the model in force.
- ``fault``: loss of effectiveness ``fault_loss`` = λ of the actuator of joint ``fault_joint``
  (1-based) from t ≥ ``fault_time``: that joint's applied torque is (1 − λ) times its command.
  The controller is not told: the lost torque is part of the lumped term it estimates.
- ``noise``: Gaussian noise on measured q and q̇ (``noise_q``, ``noise_dq``, standard
  deviations per joint), drawn from a NumPy Generator seeded with the run's ``seed``; q̈ by
  backward difference of the noisy q̇ gets noisy too.
- ``saturation``: commanded torques clipped at ``torque_limit`` (0, the default, means the
  URDF ``effort`` limits, ``model.effortLimit``); the drives report the clipped torque, which is
  the controller's ``u_prev``.
- ``friction``: joint friction with stick–slip in the true plant, per joint: ``coulomb``
  F_c [N·m], ``stribeck`` F_s [N·m], ``stribeck_velocity`` v_s [rad/s] and
  ``viscous_friction`` b [N·m·s/rad], added to the URDF's ``<dynamics damping friction>``:
  ``τ_f = (damping + b) q̇ + (friction + F_c + F_s exp(−(q̇/v_s)²)) sign(q̇)`` while sliding; a
  joint at rest stays at rest while the torque that holds it is within
  ``friction + F_c + F_s`` (:mod:`tdefx_pin.engine.friction`).

``urdf_dynamics`` (true by default, every scenario): the URDF's ``<dynamics damping friction>``
act in the true plant as the viscous and Coulomb terms above; ``--set urdf_dynamics=false``
drops them (a URDF without ``<dynamics>`` has none).

Sensor processing and timing are not plant effects; they act the same on every controller
whatever the scenario (defaults: off, the ideal sensor of the paper; see
:mod:`tdefx_pin.engine.sensing`):

- ``accel_filter_hz``: a first-order low-pass on the measured q̈ (0 = off);
- ``sensor_delay`` d: the controller at step k sees q, q̇ (and q̈) measured at step k − d;
- ``tde_delay`` z ≥ 1: TDE uses q̈ and u from z control periods ago (1 = the last period);
- ``tde_aligned`` (true by default): with latency d, TDE pairs the q̈ it sees (measured d
  periods ago) with the torque reported at that q̈'s own instant, k − z − d; false pairs it with
  the torque of step k − z (the naive pairing; the same as aligned when d = 0);
- ``encoder_counts`` c: revolute angles quantised to 2π/c, q̇ and q̈ derived from the
  quantised angle by backward differences (0 = exact angles).

The drive chain between the command and the joint acts whatever the scenario too (defaults:
off; :mod:`tdefx_pin.engine.drive`): ``torque_rate_limit`` R (the command moves by at most
R h per period) and ``current_bandwidth`` f_c (the applied torque is a first-order lag of the
drive's setpoint). Its last stage, elastic joints (Spong's flexible-joint model with
backlash; :mod:`tdefx_pin.engine.drive.elastic`): ``joint_stiffness`` K (0: rigid, the
default), ``motor_inertia`` B (the rotor, reflected to the joint side; > 0 where K > 0),
``backlash`` b (the spring's dead band) and ``measure_side`` (link or motor: what the sensors
read).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ConfigError, ParameterError, comma_names, refuse_repeats, unknown_choice
from .parameters import ParamSpec, Value, per_joint, resolve_params
from .wording import label, scenario_param_hint

__all__ = [
    "COUNT_PARAMS",
    "FLAG_PARAMS",
    "FRICTION_COEFFICIENTS",
    "MAX_BACKLASH",
    "MAX_ROTOR_INERTIA",
    "PAPER_COEFFICIENTS",
    "SCENARIOS",
    "SCENARIO_PARAMS",
    "SENSOR_PARAMS",
    "Fault",
    "Friction",
    "Noise",
    "Payload",
    "Scenario",
    "acting_params",
    "backlash_limits",
    "make_scenario",
    "parse_scenario_names",
    "recorded_params",
    "refuse_python_terms",
    "refuse_wide_backlash",
    "rotor_inertia_refusal",
    "shown_beside",
    "used_params",
]

log = logging.getLogger(__name__)

#: The paper's f̃/d̃ coefficients per joint (its §4): f̃_i = b_i q̇_i + a_i sin(w_i q_i),
#: d̃_i = c_i sin(q̇_i) with b = viscous, a = position_amp, w = position_freq,
#: c = disturbance_amp.
PAPER_COEFFICIENTS: dict[str, tuple[float, float]] = {
    "viscous": (1.5, 1.3),  # [N m s/rad]
    "position_amp": (0.5, 0.8),  # [N m]
    "position_freq": (1.5, 2.0),  # [1/rad]
    "disturbance_amp": (0.5, 1.1),  # [N m]
}
_PAPER = PAPER_COEFFICIENTS

#: Default friction torques of the ``friction`` scenario for a joint of 1 kg·m² (the paper's
#: arm has M_ii of 0.65–1.25): :func:`tdefx_pin.arm_defaults.scaled_scenario_params` scales them
#: by each joint's M_ii(home) like the paper's f̃/d̃ coefficients; ``stribeck_velocity`` is not
#: scaled. Coulomb friction of 0.5 N·m is of the size of the paper's disturbance d̃.
FRICTION_COEFFICIENTS: dict[str, float] = {
    "coulomb": 0.5,  # [N m]
    "stribeck": 0.3,  # [N m]
    "viscous_friction": 0.2,  # [N m s/rad]
}

#: Text a true/false setting accepts (``--set urdf_dynamics=false``, TOML booleans too).
_FLAG_WORDS = {"true": 1.0, "on": 1.0, "yes": 1.0, "false": 0.0, "off": 0.0, "no": 0.0}

#: Parameters of the uncertainty/disturbance model (defaults: the paper's 2-joint values).
_UNCERTAIN_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("viscous", _PAPER["viscous"], None, None, per_joint=True, unit="N m s/rad",
              doc="b in f~ = b dq + a sin(w q)"),
    ParamSpec("position_amp", _PAPER["position_amp"], None, None, per_joint=True, unit="N m",
              doc="a in f~ = b dq + a sin(w q)"),
    ParamSpec("position_freq", _PAPER["position_freq"], None, None, per_joint=True, unit="1/rad",
              doc="w in f~ = b dq + a sin(w q)"),
    ParamSpec("disturbance_amp", _PAPER["disturbance_amp"], None, None, per_joint=True,
              unit="N m", doc="c in d~ = c sin(dq)"),
)  # fmt: skip

#: Parameters of the scenarios beyond the paper, by the scenario name that uses them.
_EXTRA_PARAMS: dict[str, tuple[ParamSpec, ...]] = {
    "payload": (
        ParamSpec("payload_mass", 0.5, 0.0, None, lower_open=False, unit="kg",
                  doc="point mass attached to the last link"),
        ParamSpec("payload_time", 1.0, 0.0, None, lower_open=False, unit="s",
                  doc="time the payload is attached"),
    ),
    "fault": (
        ParamSpec("fault_joint", 1.0, 1.0, None, lower_open=False,
                  doc="joint whose actuator loses effectiveness, 1-based"),
        ParamSpec("fault_loss", 0.5, 0.0, 1.0, lower_open=False, upper_open=False,
                  doc="lambda: applied torque = (1 - lambda) u on the faulty joint"),
        ParamSpec("fault_time", 1.0, 0.0, None, lower_open=False, unit="s",
                  doc="time the fault starts"),
    ),
    "noise": (
        ParamSpec("noise_q", 1e-5, 0.0, None, lower_open=False, per_joint=True, unit="rad",
                  doc="standard deviation of the noise on measured q"),
        ParamSpec("noise_dq", 1e-3, 0.0, None, lower_open=False, per_joint=True, unit="rad/s",
                  doc="standard deviation of the noise on measured dq"),
    ),
    "saturation": (
        ParamSpec("torque_limit", 0.0, 0.0, None, lower_open=False, per_joint=True, unit="N m",
                  doc="|u| limit; 0 = the URDF effort limits"),
    ),
    "friction": (
        ParamSpec("coulomb", FRICTION_COEFFICIENTS["coulomb"], 0.0, None, lower_open=False,
                  per_joint=True, unit="N m", doc="Coulomb friction F_c (added to URDF friction)"),
        ParamSpec("stribeck", FRICTION_COEFFICIENTS["stribeck"], 0.0, None, lower_open=False,
                  per_joint=True, unit="N m",
                  doc="Stribeck excess F_s: static friction F_c + F_s, kinetic F_c at |dq| >> v_s"),
        ParamSpec("stribeck_velocity", 0.1, 0.0, None, per_joint=True, unit="rad/s",
                  doc="v_s in F_s exp(-(dq/v_s)^2)"),
        ParamSpec("viscous_friction", FRICTION_COEFFICIENTS["viscous_friction"], 0.0, None,
                  lower_open=False, per_joint=True, unit="N m s/rad",
                  doc="viscous friction b (added to URDF damping)"),
    ),
}  # fmt: skip

#: Parameters of the plant that every scenario has.
_PLANT_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("urdf_dynamics", 1.0, 0.0, 1.0, lower_open=False, upper_open=False,
              doc="true (1): the URDF's <dynamics damping friction> act in the plant; "
                  "false (0): dropped"),
)  # fmt: skip

#: Upper bound of sensor_delay and tde_delay [control periods] (the sensor keeps that many).
MAX_DELAY_PERIODS = 1_000_000
#: Upper bound of encoder_counts (finer grids are below the rounding of an angle).
MAX_ENCODER_COUNTS = 1e12

#: Sensor processing and timing, whatever the scenario (tdefx_pin.engine.sensing).
SENSOR_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("accel_filter_hz", 0.0, 0.0, None, lower_open=False, unit="Hz",
              doc="cut-off of the first-order low-pass on measured ddq; 0 = off"),
    ParamSpec("sensor_delay", 0.0, 0.0, MAX_DELAY_PERIODS, lower_open=False, upper_open=False,
              unit="control periods",
              doc="latency: the controller at step k sees q, dq measured at step k - delay"),
    ParamSpec("tde_delay", 1.0, 1.0, MAX_DELAY_PERIODS, lower_open=False, upper_open=False,
              unit="control periods",
              doc="z: TDE uses ddq and u from z control periods ago; 1 = the last period"),
    ParamSpec("tde_aligned", 1.0, 0.0, 1.0, lower_open=False, upper_open=False,
              doc="true (1): TDE pairs the ddq it sees with the torque of that ddq's instant "
                  "(k - z - sensor_delay); false (0): with the torque of step k - z"),
    ParamSpec("encoder_counts", 0.0, 0.0, MAX_ENCODER_COUNTS, lower_open=False,
              upper_open=False, unit="counts/rev",
              doc="encoder resolution: revolute angles quantised to 2 pi/counts; 0 = exact"),
)  # fmt: skip
#: The true/false parameters (1.0 or 0.0 once validated; words accepted, see _FLAG_WORDS).
#: The scenario parameters that are true/false switches (``--set tde_aligned=false``, TOML
#: ``tde_aligned = false``, or 1 / 0).
FLAG_PARAMS = ("urdf_dynamics", "tde_aligned")
#: The sensor parameters that count something: whole numbers only.
_WHOLE_PARAMS = ("sensor_delay", "tde_delay", "encoder_counts")

#: The drive chain between the controller's command and the joint, whatever the scenario
#: (tdefx_pin.engine.drive): each stage off at 0.
_DRIVE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("torque_rate_limit", 0.0, 0.0, None, lower_open=False, per_joint=True,
              unit="N m/s",
              doc="R: the command moves by at most R*dt per control period; 0 = off"),
    ParamSpec("current_bandwidth", 0.0, 0.0, None, lower_open=False, per_joint=True,
              unit="Hz",
              doc="f_c: applied torque = first-order lag of the drive's setpoint, "
                  "exp(-2 pi f_c dt) per period; 0 = off (ideal current loop)"),
)  # fmt: skip

#: What the sensors of an elastic joint read (``measure_side``), by word.
MEASURE_SIDES: dict[str, float] = {"link": 0.0, "motor": 1.0}

#: Elastic joints with backlash, the drive chain's last stage (tdefx_pin.engine.drive.elastic):
#: off at joint_stiffness 0.
_ELASTIC_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("joint_stiffness", 0.0, 0.0, None, lower_open=False, per_joint=True,
              unit="N m/rad",
              doc="K: the joint's spring tau_s = K (theta - q) between motor and link; "
                  "0 = rigid joint (off)"),
    ParamSpec("motor_inertia", 0.0, 0.0, None, lower_open=False, per_joint=True,
              unit="kg m^2",
              doc="B: the motor's rotor inertia reflected to the joint side (> 0 where "
                  "joint_stiffness > 0; kg on a prismatic joint; at most 1e5 kg m^2, 1e6 kg "
                  "on a prismatic joint)"),
    ParamSpec("backlash", 0.0, 0.0, None, lower_open=False, per_joint=True, unit="rad or m",
              doc="b: dead band of the spring, tau_s = 0 for |theta - q| <= b; below pi rad "
                  "on a revolute or continuous joint, below 0.1 m on a prismatic one"),
    ParamSpec("measure_side", 0.0, 0.0, 1.0, lower_open=False, upper_open=False,
              doc="what the sensors of an elastic joint read: link (0, default) or motor (1)"),
)  # fmt: skip

#: The backlash b each joint kind must stay below, by joint unit (rad, m: as
#: :func:`tdefx_pin.frames.joint_units`). Revolute or continuous: π rad, where the dead band
#: ``|δ| <= b`` would cover every angle (δ wraps at ±π on a continuous joint) and the spring
#: never acts. Prismatic: 0.1 m; a sliding dead band has no such end, so the bound is the
#: revolute one's distance from real drives: π rad is a thousand times a worn gear's play
#: (~3·10⁻³ rad), 0.1 m a thousand times a rack and pinion's or a belt's (~10⁻⁴ m). Either
#: lets a study exaggerate backlash, neither a value in the wrong unit (mm for m).
MAX_BACKLASH: dict[str, float] = {"rad": math.pi, "m": 0.1}


#: Largest rotor inertia reflected through a transmission, per joint unit (as
#: :func:`tdefx_pin.frames.joint_units`): kg·m² on a revolute or continuous joint ("rad"), kg on
#: a prismatic one ("m"); it bounds the robot's ``armature`` and an elastic joint's
#: ``motor_inertia`` B. A reflected inertia is N² J_rotor (a screw of lead p: J_rotor (2π N /
#: p)²). Revolute: a 0.1 kg·m² rotor (a large servo) behind a 300:1 gear reflects 9·10³ kg·m²,
#: about the base axis of the heaviest industrial arms; the ceiling is ten times that.
#: Prismatic: a 0.01 kg·m² rotor on a 5 mm-lead ball screw behind a 2.5:1 belt reflects
#: 9.9·10⁴ kg; ten times that again. No ratio to the link's own inertia is used: a link may
#: carry none (the paper's arm is point masses plus 0.5 kg·m² of armature), and a wrist's
#: reflected rotor inertia is routinely many times its link's, so no ratio separates real
#: values from nonsense (1e300 was accepted).
MAX_ROTOR_INERTIA: dict[str, float] = {"rad": 1e5, "m": 1e6}


def rotor_inertia_refusal(name: str, value: float, unit: str, joint: str) -> str:
    """Why ``value`` of ``name`` on ``joint`` (unit "rad"/"m") is refused; "" if it is not.

    ``value`` is a rotor inertia [kg·m², kg on a prismatic joint] above 0 already checked
    finite; the one wording of :data:`MAX_ROTOR_INERTIA` for ``armature`` and ``motor_inertia``.
    """
    if not value > MAX_ROTOR_INERTIA[unit]:
        return ""
    kind, si, how = (("prismatic", "kg", "J_rotor (2 pi N / lead)^2") if unit == "m"
                     else ("revolute", "kg m^2", "N^2 J_rotor"))  # fmt: skip
    return (f"{name} = {shown_beside(value, MAX_ROTOR_INERTIA[unit])} {si} on the {kind} "
            f"joint {joint} is above "
            f"{MAX_ROTOR_INERTIA[unit]:g} {si}, about ten times what the largest drives "
            f"reflect; give the rotor's inertia through its transmission, {how} [{si}], "
            "e.g. 0.1")  # fmt: skip


def shown_beside(value: float, limit: float) -> str:
    """``value`` as ``{:g}``, or with every digit if that rounds it to ``limit``'s ``{:g}``.

    ``1.000001e6`` beside the limit ``1e6`` is ``1000001.0``, not a second ``1e+06``.
    """
    short = f"{value:g}"
    return repr(float(value)) if short == f"{limit:g}" and value != limit else short


def _joint_label(i: int, joints: Sequence[str] | None) -> str:
    """How a message names joint ``i`` (0-based): its name, else its number (1-based)."""
    return str(joints[i]) if joints is not None and i < len(joints) else str(i + 1)


def backlash_limits(units: Sequence[str] | None, n: int) -> NDArray[np.float64]:
    """:data:`MAX_BACKLASH` per joint of ``units`` ("rad"/"m"); ``None``: ``n`` revolute joints."""
    return np.array([MAX_BACKLASH[u] for u in (units if units is not None else ["rad"] * n)])


#: Every scenario parameter (``--set`` keys), with defaults and valid ranges.
SCENARIO_PARAMS: tuple[ParamSpec, ...] = (
    *_UNCERTAIN_PARAMS,
    *(spec for specs in _EXTRA_PARAMS.values() for spec in specs),
    *_PLANT_PARAMS,
    *SENSOR_PARAMS,
    *_DRIVE_PARAMS,
    *_ELASTIC_PARAMS,
)

#: Scenario names and what each adds; compose them with commas.
SCENARIOS: dict[str, str] = {
    "uncertain": "the paper's uncertainty f~ and disturbance d~ (default)",
    "nominal": "rigid-body dynamics only, f~ = d~ = 0; nothing added (stands alone)",
    "payload": "a point mass payload_mass attached to the last link at payload_time",
    "fault": "actuator of fault_joint loses fault_loss of its effectiveness from fault_time",
    "noise": "Gaussian noise noise_q, noise_dq on measured q, dq (seeded by the run's seed)",
    "saturation": "torques clipped at torque_limit (0: the URDF effort limits)",
    "friction": "joint Coulomb, Stribeck and viscous friction with stick-slip in the plant",
}


@dataclass(frozen=True)
class Payload:
    """A point mass ``mass`` [kg] attached to the last link from ``time`` [s] on."""

    mass: float
    time: float


@dataclass(frozen=True)
class Fault:
    """Joint ``joint`` (0-based) keeps ``1 − loss`` of its torque from ``time`` [s] on."""

    joint: int
    loss: float
    time: float


@dataclass(frozen=True)
class Noise:
    """Standard deviations of the measurement noise per joint: ``q`` [rad], ``dq`` [rad/s]."""

    q: NDArray[np.float64]
    dq: NDArray[np.float64]


@dataclass(frozen=True)
class Friction:
    """The ``friction`` scenario's joint friction, per joint (added to the URDF's).

    Attributes:
        coulomb: F_c [N·m].
        stribeck: F_s [N·m] (static friction F_c + F_s).
        stribeck_velocity: v_s [rad/s].
        viscous: b [N·m·s/rad].
    """

    coulomb: NDArray[np.float64]
    stribeck: NDArray[np.float64]
    stribeck_velocity: NDArray[np.float64]
    viscous: NDArray[np.float64]


@dataclass(frozen=True)
class Scenario:
    """A scenario resolved for a robot with ``n`` joints.

    Attributes:
        name: Canonical name: the components joined by commas, or ``"nominal"``.
        params: Parameter values as given (scalars or per-joint tuples), for the summary.
        viscous: b per joint [N·m·s/rad].
        position_amp: a per joint [N·m].
        position_freq: w per joint [1/rad].
        disturbance_amp: c per joint [N·m].
        components: The effects added, in :data:`SCENARIOS` order (empty for nominal);
            default: parsed from ``name``.
        payload: The payload, if ``payload`` is a component.
        fault: The actuator fault, if ``fault`` is a component.
        noise: The measurement noise, if ``noise`` is a component.
        torque_limit: ``|u|`` limit per joint [N·m] if ``saturation`` is a component; zeros
            stand for the URDF effort limits (resolved by the simulator against the model).
        accel_filter_hz: Cut-off of the low-pass on measured q̈ [Hz]; 0 = off.
        friction: The extra joint friction, if ``friction`` is a component.
        urdf_dynamics: Whether the URDF's ``<dynamics damping friction>`` act in the plant.
        sensor_delay: Measurement latency d [control periods]: the controller at step k sees
            the reading of step k − d.
        tde_delay: Age z ≥ 1 of TDE's q̈ and u [control periods]; 1 = the last period.
        encoder_counts: Counts per revolution of the angle encoders; 0 = exact angles.
        tde_aligned: Whether TDE pairs the q̈ it sees with the torque of that q̈'s instant
            (k − z − d) rather than the torque of step k − z.
        torque_rate_limit: R per joint [N·m/s] (0: that joint unlimited), or None: off.
        current_bandwidth: f_c per joint [Hz] (0: that joint ideal), or None: off.
        joint_stiffness: K per joint [N·m/rad] (0: that joint rigid), or None: every joint
            rigid (no motor states).
        motor_inertia: B per joint [kg·m²] (with ``joint_stiffness``).
        backlash: b per joint [rad; m on a prismatic joint] (with ``joint_stiffness``).
        measure_side: ``"link"`` or ``"motor"``: what the sensors of an elastic joint read.
    """

    name: str
    params: dict[str, Value]
    viscous: NDArray[np.float64]
    position_amp: NDArray[np.float64]
    position_freq: NDArray[np.float64]
    disturbance_amp: NDArray[np.float64]
    components: tuple[str, ...] | None = None
    payload: Payload | None = None
    fault: Fault | None = None
    noise: Noise | None = None
    torque_limit: NDArray[np.float64] | None = None
    accel_filter_hz: float = 0.0
    friction: Friction | None = None
    urdf_dynamics: bool = True
    sensor_delay: int = 0
    tde_delay: int = 1
    encoder_counts: int = 0
    tde_aligned: bool = True
    torque_rate_limit: NDArray[np.float64] | None = None
    current_bandwidth: NDArray[np.float64] | None = None
    joint_stiffness: NDArray[np.float64] | None = None
    motor_inertia: NDArray[np.float64] | None = None
    backlash: NDArray[np.float64] | None = None
    measure_side: str = "link"

    def __post_init__(self) -> None:
        if self.components is None:
            object.__setattr__(self, "components", parse_scenario_names(self.name))

    @property
    def active(self) -> bool:
        """Whether f̃ + d̃ can be non-zero."""
        return "uncertain" in (self.components or ())


def parse_scenario_names(name: str) -> tuple[str, ...]:
    """Split ``"uncertain,noise"`` into its components in :data:`SCENARIOS` order.

    ``nominal`` (alone) gives ``()``.

    Raises:
        ConfigError: For an unknown name (listing the valid ones), an empty or a repeated
            name (``uncertain,uncertain`` would be recorded as a name of its own), or
            ``nominal`` combined with other names.
    """
    parts = comma_names("scenario", name, "uncertain,noise", SCENARIOS)
    for part in parts:
        if part not in SCENARIOS:
            raise ConfigError(unknown_choice("scenario", part, SCENARIOS))
    refuse_repeats("scenario", name, parts, "effect", "uncertain,noise")
    if "nominal" in parts and len(set(parts)) > 1:
        raise ConfigError(
            f"scenario {name!r}: 'nominal' adds nothing and cannot be combined; drop it "
            "(e.g. 'payload' alone is the rigid-body arm plus the payload)"
        )
    return tuple(s for s in SCENARIOS if s in parts and s != "nominal")


def used_params(name: str, values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` without the parameters of effects scenario ``name`` does not include.

    Raises:
        ConfigError: For an unknown scenario name.
    """
    components = parse_scenario_names(name)
    unused = {p.name for owner, ps in _EXTRA_PARAMS.items() if owner not in components for p in ps}
    return {k: v for k, v in values.items() if k not in unused}


def acting_params(name: str, values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` as a run of scenario ``name`` records them: those of the effects it includes.

    :func:`used_params`, and without the f̃/d̃ coefficients where ``uncertain`` is not a part
    (``nominal``, ``friction`` alone: f̃ = d̃ = 0). The sensor, drive and plant parameters
    act in every scenario and stay.

    Raises:
        ConfigError: For an unknown scenario name.
    """
    out = used_params(name, values)
    if "uncertain" in parse_scenario_names(name):
        return out
    absent = {p.name for p in _UNCERTAIN_PARAMS}
    return {k: v for k, v in out.items() if k not in absent}


def make_scenario(
    name: str,
    n: int,
    overrides: dict[str, Any] | None = None,
    *,
    defaults: Mapping[str, Any] | None = None,
    units: Sequence[str] | None = None,
    joints: Sequence[str] | None = None,
) -> Scenario:
    """Resolve scenario ``name`` (one name or a comma-separated composition) for ``n`` joints.

    Per-joint defaults for n ≠ 2 repeat the paper's joint-1/joint-2 pattern.

    Args:
        name: Scenario name or composition.
        n: Joints.
        overrides: Values given by the user (a warning names those of an absent effect).
        defaults: Arm-specific defaults under ``overrides``
            (:func:`tdefx_pin.arm_defaults.scaled_scenario_params`), never warned about.
        units: Each joint's unit, "rad" or "m" (:func:`tdefx_pin.frames.joint_units` of the
            robot's model), for the bounds that differ by joint kind (``backlash``:
            :data:`MAX_BACKLASH`); default: every joint revolute (the engine checks the
            bounds again on the model it runs).
        joints: Each joint's name, for the messages (default: joints by number, 1-based).

    Raises:
        ConfigError: For an unknown scenario or parameter name, or a value outside its range.
    """
    components = parse_scenario_names(name)
    overrides = dict(overrides or {})
    given = {**(defaults or {}), **overrides}
    for key in FLAG_PARAMS:
        if key in given:
            given[key] = _flag_value(given[key], key)
    if "measure_side" in given:
        given["measure_side"] = _side_value(given["measure_side"])
    values = resolve_params(SCENARIO_PARAMS, given, "scenario")
    for key in FLAG_PARAMS:
        values[key] = _flag(values, key)
    vectors = {}
    for key in _PAPER:
        value = values[key]
        if key not in given and n != 2:
            vectors[key] = np.resize(np.asarray(value, dtype=float), n)
        else:
            vectors[key] = per_joint(value, n, key, "scenario")
    _warn_unused(components, overrides)
    return Scenario(
        name=",".join(components) or "nominal",
        params=values,
        **vectors,  # type: ignore[arg-type]  # the four per-joint coefficient arrays
        components=components,
        payload=_payload(values) if "payload" in components else None,
        fault=_fault(values, n) if "fault" in components else None,
        noise=_noise(values, n) if "noise" in components else None,
        torque_limit=(
            per_joint(values["torque_limit"], n, "torque_limit", "scenario")
            if "saturation" in components
            else None
        ),
        accel_filter_hz=_scalar(values, "accel_filter_hz"),
        friction=_friction(values, n) if "friction" in components else None,
        urdf_dynamics=bool(values["urdf_dynamics"]),
        tde_aligned=bool(values["tde_aligned"]),
        **_drive_chain(values, n),  # type: ignore[arg-type]  # two per-joint arrays or None
        **_elastic(values, n, units, joints),  # three per-joint arrays or None, a side
        **_sensor_timing(values, components),  # type: ignore[arg-type]  # three int fields
    )


def _flag_value(value: Any, key: str) -> Any:
    """A true/false setting as 1.0/0.0 from a bool or a word; anything else as given."""
    if isinstance(value, (bool, np.bool_)):
        return 1.0 if value else 0.0
    if isinstance(value, str):
        word = value.strip().lower()
        if word in _FLAG_WORDS:
            return _FLAG_WORDS[word]
        if word not in ("0", "1", "0.0", "1.0"):
            raise ParameterError(
                f"scenario parameter {key!r} = {value!r} is not true or false: give "
                "true or false (or 1 or 0)"
            )
    return value


def _flag(values: dict[str, Value], key: str) -> bool:
    """A validated true/false parameter (0 or 1 after :func:`_flag_value`) as a bool."""
    value = values[key]
    if value not in (0.0, 1.0):
        raise ParameterError(
            f"scenario parameter {key!r} = {value!r} is not true or false: give true or false "
            "(or 1 or 0)"
        )
    return value == 1.0


def _friction(values: dict[str, Value], n: int) -> Friction:
    vec = {k: per_joint(values[k], n, k, "scenario") for k in
           ("coulomb", "stribeck", "stribeck_velocity", "viscous_friction")}  # fmt: skip
    return Friction(coulomb=vec["coulomb"], stribeck=vec["stribeck"],
                    stribeck_velocity=vec["stribeck_velocity"],
                    viscous=vec["viscous_friction"])  # fmt: skip


def _scalar(values: dict[str, Value], key: str) -> float:
    """A parameter declared scalar (not ``per_joint``): validation never gives it a tuple."""
    value = values[key]
    if isinstance(value, tuple):
        raise TypeError(f"scenario parameter {key!r} is scalar, got {value!r}")
    return float(value)


def _sensor_timing(values: dict[str, Value], components: tuple[str, ...]) -> dict[str, int]:
    """sensor_delay, tde_delay and encoder_counts as ints (their ranges are checked already).

    Raises:
        ParameterError: For a value that is not a whole number.
    """
    out = {}
    for key in _WHOLE_PARAMS:
        value = _scalar(values, key)
        if value != int(value):
            spec = next(s for s in SENSOR_PARAMS if s.name == key)
            raise ParameterError(
                f"scenario parameter {key!r} = {value:g} is not a whole number: give an integer "
                f"in {spec.range_text()} {spec.unit} ({spec.doc})"
            )
        out[key] = int(value)
    if out["encoder_counts"] and "noise" in components:
        log.warning(
            "encoder_counts = %d: revolute joints' velocity is the backward difference of the "
            "quantised angle, so noise_dq has no effect on them (noise_q still acts before the "
            "encoder)",
            out["encoder_counts"],
        )
    return out


def _drive_chain(values: dict[str, Value], n: int) -> dict[str, NDArray[np.float64] | None]:
    """The drive-chain stages per joint, None for a stage that is off on every joint."""
    out: dict[str, NDArray[np.float64] | None] = {}
    for spec in _DRIVE_PARAMS:
        v = per_joint(values[spec.name], n, spec.name, "scenario")
        out[spec.name] = v if np.any(v != 0) else None
    return out


#: Scenario parameters that count (joints, periods, encoder counts): whole numbers.
COUNT_PARAMS = ("fault_joint", *_WHOLE_PARAMS)


def recorded_params(params: Mapping[str, Any]) -> dict[str, Any]:
    """A scenario's ``params`` as a run records them: each value in its own kind.

    The counts (:data:`COUNT_PARAMS`) as integers, the switches (:data:`FLAG_PARAMS`) as
    true/false, ``measure_side`` as its word (``"link"``, ``"motor"``) and per-joint tuples as
    lists; validation holds them all as floats (``sensor_delay`` 3.0, ``measure_side`` 1.0).
    """
    sides = {v: k for k, v in MEASURE_SIDES.items()}
    out: dict[str, Any] = {}
    for key, value in params.items():
        if key in COUNT_PARAMS and isinstance(value, (int, float)) and value == int(value):
            value = int(value)
        elif key in FLAG_PARAMS and value in (0, 1):
            value = bool(value)
        elif key == "measure_side" and value in sides:
            value = sides[value]
        out[key] = list(value) if isinstance(value, tuple) else value
    return out


def _side_value(value: Any) -> Any:
    """``measure_side`` as 0.0 (link) / 1.0 (motor) from its word; a number as given.

    Raises:
        ParameterError: For a word that is not a side (with "Did you mean").
    """
    if not isinstance(value, str) or value.strip() in ("0", "1", "0.0", "1.0"):
        return value
    word = value.strip().lower()
    if word not in MEASURE_SIDES:
        raise ParameterError(unknown_choice("value of the scenario parameter measure_side",
                                            value, MEASURE_SIDES))  # fmt: skip
    return MEASURE_SIDES[word]


def _elastic(
    values: dict[str, Value],
    n: int,
    units: Sequence[str] | None,
    joints: Sequence[str] | None = None,
) -> dict[str, Any]:
    """The elastic joints' K, B, b per joint (None: every joint rigid) and the measured side.

    Raises:
        ParameterError: ``motor_inertia`` 0 on a joint with ``joint_stiffness`` > 0 or above
            :data:`MAX_ROTOR_INERTIA`, a ``backlash`` not below its joint kind's
            :data:`MAX_BACKLASH`, or a
            ``measure_side`` that is neither link (0) nor motor (1).
    """
    side = _scalar(values, "measure_side")
    if side not in (0.0, 1.0):
        raise ParameterError(f"scenario parameter 'measure_side' = {side:g} is not a side: "
                             "give link (0) or motor (1)")  # fmt: skip
    k, b, lash = (per_joint(values[key], n, key, "scenario")
                  for key in ("joint_stiffness", "motor_inertia", "backlash"))  # fmt: skip
    refuse_wide_backlash(lash, units, joints)
    kinds = units if units is not None else ["rad"] * n
    for i, inertia in enumerate(b):
        refusal = rotor_inertia_refusal("scenario parameter 'motor_inertia'", inertia,
                                        kinds[i], _joint_label(i, joints))  # fmt: skip
        if refusal:
            raise ParameterError(refusal)
    out: dict[str, Any] = {"measure_side": "motor" if side else "link"}
    if not np.any(k > 0):
        if np.any(lash > 0) or side:
            log.warning("backlash/measure_side are set but joint_stiffness is 0 on every joint "
                        "(rigid joints): they have no effect")  # fmt: skip
        if np.any(b > 0):
            log.warning("motor_inertia is set but joint_stiffness is 0 on every joint (rigid "
                        "joints): it has no effect (a rigid joint's rotor inertia is the robot "
                        "parameter armature, e.g. %s)",
                        label("--set armature=...", "load_robot(..., armature=[...])"))  # fmt: skip
        return out
    for key, given in (("backlash", lash), ("motor_inertia", b)):
        idle = [_joint_label(i, joints) for i in range(n) if given[i] > 0 and not k[i] > 0]
        if idle:
            log.warning("%s is set on joint(s) %s whose joint_stiffness is 0 (rigid): it has "
                        "no effect there", key, ", ".join(idle))  # fmt: skip
    soft = [_joint_label(i, joints) for i in range(n) if k[i] > 0 and not b[i] > 0]
    if soft:
        raise ParameterError(
            f"scenario parameter 'motor_inertia' is 0 on joint(s) {', '.join(soft)} whose "
            "joint_stiffness "
            "is > 0: an elastic joint needs its motor's inertia B > 0 [kg m^2] (the rotor "
            f"reflected to the joint side), e.g. {scenario_param_hint('motor_inertia', '0.1')}"
        )
    return {**out, "joint_stiffness": k, "motor_inertia": b, "backlash": lash}


def refuse_wide_backlash(
    backlash: NDArray[np.float64],
    units: Sequence[str] | None,
    joints: Sequence[str] | None = None,
) -> None:
    """Refuse a backlash b [rad or m] not below :data:`MAX_BACKLASH` of its joint's kind.

    Raises:
        ParameterError: Naming the first such joint (by its name in ``joints``, else 1-based),
            its kind and bound, in its unit.
    """
    limits = backlash_limits(units, len(backlash))
    for i, (b, limit) in enumerate(zip(backlash, limits, strict=True)):
        if b >= limit:
            unit = "m" if units is not None and units[i] == "m" else "rad"
            kind, why = (("prismatic", "the bound is a thousand times a real drive's play; "
                          "give b in m (not mm), e.g. 1e-4") if unit == "m" else
                         ("revolute", "a dead band of pi covers every angle, so the spring "
                          "would never act; give b in rad (not degrees), e.g. 1e-3"))  # fmt: skip
            raise ParameterError(
                f"scenario parameter 'backlash' = {shown_beside(b, limit)} is outside its valid "
                f"range [0, {limit:g}) {unit} of the {kind} joint {_joint_label(i, joints)}: {why}"
            )


def _payload(values: dict[str, Value]) -> Payload:
    return Payload(mass=_scalar(values, "payload_mass"), time=_scalar(values, "payload_time"))


def _fault(values: dict[str, Value], n: int) -> Fault:
    joint = _scalar(values, "fault_joint")
    if joint != int(joint) or not 1 <= joint <= n:
        raise ParameterError(
            f"scenario parameter 'fault_joint' = {joint:g} is not a joint of this robot: "
            f"give an integer in 1..{n} (1-based, in the order of the joint table)"
        )
    return Fault(
        joint=int(joint) - 1,
        loss=_scalar(values, "fault_loss"),
        time=_scalar(values, "fault_time"),
    )


def _noise(values: dict[str, Value], n: int) -> Noise:
    return Noise(
        q=per_joint(values["noise_q"], n, "noise_q", "scenario"),
        dq=per_joint(values["noise_dq"], n, "noise_dq", "scenario"),
    )


def _warn_unused(components: tuple[str, ...], overrides: dict[str, Any]) -> None:
    """Warn about parameters given for an effect that the scenario does not include."""
    for owner, specs in _EXTRA_PARAMS.items():
        if owner in components:
            continue
        for spec in specs:
            if spec.name in overrides:
                with_owner = ",".join((*components, owner))
                log.warning(
                    "scenario parameter %r is set but the scenario does not include %r: it has "
                    "no effect (e.g. %s)",
                    spec.name,
                    owner,
                    label(f"--scenario {with_owner}", f"scenario={with_owner!r}"),
                )


def refuse_python_terms(scenario: Scenario) -> None:
    """Refuse a :class:`Scenario` subclass whose Python terms the plant kernels would not run.

    The engine computes the declared scenario terms in its kernels (f̃ + d̃ in
    ``tdefx_pin.engine.rk4.uncertainty``, the one source of that formula); a subclass that
    defines an ``uncertainty()`` method of its own would silently run without its term.

    Raises:
        ConfigError: ``scenario`` is such a subclass.
    """
    cls = type(scenario)
    if cls is not Scenario and callable(getattr(cls, "uncertainty", None)):
        raise ConfigError(
            f"scenario class {cls.__name__} overrides uncertainty(), which the engine does not "
            "call (its plant kernels compute the declared scenario terms); express the term "
            "with the scenario parameters (docs/reference/parameters.md) or a built-in scenario"
        )
