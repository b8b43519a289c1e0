"""A run marked untrusted after its metrics were scored kept its settling time (review 32).

A run whose status is not ``ok`` has no settling time (null): "in the band to the end" is
unknown for one that stopped early, and not the plant's for an untrusted one. The energy
balance marks a run untrusted inside the engine, before the metrics are scored; the checks of
an unresolved mode and of a forcing faster than the RK4 step mark it after, and their runs
reported the settling time of a trajectory their own status calls off. The rule now applies
once the status is final, and the report's table says why the row is empty.
"""

from __future__ import annotations

import pytest

import tdefx_pin as tp
from tdefx_pin.report import format_summary, settling_note

SLOW_FORCING = {"position_amp": 20.0, "position_freq": 1000.0}  # 1.8 rad per RK4 step


def _run(two_link, params, substeps=1):
    return tp.simulate(two_link, tp.TDEFxFSMC(), duration=0.5, substeps=substeps,
                       scenario_params=params)  # fmt: skip


UNTRUSTED = [(SLOW_FORCING, "unresolved_forcing"), ({"viscous": 4000.0}, "unresolved_mode")]


@pytest.mark.parametrize(("params", "record"), UNTRUSTED)
def test_an_untrusted_run_has_no_settling_time_and_says_why(two_link, params, record):
    bad = _run(two_link, params)
    assert bad.status == "untrusted" and record in bad.summary
    assert bad.metrics["settling_time"] == [None, None]
    assert bad.summary["metrics"]["settling_time"] == [None, None]
    text = format_summary(bad)
    below = text.split("\n\n")[2].splitlines()  # header, table, then the lines below it
    assert below[0].startswith("settling time: not given for a run whose status is untrusted: "
                               "its integration cannot be trusted")  # fmt: skip
    shown = repr(bad)  # the result's repr: why it is untrusted, and why no settling time
    assert f"\n  untrusted: {bad.summary[record]['cause']}\n" in shown
    assert "settling time [s]: —, — (not given for a run whose status is untrusted)" in shown
    # the other metrics are given (the status and its cause say they are off)
    assert all(v is not None for v in bad.metrics["rms_error"])
    # resolved, the same run settles: the null is the status's, not "never settled"
    fine = _run(two_link, params, substeps=3)
    assert fine.status == "ok" and record not in fine.summary
    assert all(t is not None and 0.0 < t < 0.5 for t in fine.metrics["settling_time"])
    assert settling_note(fine.summary) is None
    assert "settling time: not given" not in format_summary(fine)
    assert "not given" not in repr(fine) and "untrusted" not in repr(fine)


def test_a_stopped_run_says_its_own_reason():
    note = settling_note({"status": "diverged"})
    assert note is not None and "status is diverged: it stopped before its end" in note
