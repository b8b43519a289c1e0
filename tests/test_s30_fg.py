"""Outside check 30b (fixer fg): an adaptive law's record, a resumed sweep's inputs.

- A law that changes its own ``params`` during the run (an adaptive ᾱ) is recorded with the
  values it started with, which the spec and the truth's ᾱ use (before, summary.json held the
  end value and ``--rerun`` warned falsely that the spec was edited).
- A resumed sweep whose URDF, sidecar or plugin file changed since it started is refused,
  naming the file (before, the new rows ran the edited arm beside the old rows of the first).
"""

from __future__ import annotations

import hashlib
import json
import shutil
import textwrap

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.cli import main as sim_main
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.rerun import spec_differences
from tdefx_pin.sweep import SweepSpec, parse_axis, read_rows, run_sweep
from tdefx_pin.sweep.cli import main as sweep_main

from .conftest import TWO_LINK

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


# --- 2: a resume refuses input files changed since the sweep started --------------------------


def _sweep_arm(tmp_path):
    """A copy of two_link (URDF and sidecar) in ``tmp_path``: the tests edit it."""
    urdf = tmp_path / "two_link.urdf"
    shutil.copy(TWO_LINK, urdf)
    shutil.copy(TWO_LINK.with_suffix(".toml"), tmp_path / "two_link.toml")
    return urdf


def _interrupt(out):
    """Leave ``out`` as a sweep stopped after its first run: one row, one run folder."""
    lines = (out / "summary.csv").read_text().splitlines(keepends=True)
    (out / "summary.csv").write_text("".join(lines[:2]))
    for run in sorted((out / "runs").iterdir())[1:]:
        shutil.rmtree(run)


def test_a_resume_refuses_a_urdf_edited_since_the_sweep_started(tmp_path):
    urdf = _sweep_arm(tmp_path)
    spec = SweepSpec(robot=str(urdf), axes=[parse_axis("kd=30,40")], controller="tdc",
                     simulation={"duration": 0.02})  # fmt: skip
    out = tmp_path / "ru"
    run_sweep(spec, out, backend="serial")
    _interrupt(out)
    text = urdf.read_text()
    then = json.loads((out / "sweep.json").read_text())["inputs"]["urdf"]["sha256"]
    urdf.write_text(text.replace('<mass value="0.15"/>', '<mass value="9.0"/>', 1))
    with pytest.raises(ConfigError) as err:
        run_sweep(spec, out, backend="serial", resume=True)
    now = hashlib.sha256(urdf.read_bytes()).hexdigest()
    assert then != now
    assert str(err.value) == (
        f"resume=True: {urdf.resolve()} changed since the sweep started (sha256 {then[:12]} "
        f"then, sha256 {now[:12]} now): start a new sweep in another folder"
    )
    assert len(read_rows(out)) == 1  # nothing ran, the row kept
    urdf.write_text(text)  # the file as the sweep started: the resume finishes it
    report = run_sweep(spec, out, backend="serial", resume=True)
    assert report.skipped == 1 and report.counts == {"ok": 1}


_LAW = textwrap.dedent('''
    from typing import ClassVar
    import tdefx_pin as tp
    from tdefx_pin.parameters import ParamSpec

    class Stiff(tp.Controller):
        """PD + TDE with the file's default stiffness KP."""
        name: ClassVar[str] = "stiff"
        alpha_key: ClassVar[str | None] = "alpha"
        PARAMS: ClassVar[tuple[ParamSpec, ...]] = (
            ParamSpec("alpha", 0.6, 0.0, None, per_joint=True, unit="kg m^2", doc="TDE gain"),
            ParamSpec("kp", KP, 0.0, None, unit="1/s^2", doc="stiffness"),
            ParamSpec("kd", 40.0, 0.0, None, unit="1/s", doc="damping"),
        )

        def reset(self, n_dof, dt, horizon):
            self.alpha = self.per_joint("alpha", n_dof)

        def compute(self, meas, ref):
            psi_hat = meas.ddq - meas.u_prev / self.alpha
            accel = ref.ddq - self.scalar("kd") * meas.derror - self.scalar("kp") * meas.error
            return tp.ControlOutput(u=self.alpha * (accel - psi_hat), psi_hat=psi_hat)
''')


def test_the_cli_resume_refuses_a_plugin_file_edited_since_the_sweep_started(tmp_path, capsys):
    urdf = _sweep_arm(tmp_path)
    law = tmp_path / "stiff.py"
    law.write_text("KP = 400.0\n" + _LAW)
    out = tmp_path / "rs"
    argv = [str(urdf), "--vary", "kd=30,40", "--controller", f"{law}:Stiff", "--duration",
            "0.02", "--backend", "serial", "--quiet", "--out", str(out)]  # fmt: skip
    assert sweep_main(argv) == 0
    _interrupt(out)
    law.write_text("KP = 100.0\n" + _LAW)
    capsys.readouterr()
    assert sweep_main([*argv, "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert f"--resume: {law.resolve()} changed since the sweep started (sha256 " in err[0]
    assert err[0].endswith("now): start a new sweep in another --out")
    assert len(read_rows(out)) == 1
