"""Session 30's outside check (fixer fg): a --resume of a sweep whose URDF was edited since it
started (the new rows would have run a 9 kg arm beside the old rows' 0.15 kg one)."""

from __future__ import annotations

import csv
from pathlib import Path

from . import TWO_LINK, Case, Outcome, run_command

_ARGS = ("two_link.urdf", "--vary", "kd=30,40", "--controller", "tdc", "--duration", "0.02",
         "--backend", "serial", "--out", "{tmp}/ru")  # fmt: skip


def _rows(tmp: Path) -> list[dict[str, str]]:
    with open(tmp / "ru" / "summary.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _edited_then_resumed(case: Case, tmp: Path) -> Outcome:
    """Run the sweep, keep its first row only (a stop), make the arm 9 kg, then --resume."""
    first = run_command(Case(id="", what="", program="tdefx-sweep", args=_ARGS), tmp)
    assert first.returncode == 0, first.stderr
    table = tmp / "ru" / "summary.csv"
    table.write_text("".join(table.read_text().splitlines(keepends=True)[:2]))
    urdf = tmp / "two_link.urdf"
    urdf.write_text(urdf.read_text().replace('<mass value="0.15"/>', '<mass value="9.0"/>', 1))
    return run_command(case, tmp)


def _first_row_only(tmp: Path) -> None:
    rows = _rows(tmp)
    assert [(r["run_id"], r["status"]) for r in rows] == [("r0000", "ok")], rows


CASES = [
    Case(id="s30_fg-resume-urdf-edited", program="tdefx-sweep",
         what="--resume of a sweep whose URDF was edited (a link 0.15 -> 9 kg) since it started",
         args=(*_ARGS, "--resume"),
         files={"two_link.urdf": TWO_LINK.read_bytes(),
                "two_link.toml": TWO_LINK.with_suffix(".toml").read_bytes()},
         message="--resume: two_link.urdf changed since the sweep started (sha256 b1b5d2bc3e7e "
                 "then, sha256 e24f3661861c now): start a new sweep in another --out",
         kept="the rows of the first runs; no run of the edited arm",
         driver=_edited_then_resumed, check=_first_row_only),
]  # fmt: skip
