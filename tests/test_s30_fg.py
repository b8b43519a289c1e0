"""Outside check 30b (fixer fg): an adaptive law's record, a resumed sweep's inputs.

- A law that changes its own ``params`` during the run (an adaptive ᾱ) is recorded with the
  values it started with, which the spec and the truth's ᾱ use (before, summary.json held the
  end value and ``--rerun`` warned falsely that the spec was edited).
"""

from __future__ import annotations

import json
import textwrap

import numpy as np

import tdefx_pin as tp
from tdefx_pin.cli import main as sim_main
from tdefx_pin.rerun import spec_differences

# --- 1: a law that changes its params records the start values --------------------------------

_ADAPTIVE = textwrap.dedent('''
    from typing import ClassVar
    import tdefx_pin as tp
    from tdefx_pin.parameters import ParamSpec

    class Adaptive(tp.Controller):
        """PD + TDE whose ᾱ drops from 0.6 to 0.3 at t = 0.02 s (written into its params)."""
        name: ClassVar[str] = "pd-adapt"
        alpha_key: ClassVar[str | None] = "alpha"
        PARAMS: ClassVar[tuple[ParamSpec, ...]] = (
            ParamSpec("alpha", 0.6, 0.0, None, per_joint=True, unit="kg m^2", doc="TDE gain"),
            ParamSpec("kp", 400.0, 0.0, None, unit="1/s^2", doc="stiffness"),
            ParamSpec("kd", 40.0, 0.0, None, unit="1/s", doc="damping"),
        )

        def reset(self, n_dof, dt, horizon):
            self.alpha = self.per_joint("alpha", n_dof)

        def compute(self, meas, ref):
            if meas.t >= 0.02 and self.params["alpha"] != 0.3:
                self.params["alpha"] = 0.3
                self.alpha = self.per_joint("alpha", len(meas.q))
            psi_hat = meas.ddq - meas.u_prev / self.alpha
            accel = ref.ddq - self.scalar("kd") * meas.derror - self.scalar("kp") * meas.error
            return tp.ControlOutput(u=self.alpha * (accel - psi_hat), psi_hat=psi_hat)
''')


def _adaptive_class(tmp_path):
    path = tmp_path / "adapt_ctrl.py"
    path.write_text(_ADAPTIVE)
    namespace: dict = {}
    exec(compile(_ADAPTIVE, str(path), "exec"), namespace)
    return path, namespace["Adaptive"]


def test_a_law_that_changes_its_params_is_recorded_with_the_start_values(tmp_path, two_link):
    _, adaptive = _adaptive_class(tmp_path)
    law = adaptive()
    result = tp.simulate(two_link, law, duration=0.05, seed=1)
    assert law.params["alpha"] == 0.3  # the law did change its params during the run
    summary = result.summary
    assert summary["parameters"]["controller"] == {"alpha": 0.6, "kp": 400.0, "kd": 40.0}
    assert summary["tde_stability"]["alpha"] == [0.6, 0.6]  # the truth's ᾱ: the start value
    assert spec_differences(summary) == []
    # The estimate after the change is scored against the start ᾱ (what the record says).
    late = result.t > 0.03
    psi = result.ddq[late] - result.u[late] / 0.6
    np.testing.assert_allclose(result.psi[late], psi, rtol=1e-9, atol=1e-9)


def test_rerun_of_an_adaptive_law_does_not_warn_of_an_edit(tmp_path, capsys):
    path, _ = _adaptive_class(tmp_path)
    out = tmp_path / "ad1"
    law = f"{path}:Adaptive"
    argv = ["two_link", "--controller", law, "--duration", "0.05", "--seed", "1", "--quiet"]
    assert sim_main([*argv, "--out", str(out)]) == 0
    recorded = json.loads((out / "summary.json").read_text())
    assert recorded["parameters"]["controller"]["alpha"] == 0.6
    capsys.readouterr()
    rerun = ["--rerun", str(out / "summary.json"), "--allow-plugin", law]
    rerun += ["--out", str(tmp_path / "ad2")]
    assert sim_main(rerun) == 0
    captured = capsys.readouterr()
    assert "edited" not in captured.err
    assert "--rerun reproduced the recorded run" in captured.out + captured.err
