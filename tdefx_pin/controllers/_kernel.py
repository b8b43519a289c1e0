"""The built-in controllers' common half: the law kernel on a buffer packed at reset.

A built-in names its law module (:data:`KernelController.LAW`, one of
:data:`tdefx_pin.laws.LAWS`); :meth:`KernelController.reset` packs the module's buffer,
:meth:`KernelController.compute` (the Python API) runs the module's kernel on it, and
:meth:`KernelController.engine_law` hands kernel and buffer to the engine, which runs the same
kernel inside its loop. There is no second (numpy) copy of any law.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ConfigError, unknown_choice
from ..fractional import METHODS, Method
from ..laws import ACCELERATION, EngineLaw, load
from ..measurement import Measurement, ReferenceSample
from .base import Controller, ControlOutput

__all__ = ["KernelController", "check_method"]


def check_method(method: str) -> Method:
    """``method`` if it is a fractional method (``"soe"``, ``"exact"``).

    Raises:
        ConfigError: Otherwise, with the valid choices.
    """
    if method not in METHODS:
        raise ConfigError(unknown_choice("fractional_method", str(method), METHODS))
    return method  # type: ignore[return-value]


class KernelController(Controller):
    """A controller whose law is the kernel of module :attr:`LAW` of :mod:`tdefx_pin.laws`.

    Subclasses set :attr:`LAW` and call :meth:`_pack` in ``reset``; for an ``ACCELERATION``
    law they are model-based (:class:`~tdefx_pin.controllers.ModelBasedController`), and
    :meth:`compute` turns the kernel's a_cmd into u by the nominal model's RNEA.
    """

    #: The law module's name under :mod:`tdefx_pin.laws`.
    LAW: ClassVar[str] = ""
    #: What :meth:`diagnostics` reports before any reset.
    NO_RUN_DIAGNOSTICS: ClassVar[dict[str, Any]] = {}

    _buf: NDArray[np.float64] | None = None

    def _pack(self, n_dof: int, dt: float, horizon: int, **options: Any) -> None:
        """Pack a fresh buffer of the law for ``n_dof`` joints, period ``dt`` [s], ``horizon``."""
        module = load(self.LAW)  # the instance keeps arrays only (it stays picklable)
        self._buf = module.pack(self.params, n_dof, dt, max(int(horizon), 1), **options)
        self.n = n_dof
        self._block = np.empty(5 * n_dof)

    def _packed(self) -> tuple[ModuleType, NDArray[np.float64]]:
        if self._buf is None:
            raise ConfigError(
                f"controller {self.name!r}: call reset(n_dof, dt, horizon) before compute()"
            )
        return load(self.LAW), self._buf

    @property
    def law_buffer(self) -> NDArray[np.float64]:
        """The packed gains and state of the law (advanced by every step)."""
        return self._packed()[1]

    def engine_law(self) -> EngineLaw | None:
        """The law's kernel with this controller's buffer, packed in :meth:`reset`.

        None in a subclass that overrides :meth:`compute` (the engine then calls that
        ``compute`` every step), and before :meth:`reset`. The engine advances the buffer in
        place and hands it back with :meth:`absorb_engine_state`.
        """
        if type(self).compute is not KernelController.compute or self._buf is None:
            return None
        module, buf = self._packed()
        return EngineLaw(
            kernel=module.law,
            buf=buf,
            kind=module.KIND,
            provides_psi_hat=module.PROVIDES_PSI_HAT,
            provides_s=module.PROVIDES_S,
            diagnostics=module.diagnostics,
        )

    def absorb_engine_state(self, buf: NDArray[np.float64]) -> None:
        """Continue from ``buf``, the buffer the engine advanced (diagnostics, later steps).

        Raises:
            ValueError: If ``buf`` is not a buffer of this law as packed by :meth:`reset`.
        """
        own = self._packed()[1]
        if buf is own:
            return
        if buf.shape != own.shape:
            raise ValueError(
                f"controller {self.name!r}: engine state of shape {buf.shape}, "
                f"the law's buffer has {own.shape}"
            )
        own[:] = buf

    def compute(self, meas: Measurement, ref: ReferenceSample) -> ControlOutput:
        """One step of the law's kernel on this measurement (advances the buffer)."""
        module, buf = self._packed()
        n, block = self.n, self._block
        for j, part in enumerate((meas.error, meas.derror, meas.ddq, meas.u_prev, ref.ddq)):
            block[j * n : (j + 1) * n] = part
        out = np.empty(3 * n)
        module.law(buf, block, out)
        u = out[:n]
        if module.KIND == ACCELERATION:
            u = self.nominal.inverse_dynamics(meas.q, meas.dq, u)  # type: ignore[attr-defined]
        return ControlOutput(
            u=u,
            psi_hat=out[n : 2 * n] if module.PROVIDES_PSI_HAT else None,
            s=out[2 * n :] if module.PROVIDES_S else None,
        )

    def diagnostics(self) -> dict[str, Any]:
        """The law's counters (its module's ``diagnostics`` of the buffer)."""
        if self._buf is None:
            return dict(self.NO_RUN_DIAGNOSTICS)
        return load(self.LAW).diagnostics(self._buf)
