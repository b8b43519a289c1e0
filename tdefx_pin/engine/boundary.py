"""The controller boundary for laws that run as Python: what they get and must return.

A controller without an engine kernel (a plugin's ``compute()``) gets, at each control
instant, a :class:`~tdefx_pin.measurement.Measurement` and a
:class:`~tdefx_pin.measurement.ReferenceSample` (copies: it cannot write into the engine) and
must return a :class:`~tdefx_pin.controllers.ControlOutput` whose ``u`` (and ``psi_hat``,
``s`` if given) are float arrays of shape (nv,). Anything else ends the run as failed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..controllers.base import Controller, ControlOutput
from ..measurement import ReferenceSample

__all__ = ["ControllerError", "checked_output"]


class ControllerError(Exception):
    """The controller raised in ``compute()`` or broke its output contract."""


def checked_output(
    controller: Controller, meas: Any, ref: ReferenceSample, n: int
) -> tuple[ControlOutput, NDArray[np.float64]]:
    """``controller.compute``, checked against the output contract; the torque as floats.

    Raises:
        ControllerError: ``compute()`` raised (chained), or its output is not a
            ``ControlOutput`` whose ``u`` (and ``psi_hat``, ``s`` if given) have shape (nv,).
    """
    name = controller.name or type(controller).__name__
    try:
        out = controller.compute(meas, ref)
    except Exception as exc:
        raise ControllerError(
            f"controller {name!r} raised {type(exc).__name__} in compute(): {exc}"
        ) from exc
    contract = (
        f"compute() must return a tdefx_pin.ControlOutput whose u (and psi_hat, s if given) "
        f"is a float array of shape (nv,) = ({n},)"
    )
    if not isinstance(out, ControlOutput):
        raise ControllerError(f"controller {name!r}: {contract}; got {type(out).__name__}")
    for key in ("u", "psi_hat", "s"):
        value = getattr(out, key)
        if key != "u" and value is None:
            continue
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.shape != (n,):
            got = "a non-numeric value" if arr is None else f"shape {arr.shape}"
            raise ControllerError(f"controller {name!r}: {contract}; got {key} of {got}")
    return out, np.asarray(out.u, dtype=float)
