"""The controller boundary for laws that run as Python: what they get and must return.

A controller without an engine kernel (a plugin's ``compute()``) gets, at each control
instant, a :class:`~tdefx_pin.measurement.Measurement` and a
:class:`~tdefx_pin.measurement.ReferenceSample` (copies: it cannot write into the engine) and
must return a :class:`~tdefx_pin.controllers.ControlOutput` whose ``u`` (and ``psi_hat``,
``s`` if given) are real arrays of shape (nv,), ``psi_hat`` and ``s`` finite
(:func:`non_finite_output`: a NaN estimate is never scored as a 0 error); after the run its
``diagnostics()`` must be JSON data (:func:`checked_diagnostics`). Anything else, an error
raised in either (even ``SystemExit``), ends the run as failed: the rows logged so far are
kept. A plugin with its own kernel is behind the same boundary in ``engine_law()``, the
kernel's first (warm-up) call, its outputs and ``absorb_engine_state()``
(:func:`checked_call`): an error there fails the run too.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..controllers.base import Controller, ControlOutput
from ..controllers.registry import controller_label
from ..measurement import ReferenceSample

log = logging.getLogger(__name__)

__all__ = [
    "PLUGIN_ERRORS",
    "ControllerError",
    "checked_call",
    "checked_diagnostics",
    "checked_output",
    "non_finite_output",
]


class ControllerError(Exception):
    """The controller raised in ``compute()`` or broke its output contract."""


#: What a plugin may raise that ends its run as failed: anything, ``SystemExit`` (an
#: ``exit()`` in a plugin must not end the program with its run unsaved) and other
#: ``BaseException`` subclasses (``asyncio.CancelledError``, a test framework's) included, but
#: a Ctrl-C or a stop (``KeyboardInterrupt`` and its subclasses), which interrupts the run as
#: everywhere: every ``except PLUGIN_ERRORS`` follows an ``except KeyboardInterrupt: raise``.
PLUGIN_ERRORS = (BaseException,)

#: numpy dtype kinds of a real number (integers and floats; not bool, complex, object, str).
_REAL_KINDS = "iuf"


def checked_call(controller: Controller, where: str, call: Callable[[], Any]) -> Any:
    """``call()``, a hook of ``controller`` (``engine_law()``, ``absorb_engine_state()``, ...).

    Raises:
        ControllerError: ``call()`` raised (chained; ``SystemExit`` too), naming the
            controller and ``where``.
    """
    try:
        return call()
    except KeyboardInterrupt:
        raise
    except PLUGIN_ERRORS as exc:
        name = controller_label(controller)
        raise ControllerError(
            f"controller {name!r} raised {type(exc).__name__} in {where}: {exc}"
        ) from exc


def checked_output(
    controller: Controller, meas: Any, ref: ReferenceSample, n: int
) -> tuple[ControlOutput, NDArray[np.float64]]:
    """``controller.compute``, checked against the output contract; the torque as floats.

    Raises:
        ControllerError: ``compute()`` raised (chained; ``SystemExit`` too), or its output is
            not a ``ControlOutput`` whose ``u`` (and ``psi_hat``, ``s`` if given) are real
            arrays of shape (nv,) (integers or floats: never complex, bool, strings or objects,
            which numpy would convert silently).
    """
    name = controller_label(controller)
    try:
        out = controller.compute(meas, ref)
    except KeyboardInterrupt:
        raise
    except PLUGIN_ERRORS as exc:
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
        wrong = _not_real_vector(value, n)
        if wrong:
            raise ControllerError(f"controller {name!r}: {contract}; got {key} of {wrong}")
        if key != "u":  # a non-finite u is the act kernel's (the run diverges)
            bad = non_finite_output(controller, key, np.asarray(value, dtype=float))
            if bad is not None:
                raise bad
    return out, np.asarray(out.u, dtype=float)


def non_finite_output(
    controller: Controller, key: str, values: NDArray[np.float64]
) -> ControllerError | None:
    """The error of an estimate ``psi_hat`` (or sliding variable ``s``) that is not finite.

    A NaN or infinite Ψ̂ has no error to score (the accumulator's max would skip it, a 0 in
    the log would read as a perfect estimate): the run fails at that step, keeping the rows
    logged before. None when every entry of ``values`` is finite.
    """
    bad = ~np.isfinite(values)
    if not bad.any():
        return None
    which = ", ".join(f"{values[i]} on joint index {i}" for i in np.flatnonzero(bad)[:3])
    return ControllerError(
        f"controller {controller_label(controller)!r} returned a non-finite {key} ({which}; "
        f"it must be finite: a value that is not a number cannot be scored)"
    )


def _not_real_vector(value: Any, n: int) -> str:
    """What keeps ``value`` from being a real array of shape (n,), in words; "" if nothing."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # e.g. a ragged list
        return "a non-numeric value"
    if arr.dtype.kind not in _REAL_KINDS:
        return f"dtype {arr.dtype} ({type(value).__name__})"
    if arr.shape != (n,):
        return f"shape {arr.shape}"
    return ""


def checked_diagnostics(controller: Controller, call: Callable[[], Any]) -> dict[str, Any]:
    """``call()`` (the controller's or its kernel's diagnostics), checked to be JSON data.

    The counters go into ``summary.json``: a dict with string keys whose values are numbers
    (Python or numpy, real), strings, booleans, None, or lists, tuples, real arrays and dicts
    of those.

    Raises:
        ControllerError: ``call()`` raised (chained; ``SystemExit`` too), or returned something
            else (the message names the first offending key and its type).
    """
    name = controller_label(controller)
    try:
        values = call()
    except KeyboardInterrupt:
        raise
    except PLUGIN_ERRORS as exc:
        raise ControllerError(
            f"controller {name!r} raised {type(exc).__name__} in diagnostics(): {exc}"
        ) from exc
    wrong = _not_json(values, "diagnostics()")
    if wrong or not isinstance(values, Mapping):
        raise ControllerError(
            f"controller {name!r}: diagnostics() must return a dict of numbers, strings, "
            f"booleans, None and lists or dicts of them; got {wrong or type(values).__name__}"
        )
    return dict(values)


def merge_counters(into: dict[str, Any], counters: Mapping[str, Any], name: str) -> None:
    """Add a controller's ``counters`` to ``into``, never over a value the run measured.

    A counter named like one already there (a plugin's ``energy_balance_residual`` or
    ``rms_error``) would replace the number the run measured: it is kept as
    ``diagnostics.<key>`` instead, with a warning.
    """
    for key, value in counters.items():
        if key in into:
            log.warning(
                "controller %r: its diagnostics() key %r is a measured value's name; kept "
                "as 'diagnostics.%s' (the measured value is the run's own)", name, key, key,
            )  # fmt: skip
            key = f"diagnostics.{key}"
        into[key] = value


def _not_json(value: Any, where: str) -> str:
    """The first part of ``value`` summary.json cannot hold, as ``where: type``; "" if none."""
    if value is None or isinstance(value, (bool, int, float, str, np.bool_, np.integer,
                                           np.floating)):  # fmt: skip
        return ""
    if isinstance(value, np.ndarray):
        return "" if value.dtype.kind in "b" + _REAL_KINDS else f"{where}: array of {value.dtype}"
    if isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            wrong = _not_json(item, f"{where}[{i}]")
            if wrong:
                return wrong
        return ""
    if isinstance(value, Mapping):
        for key, item in value.items():
            if not isinstance(key, str):
                return f"{where}: key {key!r} of type {type(key).__name__} (keys are strings)"
            wrong = _not_json(item, f"{where}[{key!r}]")
            if wrong:
                return wrong
        return ""
    return f"{where}: {type(value).__name__}"
