"""Scenarios: what the plant adds to the rigid-body dynamics, unknown to the controller.

The paper's plant (2.1) is ``M q̈ + C q̇ + g + f̃ + d̃ = u`` with, per joint i (SPEC §1)::

    f̃_i = b_i q̇_i + a_i sin(w_i q_i)      (uncertainty)          [N·m]
    d̃_i = c_i sin(q̇_i)                    (external disturbance)  [N·m]

Scenario ``uncertain`` uses the paper's coefficients (for n > 2 joints the two joint patterns
repeat); ``nominal`` sets f̃ = d̃ = 0. Every coefficient is a parameter (``--set viscous=1,2``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ConfigError, unknown_choice
from .parameters import ParamSpec, Value, per_joint, resolve_params

__all__ = ["SCENARIOS", "SCENARIO_PARAMS", "Scenario", "make_scenario"]

_PAPER = {
    "viscous": (1.5, 1.3),
    "position_amp": (0.5, 0.8),
    "position_freq": (1.5, 2.0),
    "disturbance_amp": (0.5, 1.1),
}

#: Parameters of the uncertainty/disturbance model (defaults: the paper's 2-joint values).
SCENARIO_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("viscous", _PAPER["viscous"], None, None, per_joint=True, unit="N m s/rad",
              doc="b in f~ = b dq + a sin(w q)"),
    ParamSpec("position_amp", _PAPER["position_amp"], None, None, per_joint=True, unit="N m",
              doc="a in f~ = b dq + a sin(w q)"),
    ParamSpec("position_freq", _PAPER["position_freq"], None, None, per_joint=True, unit="1/rad",
              doc="w in f~ = b dq + a sin(w q)"),
    ParamSpec("disturbance_amp", _PAPER["disturbance_amp"], None, None, per_joint=True,
              unit="N m", doc="c in d~ = c sin(dq)"),
)  # fmt: skip

#: Scenario names and what they mean.
SCENARIOS: dict[str, str] = {
    "uncertain": "the paper's uncertainty f~ and disturbance d~ (default)",
    "nominal": "rigid-body dynamics only, f~ = d~ = 0",
}


@dataclass(frozen=True)
class Scenario:
    """A scenario resolved for a robot with ``n`` joints.

    Attributes:
        name: One of :data:`SCENARIOS`.
        params: Parameter values as given (scalars or per-joint tuples), for the summary.
        viscous: b per joint [N·m·s/rad].
        position_amp: a per joint [N·m].
        position_freq: w per joint [1/rad].
        disturbance_amp: c per joint [N·m].
    """

    name: str
    params: dict[str, Value]
    viscous: NDArray[np.float64]
    position_amp: NDArray[np.float64]
    position_freq: NDArray[np.float64]
    disturbance_amp: NDArray[np.float64]

    @property
    def active(self) -> bool:
        """Whether f̃ + d̃ can be non-zero."""
        return self.name != "nominal"

    def uncertainty(
        self, theta: NDArray[np.float64], dq: NDArray[np.float64], t: float
    ) -> NDArray[np.float64]:
        """Return f̃ + d̃ [N·m] at joint coordinates ``theta`` (tangent, nv), velocity ``dq``."""
        if not self.active:
            return np.zeros_like(dq)
        return (
            self.viscous * dq
            + self.position_amp * np.sin(self.position_freq * theta)
            + self.disturbance_amp * np.sin(dq)
        )


def make_scenario(name: str, n: int, overrides: dict[str, Any] | None = None) -> Scenario:
    """Resolve scenario ``name`` for ``n`` joints with parameter ``overrides``.

    Per-joint defaults for n ≠ 2 repeat the paper's joint-1/joint-2 pattern.
    """
    if name not in SCENARIOS:
        raise ConfigError(unknown_choice("scenario", name, SCENARIOS))
    overrides = dict(overrides or {})
    values = resolve_params(SCENARIO_PARAMS, overrides, "scenario")
    vectors = {}
    for key, value in values.items():
        if key not in overrides and n != 2:
            vectors[key] = np.resize(np.asarray(value, dtype=float), n)
        else:
            vectors[key] = per_joint(value, n, key, "scenario")
    return Scenario(name=name, params=values, **vectors)
