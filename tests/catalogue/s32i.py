"""Session 32 (fixer s32i): the sidecar beside a rerun's URDF is a file from outside.

``--rerun DIR`` of a moved run folder reads its URDF copy ``DIR/<stem>.urdf`` never through a
link, checked by SHA-256; the sidecar beside it, ``DIR/<stem>.toml``, was read through links
(a link to a file outside was parsed and its real path printed). Now the sidecar beside the
URDF a rerun reads (the folder's copy, or the recorded path) is refused if it is a link, if
its SHA-256 is not the recorded sidecar's, or if the recorded run read none: one line, exit 2.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

from . import TWO_LINK, Case, Outcome, run_command

_FIRST = Case(id="s32i-first-run", what="the run to rerun", exit=0,
              args=("{tmp}/arm/arm.urdf", "--duration", "0.005", "--quiet", "--out",
                    "{tmp}/o"))  # fmt: skip
_RERUN = ("--rerun", "{tmp}/o", "--quiet")
_OUTSIDE = "[simulation]\nnot_a_key = 1\n"  # parsed, it would be an unknown key


def _recorded(then: Callable[[Path], None], sidecar: bool = False):
    """A driver: record a run of {tmp}/arm/arm.urdf (with a sidecar) into {tmp}/o, ``then(tmp)``."""

    def driver(case: Case, tmp: Path) -> Outcome:
        (tmp / "arm").mkdir()
        shutil.copyfile(TWO_LINK, tmp / "arm" / "arm.urdf")
        if sidecar:
            shutil.copyfile(TWO_LINK.with_suffix(".toml"), tmp / "arm" / "arm.toml")
        first = run_command(_FIRST, tmp)
        if first.returncode != 0:
            return first
        json.loads((tmp / "o" / "summary.json").read_text())  # a summary indeed
        (tmp / "x").mkdir()
        (tmp / "x" / "outside.toml").write_text(_OUTSIDE)
        then(tmp)
        return run_command(case, tmp)

    return driver


def _moved_with_linked_sidecar(tmp: Path) -> None:
    """arm/ moved away; o/ holds the URDF copy and arm.toml, a link to a file outside."""
    (tmp / "arm").rename(tmp / "moved")
    shutil.copyfile(TWO_LINK, tmp / "o" / "arm.urdf")
    (tmp / "o" / "arm.toml").symlink_to(tmp / "x" / "outside.toml")


def _linked_sidecar_at_the_recorded_path(tmp: Path) -> None:
    """The recorded URDF in place; its sidecar replaced by a link to a file outside."""
    (tmp / "arm" / "arm.toml").unlink()
    (tmp / "arm" / "arm.toml").symlink_to(tmp / "x" / "outside.toml")


def _outside_untouched(tmp: Path) -> None:
    assert (tmp / "x" / "outside.toml").read_text() == _OUTSIDE, "the link's target changed"


CASES = [
    Case(id="s32i-rerun-moved-sidecar-link",
         what="--rerun DIR of a moved run folder whose DIR/<stem>.toml beside the URDF copy is "
              "a symbolic link to a file outside the folder",
         args=_RERUN, driver=_recorded(_moved_with_linked_sidecar), check=_outside_untouched,
         message="arm.toml' is a symbolic link, not a regular file (--rerun never follows "
                 "a link there)",
         kept="nothing is written; the link is not followed, its target never parsed"),
    Case(id="s32i-rerun-recorded-sidecar-link",
         what="--rerun of a run whose sidecar at the recorded URDF's path became a symbolic "
              "link to a file outside",
         args=_RERUN, driver=_recorded(_linked_sidecar_at_the_recorded_path, sidecar=True),
         check=_outside_untouched,
         message="arm/arm.toml' is a symbolic link, not a regular file",
         kept="nothing is written; the link is not followed, its target never parsed"),
]  # fmt: skip
