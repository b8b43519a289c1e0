"""The types :func:`tdefx_pin.simulate` and :func:`tdefx_pin.compare` take, checked first.

A Python caller who passes a path for the robot or a name for the controller gets one
:class:`~tdefx_pin.exceptions.ConfigError` saying what to pass instead (not an
``AttributeError`` from deep inside the run).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .exceptions import ConfigError

__all__ = ["check_poses", "check_progress", "check_robot", "check_run_setup", "check_simulate_args"]


def check_simulate_args(
    robot: Any,
    controller: Any,
    scenario: Any,
    settings: Any,
    *,
    scenario_params: Any = None,
    reference: Any = None,
    initial: Any = None,
    progress: Any = None,
) -> None:
    """Refuse an argument of :func:`tdefx_pin.simulate` of the wrong type, saying what fits.

    Raises:
        ConfigError: ``robot`` is not a :class:`~tdefx_pin.Robot`, ``controller`` not a
            :class:`~tdefx_pin.Controller`, ``scenario`` neither a name nor a
            :class:`~tdefx_pin.scenarios.Scenario`, ``settings`` not
            :class:`~tdefx_pin.SimulationSettings`, or ``scenario_params`` / ``initial`` not
            a mapping (``initial``: of ``q`` and ``dq``), ``reference`` no reference,
            or ``progress`` not callable (``poses``: :func:`check_poses`, in ``resolve_spec``).
    """
    from .controllers import Controller

    check_robot(robot, "simulate()")
    if not isinstance(controller, Controller):
        hint = (f": build it first, tdefx_pin.make_controller({controller!r})"
                if isinstance(controller, str) else "")  # fmt: skip
        if isinstance(controller, type) and issubclass(controller, Controller):
            hint = f": build it first, {controller.__name__}() (the class, called)"
        raise ConfigError(f"simulate() takes a Controller instance as controller, got "
                          f"{_kind(controller)}{hint}")  # fmt: skip
    check_run_setup(scenario, settings, scenario_params=scenario_params, reference=reference,
                    initial=initial, where="simulate()")  # fmt: skip
    check_progress(progress, "simulate()")


def check_robot(robot: Any, where: str) -> None:
    """Refuse a ``robot`` that is not a :class:`~tdefx_pin.Robot` (a name: load it first).

    Raises:
        ConfigError: Naming ``where`` (``"simulate()"``, ``"compare()"``) and what fits.
    """
    from .robot import Robot

    if not isinstance(robot, Robot):
        hint = f": load it first, tdefx_pin.load_robot({robot!r})" if isinstance(robot, str) else ""
        raise ConfigError(f"{where} takes a Robot (tdefx_pin.load_robot), got {_kind(robot)}"
                          + hint)  # fmt: skip


def check_run_setup(
    scenario: Any,
    settings: Any,
    *,
    scenario_params: Any = None,
    reference: Any = None,
    initial: Any = None,
    where: str,
) -> None:
    """Refuse a set-up argument of the wrong type, naming the call it was given to.

    :func:`tdefx_pin.simulate` and :func:`tdefx_pin.compare` (which hands them to every run)
    take the same ``scenario``, ``settings``, ``scenario_params``, ``reference``, ``initial``.

    Raises:
        ConfigError: As :func:`check_simulate_args`, naming ``where`` (``"compare()"``).
    """
    from .scenarios import Scenario, refuse_python_terms
    from .settings import SimulationSettings

    if not isinstance(scenario, (str, Scenario)):
        raise ConfigError(f"{where} takes a scenario name (e.g. 'uncertain') or a Scenario, "
                          f"got {_kind(scenario)}")  # fmt: skip
    if isinstance(scenario, Scenario):  # the run takes its values, not its Python methods
        refuse_python_terms(scenario)
    if settings is not None and not isinstance(settings, SimulationSettings):
        raise ConfigError(f"{where} takes settings as tdefx_pin.SimulationSettings (or "
                          f"keyword overrides such as duration=2.0), got "
                          f"{_kind(settings)}")  # fmt: skip
    for name, value in (("scenario_params", scenario_params), ("initial", initial)):
        if value is not None and not isinstance(value, Mapping):
            raise ConfigError(f"{where} takes {name} as a dict, got {_kind(value)}")
    _check_reference(reference, where)


def _check_reference(reference: Any, where: str) -> None:
    """Refuse a ``reference=`` the run cannot record: only a kind or a package reference.

    A run records its reference in its specification (``to_config()``) and samples it in
    blocks (``sample_block``); an object of the user's own with ``sample(t)`` has neither.
    """
    from .references import ExponentialReference, SinusoidReference

    if reference is None or isinstance(reference, (str, ExponentialReference, SinusoidReference)):
        return
    own = callable(getattr(reference, "sample", None))
    raise ConfigError(
        f"{where} takes reference as a kind ('exponential', 'sinusoid') or "
        f"tdefx_pin.ExponentialReference(...) or tdefx_pin.references.SinusoidReference(...), got "
        f"{_kind(reference)}"
        + ("; a reference of your own is not supported: a run records its reference so that "
           "it can be run again" if own else "")
    )  # fmt: skip


def check_progress(progress: Any, where: str) -> None:
    """Refuse a ``progress`` that is neither ``None`` nor callable (it is called mid-run).

    Raises:
        ConfigError: Naming ``where`` (``"simulate()"``) and what fits.
    """
    if progress is not None and not callable(progress):
        raise ConfigError(f"{where} takes progress as a callable that receives a "
                          f"tdefx_pin.Progress (e.g. tdefx_pin.TqdmProgress()) or None, got "
                          f"{_kind(progress)}")  # fmt: skip


def check_poses(robot: Any, poses: Any) -> tuple[Any, ...] | None:
    """``poses`` as a tuple of finite configurations of ``robot`` (``nq`` values each).

    An iterator or generator is read once, here: the tuple is what the run gets.

    Raises:
        ConfigError: Not a list of poses, empty, or a pose of another width or not finite.
    """
    import numpy as np

    if poses is None:
        return None
    if isinstance(poses, (str, bytes, Mapping)) or not hasattr(poses, "__iter__"):
        raise ConfigError(f"poses= takes a list of configurations [nq], got {_kind(poses)}")
    taken = tuple(poses)
    if not taken:
        raise ConfigError("poses= is empty: give one or more configurations [nq], or None for "
                          "the sampled ones")  # fmt: skip
    nq = robot.nq
    for i, pose in enumerate(taken):
        try:
            q = np.asarray(pose, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"poses= [{i}] is not a list of numbers: {_kind(pose)}") from None
        if q.shape != (nq,):
            raise ConfigError(f"poses= [{i}] has shape {q.shape}, but {robot.name} needs {nq} "
                              f"coordinates (robot.nq) per pose")  # fmt: skip
        if not np.all(np.isfinite(q)):
            raise ConfigError(f"poses= [{i}] is not finite: {q.tolist()}")
    return taken


def _kind(value: Any) -> str:
    """``value``'s type and a short repr of it, for a message."""
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= 60 else text[:57] + '...'}"
