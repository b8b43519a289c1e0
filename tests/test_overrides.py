"""Routing of --set/--vary keys, shared by tdefx-sim and tdefx-sweep."""

from __future__ import annotations

import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.overrides import route_overrides, split_sets, valid_keys

CTRL = ["alpha", "kappa1"]


def test_keys_land_in_their_section_and_simulation_values_are_typed():
    out = route_overrides(
        [("alpha", (0.5, 0.6)), ("viscous", "1,2"), ("log_every", 10.0), ("dt", "1e-3"),
         ("acceleration", "exact")],
        CTRL,
    )  # fmt: skip
    assert out["controller"] == {"alpha": (0.5, 0.6)}
    assert out["scenario"] == {"viscous": "1,2"}  # validated later by its ParamSpec
    assert out["simulation"] == {"log_every": 10, "dt": 1e-3, "acceleration": "exact"}
    assert isinstance(out["simulation"]["log_every"], int)


def test_split_sets_matches_route_overrides():
    assert split_sets(["alpha=0.5", "duration=2"], CTRL) == route_overrides(
        [("alpha", "0.5"), ("duration", "2")], CTRL
    )


def test_controller_keys_win_over_simulation_keys():
    assert valid_keys(["dt"])["dt"] == "controller"


@pytest.mark.parametrize(
    "pairs,needle",
    [
        ([("kapa1", 1.0)], "Did you mean 'kappa1'"),
        ([("duration", (1.0, 2.0))], "takes one value"),
        ([("duration", "1,2")], "takes one value"),
        ([("duration", "abc")], "not a number"),
    ],
)
def test_errors(pairs, needle):
    with pytest.raises(ConfigError, match=needle):
        route_overrides(pairs, CTRL)


def test_malformed_assignment():
    with pytest.raises(ConfigError, match="expects KEY=VALUE"):
        split_sets(["alpha"], CTRL)
