"""The controller interface: measurements and reference in, torque out.

A controller is constructed from parameters only (never from a robot model) and sees, at each
control instant, a :class:`~tdefx_pin.measurement.Measurement` and a
:class:`~tdefx_pin.measurement.ReferenceSample`. To validate your own controller, subclass
:class:`Controller`, declare ``PARAMS``, implement :meth:`Controller.reset` and
:meth:`Controller.compute`; run it with ``tdefx-sim ROBOT --controller my_module:MyClass`` (or
``path/to/file.py:MyClass``), or pass an instance to :func:`tdefx_pin.simulate`.

What a controller needs is declared on the class:

* ``needs_model = False`` (default): measurements only (model-free, e.g. TDE-based laws).
* ``needs_model = True``: the simulator calls :meth:`Controller.bind_nominal_model` with a
  *nominal* Pinocchio model before :meth:`Controller.reset` -- a separate model built from the
  URDF (see :mod:`tdefx_pin.nominal`), never the plant's objects. Model errors are the
  controller's business (e.g. a ``model_error`` parameter, as in
  :class:`~tdefx_pin.controllers.model_based.ModelBasedController`).
* ``alpha_key``: if the law estimates the lumped term by TDE with a constant gain ᾱ (= M̄),
  the name of that parameter; the simulator then logs the truth Ψ = q̈ − ᾱ⁻¹u beside the
  controller's ``psi_hat``. Laws without TDE leave it ``None`` and return no ``psi_hat``.

How the engine runs a controller (the engine-law protocol):

* :meth:`Controller.engine_law` returns ``None`` (the default, every plugin that only writes
  ``compute``): the engine calls :meth:`Controller.compute` once per control step, a Python
  call with a :class:`~tdefx_pin.measurement.Measurement`.
* Or it returns a :class:`tdefx_pin.laws.EngineLaw`: a kernel ``kernel(buf, meas, out)``
  (a ``@tdefx_pin.engine.jit.kernel`` or ``numba.njit`` function), the float64 buffer ``buf``
  it advances in place (gains and state, packed in :meth:`Controller.reset`), ``kind``
  (``TORQUE``: ``out[0:n]`` is u [N m]; ``ACCELERATION``: an acceleration command [rad/s²]
  that the engine turns into u = M₀(q) a + C₀(q, q̇) q̇ + g₀(q) with the controller's nominal
  model), which of Ψ̂ and S it provides, and ``diagnostics(buf)``. Each step the kernel gets
  ``meas`` = [ε, ε̇, q̈(t − z), u(t − z), q̈_d] (5n: the fields of the Measurement, in that
  order, and the reference's q̈) and writes ``out`` = [u or a, Ψ̂, S] (3n, zeros where not
  provided). The engine calls a built-in law's kernel inside its compiled step, and a plugin's
  kernel from its loop once per step (one call, no Measurement objects); after the run it
  calls :meth:`Controller.absorb_engine_state` with the advanced buffer. The built-in laws are
  written this way (:mod:`tdefx_pin.laws`), and their
  ``compute`` runs the same kernel; ``scripts/example_controller.py`` shows both ways.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ConfigError, ParameterError
from ..measurement import Measurement, ReferenceSample
from ..parameters import Constraint, ParamSpec, Value, per_joint, resolve_params

if TYPE_CHECKING:
    import pinocchio as pin

    from ..laws import EngineLaw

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


@functools.cache
def check_declaration(cls: type[Controller]) -> None:
    """Refuse a class whose ``PARAMS`` repeat a name or take a setting's (once per class).

    A parameter named like a scenario, simulation or robot setting (``duration``,
    ``viscous``) would capture that setting's flag and ``--set`` key, so a run would silently
    take ``--duration 0.1`` for the law's parameter and run the default duration.

    Raises:
        ParameterError: Naming the class, the parameter and what took its name.
    """
    from ..overrides import setting_section

    seen: set[str] = set()
    for spec in cls.PARAMS:
        if spec.name in seen:
            raise ParameterError(f"{cls.__name__}.PARAMS declares {spec.name!r} twice; give "
                                 "each parameter one ParamSpec")  # fmt: skip
        seen.add(spec.name)
        section = setting_section(spec.name)
        if section is not None:
            raise ParameterError(
                f"{cls.__name__}.PARAMS: {spec.name!r} is already a {section} setting's name "
                f"(--set {spec.name}=... would silently set the law's parameter instead); rename "
                "the parameter"
            )


class Controller(ABC):
    """Base class of all controllers.

    Attributes:
        name: CLI name (``--controller NAME``).
        PARAMS: Declared parameters with defaults and valid ranges.
        CONSTRAINTS: Declared rules between two parameters (e.g. ``lambda1 > lambda2``),
            checked with the ranges whenever the controller is created.
        alpha_key: Name of the parameter that is the TDE gain ᾱ, if the law has one (used by
            the simulator to compute the ground truth of Ψ in the controller's own convention).
        needs_model: Whether the law is model-based: then :meth:`bind_nominal_model` is called
            with a nominal model before every run.
    """

    name: ClassVar[str] = ""
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = ()
    CONSTRAINTS: ClassVar[tuple[Constraint, ...]] = ()
    alpha_key: ClassVar[str | None] = None
    needs_model: ClassVar[bool] = False

    def __init__(self, *args: Any, **params: Any) -> None:
        """Create the controller; unknown, out-of-range or inconsistent parameters raise.

        Parameters are keyword arguments only (``TDEFxFSMC(alpha=0.5)``): a positional value
        names no parameter, so it is refused rather than taken for the first one.

        Raises:
            ConfigError: For a positional argument, an unknown parameter (``ParameterError``,
                a subclass, for a value outside its range or values that break one of
                :attr:`CONSTRAINTS`).
        """
        if args:
            who, names = type(self).__name__, [p.name for p in self.PARAMS]
            key = "alpha" if "alpha" in names else (names or ["name"])[0]
            raise ConfigError(f"{who} takes its parameters by keyword, e.g. {who}({key}=...) "
                              f"({who}.PARAMS lists them), got the positional argument "
                              f"{args[0]!r:.60}")  # fmt: skip
        check_declaration(type(self))
        self.params: dict[str, Value] = resolve_params(
            self.PARAMS, params, self.name or type(self).__name__, self.CONSTRAINTS
        )
        #: Where each parameter value came from: "default" or "given" (set by a caller that
        #: derives values, e.g. "proposed" for a model-based ᾱ proposal).
        self.param_sources: dict[str, str] = {
            s.name: "given" if s.name in params else "default" for s in self.PARAMS
        }
        #: The values a run's resolution took from a lower layer (the sidecar, a config) and
        #: marked "given": not the caller's, so a later run on another arm resolves them anew
        #: (:func:`tdefx_pin.spec.resolve_call`).
        self.layered_params: dict[str, Value] = {}

    def scalar(self, name: str) -> float:
        """The value of the one-number parameter ``name`` (typed ``float`` for the laws).

        Raises:
            TypeError: If the value is per joint (use :meth:`per_joint` for those).
        """
        value = self.params[name]
        if isinstance(value, tuple):
            raise TypeError(
                f"{self.name or type(self).__name__} parameter {name!r} is per joint "
                f"({list(value)}); read it with per_joint(name, n_dof)"
            )
        return float(value)

    def per_joint(self, name: str, n: int) -> NDArray[np.float64]:
        """The parameter ``name`` broadcast to ``n`` joints (a new array; checks the length).

        Raises:
            ParameterError: If it has a number of values other than 1 or ``n``.
        """
        return per_joint(self.params[name], n, name, self.name)

    def bind_nominal_model(self, model: pin.Model) -> None:
        """Receive the nominal model of a model-based law (``needs_model = True``).

        Called by :func:`tdefx_pin.simulate` before :meth:`reset`, with a model the controller
        may keep and modify (it is built for this controller alone). The default stores it as
        ``self.nominal_model``; override to derive what the law needs from it.
        """
        self.nominal_model = model

    @abstractmethod
    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        """Prepare for a run: ``n_dof`` joints, control period ``dt`` [s], ``horizon`` steps."""

    @abstractmethod
    def compute(self, meas: Measurement, ref: ReferenceSample) -> ControlOutput:
        """Return the torque for this control instant."""

    def engine_law(self) -> EngineLaw | None:
        """The law as a kernel the engine runs in its loop, or None to be called by compute.

        The default is None: the engine calls :meth:`compute` every step. Return a
        :class:`~tdefx_pin.laws.EngineLaw` (after :meth:`reset`) to hand the engine a kernel
        and its buffer instead (see the module docstring for the protocol).
        """
        return None

    def absorb_engine_state(self, buf: NDArray[np.float64]) -> None:  # noqa: B027
        """Take back the buffer of :meth:`engine_law` after the engine advanced it.

        The default does nothing (the engine advanced the very array :meth:`engine_law`
        handed out); override if the controller keeps its state elsewhere.
        """

    def diagnostics(self) -> dict[str, Any]:
        """Counters worth reporting after a run (e.g. how often a guard acted)."""
        return {}
