"""How a message names a setting: as the command line's flag or as the Python keyword.

The same check runs under ``tdefx-sim`` and under ``tp.simulate(...)``; its message should say
what to type where the user is. The command lines run inside :func:`command_line_wording`;
everywhere else (a script, a notebook) a message names the keyword arguments::

    lock_hint(["a", "b"])                 # lock=['a', 'b']          | --lock a,b
    setting_hint("log_every", 131)        # log_every=131            | --log-every 131
    controller_hint("alpha", "0.5,0.5")   # alpha=[0.5, 0.5]         | --set alpha=0.5,0.5
    scenario_param_hint("torque_limit")   # scenario_params={'torque_limit': VALUE} | --set ...
    scenario_hint("saturation")           # scenario="...,saturation" | --scenario ...,saturation
    out_directory()                       # directory                | --out directory
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator, Sequence
from typing import Any

__all__ = [
    "LAW_KEYS",
    "another_out",
    "command_line",
    "command_line_wording",
    "controller_hint",
    "label",
    "law_key_message",
    "lock_hint",
    "out_directory",
    "out_flag",
    "resume_hint",
    "resume_words",
    "robot_list_hint",
    "scenario_hint",
    "scenario_param_hint",
    "setting_hint",
]

_COMMAND_LINE = contextvars.ContextVar("tdefx_pin_command_line_wording", default=False)


@contextlib.contextmanager
def command_line_wording() -> Iterator[None]:
    """Word messages for the command line (``tdefx-sim``, ``tdefx-sweep``) inside the block."""
    token = _COMMAND_LINE.set(True)
    try:
        yield
    finally:
        _COMMAND_LINE.reset(token)


def command_line() -> bool:
    """Whether messages are worded for the command line."""
    return _COMMAND_LINE.get()


def label(flag: str, keyword: str) -> str:
    """``flag`` on the command line, else ``keyword`` (e.g. ``"--set"`` / ``"sets"``)."""
    return flag if command_line() else keyword


def out_flag() -> str:
    """A sweep's folder: ``--out`` on the command line, else ``out`` (``run_sweep``'s argument)."""
    return label("--out", "out")


def out_directory() -> str:
    """A result's folder: ``--out directory``, else ``directory`` (``SimulationResult.save``)."""
    return label("--out directory", "directory")


def robot_list_hint() -> str:
    """Where the runnable arms are listed: ``tdefx-sim --list`` or ``available_robots()``."""
    return label("tdefx-sim --list shows them", "tdefx_pin.available_robots() lists them")


def shipped_robot_hint(name: str) -> str:
    """How to run the shipped robot ``name`` from any folder: ``tdefx-sim NAME`` or load_robot."""
    return label(f"tdefx-sim {name}", f"tdefx_pin.load_robot({name!r})")


def _number_list(value: Any) -> str:
    """``"0.5,0.6"`` or ``[0.5, 0.6]`` as a Python literal: ``[0.5, 0.6]`` (a scalar as is)."""
    if isinstance(value, str) and "," in value:
        return "[" + ", ".join(v.strip() for v in value.split(",")) + "]"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(str(v) for v in value) + "]"
    return str(value)


def lock_hint(names: Sequence[str]) -> str:
    """How to lock ``names``: ``--lock a,b`` or ``lock=['a', 'b']`` (``load_robot``)."""
    if command_line():
        return f"--lock {','.join(names)}"
    return f"lock={list(names)!r} (load_robot)"


def setting_hint(key: str, value: Any) -> str:
    """A simulation setting: ``--log-every 131`` or ``log_every=131`` (``simulate``)."""
    if command_line():
        return f"--{key.replace('_', '-')} {value}"
    return f"{key}={_number_list(value)}"


def controller_hint(key: str, value: Any) -> str:
    """A controller parameter: ``--set alpha=0.5`` or ``alpha=0.5`` (the controller's keyword)."""
    if command_line():
        return f"--set {key}={value}"
    return f"{key}={_number_list(value)} (a keyword of the controller)"


#: Keys of a ``[controller]`` table that guess at choosing the law (no law has such a parameter).
LAW_KEYS: tuple[str, ...] = ("name", "controller", "law")


def law_key_message(key: str, value: Any) -> str:
    """``[controller] name = ...``: the law is chosen with ``--controller`` or ``controller=``."""
    name = value.strip() if isinstance(value, str) and value.strip() else None
    if command_line():
        how = f"--controller {name or 'NAME'}"
    else:
        shown = repr(name) if name else "NAME"
        how = (f"the controller argument: simulate(robot, tp.make_controller({shown})) or "
               f"resolve_spec(robot, controller={shown})")  # fmt: skip
    return (f"[controller] has no key {key!r}: the law is chosen with {how}; [controller] "
            "holds the law's parameters (e.g. alpha = 0.5)")  # fmt: skip


def scenario_param_hint(key: str, value: str = "VALUE") -> str:
    """A scenario parameter: ``--set key=VALUE`` or ``scenario_params={'key': VALUE}``."""
    if command_line():
        return f"--set {key}={value}"
    return f"scenario_params={{{key!r}: {value}}}"


def scenario_hint(component: str) -> str:
    """Adding a scenario component: ``--scenario ...,NAME`` or ``scenario="...,NAME"``."""
    if command_line():
        return f"--scenario ...,{component}"
    return f'scenario="...,{component}"'


def another_out() -> str:
    """Where else a sweep may go: ``another --out`` or ``another folder`` (``run_sweep(out=)``)."""
    return "another --out" if command_line() else "another folder"


def resume_words() -> str:
    """How to continue a sweep: ``--resume`` or ``resume=True`` (``run_sweep``)."""
    return "--resume" if command_line() else "resume=True"


def resume_hint() -> str:
    """How to finish an interrupted sweep: ``--resume`` or ``run_sweep(..., resume=True)``."""
    if command_line():
        return "run the same command with --resume"
    return "call run_sweep again with resume=True"
