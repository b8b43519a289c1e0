"""What a run logs agrees with what it scores and summarises.

* A law without TDE (CTC, AFxSMC, AFTFOSMC) has no TDE condition: the summary's
  ``tde_condition_max`` is null and the time series has no ``tde_condition`` column (a logged
  0 would read as a perfectly conditioned TDE); every consumer of a result takes that.
* A run stopped by Ctrl-C at any point of a step reports as many steps as it scored, and
  logged the rows of exactly those steps.
"""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.metrics import compute_metrics


@pytest.fixture(scope="module")
def ctc_and_tde(two_link):
    return tp.compare(two_link, [tp.make_controller("ctc"), tp.make_controller("tdefxfsmc")],
                      "uncertain", duration=0.05, log_every=1)  # fmt: skip


def test_a_law_without_tde_logs_no_condition_and_a_law_with_tde_logs_it(ctc_and_tde):
    ctc, tde = ctc_and_tde.results["ctc"], ctc_and_tde.results["tdefxfsmc"]
    assert ctc.metrics["tde_condition_max"] is None
    assert "tde_condition" not in ctc.arrays
    cond = tde.arrays["tde_condition"]
    assert np.all(np.isfinite(cond)) and np.all(cond > 0)
    assert np.max(cond) <= tde.metrics["tde_condition_max"] + 1e-12


def test_every_consumer_of_a_result_takes_a_law_without_tde(ctc_and_tde, tmp_path):
    pytest.importorskip("pandas")
    ctc = ctc_and_tde.results["ctc"]
    loaded = tp.SimulationResult.load(ctc.save(tmp_path / "ctc"))
    assert loaded == ctc and "tde_condition" not in loaded.arrays
    assert all(np.all(np.isfinite(v)) for v in loaded.arrays.values())  # no file holds NaN
    frame = loaded.to_dataframe()
    assert "tde_condition" not in frame.columns and "rnea_residual" in frame.columns
    assert "tde_condition" in ctc_and_tde.results["tdefxfsmc"].to_dataframe().columns
    from tdefx_pin.report import format_summary

    assert "along the run" not in format_summary(loaded)
    assert "along the run" in format_summary(ctc_and_tde.results["tdefxfsmc"])
    table = ctc_and_tde.to_dataframe()
    assert set(table.index.get_level_values("controller")) == {"ctc", "tdefxfsmc"}
    assert "ctc" in repr(ctc_and_tde)
    again = tp.Comparison.load(ctc_and_tde.save(tmp_path / "both"))
    assert again.results["ctc"] == ctc
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from tdefx_pin.plotting import PANELS

    fig = loaded.plot(panels=PANELS)
    assert len(fig.axes) >= len(PANELS) * 2
    ctc_and_tde.plot()


def test_metrics_of_a_series_without_a_condition_are_null(ctc_and_tde):
    ctc = ctc_and_tde.results["ctc"]
    kw = dict(dt=ctc.summary["dt"], transient=0.01, settling_tolerance=0.01,
              torque_peak=np.ones(2), torque_total_variation=np.zeros(2), wall_time_s=1.0,
              steps=len(ctc.arrays["t"]))  # fmt: skip
    assert compute_metrics(ctc.arrays, **kw)["tde_condition_max"] is None
    nan = {**ctc.arrays, "tde_condition": np.full(len(ctc.arrays["t"]), np.nan)}
    assert compute_metrics(nan, **kw)["tde_condition_max"] is None
    tde = ctc_and_tde.results["tdefxfsmc"]
    got = compute_metrics(tde.arrays, **kw)["tde_condition_max"]
    assert got == pytest.approx(float(np.max(tde.arrays["tde_condition"])))
