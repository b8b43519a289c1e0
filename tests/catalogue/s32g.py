"""Session 32 (fixer s32g): what ``--rerun`` reads that a summary names is from outside.

A run folder's ``summary.json`` is never read through a link (the folder, and a file the
user names, may be links: the user's paths); a ``spec.robot.source`` edited to a relative
path, a link, or a file the run did not read (``/etc/passwd``) is refused unparsed in one line
naming the field and ``--rerun-urdf``; the recorded URDF is read once and its SHA-256 checked
before anything parses it; a too-large copy says its limit in MiB and the fix once.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from . import Case, Outcome, printing, record_arm_run, run_command

_RERUN = ("--rerun", "{tmp}/o", "--quiet")
_FIX = "give the URDF with --rerun-urdf PATH"
_REPRODUCED = "--rerun reproduced the recorded run"


def _recorded(then: Callable[[Path, dict], None]):
    """A driver: record a run of {tmp}/arm/arm.urdf into {tmp}/o, ``then(tmp, summary)``.

    ``then`` edits the summary (written back to o/summary.json) or the files around it.
    """

    def driver(case: Case, tmp: Path) -> Outcome:
        first = record_arm_run(tmp)
        if first.returncode != 0:
            return first
        path = tmp / "o" / "summary.json"
        summary = json.loads(path.read_text())
        then(tmp, summary)
        if not path.is_symlink():
            path.write_text(json.dumps(summary))
        return run_command(case, tmp)

    return driver


def _summary_linked(tmp: Path, summary: dict) -> None:
    """o/summary.json a link to a copy elsewhere (the copy: not JSON, were it read)."""
    (tmp / "x").mkdir()
    (tmp / "x" / "s_real.json").write_text("{not json")
    (tmp / "o" / "summary.json").unlink()
    (tmp / "o" / "summary.json").symlink_to(tmp / "x" / "s_real.json")


def _folder_linked(tmp: Path, summary: dict) -> None:
    (tmp / "o_link").symlink_to(tmp / "o")


def _source(value: str) -> Callable[[Path, dict], None]:
    def edit(tmp: Path, summary: dict) -> None:
        summary["spec"]["robot"]["source"] = value.format(tmp=tmp)

    return edit


def _source_link(tmp: Path, summary: dict) -> None:
    (tmp / "arm" / "link.urdf").symlink_to(tmp / "arm" / "arm.urdf")
    summary["spec"]["robot"]["source"] = str((tmp / "arm").resolve() / "link.urdf")


def _foreign_source(tmp: Path, summary: dict) -> None:
    (tmp / "passwd").write_text("root:x:0:0:root:/root:/bin/bash\n")
    summary["spec"]["robot"]["source"] = str((tmp / "passwd").resolve())


def _broken_urdf(tmp: Path, summary: dict) -> None:
    (tmp / "arm" / "arm.urdf").write_text("<robot name='x'><link name='a'/>")


def _too_large_copy(tmp: Path, summary: dict) -> None:
    (tmp / "arm").rename(tmp / "moved")
    (tmp / "o" / "arm.urdf").write_bytes(b" " * (20 * 2**20 + 1))


def _target_untouched(tmp: Path) -> None:
    assert (tmp / "x" / "s_real.json").read_text() == "{not json", "the link's target changed"


CASES = [
    Case(id="s32g-rerun-summary-link",
         what="--rerun DIR whose summary.json is a symbolic link to a file elsewhere",
         args=_RERUN, driver=_recorded(_summary_linked), check=_target_untouched,
         message="summary.json' is a symbolic link, not a regular file: a run folder's "
                 "summary.json is never read through a link",
         kept="nothing is written; the link's target is not read"),
    Case(id="s32g-rerun-folder-link",
         what="--rerun DIR where DIR is a symbolic link the user made to a run folder",
         args=("--rerun", "{tmp}/o_link"), exit=0,
         driver=printing(_recorded(_folder_linked), _REPRODUCED),
         kept="the rerun reads the folder the user named and reproduces the recorded run"),
    Case(id="s32g-rerun-source-relative",
         what="--rerun of a summary whose spec.robot.source was edited to a relative path",
         args=_RERUN, driver=_recorded(_source("arm/arm.urdf")),
         message="spec.robot.source 'arm/arm.urdf' is a relative path, which a run never "
                 f"records (it records its URDF's absolute path: the summary was edited?); "
                 f"nothing was read: {_FIX} (its sha256 is ",
         kept="nothing is written; no file is read"),
    Case(id="s32g-rerun-source-link",
         what="--rerun of a summary whose spec.robot.source was edited to a symbolic link",
         args=_RERUN, driver=_recorded(_source_link),
         message="link.urdf' is a symbolic link (its real path is ",
         kept="nothing is written; the link is not followed"),
    Case(id="s32g-rerun-source-foreign",
         what="--rerun of a summary whose spec.robot.source names a file the run did not read "
              "(a copy of /etc/passwd)",
         args=_RERUN, driver=_recorded(_foreign_source),
         message="passwd' is not a file the recorded run read (sha256 ",
         kept="nothing is written; the file is hashed (bounded), never parsed"),
    Case(id="s32g-rerun-edited-urdf-broken",
         what="--rerun of a run whose URDF was edited since into one that does not load",
         args=_RERUN, driver=_recorded(_broken_urdf),
         message="arm.urdf' is not the file the recorded run read (sha256 ",
         kept="nothing is written; the line says the URDF changed, then why it does not load"),
    Case(id="s32g-rerun-copy-too-large",
         what="--rerun of a moved run folder holding a 20 MiB + 1 byte 'copy' of its URDF",
         args=_RERUN, driver=_recorded(_too_large_copy),
         message="arm.urdf' is larger than 20 MiB, the most read; give it with --rerun-urdf "
                 "PATH (its sha256 is ",
         kept="nothing is written; at most 20 MiB + 1 byte is read"),
]  # fmt: skip
