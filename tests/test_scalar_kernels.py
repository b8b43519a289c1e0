"""engine/scalar.py keeps Python's max and min exactly (NaN, ±0, ±inf), compiled and plain.

The kernels replace numba's builtin ``max``/``min`` in the engine (each a code library of its
own on a first run); a difference of rule would change a run's peaks and clipped torques.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from tdefx_pin.engine.scalar import clamp, raise_to

#: Every float, the special ones drawn often: NaN, ±0, ±inf, subnormals.
FLOATS = st.one_of(st.sampled_from([math.nan, 0.0, -0.0, math.inf, -math.inf, 5e-324]),
                   st.floats(allow_nan=True, allow_infinity=True))  # fmt: skip


def same(a: float, b: float) -> bool:
    """The same float, bit for bit (NaN equals NaN, 0.0 is not -0.0)."""
    return np.float64(a).tobytes() == np.float64(b).tobytes()


@given(FLOATS, FLOATS)
def test_raise_to_is_pythons_max(a: float, x: float) -> None:
    arr = np.array([7.0, a, 7.0])
    raise_to(arr, 1, x)
    assert same(arr[1], max(a, x)), (a, x, arr[1])
    assert arr[0] == 7.0 and arr[2] == 7.0  # only entry j


@given(FLOATS, FLOATS, FLOATS)
def test_clamp_is_min_of_max(x: float, low: float, high: float) -> None:
    assert same(clamp(x, low, high), min(max(x, low), high)), (x, low, high)
