"""Declared parameters: name, default, valid range, unit; validation with messages naming both.

Controllers and scenarios declare their parameters as a tuple of :class:`ParamSpec`; values
from TOML files, ``--set key=value`` and Python keywords all go through :func:`resolve_params`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .exceptions import ConfigError, ParameterError, unknown_choice

__all__ = ["ParamSpec", "parse_value", "resolve_params"]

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
                unit = f" {self.unit}" if self.unit else ""
                raise ParameterError(
                    f"{owner} parameter {self.name!r} = {v:g} is outside its valid range "
                    f"{self.range_text()}{unit} ({self.doc})"
                )
        if len(values) == 1 and not isinstance(value, (Sequence, np.ndarray)):
            return values[0]
        return values


def _as_float(v: Any, owner: str, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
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
    specs: Sequence[ParamSpec], overrides: Mapping[str, Any], owner: str
) -> dict[str, Value]:
    """Merge ``overrides`` into the defaults of ``specs``, validating every value.

    Raises:
        ConfigError: For an unknown key (the message lists the valid ones).
        ParameterError: For a value outside its range.
    """
    by_name = {s.name: s for s in specs}
    values: dict[str, Value] = {s.name: s.default for s in specs}
    for key, value in overrides.items():
        if key not in by_name:
            raise ConfigError(unknown_choice(f"{owner} parameter", key, by_name))
        values[key] = by_name[key].validate(value, owner)
    return values


def per_joint(value: Value, n: int, name: str, owner: str) -> np.ndarray:
    """Broadcast a scalar or per-joint value to a length-``n`` array (checks the length)."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        return np.full(n, float(arr[0]))
    if arr.size != n:
        raise ParameterError(
            f"{owner} parameter {name!r} has {arr.size} values but the robot has {n} joints: "
            f"give one value or {n}"
        )
    return arr.copy()
