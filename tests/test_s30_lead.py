"""A law's parameter declarations are checked where it is first made (outside check s30, G0/G3).

A plugin parameter named ``duration`` took ``--duration 0.1`` for itself and the run ran the
default 10 s, status ok; one named ``viscous`` took ``--set viscous=...`` from the scenario.
"""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.controllers.registry import CONTROLLERS
from tdefx_pin.exceptions import ParameterError
from tdefx_pin.parameters import ParamSpec


def _law(*params: ParamSpec) -> type[tp.Controller]:
    class Law(tp.Controller):
        name = "law"
        PARAMS = params

        def reset(self, n_dof: int, dt: float, horizon: float) -> None:
            self.n = n_dof

        def compute(self, meas, ref):  # type: ignore[no-untyped-def]
            return tp.ControlOutput(u=np.zeros(self.n))

    return Law


_TAKEN = [("duration", "simulation"), ("seed", "simulation"), ("viscous", "scenario"),
          ("armature", "robot")]  # fmt: skip


@pytest.mark.parametrize(("name", "section"), _TAKEN)
def test_a_parameter_named_like_a_setting_is_refused_in_python(name: str, section: str) -> None:
    law = _law(ParamSpec(name, 1.0, 0.0, None))
    with pytest.raises(ParameterError, match=f"'{name}' is already a {section} setting's name"):
        law()


def test_a_repeated_or_dotted_name_is_refused() -> None:
    with pytest.raises(ParameterError, match="declares 'kp' twice"):
        _law(ParamSpec("kp", 1.0), ParamSpec("kp", 2.0))()
    with pytest.raises(ParameterError, match="is a Python identifier"):
        ParamSpec("a.b", 1.0)


def test_every_built_in_law_passes_its_own_declaration_check() -> None:
    names = list(CONTROLLERS)
    assert len(names) >= 6
    for name in names:
        law = tp.make_controller(name)
        assert {s.name for s in law.PARAMS} == set(law.params)


class _PDTDE(tp.Controller):
    """Tutorial 03's law: u = ᾱ (q̈_d − K_D ė − K_P e − Ψ̂), Ψ̂ = q̈(t − h) − u(t − h)/ᾱ."""

    name = "pd-tde-test"
    alpha_key = "alpha"
    PARAMS = (ParamSpec("alpha", 0.6, 0.0, None, per_joint=True),
              ParamSpec("warm_up", 0.0, 0.0, None, lower_open=False))  # fmt: skip

    def reset(self, n_dof: int, dt: float, horizon: float) -> None:
        self.alpha = self.per_joint("alpha", n_dof)

    def compute(self, meas, ref):  # type: ignore[no-untyped-def]
        psi_hat = meas.ddq - meas.u_prev / self.alpha
        accel = ref.ddq - 40.0 * meas.derror - 400.0 * meas.error
        u = self.alpha * (accel - psi_hat)
        given = meas.t >= self.scalar("warm_up")
        return tp.ControlOutput(u=u, psi_hat=psi_hat if given else None)


class _NoKey(_PDTDE):
    name = "pd-tde-no-key"
    alpha_key = None


def test_steps_without_an_estimate_are_left_out_of_the_tde_metrics() -> None:
    """A law giving Ψ̂ after a 0.1 s warm-up: scored where it gave one (was: Ψ̂ = 0 before)."""
    robot = tp.load_robot("two_link")
    res = tp.simulate(robot, _PDTDE(warm_up=0.1), "uncertain", duration=0.3, seed=1, log_every=1)
    a, metrics = res.arrays, res.summary["metrics"]
    with_estimate = (a["t"] >= 0.1) & (a["t"] > 0)
    assert np.all(np.isnan(a["psi_hat"][a["t"] < 0.1]))  # no estimate: NaN, not 0
    d = a["psi"][with_estimate] - a["psi_hat"][with_estimate]
    np.testing.assert_allclose(metrics["tde_rms_error"], np.sqrt(np.mean(d**2, axis=0)),
                               rtol=1e-9)  # fmt: skip
    np.testing.assert_allclose(metrics["tde_max_abs_error"], np.max(np.abs(d), axis=0), rtol=1e-12)
    whole = tp.simulate(robot, _PDTDE(), "uncertain", duration=0.3, seed=1)
    assert whole.summary["metrics"]["tde_rms_error"] != metrics["tde_rms_error"]


def test_an_estimate_without_alpha_key_is_not_scored(caplog: pytest.LogCaptureFixture) -> None:
    """Without the law's ᾱ the truth Ψ = q̈ − ᾱ⁻¹u is unknown: it was scored against ᾱ = 1."""
    res = tp.simulate(tp.load_robot("two_link"), _NoKey(), "uncertain", duration=0.05)
    metrics = res.summary["metrics"]
    assert metrics["tde_rms_error"] == metrics["tde_relative_error"] == [None, None]
    assert "returns psi_hat but declares no alpha_key" in caplog.text


class _Cancels(_PDTDE):
    """Raises a BaseException, not an Exception (asyncio's CancelledError), at t ≥ 0.01 s."""

    name = "cancels"
    error: type[BaseException] = asyncio.CancelledError

    def compute(self, meas, ref):  # type: ignore[no-untyped-def]
        if meas.t >= 0.01:
            raise self.error("stop here")
        return super().compute(meas, ref)


def test_a_base_exception_from_a_plugin_fails_its_run_keeping_the_rows() -> None:
    """It ended tdefx-sim with a traceback and nothing saved; Ctrl-C still interrupts."""
    res = tp.simulate(tp.load_robot("two_link"), _Cancels(), "uncertain", duration=0.05)
    assert res.status == "failed" and res.arrays["t"].tolist() == [k * 1e-3 for k in range(10)]
    assert "raised CancelledError in compute(): stop here" in res.summary["failure"]["cause"]

    class Interrupts(_Cancels):
        error = KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        tp.simulate(tp.load_robot("two_link"), Interrupts(), "uncertain", duration=0.05)


class _FailsAtOnce(_PDTDE):
    """Breaks the output contract at step 0: the run logs no row."""

    name = "fails-at-once"

    def compute(self, meas, ref):  # type: ignore[no-untyped-def]
        return tp.ControlOutput(u=np.zeros((2, 1)))


def test_a_plot_of_a_run_with_no_logged_row_is_one_parameter_error() -> None:
    """It was a raw ValueError (max() of an empty sequence) from Python and from --plot."""
    pytest.importorskip("matplotlib")
    res = tp.simulate(tp.load_robot("two_link"), _FailsAtOnce(), "uncertain", duration=0.05)
    assert res.status == "failed" and len(res.arrays["t"]) == 0
    with pytest.raises(ParameterError, match="nothing to plot: the run logged no rows"):
        res.plot()


def test_an_unscored_estimate_is_neither_plotted_nor_compared() -> None:
    """One rule (summary["estimate_scored"]): the TDE panel drew Ψ̂ against the ᾱ = 1 truth."""
    pytest.importorskip("matplotlib")
    robot = tp.load_robot("two_link")
    res = tp.simulate(robot, _NoKey(), "uncertain", duration=0.02)
    assert res.summary["estimate_scored"] is False and res.summary["controller_provides"]["psi_hat"]
    plot = res.plot(panels=("tde",))
    assert all(not ax.lines for ax in np.ravel(plot.axes))
    scored = tp.simulate(robot, _PDTDE(), "uncertain", duration=0.02)
    assert scored.summary["estimate_scored"] is True
    assert any(ax.lines for ax in np.ravel(scored.plot(panels=("tde",)).axes))
    frame = tp.compare(robot, [_NoKey(), _PDTDE()], "uncertain", duration=0.02).to_dataframe()
    tde = frame["tde_rms_error"] if "tde_rms_error" in frame else frame.filter(like="tde_rms")
    assert tde.notna().values.sum() > 0 and tde.isna().values.sum() > 0


def test_the_zoom_inset_scales_to_an_estimate_given_on_some_steps() -> None:
    """NaN steps of Ψ̂ were dropped with the whole series: Ψ̂ could sit off the inset."""
    pytest.importorskip("matplotlib")

    class OddSteps(_PDTDE):
        def compute(self, meas, ref):  # type: ignore[no-untyped-def]
            out = super().compute(meas, ref)
            odd = round(meas.t / 1e-4) % 2 == 1
            return tp.ControlOutput(u=out.u, psi_hat=out.psi_hat * 50.0 if odd else None)

    res = tp.simulate(tp.load_robot("two_link"), OddSteps(), "uncertain", duration=0.3,
                      log_every=1, transient=0.1)  # fmt: skip
    plot = res.plot(panels=("tde",))
    late = res.arrays["t"] >= 0.1
    for j, inset in enumerate(plot.insets[0] if np.ndim(plot.insets) > 1 else plot.insets):
        if inset is None:
            continue
        lo, hi = inset.get_ylim()
        assert np.isfinite([lo, hi]).all()
        psi_hat = res.arrays["psi_hat"][late, j]
        assert lo <= np.nanmin(psi_hat) and np.nanmax(psi_hat) <= hi


def test_steps_without_s_are_nan_not_zero() -> None:
    class SomeS(_PDTDE):
        def compute(self, meas, ref):  # type: ignore[no-untyped-def]
            out = super().compute(meas, ref)
            return tp.ControlOutput(u=out.u, psi_hat=out.psi_hat,
                                    s=np.ones(2) if meas.t < 0.005 else None)  # fmt: skip

    res = tp.simulate(tp.load_robot("two_link"), SomeS(), "uncertain", duration=0.01, log_every=1)
    s, t = res.arrays["s"], res.arrays["t"]
    assert np.all(s[t < 0.005] == 1.0) and np.all(np.isnan(s[t >= 0.005]))


def test_a_plugin_file_that_exits_while_imported_is_one_config_error(tmp_path: Path) -> None:
    from tdefx_pin.exceptions import ConfigError

    plugin = tmp_path / "quits.py"
    plugin.write_text("raise SystemExit('bye')\n")
    with pytest.raises(ConfigError, match=r"importing controller file .* failed: SystemExit: bye"):
        tp.load_controller_class(f"{plugin}:Law")
