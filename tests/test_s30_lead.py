"""A law's parameter declarations are checked where it is first made (outside check s30, G0/G3).

A plugin parameter named ``duration`` took ``--duration 0.1`` for itself and the run ran the
default 10 s, status ok; one named ``viscous`` took ``--set viscous=...`` from the scenario.
"""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.controllers.registry import CONTROLLERS
from tdefx_pin.exceptions import ParameterError
from tdefx_pin.parameters import ParamSpec


def _law(*params: ParamSpec) -> type[tp.Controller]:
    class Law(tp.Controller):
        name = "law"
        PARAMS = params

        def reset(self, n_dof: int, dt: float, horizon: float) -> None:
            self.n = n_dof

        def compute(self, meas, ref):  # type: ignore[no-untyped-def]
            return tp.ControlOutput(u=np.zeros(self.n))

    return Law


_TAKEN = [("duration", "simulation"), ("seed", "simulation"), ("viscous", "scenario"),
          ("armature", "robot")]  # fmt: skip


@pytest.mark.parametrize(("name", "section"), _TAKEN)
def test_a_parameter_named_like_a_setting_is_refused_in_python(name: str, section: str) -> None:
    law = _law(ParamSpec(name, 1.0, 0.0, None))
    with pytest.raises(ParameterError, match=f"'{name}' is already a {section} setting's name"):
        law()


def test_a_repeated_or_dotted_name_is_refused() -> None:
    with pytest.raises(ParameterError, match="declares 'kp' twice"):
        _law(ParamSpec("kp", 1.0), ParamSpec("kp", 2.0))()
    with pytest.raises(ParameterError, match="is a Python identifier"):
        ParamSpec("a.b", 1.0)


def test_every_built_in_law_passes_its_own_declaration_check() -> None:
    names = list(CONTROLLERS)
    assert len(names) >= 6
    for name in names:
        law = tp.make_controller(name)
        assert {s.name for s in law.PARAMS} == set(law.params)
