"""``initial_error_scale`` multiplies ε(0) = q(0) ⊖ q_d(0) and leaves the reference alone."""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError


@pytest.mark.parametrize("scale", [0.0, 0.01, 37.5])
def test_scale_multiplies_the_initial_error_only(two_link, scale):
    base = tp.simulate(two_link, tp.TDEFxFSMC(), duration=0.002, log_every=1)
    scaled = tp.simulate(
        two_link, tp.TDEFxFSMC(), duration=0.002, log_every=1, initial_error_scale=scale
    )
    a, b = base.arrays, scaled.arrays
    np.testing.assert_allclose(a["error"][0], [2.1 - 0.2, 0.3 - 1.0], atol=1e-14)
    np.testing.assert_allclose(b["error"][0], scale * a["error"][0], atol=1e-12)
    np.testing.assert_array_equal(a["q_ref"], b["q_ref"])
    np.testing.assert_array_equal(a["dq"][0], b["dq"][0])
    assert scaled.summary["parameters"]["simulation"]["initial_error_scale"] == scale
    np.testing.assert_allclose(scaled.summary["parameters"]["initial"]["q"], b["q"][0])


def test_scale_on_an_arm_without_sidecar():
    """ur5 starts from default_motion(); ε(0) scales exactly there too."""
    robot = tp.load_robot("ur5")
    ctrl = tp.TDEFxFSMC(alpha=0.01)
    base = tp.simulate(robot, ctrl, duration=0.001, log_every=1)
    scaled = tp.simulate(robot, ctrl, duration=0.001, log_every=1, initial_error_scale=3.0)
    np.testing.assert_allclose(scaled.arrays["error"][0], 3 * base.arrays["error"][0], atol=1e-12)


def test_negative_scale_is_rejected():
    with pytest.raises(ConfigError, match="initial_error_scale"):
        tp.SimulationSettings(initial_error_scale=-1.0)


def test_tdefx_sim_accepts_it_as_a_setting(tmp_path):
    import json

    from tdefx_pin.cli import main

    from .conftest import TWO_LINK

    out = tmp_path / "o"
    argv = [
        str(TWO_LINK),
        "--duration",
        "0.01",
        "--set",
        "initial_error_scale=2",
        "--out",
        str(out),
    ]
    assert main([*argv, "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["parameters"]["simulation"]["initial_error_scale"] == 2.0
    np.testing.assert_allclose(s["parameters"]["initial"]["q"], [0.2 + 3.8, 1.0 - 1.4])
