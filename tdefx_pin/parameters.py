"""Declared parameters: name, default, valid range, unit; validation with messages naming both.

Controllers and scenarios declare their parameters as a tuple of :class:`ParamSpec`, and rules
between two parameters (e.g. ``λ1 > λ2``) as a tuple of :class:`Constraint`; values from TOML
files, ``--set key=value`` and Python keywords all go through :func:`resolve_params`, which
checks both. The declarations are the one rule: the error messages and the test strategies
(which draw only valid inputs) are derived from them.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ConfigError, ParameterError, unknown_choice

__all__ = ["Constraint", "ParamSpec", "parse_value", "resolve_params"]

Value = float | tuple[float, ...]


@dataclass(frozen=True)
class ParamSpec:
    """One tunable parameter.

    Attributes:
        name: Key used in ``--set``, TOML and Python keywords.
        default: Default value (the paper's where it has one).
        lower: Lower bound, or ``None``.
        upper: Upper bound, or ``None``.
        lower_open: Whether the lower bound itself is excluded.
        upper_open: Whether the upper bound itself is excluded.
        per_joint: Whether a per-joint vector is accepted as well as a scalar.
        unit: Unit, for messages and docs.
        doc: One-line meaning (with the paper's symbol).
    """

    name: str
    default: Value
    lower: float | None = None
    upper: float | None = None
    lower_open: bool = True
    upper_open: bool = True
    per_joint: bool = False
    unit: str = ""
    doc: str = ""

    def __post_init__(self) -> None:
        """Refuse a name that is not an identifier, or a default its own range refuses.

        Raises:
            ParameterError: Naming the parameter (and its default and range).
        """
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise ParameterError(
                f"ParamSpec {self.name!r}: a parameter's name is a Python identifier (letters, "
                "digits and _), as keyword arguments, --set NAME=... and TOML keys name it"
            )
        default: Any = _unwrap_0d(self.default)  # a Value; checked here: a plugin may give any
        if default is not self.default and _is_number(default):
            object.__setattr__(self, "default", float(default))  # np.array(0.5) is 0.5
        many = isinstance(default, (Sequence, np.ndarray)) and not isinstance(default, str)
        values: list[Any] = list(default) if many else [default]
        numbers = [float(v) for v in values if _is_number(v)]
        if len(numbers) != len(values) or not values or (many and not self.per_joint):
            what = "one number or, with per_joint=True, a list" if many else "a number"
            raise ParameterError(
                f"ParamSpec {self.name!r}: its default {default!r:.60} is not {what}; "
                "declare a default number inside its range"
            )
        bad = next((v for v in numbers if not self._in_range(v)), None)
        if bad is not None:
            unit = f" {self.unit}" if self.unit not in ("", "-") else ""
            where = (f"outside its own valid range {self.range_text()}{unit}"
                     if math.isfinite(bad) else "not a finite number")  # fmt: skip
            raise ParameterError(
                f"ParamSpec {self.name!r}: its default {bad:g} is {where}, so every run that "
                f"does not set {self.name} would fail; declare a default inside the range (or "
                "widen the range)"
            )

    def range_text(self) -> str:
        """Human-readable valid range, e.g. ``(0, 1)`` or ``> 0``."""
        lo, hi = self.lower, self.upper
        if lo is not None and hi is not None:
            return (
                f"{'(' if self.lower_open else '['}{lo:g}, {hi:g}{')' if self.upper_open else ']'}"
            )
        if lo is not None:
            return f"{'>' if self.lower_open else '>='} {lo:g}"
        if hi is not None:
            return f"{'<' if self.upper_open else '<='} {hi:g}"
        return "any finite number"

    def _refusal(self, v: float) -> str:
        """Why ``v`` (outside the range) is refused, with the range and what the value means."""
        # "-" (dimensionless) would read as a minus sign after the range: no unit
        unit = f" {self.unit}" if self.unit not in ("", "-") else ""
        if self.lower is None and self.upper is None:  # only nan and ±inf are outside
            must = f"finite, in{unit}" if unit else "finite"
            return f"is not a finite number: it must be {must} ({self.doc})"
        return f"is outside its valid range {self.range_text()}{unit} ({self.doc})"

    def _in_range(self, v: float) -> bool:
        if not math.isfinite(v):
            return False
        if self.lower is not None and (v <= self.lower if self.lower_open else v < self.lower):
            return False
        return not (
            self.upper is not None and (v >= self.upper if self.upper_open else v > self.upper)
        )

    def validate(self, value: Any, owner: str) -> Value:
        """Return ``value`` as a float (or tuple of floats), or raise :class:`ParameterError`."""
        value = _unwrap_0d(value)
        if isinstance(value, str):
            value = parse_value(value, f"{owner} parameter {self.name!r}")
        if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, str):
            if not self.per_joint:
                raise ParameterError(
                    f"{owner} parameter {self.name!r} takes one number, got a list {list(value)}"
                )
            values = tuple(_as_float(v, owner, self.name) for v in value)
            if not values:
                raise ParameterError(f"{owner} parameter {self.name!r}: empty list")
        else:
            values = (_as_float(value, owner, self.name),)
        for v in values:
            if not self._in_range(v):
                raise ParameterError(f"{owner} parameter {self.name!r} = {v:g} {self._refusal(v)}")
        if len(values) == 1 and not isinstance(value, (Sequence, np.ndarray)):
            return values[0]
        return values


_COMPARISONS: dict[str, Callable[[Any, Any], Any]] = {
    ">": operator.gt,
    ">=": operator.ge,
    "<": operator.lt,
    "<=": operator.le,
}
_MIRROR = {">": "<", ">=": "<=", "<": ">", "<=": ">="}


@dataclass(frozen=True)
class Constraint:
    """A declared rule between two parameters of one owner, e.g. ``λ1 > λ2``.

    Written as text, ``Constraint("lambda1 > lambda2", "the NFTSM surface needs it")``: two
    parameter names around one of ``>``, ``>=``, ``<``, ``<=``. For per-joint values the rule
    must hold joint by joint (a scalar applies to every joint).

    Attributes:
        rule: ``"LEFT OP RIGHT"``.
        doc: Why the law needs it (shown in the error message).
    """

    rule: str
    doc: str = ""

    def __post_init__(self) -> None:
        parts = self.rule.split()
        if len(parts) != 3 or parts[1] not in _COMPARISONS:
            raise ValueError(
                f"constraint {self.rule!r}: write 'NAME OP NAME' with OP one of "
                f"{', '.join(_COMPARISONS)}"
            )

    @property
    def left(self) -> str:
        """Name of the parameter on the left of the comparison."""
        return self.rule.split()[0]

    @property
    def op(self) -> str:
        """The comparison: ``>``, ``>=``, ``<`` or ``<=``."""
        return self.rule.split()[1]

    @property
    def right(self) -> str:
        """Name of the parameter on the right of the comparison."""
        return self.rule.split()[2]

    @property
    def text(self) -> str:
        """The rule with its reason, for docs: ``"lambda1 > lambda2 (why)"``."""
        return f"{self.rule} ({self.doc})" if self.doc else self.rule

    @property
    def names(self) -> tuple[str, str]:
        """Both parameter names, left first."""
        return self.left, self.right

    def holds(self, values: Mapping[str, Value]) -> bool:
        """Whether the rule holds for ``values`` (every joint, for per-joint values)."""
        left = np.asarray(values[self.left], dtype=float)
        right = np.asarray(values[self.right], dtype=float)
        return bool(np.all(_COMPARISONS[self.op](left, right)))

    def bound_on(self, name: str, other: float) -> tuple[str, float, bool]:
        """What the rule says about ``name`` once the other parameter is ``other``.

        Returns:
            ``(side, value, open)``: ``side`` is ``"lower"`` or ``"upper"``, ``value`` the
            bound, ``open`` whether the bound itself is excluded. E.g. for ``lambda1 > lambda2``,
            ``bound_on("lambda1", 1.5)`` is ``("lower", 1.5, True)``.
        """
        if name == self.left:
            op = self.op
        elif name == self.right:
            op = _MIRROR[self.op]
        else:
            raise KeyError(f"constraint {self.rule!r} does not involve {name!r}")
        side = "lower" if op.startswith(">") else "upper"
        return side, float(other), not op.endswith("=")

    def check(self, values: Mapping[str, Value], owner: str) -> None:
        """Raise :class:`ParameterError` naming the rule and both values unless it holds."""
        if self.holds(values):
            return
        why = f" ({self.doc})" if self.doc else ""
        raise ParameterError(
            f"{owner} needs {self.rule}{why}, got {self.left} = {_show(values[self.left])} and "
            f"{self.right} = {_show(values[self.right])}: change one of them"
        )


def _show(value: Value) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    return f"{float(value):g}"


def _unwrap_0d(value: Any) -> Any:
    """The one element of a 0-d numpy array (``np.array(0.5)`` -> 0.5); any other value as is."""
    return value.item() if isinstance(value, np.ndarray) and value.ndim == 0 else value


def _is_number(v: Any) -> bool:
    """Whether ``v`` is a real number (int, float or numpy's), not a bool."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(
        v, (bool, np.bool_)
    )


def _as_float(v: Any, owner: str, name: str) -> float:
    if not _is_number(v):
        raise ParameterError(f"{owner} parameter {name!r} must be a number, got {v!r}")
    return float(v)


def parse_value(text: str, what: str) -> float | tuple[float, ...]:
    """Parse ``"0.5"`` or a comma-separated per-joint list ``"0.5,0.7"`` into floats."""
    parts = [p.strip() for p in text.strip().strip("[]").split(",")]
    if not text.isascii():  # float() also reads Arabic-Indic or full-width digits
        raise ConfigError(f"{what}: {text!r} is not a number; write numbers with ASCII digits 0-9")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ConfigError(
            f"{what}: {text!r} is not a number or a comma-separated list of numbers"
        ) from None
    return values[0] if len(values) == 1 else values


def resolve_params(
    specs: Sequence[ParamSpec],
    overrides: Mapping[str, Any],
    owner: str,
    constraints: Sequence[Constraint] = (),
) -> dict[str, Value]:
    """Merge ``overrides`` into the defaults of ``specs``, validating every value.

    Args:
        specs: The declared parameters.
        overrides: Values by name (numbers, per-joint sequences or text).
        owner: Who owns them, for messages (e.g. ``"tde-nftsmc"``).
        constraints: Declared rules between parameters, checked on the merged values.

    Raises:
        ConfigError: For an unknown key (the message lists the valid ones).
        ParameterError: For a value outside its range, or values that break a constraint.
    """
    by_name = {s.name: s for s in specs}
    values: dict[str, Value] = {s.name: s.default for s in specs}
    for key, value in overrides.items():
        if key not in by_name:
            raise ConfigError(unknown_choice(f"{owner} parameter", key, by_name))
        values[key] = by_name[key].validate(value, owner)
    for constraint in constraints:
        missing = [name for name in constraint.names if name not in by_name]
        if missing:
            raise ConfigError(
                f"{owner}: constraint {constraint.rule!r} names {missing[0]!r}, which is not "
                "a declared parameter; declare it in PARAMS or fix the constraint"
            )
        constraint.check(values, owner)
    return values


def per_joint(value: Value, n: int, name: str, owner: str) -> NDArray[np.float64]:
    """Broadcast a scalar or per-joint value to a length-``n`` array (checks the length).

    Raises:
        ParameterError: ``value`` is not one real number or a list of them (text, booleans,
            complex numbers are refused, never converted), or has neither 1 nor ``n`` values.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):  # a ragged list
        raw = np.asarray(None)
    if raw.dtype.kind not in "iuf":
        raise ParameterError(
            f"{owner} parameter {name!r} must be a number or a list of {n} numbers, got {value!r}"
        )
    arr = np.atleast_1d(raw.astype(float))
    if arr.size == 1:
        return np.full(n, float(arr[0]))
    if arr.size != n:
        raise ParameterError(
            f"{owner} parameter {name!r} has {arr.size} values but the robot has {n} joints: "
            f"give one value or {n}"
        )
    return arr.copy()
