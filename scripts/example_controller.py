"""Bring your own controller: a tiny PD + TDE law run through the same validation.

    tdefx-sim robots/two_link.urdf --controller scripts/example_controller.py:PDTDE \
        --set kp=400 --duration 2

or from Python::

    from tdefx_pin import load_controller_class
    PDTDE = load_controller_class("scripts/example_controller.py:PDTDE")

A controller subclasses ``tdefx_pin.Controller``: it declares its parameters (``PARAMS``, with
valid ranges, settable by ``--set``), says whether it needs a nominal model (``needs_model``;
this one does not) and which parameter is its TDE gain (``alpha_key``, so the run logs the
truth Ψ beside its ``psi_hat``), and implements ``reset`` and ``compute``.
"""

from __future__ import annotations

from typing import ClassVar

import tdefx_pin as tp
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
