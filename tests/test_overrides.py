"""Routing of --set/--vary keys, shared by tdefx-sim and tdefx-sweep."""

from __future__ import annotations

import os
import re
import threading

import pytest

from tdefx_pin import TDEFxFSMC
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.overrides import ascii_float, route_overrides, split_sets, valid_keys
from tdefx_pin.settings import MAX_STEPS, MAX_SUBSTEPS, SimulationSettings
from tdefx_pin.toml_files import MAX_TOML_BYTES, read_toml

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


# -- ASCII numerals, settings bounds, TOML files (issue 11 items 6 and 9) ---------------------

FOREIGN = ["\u0661", "\uff11", "\u0966.5", "1\u0660", "\U0001d7e3"]  # Arabic, full-width, ...


@pytest.mark.parametrize("text", FOREIGN)
def test_only_ascii_numerals_are_numbers(text):
    assert float(text) > 0  # what Python itself would accept
    with pytest.raises(ConfigError, match="ASCII"):
        ascii_float(text)
    with pytest.raises(ConfigError, match="ASCII"):
        route_overrides([("alpha", "0.5"), ("duration", text)], CTRL)
    with pytest.raises(ConfigError, match="ASCII"):
        TDEFxFSMC(alpha=text)  # a TOML string value or a --set text


def test_ascii_numbers_still_parse():
    assert ascii_float("1e-3") == 1e-3
    assert route_overrides([("duration", " 2.5 ")], CTRL)["simulation"] == {"duration": 2.5}


@pytest.mark.parametrize(
    "changes,needle",
    [
        ({"duration": 1e9}, "1e+13 control steps, more than the 1e+09"),
        ({"dt": 1e-12}, "1e+13 control steps"),
        ({"duration": MAX_STEPS * 1e-4 + 1e-4}, "more than the 1e+09"),
        ({"substeps": MAX_SUBSTEPS + 1}, "substeps = 1001"),
        ({"acceleration": 3}, "'acceleration' must be text, got 3"),
        ({"acceleration": None}, "must be text"),
    ],
)
def test_settings_beyond_the_bounds_are_refused_up_front(changes, needle):
    with pytest.raises(ConfigError, match=re.escape(needle)):
        SimulationSettings(**changes)


def test_settings_at_the_bounds_are_accepted():
    s = SimulationSettings(duration=MAX_STEPS * 1e-4, substeps=MAX_SUBSTEPS)
    assert s.steps == MAX_STEPS


def _read_in_thread(path):
    """read_toml(path) with a 10 s guard: a hang is a failure, not a stuck suite."""
    out = {}

    def target():
        try:
            read_toml(path)
        except ConfigError as exc:
            out["error"] = str(exc)

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(10)
    assert not thread.is_alive(), f"read_toml({path}) did not return"
    return out.get("error", "")


def test_a_fifo_or_device_is_refused_without_reading(tmp_path):
    fifo = tmp_path / "c.toml"
    os.mkfifo(fifo)
    assert "FIFO" in _read_in_thread(fifo)
    assert "character device" in _read_in_thread("/dev/zero")
    assert "is a directory" in _read_in_thread(tmp_path)


def test_toml_files_above_the_size_limit_are_refused(tmp_path):
    ok, big = tmp_path / "ok.toml", tmp_path / "big.toml"
    ok.write_text("[simulation]\nduration = 1.0\n" + "#" * (MAX_TOML_BYTES - 100))
    big.write_text("#" * (MAX_TOML_BYTES + 1))
    assert read_toml(ok) == {"simulation": {"duration": 1.0}}
    assert "larger than 1 MB" in _read_in_thread(big)
