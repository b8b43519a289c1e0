"""Session 30, fixer fb (outside30): inputs that were accepted or reported in the wrong words."""

from __future__ import annotations

from . import Case, ends_before_the_engine
from .arguments import bad_args
from .mimic import arm, mimic
from .robot_trees import tree

_BEFORE = [
    tree("s30_fb-mimic-offset-1e300",
         'a mimic joint with offset="1e300" (q_mimic = q_leader + 1e300 keeps no digit of q)',
         arm(j3=mimic("j2", offset="1e300")),
         '<mimic offset="1e300"> is out of range: the numbers that place and weigh a body are '
         "at most 1e+09"),
    bad_args("s30_fb-scenario-repeated", ("--scenario", "uncertain,uncertain"),
             "scenario 'uncertain,uncertain' names 'uncertain' twice; give each effect once"),
    bad_args("s30_fb-controllers-empty", ("--controllers", "tdc,,ctc"),
             "--controllers 'tdc,,ctc' has an empty name; give names separated by commas"),
    bad_args("s30_fb-controllers-repeated", ("--controllers", "tdc,ctc,tdc"),
             "--controllers 'tdc,ctc,tdc' names 'tdc' twice; give each controller once"),
    Case(id="s30_fb-sweep-scenario-repeated", what="tdefx-sweep --scenario noise,uncertain,noise",
         program="tdefx-sweep",
         args=("{two_link}", "--scenario", "noise,uncertain,noise", "--vary", "alpha=0.5,0.6",
               "--out", "{tmp}/sw", "--dry-run"),
         message="names 'noise' twice"),
]  # fmt: skip
CASES = ends_before_the_engine(_BEFORE)
