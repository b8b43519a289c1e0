"""Session 32 (fixer s32b): ``--rerun`` of a run folder moved or copied from elsewhere (its
recorded URDF path gone: a checked copy, ``--rerun-urdf``, or one line naming both), and the
settling time of a run marked untrusted after it was scored."""

from __future__ import annotations

from pathlib import Path

from . import TWO_LINK, Case, Outcome, ends_before_the_engine, printing, record_arm_run, run_command


def _moved(copy: bytes | None = None, link: bool = False):
    """A driver: record a run of {tmp}/arm/arm.urdf, move arm/ away, put ``copy`` in o/."""

    def driver(case: Case, tmp: Path) -> Outcome:
        first = record_arm_run(tmp)
        if first.returncode != 0:
            return first
        (tmp / "arm").rename(tmp / "moved")
        if copy is not None:
            (tmp / "o" / "arm.urdf").write_bytes(copy)
        if link:
            (tmp / "o" / "arm.urdf").symlink_to(tmp / "moved" / "arm.urdf")
        return run_command(case, tmp)

    return driver


def _not_copied_in(tmp: Path) -> None:
    assert not (tmp / "o" / "arm.urdf").exists(), "the rerun wrote into the run folder"


_RERUN = ("--rerun", "{tmp}/o", "--quiet")
_REPRODUCED = "--rerun reproduced the recorded run"
_FIX = "give it with --rerun-urdf PATH (its sha256 is "

CASES = [
    Case(id="s32b-rerun-moved-no-copy",
         what="--rerun of a run folder whose URDF (recorded by absolute path) was moved away",
         args=_RERUN, driver=_moved(), message=_FIX, check=_not_copied_in,
         kept="nothing is written; the line names the missing URDF, its sha256 and the flag"),
    Case(id="s32b-rerun-moved-edited-copy",
         what="--rerun of a moved run folder holding an edited copy of its URDF",
         args=_RERUN, driver=_moved(copy=TWO_LINK.read_bytes() + b"<!-- edited -->\n"),
         message="arm.urdf' is not the file it read (sha256 ",
         kept="nothing is written; the copy is not loaded"),
    Case(id="s32b-rerun-moved-linked-copy",
         what="--rerun of a moved run folder whose 'copy' of its URDF is a symbolic link",
         args=_RERUN, driver=_moved(link=True),
         message="arm.urdf' is a symbolic link, not a regular file; give it with --rerun-urdf",
         kept="nothing is written; the link is not followed"),
    Case(id="s32b-rerun-moved-checked-copy",
         what="--rerun of a moved run folder holding a copy of its URDF (the recorded sha256)",
         args=("--rerun", "{tmp}/o"), exit=0,
         driver=printing(_moved(copy=TWO_LINK.read_bytes()), _REPRODUCED),
         message="is not there; reading ",
         kept="the rerun reads the copy and says it reproduced the recorded run"),
    Case(id="s32b-rerun-urdf-wrong-file",
         what="--rerun of a moved run folder with --rerun-urdf naming another URDF",
         args=(*_RERUN, "--rerun-urdf", str(TWO_LINK.parent / "planar_3link.urdf")),
         driver=_moved(), message="is not the URDF the recorded run read (sha256 ",
         kept="nothing is written; the other file is not run"),
    Case(id="s32b-rerun-urdf-given",
         what="--rerun of a moved run folder with --rerun-urdf naming the moved URDF",
         args=("--rerun", "{tmp}/o", "--rerun-urdf", "{tmp}/moved/arm.urdf"), exit=0,
         driver=printing(_moved(), _REPRODUCED),
         message="/moved/arm.urdf' (its sha256 is the recorded one)",
         kept="the rerun reads the named file and reproduces the recorded run"),
    Case(id="s32b-untrusted-settling",
         what="a run marked untrusted by its forcing check (w·max|q̇|·h_rk = 1.8 rad) that settles",
         args=("{two_link}", "--duration", "0.5", "--set", "position_amp=20", "--set",
               "position_freq=1000"), exit=3,
         driver=printing(run_command, "settling time: not given for a run whose status is "
                                       "untrusted"),
         message="the run is untrusted: the position-periodic disturbance",
         kept="the results; settling time null, the report saying why below its table"),
    *ends_before_the_engine([
        Case(id="s32b-rerun-urdf-without-rerun", what="--rerun-urdf without --rerun",
             args=("{two_link}", "--rerun-urdf", "{two_link}"),
             message="--rerun-urdf goes with --rerun (to run a URDF, give it as the robot)"),
    ]),
]  # fmt: skip
