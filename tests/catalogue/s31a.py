"""Session 31a: ``--resume --dry-run`` checks what ``--resume`` checks and counts what it runs."""

from __future__ import annotations

from pathlib import Path

from . import TWO_LINK, Case, Outcome, run_command

_SWEEP = ("two_link.urdf", "--vary", "kd=30,40,50", "--samples", "2", "--controller", "tdc",
          "--duration", "0.02", "--backend", "serial", "--out", "sw")  # fmt: skip
_FILES = {"two_link.urdf": TWO_LINK.read_bytes(),
          "two_link.toml": TWO_LINK.with_suffix(".toml").read_bytes()}  # fmt: skip
_SAVED = ("sw/summary.csv", "sw/sweep.json")


def _half_done(case: Case, tmp: Path) -> Outcome:
    """Run the 6-run sweep (seed 3), keep 3 rows (the second one failed), then run the case.

    What the dry run printed is left in ``dry-run.out``; the sweep's files as they were before
    it, in ``*.before``.
    """
    first = run_command(Case(id="", what="", program="tdefx-sweep",
                             args=(*_SWEEP, "--seed", "3", "--quiet")), tmp)  # fmt: skip
    assert first.returncode == 0, first.stderr
    table = tmp / "sw" / "summary.csv"
    lines = table.read_text().splitlines(keepends=True)
    lines[2] = lines[2].replace(",ok,", ",failed,", 1)
    table.write_text("".join(lines[:4]))
    for name in _SAVED:
        (tmp / f"{Path(name).name}.before").write_bytes((tmp / name).read_bytes())
    outcome = run_command(case, tmp)
    (tmp / "dry-run.out").write_text(outcome.stdout)
    return outcome


def _untouched(tmp: Path) -> None:
    for name in _SAVED:
        assert (tmp / name).read_bytes() == (tmp / f"{Path(name).name}.before").read_bytes(), name


def _counted(tmp: Path) -> None:
    _untouched(tmp)
    lines = (tmp / "dry-run.out").read_text().splitlines()
    assert lines[-1] == "6 runs, 2 done: --resume would run 4 (the 1 failed again)", lines
    assert [line.split()[0] for line in lines[:-1]] == ["r0001", "r0003", "r0004", "r0005"], lines


CASES = [
    Case(id="s31a-resume-dry-run-other-seed", program="tdefx-sweep",
         what="--resume --dry-run with another --seed than the sweep in the folder",
         args=(*_SWEEP, "--seed", "4", "--resume", "--dry-run"), files=_FILES,
         message="--resume: sw holds a sweep with a different 'seed' (3 there, 4 now); give the "
                 "same arguments or another --out",
         kept="the folder as it was", driver=_half_done, check=_untouched),
    Case(id="s31a-resume-dry-run-counts", program="tdefx-sweep", exit=0,
         what="--resume --dry-run of a sweep with 3 of 6 rows, one of them failed",
         args=(*_SWEEP, "--seed", "3", "--resume", "--dry-run"), files=_FILES,
         kept="the folder as it was; it lists the 4 runs a resume would run and says "
              "'6 runs, 2 done: --resume would run 4 (the 1 failed again)'",
         driver=_half_done, check=_counted),
]  # fmt: skip
