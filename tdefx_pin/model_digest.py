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
    """
    return hashlib.sha256(model.saveToString().encode()).hexdigest()
