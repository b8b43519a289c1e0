"""Hypothesis strategies derived from the parameter declarations (ParamSpec and Constraint).

The declarations are the one rule: a strategy here draws only what the owner's own
validation accepts, so a property test never trips over an input the law refuses.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from hypothesis import strategies as st

from tdefx_pin.parameters import Constraint, ParamSpec

#: Width of the interval drawn for a parameter without an upper bound.
UNBOUNDED_SPAN = 100.0


def _interval(
    spec: ParamSpec, drawn: Mapping[str, float], constraints: Sequence[Constraint]
) -> tuple[float, float, bool, bool]:
    """``(lo, hi, lo_open, hi_open)`` for ``spec`` given the values drawn so far."""
    lo = spec.lower if spec.lower is not None else -10.0
    lo_open = spec.lower_open and spec.lower is not None
    hi = spec.upper if spec.upper is not None else lo + UNBOUNDED_SPAN
    hi_open = spec.upper_open and spec.upper is not None
    for c in constraints:
        if spec.name not in c.names:
            continue
        other = c.right if spec.name == c.left else c.left
        if other not in drawn:
            continue
        side, bound, is_open = c.bound_on(spec.name, drawn[other])
        if side == "lower" and (bound > lo or (bound == lo and is_open)):
            lo, lo_open = bound, is_open
        elif side == "upper" and (bound < hi or (bound == hi and is_open)):
            hi, hi_open = bound, is_open
    return lo, hi, lo_open, hi_open


def value_in(lo: float, hi: float, lo_open: bool, hi_open: bool) -> st.SearchStrategy[float]:
    """Floats in the interval, kept a relative 1e-6 of its width off an excluded end."""
    eps = 1e-6 * max(1.0, abs(hi - lo)) if math.isfinite(hi - lo) else 1e-6
    a, b = (lo + eps if lo_open else lo), (hi - eps if hi_open else hi)
    if a > b:  # an interval narrower than the margin: its middle is inside
        a = b = 0.5 * (lo + hi)
    return st.floats(a, b, exclude_min=lo_open and a == lo, exclude_max=hi_open and b == hi)


@st.composite
def valid_params(
    draw: st.DrawFn, specs: Sequence[ParamSpec], constraints: Sequence[Constraint] = ()
) -> dict[str, float]:
    """One valid value per declared parameter, honouring every declared constraint.

    Parameters are drawn in declaration order; each constraint narrows the interval of the
    second of its two parameters to what the first one allows.
    """
    values: dict[str, float] = {}
    for spec in specs:
        values[spec.name] = draw(value_in(*_interval(spec, values, constraints)))
    return values


def params_for(cls: type) -> st.SearchStrategy[dict[str, float]]:
    """Valid parameters of a controller class (its ``PARAMS`` and ``CONSTRAINTS``)."""
    return valid_params(cls.PARAMS, getattr(cls, "CONSTRAINTS", ()))
