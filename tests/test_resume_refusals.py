"""``--resume`` refuses a folder that holds no sweep, and its dry run refuses what it refuses.

An outside tester's findings: ``--resume`` with a mistyped ``--out`` (no folder, or an empty
one) started the whole sweep anew and exited 0, though sweeps.md says ``sweep.json`` "must be
there"; and ``--resume --dry-run`` approved a folder whose ``runs/`` (or a run's folder) was a
planted link, which the real ``--resume`` refuses ("makes the same checks": the same line).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.sweep import SweepSpec, parse_axis, run_sweep
from tdefx_pin.sweep.cli import main

from .conftest import TWO_LINK

SWEEP = [str(TWO_LINK), "--vary", "alpha=0.5,0.6", "--duration", "0.01", "--backend", "serial"]


def _sweep(out: Path, *extra: str) -> int:
    return main([*SWEEP, "--quiet", "--out", str(out), *extra])


@pytest.mark.parametrize("folder", ["missing", "empty"])
def test_a_resume_of_a_folder_without_a_sweep_is_refused(tmp_path, capsys, folder) -> None:
    out = tmp_path / "typo"
    if folder == "empty":
        out.mkdir()
    for extra in (("--resume",), ("--resume", "--dry-run")):
        capsys.readouterr()
        assert _sweep(out, *extra) == 2
        err = capsys.readouterr().err
        assert err == (f"tdefx-sweep: error: --resume: {out} holds no sweep to resume (no "
                       "sweep.json); give the folder of the sweep to resume, or leave out "
                       "--resume to start one\n")  # fmt: skip
    assert out.exists() == (folder == "empty")  # a missing folder is not created
    assert not (out / "summary.csv").exists() and not (out / "sweep.json").exists()


def test_run_sweep_resume_of_a_new_folder_is_refused_in_python_words(tmp_path) -> None:
    spec = SweepSpec(str(TWO_LINK), [parse_axis("alpha=0.5")],
                        simulation={"duration": 0.01})  # fmt: skip
    with pytest.raises(ConfigError, match=r"^resume=True: .* leave out resume=True to start"):
        run_sweep(spec, tmp_path / "typo", backend="serial", resume=True)
    assert not (tmp_path / "typo").exists()


def _plant(out: Path, where: str, tmp_path: Path) -> None:
    """Replace ``runs/`` or one run's folder by a link to a copy elsewhere."""
    target = out / "runs" if where == "runs" else out / "runs" / "r0001"
    elsewhere = tmp_path / f"elsewhere-{where}"
    target.rename(elsewhere)
    target.symlink_to(elsewhere)


@pytest.mark.parametrize("where", ["runs", "r0001"])
def test_the_dry_run_refuses_a_planted_link_as_the_resume_does(tmp_path, capsys, where) -> None:
    out = tmp_path / "o"
    assert _sweep(out) == 0
    _plant(out, where, tmp_path)
    capsys.readouterr()
    assert _sweep(out, "--resume", "--dry-run") == 2
    dry = capsys.readouterr()
    assert dry.out == ""  # no list of runs: refused before
    assert _sweep(out, "--resume") == 2
    real = capsys.readouterr().err
    planted = out / "runs" if where == "runs" else out / "runs" / "r0001"
    assert real.startswith(f"tdefx-sweep: error: {planted} is a symbolic link"), real
    assert dry.err == real and len(real.splitlines()) == 1
