"""Controllers: the paper's TDEFxFSMC, the baselines, and the registry of ``--controller`` names.

* ``tdefxfsmc``: the paper's TDE + fractional-order fixed-time SMC (measurements only).
* ``afxsmc``: RECONSTRUCTION of the family of ref. [41], adaptive non-singular fixed-time SMC
  (nominal model).
* ``aftfosmc``: RECONSTRUCTION of the family of ref. [42], adaptive fractional-order terminal
  SMC (nominal model).
* ``tdc``: classic time-delay control, TDE + PD target dynamics (measurements only).
* ``tde-nftsmc``: TDE + nonsingular fast terminal SMC, Van/Ge/Ren 2016 structure
  (measurements only).
* ``ctc``: computed torque on a nominal model, an oracle when ``model_error = 0``.
"""

from __future__ import annotations

from .aftfosmc import AFtFoSMC
from .afxsmc import AFxSMC
from .base import Controller, ControlOutput
from .ctc import CTC
from .model_based import ModelBasedController
from .registry import (
    CONTROLLERS,
    check_controller_table,
    controller_name,
    controller_params,
    load_controller_class,
)
from .tdc import TDC
from .tde_nftsmc import TDENFTSMC
from .tdefxfsmc import TDEFxFSMC

__all__ = [
    "CONTROLLERS",
    "CTC",
    "TDC",
    "TDENFTSMC",
    "AFtFoSMC",
    "AFxSMC",
    "ControlOutput",
    "Controller",
    "ModelBasedController",
    "TDEFxFSMC",
    "check_controller_table",
    "controller_name",
    "controller_params",
    "load_controller_class",
]
