"""What a user changed in a loaded robot's model: the edits a run's spec cannot record.

A run records its arm as the spec's robot (the URDF or name, the locks, gravity, armature),
and replaying the spec loads that arm again. A notebook can also change ``robot.model`` in
place (a link's mass, a limit) before a run: the run then simulates the changed arm, which no
record names. :func:`fingerprint` digests the parts of a model such edits reach, once when the
robot is loaded; :func:`changed_parts` names those that differ at a run, so that the run says
so (``summary["model_edited_after_load"]`` and a warning). Gravity and armature are not
among them: a spec records the model's own.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

__all__ = ["changed_parts", "fingerprint"]


def _inertias(model: Any) -> Iterable[Any]:
    for inertia in model.inertias:
        yield inertia.mass
        yield inertia.lever
        yield inertia.inertia


def _placements(model: Any) -> Iterable[Any]:
    return (placement.homogeneous for placement in model.jointPlacements)


#: The parts of a model a run's spec does not record, with how to read each.
PARTS: dict[str, Callable[[Any], Iterable[Any]]] = {
    "link inertias": _inertias,
    "joint placements": _placements,
    "effort limits": lambda m: [m.effortLimit],
    "velocity limits": lambda m: [m.velocityLimit],
    "position limits": lambda m: [m.lowerPositionLimit, m.upperPositionLimit],
    "joint damping": lambda m: [m.damping],
    "joint friction": lambda m: [m.friction],
}


def fingerprint(model: Any) -> dict[str, str]:
    """SHA-256 of each part of ``model`` in :data:`PARTS` (its float64 bytes)."""
    out = {}
    for part, values in PARTS.items():
        digest = hashlib.sha256()
        for value in values(model):
            digest.update(np.ascontiguousarray(value, dtype=np.float64).tobytes())
        out[part] = digest.hexdigest()
    return out


def changed_parts(model: Any, loaded: Mapping[str, str]) -> list[str]:
    """The parts of ``model`` that differ from the ``loaded`` fingerprint (none if unknown)."""
    if not loaded:
        return []
    now = fingerprint(model)
    return [part for part in PARTS if loaded.get(part) != now[part]]
