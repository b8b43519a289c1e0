"""Session 30, fixer fb (outside30): inputs that were accepted or reported in the wrong words."""

from __future__ import annotations

from . import ends_before_the_engine
from .mimic import arm, mimic
from .robot_trees import tree

_BEFORE = [
    tree("s30_fb-mimic-offset-1e300",
         'a mimic joint with offset="1e300" (q_mimic = q_leader + 1e300 keeps no digit of q)',
         arm(j3=mimic("j2", offset="1e300")),
         '<mimic offset="1e300"> is out of range: the numbers that place and weigh a body are '
         "at most 1e+09"),
]  # fmt: skip
CASES = ends_before_the_engine(_BEFORE)
