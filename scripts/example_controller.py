"""Bring your own controller: a tiny PD + TDE law run through the same validation, two ways.

    tdefx-sim robots/two_link.urdf --controller scripts/example_controller.py:PDTDE \
        --set kp=400 --duration 2
    tdefx-sim robots/two_link.urdf --controller scripts/example_controller.py:PDTDEKernel \
        --set kp=400 --duration 2

or from Python::

    from tdefx_pin import load_controller_class
    PDTDE = load_controller_class("scripts/example_controller.py:PDTDE")

A controller subclasses ``tdefx_pin.Controller``: it declares its parameters (``PARAMS``, with
valid ranges, settable by ``--set``), says whether it needs a nominal model (``needs_model``;
this one does not) and which parameter is its TDE gain (``alpha_key``, so the run logs the
truth Ψ beside its ``psi_hat``), and implements ``reset`` and ``compute``.

1. :class:`PDTDE` writes the law in Python, in ``compute``: the engine calls it once per
   control step (simple; a Python call per step).
2. :class:`PDTDEKernel` is the same law as a kernel the engine runs inside its loop
   (``engine_law``, the protocol in ``tdefx_pin/controllers/base.py``): a function
   ``law(buf, meas, out)`` over float64 arrays in the subset of Python numba compiles,
   decorated with ``tdefx_pin.engine.jit.kernel`` (numba's ``njit`` when numba is installed,
   the plain function otherwise), and one float64 buffer with its gains and state.
   ``meas`` is [ε, ε̇, q̈(t − z), u(t − z), q̈_d] (5n), ``out`` [u, Ψ̂, S] (3n). Its
   ``compute`` runs the same kernel, so both paths give the same numbers.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

import tdefx_pin as tp
from tdefx_pin.engine.jit import kernel
from tdefx_pin.laws import TORQUE, EngineLaw
from tdefx_pin.parameters import ParamSpec, per_joint


class PDTDE(tp.Controller):
    """u = ᾱ (q̈_d − K_D ε̇ − K_P ε − Ψ̂),  Ψ̂ = q̈(t−h) − u(t−h)/ᾱ."""

    name: ClassVar[str] = "pd-tde"
    alpha_key: ClassVar[str | None] = "alpha"
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = (
        ParamSpec("alpha", 0.6, 0.0, None, per_joint=True, unit="kg m^2", doc="TDE gain ᾱ > 0"),
        ParamSpec("kp", 100.0, 0.0, None, unit="1/s^2", doc="stiffness K_P > 0"),
        ParamSpec("kd", 20.0, 0.0, None, unit="1/s", doc="damping K_D > 0"),
    )

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        self.alpha = per_joint(self.params["alpha"], n_dof, "alpha", self.name)

    def compute(self, meas: tp.Measurement, ref: tp.ReferenceSample) -> tp.ControlOutput:
        psi_hat = meas.ddq - meas.u_prev / self.alpha
        accel = ref.ddq - self.params["kd"] * meas.derror - self.params["kp"] * meas.error
        return tp.ControlOutput(u=self.alpha * (accel - psi_hat), psi_hat=psi_hat)


@kernel
def pd_tde_law(
    buf: NDArray[np.float64], meas: NDArray[np.float64], out: NDArray[np.float64]
) -> None:
    """PDTDE's law on ``buf`` = [n, K_P, K_D, ᾱ (n)]: writes [u, Ψ̂, 0] (all 3n entries)."""
    n = int(buf[0])
    kp, kd = buf[1], buf[2]
    for i in range(n):
        alpha = buf[3 + i]
        psi_hat = meas[2 * n + i] - meas[3 * n + i] / alpha  # q̈(t − z) − u(t − z)/ᾱ
        accel = meas[4 * n + i] - kd * meas[n + i] - kp * meas[i]  # q̈_d − K_D ε̇ − K_P ε
        out[i] = alpha * (accel - psi_hat)
        out[n + i] = psi_hat
        out[2 * n + i] = 0.0  # no sliding variable


class PDTDEKernel(PDTDE):
    """PDTDE's law as an engine kernel (:func:`pd_tde_law`): no Python call per step."""

    name: ClassVar[str] = "pd-tde-kernel"

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        super().reset(n_dof, dt, horizon)
        head = [n_dof, self.params["kp"], self.params["kd"]]
        self.buf = np.concatenate((np.array(head, dtype=np.float64), self.alpha))

    def engine_law(self) -> EngineLaw:
        return EngineLaw(
            kernel=pd_tde_law,
            buf=self.buf,  # the engine advances this array in place (this law has no state)
            kind=TORQUE,
            provides_psi_hat=True,
            provides_s=False,
            diagnostics=lambda buf: {},
        )

    def compute(self, meas: tp.Measurement, ref: tp.ReferenceSample) -> tp.ControlOutput:
        n = len(self.alpha)
        block = np.concatenate((meas.error, meas.derror, meas.ddq, meas.u_prev, ref.ddq))
        out = np.empty(3 * n)
        pd_tde_law(self.buf, block, out)
        return tp.ControlOutput(u=out[:n], psi_hat=out[n : 2 * n])
