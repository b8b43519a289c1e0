"""``initial`` follows the per-joint rule, and its message says so.

An outside tester's report: ``initial={"q": [1.0]}`` on a 2-joint arm was spread to [1, 1]
while the refusal of a wrong length said only "one number or a list of 2", which a list of one
is not. A per-joint parameter (``tdefx_pin.parameters.per_joint``: ``scenario_params``) takes a
list of one as one value for every joint; ``initial`` does the same, and its refusal says it.
"""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.scenarios import make_scenario


def test_a_list_of_one_is_one_value_for_every_joint_as_for_a_scenario_parameter():
    robot = tp.load_robot("two_link")
    res = tp.simulate(robot, tp.TDEFxFSMC(), duration=0.002, log_every=1, transient=0.0,
                      initial={"q": [1.0], "dq": [0.5]})  # fmt: skip
    assert res.summary["parameters"]["initial"] == {"q": [1.0, 1.0], "dq": [0.5, 0.5]}
    np.testing.assert_array_equal(res.arrays["q"][0], [1.0, 1.0])
    np.testing.assert_array_equal(res.arrays["dq"][0], [0.5, 0.5])
    # the same rule as a per-joint ParamSpec parameter's
    np.testing.assert_array_equal(make_scenario("uncertain", 2, {"viscous": [1.0]}).viscous,
                                  [1.0, 1.0])  # fmt: skip


@pytest.mark.parametrize("bad", [[1.0, 2.0, 3.0], [], [1.0, float("nan")]])
def test_the_refusal_says_a_list_of_one_is_accepted(bad):
    with pytest.raises(ConfigError) as info:
        tp.simulate(tp.load_robot("two_link"), tp.TDEFxFSMC(), duration=0.002,
                    initial={"q": bad})  # fmt: skip
    text = str(info.value)
    assert text.startswith("initial['q'] must be one number or a list of 2 finite numbers (rad "
                           "or m), got ")  # fmt: skip
    assert text.endswith("(a list of one number is that number for every joint, as for a "
                         "per-joint parameter)")  # fmt: skip
