"""A stop request is never lost: the loops check the flag even if KeyboardInterrupt is swallowed."""

from __future__ import annotations

import pytest

import tdefx_pin as tp
from tdefx_pin.stop import clear_stop, request_stop


@pytest.fixture(autouse=True)
def _clean_flag():
    clear_stop()
    yield
    clear_stop()


def test_a_requested_stop_ends_the_run_as_interrupted(two_link):
    seen = []

    def progress(report):  # asks for a stop the way the CLI's signal handler does, no raise
        seen.append(report.done)
        if report.done >= 2000 and report.stage == "running":
            request_stop()

    res = tp.simulate(two_link, tp.make_controller("tdefxfsmc"), "uncertain", duration=2.0,
                      progress=progress)  # fmt: skip
    assert res.status == "interrupted"
    assert 2000 <= res.summary["steps"] < 20000
    assert len(res.arrays["t"]) == -(-res.summary["steps"] // 10)  # every row of what ran kept


def test_an_interrupted_comparison_runs_no_further_controller(two_link):
    request_stop()
    ctrls = [tp.make_controller(n) for n in ("tdc", "ctc", "tdefxfsmc")]
    cmp = tp.compare(two_link, ctrls, "nominal", duration=0.5)
    assert list(cmp.results) == ["tdc"] and cmp.status == "interrupted"
