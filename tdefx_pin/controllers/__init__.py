"""Controllers: the paper's TDEFxFSMC, and the registry of names for ``--controller``."""

from __future__ import annotations

from typing import Any

from ..exceptions import ConfigError, unknown_choice
from .base import Controller, ControlOutput
from .tdefxfsmc import TDEFxFSMC

__all__ = ["CONTROLLERS", "ControlOutput", "Controller", "TDEFxFSMC", "make_controller"]

#: Controllers by CLI name.
CONTROLLERS: dict[str, type[Controller]] = {TDEFxFSMC.name: TDEFxFSMC}


def make_controller(name: str, **params: Any) -> Controller:
    """Build the controller registered as ``name`` with parameter overrides."""
    if name not in CONTROLLERS:
        raise ConfigError(unknown_choice("controller", name, CONTROLLERS))
    return CONTROLLERS[name](**params)
