"""The controller interface: measurements and reference in, torque out.

A controller is constructed from parameters only (never from a robot model) and sees, at each
control instant, a :class:`~tdefx_pin.measurement.Measurement` and a
:class:`~tdefx_pin.measurement.ReferenceSample`. To validate your own controller, subclass
:class:`Controller`, declare ``PARAMS``, implement :meth:`Controller.reset` and
:meth:`Controller.compute`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..measurement import Measurement, ReferenceSample
from ..parameters import ParamSpec, Value, resolve_params

__all__ = ["ControlOutput", "Controller"]


@dataclass
class ControlOutput:
    """One control step's result.

    Attributes:
        u: Torque to apply over the next period (nv) [N·m].
        psi_hat: The controller's estimate of the lumped term Ψ (nv), if it makes one.
        s: Its sliding variable (nv), if it has one.
    """

    u: NDArray[np.float64]
    psi_hat: NDArray[np.float64] | None = None
    s: NDArray[np.float64] | None = None


class Controller(ABC):
    """Base class of all controllers.

    Class attributes:
        name: CLI name (``--controller NAME``).
        PARAMS: Declared parameters with defaults and valid ranges.
        alpha_key: Name of the parameter that is the TDE gain ᾱ, if the law has one (used by
            the simulator to compute the ground truth of Ψ in the controller's own convention).
    """

    name: ClassVar[str] = ""
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = ()
    alpha_key: ClassVar[str | None] = None

    def __init__(self, **params: Any) -> None:
        """Create the controller; unknown or out-of-range parameters raise ``ConfigError``."""
        self.params: dict[str, Value] = resolve_params(
            self.PARAMS, params, self.name or type(self).__name__
        )
        #: Where each parameter value came from: "default" or "given" (set by a caller that
        #: derives values, e.g. "proposed" for a model-based ᾱ proposal).
        self.param_sources: dict[str, str] = {
            s.name: "given" if s.name in params else "default" for s in self.PARAMS
        }

    @abstractmethod
    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        """Prepare for a run: ``n_dof`` joints, control period ``dt`` [s], ``horizon`` steps."""

    @abstractmethod
    def compute(self, meas: Measurement, ref: ReferenceSample) -> ControlOutput:
        """Return the torque for this control instant."""

    def diagnostics(self) -> dict[str, Any]:
        """Counters worth reporting after a run (e.g. how often a guard acted)."""
        return {}
