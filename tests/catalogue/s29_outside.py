"""Session 29 (outside tester's findings on issue 22): what a load error offers to fix."""

from __future__ import annotations

from . import Case, ends_before_the_engine

_BEFORE = [
    Case(id="s29-massless-gripper-offers-the-lock",
         what="bravo7_gripper, whose finger joints move no mass (a singular mass matrix)",
         args=("bravo7_gripper", "--duration", "0.01"),
         message="or lock them with --lock bravo_finger1_joint,bravo_finger2_joint"),
]  # fmt: skip
CASES = ends_before_the_engine(_BEFORE)
