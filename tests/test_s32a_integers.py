"""Integer settings (seed, log_every, substeps) read alike by flags, --set, --config and Python.

Review 32: ``--set seed=1e3`` ran with seed 1000 while ``--seed 1e3`` and ``seed = 1e3`` in a
``--config`` file were refused; ``--set seed=1e30`` ran with 1000000000000000019884624838656
(the float's integer, not the one written) and ``--set seed=nan`` raised ValueError with a
traceback. Every way now goes through :func:`tdefx_pin.settings.integer_setting`.
"""

from __future__ import annotations

import numpy as np
import pytest
import tomllib

import tdefx_pin as tp
from tdefx_pin.cli import get_argument_parser
from tdefx_pin.exceptions import ConfigError, TdefxError
from tdefx_pin.settings import MAX_SEED, SimulationSettings, integer_setting
from tdefx_pin.spec import resolve_spec

#: (setting, text as typed, the integer it means or None for refused). The text is also TOML.
CASES = [
    ("seed", "1e3", 1000),
    ("seed", "1000.0", 1000),
    ("seed", "1_000", 1000),
    ("seed", "+5", 5),
    ("seed", "1.5", None),
    ("seed", "-1", None),
    ("seed", "true", None),
    ("seed", "nan", None),
    ("seed", "inf", None),
    ("seed", str(MAX_SEED), MAX_SEED),
    ("seed", str(MAX_SEED + 1), None),
    ("seed", "1" + "0" * 30, None),
    ("log_every", "1e3", 1000),
    ("log_every", "2.0", 2),
    ("log_every", "0", None),
    ("log_every", "1e30", None),
    ("substeps", "4.0", 4),
    ("substeps", "1e3", 1000),
    ("substeps", "1001", None),
    ("substeps", "0.5", None),
]

FLAGS = {"seed": "--seed", "log_every": "--log-every", "substeps": "--substeps"}


def _outcome(call):
    try:
        return call()
    except TdefxError as exc:
        return type(exc), str(exc).split(", got ")[0]


def _ways(robot: tp.Robot, key: str, text: str) -> dict[str, object]:
    """What each way of giving ``key = text`` resolves to (the setting, or the refusal)."""
    flag_text = getattr(get_argument_parser().parse_args(["arm", FLAGS[key], text]), key)
    toml_value = tomllib.loads(f"{key} = {text}\n")[key]

    def run(**layer: object) -> object:
        return getattr(resolve_spec(robot, scenario="nominal", **layer).simulation, key)

    return {
        "flag": _outcome(lambda: run(flags={key: flag_text})),
        "--set": _outcome(lambda: run(sets=[f"{key}={text}"])),
        "--config": _outcome(lambda: run(config={"simulation": {key: toml_value}})),
        "python": _outcome(lambda: getattr(SimulationSettings(**{key: toml_value}), key)),
    }


@pytest.mark.parametrize(("key", "text", "expected"), CASES)
def test_every_way_reads_an_integer_setting_alike(two_link, key, text, expected):
    ways = _ways(two_link, key, text)
    if expected is not None:
        assert ways == dict.fromkeys(ways, expected)
        assert all(type(v) is int for v in ways.values())
    else:
        refusals = set(ways.values())
        assert len(refusals) == 1, ways  # one wording, whichever way the value came
        ((cls, words),) = refusals
        assert issubclass(cls, ConfigError)
        assert f"simulation setting '{key}' must be an integer" in words or (
            key == "substeps" and "is more than 1000" in words
        )


def test_a_huge_exponent_is_refused_without_building_its_integer():
    # 10**999999999 has a billion digits: the range is checked on the exact decimal first
    with pytest.raises(ConfigError, match="must be an integer >= 0 and <= 9223372036854775807"):
        integer_setting("seed", "1e999999999")


@pytest.mark.parametrize("text", ["0x10", "0b11", "1,2", "１", "seven"])
def test_text_that_is_not_a_decimal_number_is_one_line(text):
    with pytest.raises(ConfigError) as info:
        integer_setting("seed", text)
    assert "\n" not in str(info.value) and "'seed'" in str(info.value)


def test_numpy_numbers_and_text_in_python():
    assert SimulationSettings(seed=np.int64(7), log_every=np.float64(20.0)).log_every == 20
    with pytest.raises(ConfigError, match="got the text '7'"):
        SimulationSettings(seed="7")  # a Python (or TOML) string is not a number
    with pytest.raises(ConfigError, match=r"above 2\*\*53"):
        SimulationSettings(seed=1e17)  # a float that large may not be the integer meant
