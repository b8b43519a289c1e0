"""``FractionalOperator`` refuses a size, horizon or resolution it cannot run with, up front."""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError


@pytest.mark.parametrize("size", [-3, 0, 2.5, "2", True])
def test_a_size_that_is_no_signal_length_is_refused(size: object) -> None:
    with pytest.raises(ConfigError, match="size must be a whole number >= 1"):
        tp.FractionalOperator(0.5, 1e-4, size)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("key", "value"),
    [("horizon", 0), ("resolution", -0.5), ("resolution", float("inf")), ("horizon", float("inf"))],
)
def test_a_bad_soe_setting_is_refused(key: str, value: float) -> None:
    with pytest.raises(ConfigError, match=f"{key} must be finite and > 0"):
        tp.FractionalOperator(0.5, 1e-4, 2, **{key: value})


def test_a_numpy_size_runs() -> None:
    op = tp.FractionalOperator(0.5, 1e-3, np.int64(2), method="exact")
    assert op.step(np.ones(2)).shape == (2,)
