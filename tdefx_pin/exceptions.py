"""One exception family for everything a user can get wrong.

Every message says what is wrong and how to fix it; where there is a set of valid
choices, the message lists them. The CLI turns any :class:`TdefxError` into one line
on stderr and exit code 2.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from typing import Any


class TdefxError(Exception):
    """Root of all errors raised by tdefx_pin for bad user input."""


class RobotLoadError(TdefxError, ValueError):
    """The robot (URDF path or example-robot-data name) cannot be loaded."""


class ConfigError(TdefxError, ValueError):
    """A setting (CLI flag, ``--set`` key, TOML file entry) is missing, unknown or invalid."""


class ParameterError(ConfigError):
    """A controller or scenario parameter is outside its valid range."""


class UnknownKeyError(TdefxError, KeyError):
    """A mapping of the results (``result.metrics``) has no such key; the message lists them.

    Also a ``KeyError``, so ``except KeyError`` and ``dict.get``-style code keep working; unlike
    a bare ``KeyError`` its text is the one-line message (with "Did you mean"), not a quoted key.
    """

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class MissingExtraError(TdefxError, ImportError):
    """An optional extra (``plot``: matplotlib) is not installed; the message names the pip command.

    Also an ``ImportError``, so code that catches a missing library that way still does.
    """


class ViewerError(TdefxError):
    """The Meshcat viewer cannot start, connect to its server, or write its output."""


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT, a notebook's kernel interrupt) or SIGTERM stopped a computation.

    Raised by :func:`tdefx_pin.simulate`, :func:`tdefx_pin.run_spec`, :func:`tdefx_pin.compare`
    and :func:`tdefx_pin.sweep.run_sweep`, so an interrupt stops a loop of runs as it stops any
    Python loop; what was computed is not lost: :attr:`result` holds it, with status
    ``"interrupted"`` (a stop that came after the control loop, while the result was scored,
    waits until it is complete: the result then has the status the run earned). Not a
    :class:`TdefxError` (nothing was wrong with the input); a subclass of
    ``KeyboardInterrupt``, so ``except Exception`` does not swallow it. The command line
    catches it, saves :attr:`result` and exits with code 3.

    Attributes:
        result: What was computed before the stop: a
            :class:`~tdefx_pin.result.SimulationResult` (the rows logged so far, every step
            done scored), a :class:`~tdefx_pin.compare.Comparison` (the runs so far, the last
            one interrupted) or a :class:`~tdefx_pin.sweep.SweepReport` (the rows recorded so
            far in ``summary.csv``); ``None`` when the stop came before anything was computed
            (while ``simulate``/``run_spec`` prepared the run, or ``compare`` its first one).
    """

    def __init__(self, message: str, result: Any) -> None:
        super().__init__(message)
        self.result: Any = result

    def __reduce__(self) -> tuple[type[RunInterrupted], tuple[str, Any]]:
        return type(self), (str(self), self.result)


def unknown_choice(kind: str, value: str, choices: Iterable[str]) -> str:
    """Build the message for an unknown name, listing close matches and all valid choices.

    A close match is looked for as written, then in lower case (``PANDA``: ``panda``).

    Args:
        kind: What was looked up, e.g. ``"controller"``.
        value: The name the user gave.
        choices: All valid names.

    Returns:
        A one-line message.
    """
    valid = sorted(choices)
    close = difflib.get_close_matches(value, valid, n=3, cutoff=0.6)
    if not close and isinstance(value, str):  # 'PANDA' for 'panda': compared in lower case
        lower = {c.lower(): c for c in reversed(valid)}
        close = [lower[c] for c in difflib.get_close_matches(value.lower(), list(lower), n=3,
                                                             cutoff=0.6)]  # fmt: skip
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    return f"unknown {kind} {value!r}.{hint} Valid choices: {', '.join(valid)}"


def comma_names(what: str, text: Any, example: str, choices: Iterable[str]) -> list[str]:
    """The names of the comma-separated list ``text``, each stripped, none of them empty.

    The one reading of a list of names (``--controllers tdc,ctc``, ``scenario
    uncertain,noise``); :func:`refuse_repeats` then refuses a name given twice.

    Args:
        what: How the message names the list, e.g. ``"--controllers"`` or ``"scenario"``.
        text: The list as given.
        example: A valid list, for the message (``"tdc,ctc"``).
        choices: The valid names (listed sorted, as :func:`unknown_choice` lists them).

    Raises:
        ConfigError: An empty name (``tdc,,ctc``, a trailing comma), naming the valid ones.
    """
    names = [n.strip() for n in str(text).split(",")]
    if not all(names):
        raise ConfigError(
            f"{what} {text!r} has an empty name; give names separated by commas, e.g. "
            f"{example}. Valid choices: {', '.join(sorted(choices))}"
        )
    return names


def refuse_repeats(what: str, text: Any, names: Sequence[str], noun: str, example: str) -> None:
    """Refuse a list of names (from :func:`comma_names`) that names one of them twice.

    Args:
        what: How the message names the list, e.g. ``"--controllers"``.
        text: The list as given.
        names: Its names.
        noun: What each name is, e.g. ``"controller"``.
        example: A valid list, for the message.

    Raises:
        ConfigError: The first name given twice (the same runs twice, or a scenario recorded
            under a name of its own).
    """
    twice = next((n for i, n in enumerate(names) if n in names[:i]), None)
    if twice is not None:
        raise ConfigError(
            f"{what} {text!r} names {twice!r} twice; give each {noun} once, e.g. {example}"
        )
