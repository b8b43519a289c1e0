"""Simulation settings (``[simulation]`` table, ``--duration``, ``--dt``, ``--log-every`` ...)."""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, fields, replace
from decimal import Decimal, InvalidOperation
from typing import Any

import numpy as np

from .exceptions import ConfigError, unknown_choice
from .measurement import ACCELERATION_SOURCES
from .wording import command_line

__all__ = [
    "INTEGER_SETTINGS",
    "MAX_SEED",
    "MAX_STEPS",
    "MAX_SUBSTEPS",
    "SimulationSettings",
    "integer_setting",
    "read_integer",
]

#: What a Python caller who passed ``profile=`` to a run's settings is told.
_PROFILE_HINT = (
    "; a real-arm profile is a layer of the run's description, not a setting: "
    "tdefx_pin.run_spec(tdefx_pin.resolve_spec(robot, controller=..., profile='real'))"
)

#: Most control steps a run may have (duration / dt): 1e5 s at the paper's dt = 1e-4 s.
MAX_STEPS = 10**9

#: Most plant RK4 steps per control period.
MAX_SUBSTEPS = 1000

#: Largest seed: the largest integer an int64 holds (the run's seed is written to
#: ``summary.json``, the timeseries' attributes and a sweep's int64 tables).
MAX_SEED = 2**63 - 1

#: The integer settings and their valid ranges ``(lowest, highest)``, inclusive. ``log_every``
#: above :data:`MAX_STEPS` would log what ``MAX_STEPS`` logs (t = 0 only).
INTEGER_SETTINGS: dict[str, tuple[int, int]] = {
    "log_every": (1, MAX_STEPS),
    "substeps": (1, MAX_SUBSTEPS),
    "seed": (0, MAX_SEED),
}

#: What a value above its setting's highest is told, where more than the range helps.
_ABOVE = {
    "substeps": "substeps = {} plant steps per control period is more than "
    f"{MAX_SUBSTEPS}; use a smaller substeps or a shorter dt",
}

#: Above this a float is not the integer meant (not every integer is a float there).
_EXACT_FLOATS = 2**53


@dataclass(frozen=True)
class SimulationSettings:
    """How a run is simulated, logged and scored.

    Attributes:
        duration: Simulated time [s].
        dt: Control period h [s]; also the TDE delay z (paper: 1e-4).
        log_every: Log one row every this many control steps.
        substeps: RK4 steps of the plant per control period.
        acceleration: What the controller sees as q̈: ``"fd"`` (backward difference of the
            measured q̇, default) or ``"exact"`` (the plant's true q̈ at t − h).
        seed: Seed of the run's random generator (recorded; used by noisy scenarios).
        transient: Start of the "after transient" window for metrics [s].
        settling_tolerance: Band ``|ε| ≤ tol`` that defines the settling time [rad].
        max_velocity: A run whose ``|q̇|`` exceeds this is stopped as diverged [rad/s].
        max_torque: A run whose ``|u|`` exceeds this is stopped as diverged [N·m].
        initial_error_scale: Multiplies the initial tracking error ε(0) = q(0) ⊖ q_d(0): the
            run starts at q_d(0) ⊕ scale·ε(0); the reference and q̇(0) are unchanged.

    The object remembers which fields its constructor (or :meth:`updated`) was given
    (:attr:`given`): as a layer of a call (``simulate(..., settings=...)``) only those override
    the robot sidecar's ``[simulation]`` table, as the keyword form ``duration=...`` does.
    """

    duration: float = 10.0
    dt: float = 1e-4
    log_every: int = 10
    substeps: int = 1
    acceleration: str = "fd"
    seed: int = 0
    transient: float = 1.0
    settling_tolerance: float = 1e-2
    max_velocity: float = 1e4
    max_torque: float = 1e9
    initial_error_scale: float = 1.0

    def __new__(cls, *args: Any, **kwargs: Any) -> SimulationSettings:
        """Record the fields the call gives (positional or by name) before ``__init__`` runs."""
        self = super().__new__(cls)
        names = [f.name for f in fields(cls)]
        object.__setattr__(self, "_given", frozenset(names[: len(args)]) | frozenset(kwargs))
        return self

    @property
    def given(self) -> frozenset[str]:
        """The fields set by the constructor or :meth:`updated`; the others are defaults."""
        given: frozenset[str] = self.__dict__.get("_given", frozenset(f.name for f in fields(self)))
        return given

    def given_dict(self) -> dict[str, Any]:
        """The given fields and their values: what this object sets as a layer of a call."""
        return {k: v for k, v in self.to_dict().items() if k in self.given}

    def __post_init__(self) -> None:
        self._plain_numbers()
        self._check_types()
        for name in ("duration", "dt", "transient", "settling_tolerance", "max_velocity",
                     "max_torque", "initial_error_scale"):  # fmt: skip
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"simulation setting {name!r} must be a finite number, got {v!r}")
        for name in ("duration", "dt", "settling_tolerance", "max_velocity", "max_torque"):
            if getattr(self, name) <= 0:
                raise ConfigError(
                    f"simulation setting {name!r} must be > 0, got {getattr(self, name)!r}"
                )
        if self.initial_error_scale < 0:
            raise ConfigError(
                f"simulation setting 'initial_error_scale' must be >= 0, got "
                f"{self.initial_error_scale}"
            )
        if self.transient < 0:
            raise ConfigError(f"simulation setting 'transient' must be >= 0, got {self.transient}")
        if self.dt > self.duration:
            raise ConfigError(
                f"dt = {self.dt:g} s is longer than duration = {self.duration:g} s; "
                "choose dt <= duration"
            )
        steps = self.duration / self.dt
        if steps > MAX_STEPS:
            raise ConfigError(
                f"duration = {self.duration:g} s at dt = {self.dt:g} s is {steps:.3g} control "
                f"steps, more than the {MAX_STEPS:.0e} a run may take; shorten the duration or "
                "lengthen dt"
            )
        if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
            raise ConfigError(
                f"duration = {self.duration:g} s is not a whole number of control periods "
                f"dt = {self.dt:g} s ({steps:.6g}); choose a duration that is a multiple of dt"
            )
        for name in INTEGER_SETTINGS:
            v = getattr(self, name)
            if isinstance(v, str):  # text is a command line's; a TOML string is not a number
                raise ConfigError(f"{_must_be(name)}, got the text {v!r}")
            object.__setattr__(self, name, integer_setting(name, v))
        if self.acceleration not in ACCELERATION_SOURCES:
            raise ConfigError(unknown_choice("acceleration source", self.acceleration,
                                             ACCELERATION_SOURCES))  # fmt: skip

    def _plain_numbers(self) -> None:
        """Python numbers for numpy's: ``np.float32(0.01)`` is a duration, ``np.int64(2)`` a count.

        A float field takes a numpy integer or float, an integer field a numpy integer (the
        value the run reports is the one it ran with, ``float(np.float32(0.01))``).
        """
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type == "float" and isinstance(v, (np.floating, np.integer)):
                object.__setattr__(self, f.name, float(v))
            elif f.type == "int" and isinstance(v, np.integer):
                object.__setattr__(self, f.name, int(v))

    def _check_types(self) -> None:
        """Text settings must be text (``acceleration = 3`` in a TOML file is refused)."""
        for f in fields(self):
            if f.type == "str" and not isinstance(getattr(self, f.name), str):
                raise ConfigError(
                    f"simulation setting {f.name!r} must be text, got {getattr(self, f.name)!r}"
                    + (f"; one of {', '.join(ACCELERATION_SOURCES)}" if f.name == "acceleration"
                       else "")
                )  # fmt: skip

    @property
    def steps(self) -> int:
        """Number of control steps, ``round(duration / dt)``."""
        return max(1, round(self.duration / self.dt))

    def updated(self, **changes: Any) -> SimulationSettings:
        """Return a copy with ``changes``; unknown names raise :class:`ConfigError`."""
        valid = {f.name for f in fields(self)}
        for key in changes:
            if key not in valid:
                hint = _PROFILE_HINT if key == "profile" and not command_line() else ""
                raise ConfigError(unknown_choice("simulation setting", key, valid) + hint)
        new = replace(self, **changes)
        object.__setattr__(new, "_given", self.given | frozenset(changes))
        return new

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for ``summary.json``."""
        return asdict(self)


def _must_be(name: str) -> str:
    """``simulation setting 'seed' must be an integer >= 0 and <= ...``: the range of ``name``."""
    low, high = INTEGER_SETTINGS[name]
    return _range_words(f"simulation setting {name!r}", low, high)


def _range_words(what: str, low: int, high: int) -> str:
    """``{what} must be an integer >= {low} and <= {high}``: the one wording of a range."""
    return f"{what} must be an integer >= {low} and <= {high}"


def integer_setting(name: str, value: Any) -> int:
    """The integer setting ``name`` (:data:`INTEGER_SETTINGS`) as an ``int``, from any source.

    The one reading of an integer setting: ``--seed``/``--log-every``/``--substeps`` and
    ``--set`` give text, ``--config`` and Python give numbers; every way accepts and refuses
    the same values with the same words (:func:`read_integer`, which also reads
    ``tdefx-sweep``'s ``--seed``, ``--samples``, ``--workers`` and a ``linspace`` count).

    Raises:
        ConfigError: One line naming the setting, its range and the value given.
    """
    low, high = INTEGER_SETTINGS[name]
    return read_integer(f"simulation setting {name!r}", value, low, high, _ABOVE.get(name))


def read_integer(what: str, value: Any, low: int, high: int, above: str | None = None) -> int:
    """``value`` as an ``int`` in ``[low, high]``; ``what`` names it in the message.

    A whole number is accepted however it is written: ``1000``, ``+1000``, ``1_000``, ``1e3``,
    ``1000.0`` (text is read exactly, as a decimal number; a float above 2**53 is refused, it
    may not be the integer meant). Refused: a fraction (``1.5``, checked before the range, so
    ``1000.5`` is "not an integer" whatever the range), true/false, nan/inf, text that is not
    a decimal number in ASCII digits (``0x10``, ``١٢``; a TOML file's own ``0x10`` is the
    integer 16 before it reaches here), an underscore that is not between two digits (``1__0``,
    ``_10``, ``10_``, ``1_e3``: Python's rule for a literal, as for a float), and a value
    outside the range (checked before any conversion, so ``1e999999999`` never builds its
    integer). ``above``: the message of a value above ``high``, ``{}`` the value as given.

    Raises:
        ConfigError: One line naming ``what``, its range and the value given.
    """
    must = _range_words(what, low, high)
    shown = _shown_value(value)
    if isinstance(value, str):
        value = _decimal(what, must, value)
    elif isinstance(value, (np.integer, np.floating)):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, (int, float, Decimal)):
        raise ConfigError(f"{must}, got {shown}")
    if isinstance(value, float) and abs(value) > _EXACT_FLOATS and math.isfinite(value):
        raise ConfigError(f"{must}, got {shown}: above 2**53 a decimal point or an "
                          "exponent may round to another integer; write its digits")  # fmt: skip
    number = Decimal(value)  # exact for an int and a float alike
    if not number.is_finite() or number != number.to_integral_value():
        raise ConfigError(f"{must}, got {shown}")
    if number > high and above is not None:
        raise ConfigError(above.format(shown))
    if not low <= number <= high:
        raise ConfigError(f"{must}, got {shown}")
    return int(number)


#: The most characters of a value an error line repeats (a 5000-digit ``--seed``: its start).
_SHOWN_CHARS = 60


def _shown_value(value: Any) -> str:
    """``value`` as an error line shows it (text stripped), cut to :data:`_SHOWN_CHARS`."""
    try:
        text = value.strip() if isinstance(value, str) else repr(value)
    except ValueError:  # an int beyond Python's digit limit for str()
        text = f"an integer of {value.bit_length()} bits"
    if len(text) <= _SHOWN_CHARS:
        return text
    return f"{text[:_SHOWN_CHARS]}... ({len(text)} characters)"


#: An underscore with no digit on one side: not a number's (Python's rule for literals).
_LONE_UNDERSCORE = re.compile(r"(?<![0-9])_|_(?![0-9])")


def _decimal(what: str, must: str, text: str) -> Decimal:
    """Command-line text as the exact decimal number it writes (``"1e3"`` is 1000 exactly)."""
    if not text.isascii():  # Decimal also reads Arabic-Indic or full-width digits
        raise ConfigError(f"{what} = {_shown_value(text)!r} is not an integer (ASCII "
                          "digits): write it with the digits 0-9")  # fmt: skip
    if _LONE_UNDERSCORE.search(text.strip()):  # Decimal reads "1__0", "_10" and "10_" as 10
        raise ConfigError(f"{must}, got {_shown_value(text)!r}: an underscore goes between two "
                          "digits only, e.g. 1_000")  # fmt: skip
    try:
        return Decimal(text.strip())
    except InvalidOperation:
        raise ConfigError(
            f"{must}, got {_shown_value(text)!r}: write it in decimal digits, e.g. 1000, 1_000 "
            "or 1e3"
        ) from None
