"""The content digest of a Pinocchio model: what runs that share an arm are grouped by.

Its own module so that the pre-run checks (:mod:`tdefx_pin.integrity`) can key on a model
without importing the plant (which imports the engine, which imports the checks).
"""

from __future__ import annotations

import hashlib

import pinocchio as pin

__all__ = ["model_key"]


def model_key(model: pin.Model) -> str:
    """SHA-256 of all of ``model`` (Pinocchio's serialisation): equal keys, the same arm.

    What runs that share a model are grouped by (a batch, RK4's stability check), now that
    each plant holds its own copy (~0.2 ms for two_link, ~0.6 ms for the Panda).

    The serialisation is that of a copy, ``pin.Model(model)``: a mimic joint
    (``JointModelMimic``) keeps in it the index of its primary joint's own model as it was
    when the mimic was built, which a copy renumbers (baxter's grippers: 8 → 9), although
    Pinocchio calls both equal (``==``) and their dynamics are the same. The copy of a copy
    serialises as the copy, so the loaded model and the plant's copy of it have one key, and
    any edit a copy keeps (a mass, a placement, a limit, a mimic ratio) still changes it.
    """
    return hashlib.sha256(pin.Model(model).saveToString().encode()).hexdigest()
