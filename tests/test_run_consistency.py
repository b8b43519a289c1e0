"""What a run logs agrees with what it scores and summarises.

* A law without TDE (CTC, AFxSMC, AFTFOSMC) has no TDE condition: the summary's
  ``tde_condition_max`` is null and the time series has no ``tde_condition`` column (a logged
  0 would read as a perfectly conditioned TDE); every consumer of a result takes that.
* A run stopped by Ctrl-C at any point of a step reports as many steps as it scored, and
  logged the rows of exactly those steps.
* A controller made for an arm (its ᾱ proposed over sampled poses) lends those poses to the
  run's TDE check on that arm, reference and duration: sampled once, not twice.
"""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp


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

    fig = loaded.plot(panels=PANELS).figure
    assert len(fig.axes) >= len(PANELS) * 2
    ctc_and_tde.plot()


# -- Ctrl-C at any point of a step ------------------------------------------------------------

DT, EVERY = 1e-3, 3


class _Cut:
    """Wraps a Pinocchio function so that its ``at``-th call in the run raises Ctrl-C.

    Counting starts when the run reports "preparing" (before the engine warms up), so the
    calls of the run's set-up do not count.
    """

    def __init__(self, monkeypatch, name, at):
        import pinocchio

        self.real, self.at, self.calls, self.armed = getattr(pinocchio, name), at, 0, False
        monkeypatch.setattr(pinocchio, name, self)

    def __call__(self, *args):
        if self.armed:
            self.calls += 1
            if self.calls == self.at:
                raise KeyboardInterrupt
        return self.real(*args)

    def progress(self, p):
        if p.stage == "preparing":
            self.armed = True


def _check_agrees(result):
    """The summary's steps, the metrics' steps and the logged rows are the same steps."""
    steps, m, t = result.summary["steps"], result.metrics, result.arrays["t"]
    assert result.status == "interrupted"
    assert result.summary["simulated_time"] == pytest.approx(steps * DT)
    assert len(t) == -(-steps // EVERY)  # rows of steps 0, EVERY, 2 EVERY, ... before `steps`
    if steps:
        start, end = m["transient_window_s"]  # end: the last step scored, null before start
        late = (steps - 1) * DT >= start
        assert end == (pytest.approx((steps - 1) * DT) if late else None)
        assert t[-1] == pytest.approx((steps - 1) // EVERY * EVERY * DT)
        assert np.all(np.isfinite(result.arrays["u"]))
    return steps


@pytest.mark.parametrize("name", ["aba", "rnea", "integrate", "computeMinverse"])
def test_ctrl_c_inside_a_step_reports_the_steps_it_scored_and_logged(two_link, monkeypatch, name):
    """Ctrl-C lands between any two calls of a step (here: in place of one Pinocchio call of
    steps 3 to 7); the run then counts, scores and logs the same steps."""
    per_step = {"aba": 4, "rnea": 1, "integrate": 1, "computeMinverse": 1}[name]
    seen = set()
    for at in range(1 + 3 * per_step, 1 + 8 * per_step):
        with monkeypatch.context() as mp:
            cut = _Cut(mp, name, at)
            with pytest.raises(tp.RunInterrupted) as stop:
                tp.simulate(two_link, tp.make_controller("tdefxfsmc"), "uncertain",
                            duration=0.02, dt=DT, log_every=EVERY,
                            progress=cut.progress)  # fmt: skip
        seen.add(_check_agrees(stop.value.result))
    assert len(seen) >= 4  # the cuts fell in different steps


def test_ctrl_c_at_a_progress_report_counts_the_last_step(two_link):
    """The progress callback runs after a chunk of steps, all scored and logged."""

    def progress(p):
        if p.stage == "running":
            raise KeyboardInterrupt

    with pytest.raises(tp.RunInterrupted) as stop:
        tp.simulate(two_link, tp.make_controller("tdefxfsmc"), "uncertain", duration=1.5,
                    dt=DT, log_every=EVERY, progress=progress)  # fmt: skip
    from tdefx_pin.engine.runner import CHUNK

    assert _check_agrees(stop.value.result) == CHUNK


# -- the TDE check's poses, sampled once per run, and the proposal made for the run ----------


@pytest.fixture
def short_arm(tmp_path):
    """The paper's arm with a sidecar of 0.05 s runs and no ᾱ (so one is proposed)."""
    from .conftest import TWO_LINK

    urdf = tmp_path / "arm.urdf"
    urdf.write_text(TWO_LINK.read_text())
    (tmp_path / "arm.toml").write_text("[simulation]\nduration = 0.05\n")
    return tp.load_robot(urdf)


@pytest.fixture
def sampled(monkeypatch):
    """Counts the calls of arm_defaults.sample_poses (the proposal's and the check's)."""
    from tdefx_pin import arm_defaults

    calls = []
    real = arm_defaults.sample_poses

    def counted(*args, **kwargs):
        calls.append(args[2] if len(args) > 2 else kwargs.get("duration"))
        return real(*args, **kwargs)

    monkeypatch.setattr(arm_defaults, "sample_poses", counted)
    return calls


def test_a_run_samples_its_poses_once_for_its_proposal_and_its_check(short_arm, sampled):
    ctrl = tp.make_controller("tdefxfsmc", robot=short_arm)
    assert ctrl.param_sources["alpha"] == "proposed" and sampled == [0.05]
    res = tp.simulate(short_arm, ctrl, "uncertain")  # a proposed value is not the user's
    assert sampled == [0.05, 0.05]  # the run's own poses: its proposal's and its check's
    stability = res.summary["tde_stability"]
    assert stability["alpha_source"] == "proposed" and stability["poses"] > 0
    # the same record as a run that gives that ᾱ: the same poses checked
    alpha = res.summary["spec"]["controller"]["params"]["alpha"]
    given = tp.make_controller("tdefxfsmc", alpha=alpha)
    again = tp.simulate(short_arm, given, "uncertain")
    assert len(sampled) == 3
    ours = {k: v for k, v in stability.items() if k != "alpha_source"}
    assert ours == {k: v for k, v in again.summary["tde_stability"].items()
                    if k != "alpha_source"}  # fmt: skip


def test_a_run_on_another_set_up_proposes_its_own_alpha(short_arm, sampled):
    ctrl = tp.make_controller("tdefxfsmc", robot=short_arm)
    tp.simulate(short_arm, ctrl, "uncertain", duration=0.04)  # another duration
    assert sampled == [0.05, 0.04]
    res = tp.simulate(short_arm, ctrl, "uncertain", reference="sinusoid")  # another reference
    assert len(sampled) == 3
    cli = tp.resolve_spec(short_arm, reference="sinusoid")  # tdefx-sim --reference sinusoid
    assert res.summary["spec"]["controller"]["params"]["alpha"] == list(
        cli.controller_params["alpha"]
    )
    other = tp.load_robot(short_arm.urdf_path)  # the same URDF, another model object
    tp.simulate(other, ctrl, "uncertain")
    import pickle

    copy = pickle.loads(pickle.dumps(ctrl))  # a controller that ran stays picklable
    assert tp.simulate(short_arm, copy, "uncertain").status == "ok"
