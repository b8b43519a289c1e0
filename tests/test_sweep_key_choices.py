"""An unknown ``--vary``/``--set`` key of a sweep lists only keys a sweep takes.

The list named ``seed``, which a sweep refuses to vary or set (each run's seed is derived
from the sweep's ``--seed``): an outside tester followed it and was refused.
"""

from __future__ import annotations

import re

import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep

from .conftest import TWO_LINK


@pytest.mark.parametrize("where", ["axes", "sets"])
def test_the_valid_choices_of_an_unknown_key_leave_out_seed(where) -> None:
    kw = ({"axes": [parse_axis("kappa9=1,2")]} if where == "axes"
          else {"axes": [parse_axis("alpha=0.5")], "sets": {"kappa9": 1.0}})  # fmt: skip
    with pytest.raises(ConfigError) as info:
        plan_sweep(SweepSpec(str(TWO_LINK), simulation={"duration": 0.01}, **kw))
    text = str(info.value)
    listed = re.search(r"Valid choices: (.*)$", text)
    assert listed is not None, text
    choices = [c.strip() for c in listed.group(1).split(",")]
    assert "alpha" in choices and "duration" in choices and "seed" not in choices
