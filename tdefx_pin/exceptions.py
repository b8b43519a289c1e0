"""One exception family for everything a user can get wrong.

Every message says what is wrong and how to fix it; where there is a set of valid
choices, the message lists them. The CLI turns any :class:`TdefxError` into one line
on stderr and exit code 2.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class TdefxError(Exception):
    """Root of all errors raised by tdefx_pin for bad user input."""


class RobotLoadError(TdefxError, ValueError):
    """The robot (URDF path or example-robot-data name) cannot be loaded."""


class ConfigError(TdefxError, ValueError):
    """A setting (CLI flag, ``--set`` key, TOML file entry) is missing, unknown or invalid."""


class ParameterError(ConfigError):
    """A controller or scenario parameter is outside its valid range."""


class ViewerError(TdefxError):
    """The Meshcat viewer cannot start, connect to its server, or write its output."""


def unknown_choice(kind: str, value: str, choices: Iterable[str]) -> str:
    """Build the message for an unknown name, listing close matches and all valid choices.

    Args:
        kind: What was looked up, e.g. ``"controller"``.
        value: The name the user gave.
        choices: All valid names.

    Returns:
        A one-line message.
    """
    valid = sorted(choices)
    close = difflib.get_close_matches(value, valid, n=3, cutoff=0.6)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    return f"unknown {kind} {value!r}.{hint} Valid choices: {', '.join(valid)}"
