"""A stop that lands while a sweep's run is scored: that run's row is kept, then the sweep stops.

From Python on the serial backend, a Ctrl-C after a run's last step is held until the run's
result is complete (run_spec answers it with RunInterrupted carrying that result). The worker
recorded it as a plain row and the sweep went on through every other run, returning "ok".
"""

from __future__ import annotations

import signal

import pytest

import tdefx_pin.simulator as simulator
from tdefx_pin.exceptions import RunInterrupted
from tdefx_pin.sweep import SweepSpec, parse_axis, run_sweep


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_while_a_run_is_scored_stops_the_sweep_after_its_row(tmp_path, monkeypatch, sig):
    real, fired = simulator._score, []

    def score(*args):  # the first run's scoring is where the stop lands
        if not fired:
            fired.append(True)
            signal.raise_signal(sig)
        return real(*args)

    monkeypatch.setattr(simulator, "_score", score)
    spec = SweepSpec("two_link", [parse_axis("alpha=0.3,0.4,0.5")], controller="tdefxfsmc",
                     simulation={"duration": 0.02})  # fmt: skip
    with pytest.raises(RunInterrupted) as stop:
        run_sweep(spec, tmp_path / "sw", backend="serial")
    report = stop.value.result
    assert report.status == "interrupted"
    rows = report.to_dataframe()
    assert list(rows.index) == ["r0000"] and rows["status"].tolist() == ["ok"]
