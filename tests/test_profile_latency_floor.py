"""A profile's latency shorter than half the run's period runs as one period: said, recorded.

At ``--dt 3e-3`` the panda profile's 1 ms latency (libfranka's 1 kHz cycle) ran as one period
of 3 ms, three times the source's, while the record and the printed profile line said the value
acted as the profile gives it (no ``converted``, no ``used``): the count of periods was the
profile's, so nothing looked changed.
"""

from __future__ import annotations

import pytest

import tdefx_pin as tp
from tdefx_pin.report import profile_line
from tdefx_pin.spec import resolve_spec


@pytest.fixture(scope="module")
def panda() -> tp.Robot:
    return tp.load_robot("panda")


@pytest.mark.parametrize("dt", [3e-3, 2.5e-3])
def test_a_latency_lengthened_to_one_period_is_recorded_and_said(panda, dt) -> None:
    spec = resolve_spec(panda, profile="real", flags={"dt": dt, "duration": 0.06})
    assert spec.scenario_params["sensor_delay"] == 1  # one period of dt: longer than 1 ms
    entry = dict(spec.profile["values"]["scenario.sensor_delay"])
    assert entry["value"] == 1 and entry["used"] == 1 and entry["lengthened"] is True
    assert f"({dt:g} s): at least one period, longer than the source's" in entry["converted"]
    assert "(0.001 s)" in entry["converted"] and "overridden" not in entry
    line = profile_line({"spec": spec.to_dict()})
    assert line is not None
    assert ("1 shorter than this run's dt, run as one period of it (a longer latency than the "
            "source's): scenario.sensor_delay (ran 1)") in line  # fmt: skip
    assert "duration kept" not in line


def test_a_latency_kept_to_the_nearest_period_is_not_called_longer(panda) -> None:
    spec = resolve_spec(panda, profile="real", flags={"dt": 4e-4, "duration": 0.06})
    entry = dict(spec.profile["values"]["scenario.sensor_delay"])
    assert entry["used"] == 3 and "lengthened" not in entry  # 1.2 ms: the nearest period
    assert entry["converted"].endswith("the source's duration kept")
