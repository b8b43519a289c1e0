"""Reading TOML files (robot sidecars and ``--config`` files) with clear errors."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .exceptions import ConfigError, unknown_choice
from .scenarios import FLAG_PARAMS
from .wording import LAW_KEYS, law_key_message

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "FLAG_KEYS",
    "MAX_TOML_BYTES",
    "MAX_TOML_DEPTH",
    "SECTIONS",
    "TEXT_KEYS",
    "check_keys",
    "check_sections",
    "check_value_types",
    "nesting_depth",
    "parse_toml_bytes",
    "read_bounded",
    "read_toml",
    "toml_tables",
]

#: Largest TOML file read (sidecar or ``--config``) [bytes]; real ones are a few kB.
MAX_TOML_BYTES = 1_000_000
#: Deepest nesting of tables/arrays accepted in a TOML file (the shipped ones nest 5 deep).
MAX_TOML_DEPTH = 16

#: Sections a sidecar or ``--config`` file may hold.
SECTIONS: tuple[str, ...] = (
    "robot",
    "initial",
    "reference",
    "simulation",
    "controller",
    "scenario",
)


def read_toml(path: str | Path, what: str = "config file", follow: bool = True) -> dict[str, Any]:
    """Read a TOML file whose top level may only hold :data:`SECTIONS` tables.

    ``what`` names the file in error messages (``"config file"``, ``"robot sidecar"``);
    ``follow=False`` refuses a symbolic link (a file from outside, e.g. beside a rerun's URDF).
    """
    path = Path(path)
    return toml_tables(read_bounded(path, MAX_TOML_BYTES, what, follow), path, what)


def toml_tables(raw: bytes, path: Path, what: str) -> dict[str, Any]:
    """The checked tables of a TOML file's bytes ``raw`` (read from ``path``): as read_toml."""
    data = parse_toml_bytes(raw, str(path), what)
    check_sections(data, f"section in {path.name}", f"{path.name}: [{{}}] must be a table")
    for name, section in data.items():
        check_value_types(section, name, path.name)
    return data


def parse_toml_bytes(raw: bytes, name: str, what: str) -> dict[str, Any]:
    """Parse TOML text ``raw`` (read from ``name``): the one place a TOML file is parsed.

    Nesting is bounded like a JSON file's (:func:`tdefx_pin.safe_io.parse_json_bytes`):
    ``tomllib`` recurses once per nested array or inline table, so ``alpha = [[[...]]]`` 400
    deep (822 bytes) would end in a ``RecursionError``; that error, and any result nested more
    than :data:`MAX_TOML_DEPTH` deep (dotted keys ``a.b.c...`` nest without recursing), are
    refused here, before anything walks the tables.

    Args:
        raw: The file's bytes.
        name: The file, for messages.
        what: What the file is, for messages (``"config file"``, ``"profile"``).

    Raises:
        ConfigError: Not UTF-8, not valid TOML, or nested too deep.
    """
    too_deep = ConfigError(
        f"{what} {name!r} nests tables/arrays more than {MAX_TOML_DEPTH} deep (a settings "
        "file needs at most 5): give the right file"
    )
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{what} {name!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise too_deep from None
    if nesting_depth(data) > MAX_TOML_DEPTH:
        raise too_deep
    return data


def nesting_depth(value: Any) -> int:
    """How deep dicts and lists nest in ``value`` (a scalar 0, ``{"a": [1]}`` 2); no recursion."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            item = list(item.values())
        elif not isinstance(item, list):
            continue
        deepest = max(deepest, depth + 1)
        stack.extend((child, depth + 1) for child in item)
    return deepest


def check_sections(data: Mapping[str, Any], what: str, not_table: str) -> None:
    """The one check of a config's top level: only :data:`SECTIONS`, each a table.

    Used for a ``--config`` file (:func:`read_toml`) and for the ``config=`` tables of
    :func:`tdefx_pin.resolve_spec`, so a misspelt table (``[simulaton]``) is refused in both,
    never silently ignored.

    Args:
        data: The tables by name.
        what: What a name is, for the message (``"section in run.toml"``).
        not_table: The message's start for a value that is not a table, ``{}`` the name.

    Raises:
        ConfigError: An unknown name ("Did you mean"), or a value that is not a table.
    """
    check_keys(data, SECTIONS, what)
    for name, section in data.items():
        if not isinstance(section, Mapping):
            raise ConfigError(f"{not_table.format(name)}, got {section!r}")


#: Keys whose TOML value is text (a list of text for ``[robot] lock``), by section: checked
#: where they land (``acceleration`` against its choices, ``kind`` against the reference kinds,
#: ``lock`` as joint names), so the rule below leaves them to those checks.
TEXT_KEYS: dict[str, tuple[str, ...]] = {
    "reference": ("kind",),
    "robot": ("lock",),
    "scenario": ("measure_side",),
    "simulation": ("acceleration",),
}

#: Keys whose TOML value is a true/false switch (a boolean, or 1 / 0), by section.
FLAG_KEYS: dict[str, tuple[str, ...]] = {"scenario": FLAG_PARAMS}


def check_value_types(table: Mapping[str, Any], section: str, where: str) -> None:
    """The one rule for the type of every value of a TOML table: typed as it is written.

    A value is a number (an integer or a float, or a list of them) but for the keys of
    :data:`TEXT_KEYS` (text, checked where it lands) and :data:`FLAG_KEYS` (a boolean, or
    1 / 0). TOML has types, so ``"3"`` (text) and ``true`` are never numbers; sub-tables
    (``[controller.tdc]``, ``[reference]`` terms) follow the same rule. (The command line's
    ``--set`` values are text, parsed as numbers where they land.)

    Raises:
        ConfigError: The first value of the wrong type, naming its file, section and key.
    """
    for key, value in table.items():
        name = f"[{section}] {key}"
        if isinstance(value, dict):
            check_value_types(value, f"{section}.{key}", where)
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for i, item in enumerate(value):
                check_value_types(item, f"{section}] {key}[{i}", where)
        elif key in TEXT_KEYS.get(section, ()):
            continue
        elif section == "controller" and key in LAW_KEYS:  # the key is refused, whatever its type
            raise ConfigError(f"{where}: {law_key_message(key, value)}")
        elif key in FLAG_KEYS.get(section, ()):
            if not (isinstance(value, bool) or value in (0, 1)):
                raise ConfigError(f"{where}: {name} must be true or false, got {_toml(value)}")
        elif not _number(value):
            raise ConfigError(
                f"{where}: {name} = {_toml(value)} must be a number or a list of numbers; in TOML, "
                'true/false and quoted text are not numbers (write 3, not "3")'
            )


def _toml(value: Any) -> str:
    """``value`` as TOML writes it (``true``, ``"3"``), for a message."""
    return json.dumps(value, default=str, ensure_ascii=False)


def _number(value: Any) -> bool:
    """An integer or a float (never a boolean), or a non-nested list of them."""
    if isinstance(value, list):
        return all(_number(v) and not isinstance(v, list) for v in value)
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def read_bounded(path: Path, limit: int, what: str, follow: bool = True) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``limit`` bytes.

    A directory, FIFO, device or socket is refused before it is opened (a FIFO would block,
    ``/dev/zero`` never ends), and at most ``limit + 1`` bytes are ever read
    (:func:`tdefx_pin.safe_io.read_regular_file`, in the words of a settings file);
    ``follow=False``: a symbolic link is refused too (opened ``O_NOFOLLOW``).

    Raises:
        ConfigError: Missing, not a regular file, unreadable, or larger than ``limit``.
    """
    from .safe_io import read_regular_file  # numpy-free start-up: toml_files is read early

    return read_regular_file(
        path, limit, what, follow=follow, kind_hint="; give a TOML file",
        size_hint="a settings file is a few kB: give the right file",
    )  # fmt: skip


def check_keys(table: Mapping[str, Any], valid: Iterable[str], what: str) -> None:
    """Raise :class:`ConfigError` naming the first key of ``table`` not in ``valid``."""
    valid = tuple(valid)
    for key in table:
        if key not in valid:
            raise ConfigError(unknown_choice(what, key, valid))


def merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """Merge two two-level config dicts; ``top`` wins key by key inside each section."""
    out = {k: dict(v) for k, v in base.items()}
    for k, v in top.items():
        out.setdefault(k, {}).update(v)
    return out
