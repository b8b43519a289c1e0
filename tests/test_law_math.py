"""The laws' scalar helpers (tdefx_pin/laws/_math.py) in both modes, against Python's own powers.

Each helper runs compiled (the numba dispatcher) and as plain Python (its ``py_func``, the
function ``TDEFX_PIN_FAST=0`` runs), so the edge cases where Python's float ``**`` raises and
IEEE ``pow`` does not are checked where they matter.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tdefx_pin.laws import _math

CEILING = _math.CEILING


def _modes(name: str) -> list[Any]:
    fn = getattr(_math, name)
    plain = getattr(fn, "py_func", None)
    return [pytest.param(fn, id="compiled")] + (
        [pytest.param(plain, id="plain")] if plain is not None else []
    )


def _reference_power(x: float, p: float) -> float:
    """min(x^p, CEILING) by Python's exact-rounded-ish ``**``, inf where it overflows."""
    if x == 0.0:
        return 0.0 if p > 0 else CEILING
    try:
        return min(x**p, CEILING)
    except OverflowError:
        return CEILING


magnitudes = st.floats(min_value=1e-300, max_value=1e300, allow_nan=False)
exponents = st.floats(min_value=0.05, max_value=3.0)


@pytest.mark.parametrize("power", _modes("power"))
def test_power_is_ieee_pow_at_zero_and_on_overflow(power: Callable[..., float]) -> None:
    assert power(0.0, -0.5) == math.inf  # Python's 0.0 ** -0.5 raises ZeroDivisionError
    assert power(0.0, 0.5) == 0.0
    assert power(1e300, 3.0) == math.inf  # Python's 1e300 ** 3.0 raises OverflowError
    assert power(4.0, 0.5) == 2.0
    assert power(1e-320, -0.99) == math.inf  # a tiny base to a negative power overflows too
    assert power(0.5, -2000.0) == math.inf
    assert power(1e-300, -0.5) == 1e150
    assert power(math.inf, -0.5) == 0.0
    assert math.isnan(power(math.nan, 0.5))


@pytest.mark.parametrize("power", _modes("power"))
@given(x=st.floats(min_value=0.0, max_value=1e308), p=st.floats(min_value=-1e3, max_value=1e3))
def test_power_never_raises_and_is_ieee_pow(
    power: Callable[..., float], x: float, p: float
) -> None:
    got = power(x, p)
    try:
        want = x**p
    except (OverflowError, ZeroDivisionError):
        want = math.inf
    assert got == want or abs(got - want) <= 1e-15 * abs(want), (x, p, got, want)


@pytest.mark.parametrize("power_pair", _modes("power_pair"))
@given(x=magnitudes, p1=exponents, p2=exponents)
def test_power_pair_is_two_capped_powers(
    power_pair: Callable[..., tuple[float, float]], x: float, p1: float, p2: float
) -> None:
    for got, p in zip(power_pair(x, p1, p2), (p1, p2), strict=True):
        want = _reference_power(x, p)
        # one rounding of p ln x: relative error <= |p ln x| 2^-52 (+ exp's own ulp)
        tol = (abs(p * math.log(x)) + 4.0) * 2.0**-52 * want
        assert got <= CEILING
        assert abs(got - want) <= tol, (x, p, got, want)


@pytest.mark.parametrize("power_pair", _modes("power_pair"))
def test_power_pair_at_zero_and_nan(power_pair: Callable[..., tuple[float, float]]) -> None:
    assert power_pair(0.0, 0.5, 2.0) == (0.0, 0.0)
    assert power_pair(0.0, -0.5, 0.5) == (CEILING, 0.0)
    assert all(math.isnan(v) for v in power_pair(math.nan, 0.5, 2.0))


@pytest.mark.parametrize("sig_pair", _modes("sig_pair"))
@given(x=st.floats(min_value=-1e300, max_value=1e300, allow_nan=False), p1=exponents,
       p2=exponents)  # fmt: skip
def test_sig_pair_equals_sig(
    sig_pair: Callable[..., tuple[float, float]], x: float, p1: float, p2: float
) -> None:
    for got, p in zip(sig_pair(x, p1, p2), (p1, p2), strict=True):
        want = _math.sig(x, p)
        tol = (abs(p * math.log(abs(x))) + 4.0) * 2.0**-52 * abs(want) if x != 0 else 0.0
        assert np.sign(got) == np.sign(want)
        assert abs(got - want) <= tol, (x, p, got, want)


@pytest.mark.parametrize("power_less_one", _modes("power_less_one"))
@given(x=magnitudes, p=exponents)
def test_power_less_one_is_the_next_lower_power(
    power_less_one: Callable[..., float], x: float, p: float
) -> None:
    xp = _reference_power(x, p)
    got = power_less_one(x, xp, p)
    try:
        want = x ** (p - 1.0)
    except OverflowError:
        want = math.inf
    if want == math.inf or want > 1e300:
        assert got > 1e299
    else:  # the reference's exponent p − 1 is itself rounded: |ln x| ulp of the result
        assert abs(got - want) <= (abs(math.log(x)) + 4.0) * 2.0**-52 * want, (x, p, got, want)


@pytest.mark.parametrize("power_less_one", _modes("power_less_one"))
def test_power_less_one_at_zero(power_less_one: Callable[..., float]) -> None:
    assert power_less_one(0.0, 0.0, 0.5) == math.inf  # 0^(−0.5)
    assert power_less_one(0.0, 0.0, 2.0) == 0.0  # 0^1


@pytest.mark.parametrize("sig", _modes("sig"))
@given(x=st.floats(min_value=-1e300, max_value=1e300, allow_nan=False), p=exponents)
def test_sig_is_the_capped_signed_power(sig: Callable[..., float], x: float, p: float) -> None:
    want = math.copysign(_reference_power(abs(x), p), x) if x != 0 else 0.0
    got = sig(x, p)
    assert got == want or abs(got - want) <= 2.0**-51 * abs(want), (x, p, got, want)


@pytest.mark.parametrize("sig", _modes("sig"))
def test_sig_at_signed_zero_and_nan(sig: Callable[..., float]) -> None:
    assert math.copysign(1.0, sig(-0.0, 0.5)) == -1.0 and sig(-0.0, 0.5) == 0.0
    assert sig(0.0, -0.5) == 0.0  # 0^(−0.5) is capped, times sign(0) = 0
    assert math.isnan(sig(math.nan, 0.5))
