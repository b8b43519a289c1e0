"""Controller names for ``--controller``, user plugins ``module:Class``, and their parameters.

A controller is named either by its registered name (``tdc``) or as ``module:Class`` (an
importable module) or ``path/to/file.py:Class`` (a Python file); the class must subclass
:class:`~tdefx_pin.controllers.Controller`.

Parameters come from ``[controller]`` tables (sidecar, ``--config``) and ``--set``. A plain
key (``kp``) applies to every selected controller that declares it; ``name.key`` (``tdc.kp``,
or a sub-table ``[controller.tdc]``) to that controller only, and wins over a plain key.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import shlex
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError, unknown_choice
from ..wording import LAW_KEYS, label, law_key_message
from .aftfosmc import AFtFoSMC
from .afxsmc import AFxSMC
from .base import Controller
from .ctc import CTC
from .tdc import TDC
from .tde_nftsmc import TDENFTSMC
from .tdefxfsmc import TDEFxFSMC

__all__ = [
    "CONTROLLERS",
    "check_controller_table",
    "controller_label",
    "controller_name",
    "controller_params",
    "load_controller_class",
    "plugin_label",
]

#: Controllers by CLI name, in the order ``--compare`` runs them.
CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls for cls in (TDEFxFSMC, AFxSMC, AFtFoSMC, TDC, TDENFTSMC, CTC)
}


#: Module name prefix of a plugin imported from a file (``path/file.py:Class``).
PLUGIN_MODULE_PREFIX = "tdefx_user_"


def controller_name(cls: type[Controller]) -> str:
    """The name a controller class is known by: its ``name``, else the class name.

    A class that is not the registered one but bears a registered name (a plugin, or a subclass
    of a built-in, whose ``name`` is ``tdefxfsmc``) is known by where it comes from instead,
    ``file.py:Class`` or ``module:Class``: its runs, logs and ``[controller.NAME]`` tables are
    never taken for the built-in's.
    """
    name = cls.name or cls.__name__
    if name in CONTROLLERS and CONTROLLERS[name] is not cls:
        return plugin_label(cls)
    return name


#: Module names of a user's script run as ``python script.py`` (``__mp_main__``: the same
#: script re-imported by a spawned worker process).
_SCRIPT_MODULES = ("__main__", "__mp_main__")


def plugin_label(cls: type[Controller]) -> str:
    """Where ``cls`` comes from: ``file.py:Class``, ``module:Class``, or ``Class``.

    A class of a controller file (``--controller path/file.py:Class``) or of the user's script
    (``python myscript.py``, module ``__main__``) is named by the file's base name,
    ``file.py:Class``; a class of a script without a file (a notebook, ``python -c``) by its
    class name alone (unless that is a built-in's name); any other by its ``module:Class``.
    """
    module = sys.modules.get(cls.__module__)
    file = getattr(module, "__file__", None)
    from_file = cls.__module__.startswith(PLUGIN_MODULE_PREFIX)
    if (from_file or cls.__module__ in _SCRIPT_MODULES) and isinstance(file, str) and file:
        return f"{Path(file).name}:{cls.__qualname__}"
    if cls.__module__ in _SCRIPT_MODULES and cls.__qualname__ not in CONTROLLERS:
        return cls.__qualname__
    return f"{cls.__module__}:{cls.__qualname__}"


def controller_label(controller: Controller) -> str:
    """The name a controller instance is reported by (:func:`controller_name` of its class)."""
    return controller_name(type(controller))


def load_controller_class(spec: str) -> type[Controller]:
    """Resolve a registered name, ``module:Class`` or ``path/to/file.py:Class``.

    Raises:
        ConfigError: Unknown name, unimportable module or file, missing class, or a class
            that is not a :class:`Controller`.
    """
    if spec in CONTROLLERS:
        return CONTROLLERS[spec]
    if ":" not in spec:
        raise ConfigError(
            unknown_choice("controller", spec, CONTROLLERS)
            + " (or your own as module:Class or path/to/file.py:Class)"
        )
    where, _, cls_name = spec.rpartition(":")
    module = _import(where, spec)
    cls = getattr(module, cls_name, None)
    if cls is None:
        found = [k for k, v in vars(module).items() if _is_controller(v)]
        raise ConfigError(
            f"{where!r} has no class {cls_name!r}"
            + (f". Controllers in it: {', '.join(sorted(found))}" if found else "")
        )
    if not _is_controller(cls):
        raise ConfigError(
            f"{spec!r} is not a controller: subclass tdefx_pin.Controller and implement "
            "reset() and compute()"
        )
    return cls


def _is_controller(obj: Any) -> bool:
    return inspect.isclass(obj) and issubclass(obj, Controller) and not inspect.isabstract(obj)


def _import(where: str, spec: str) -> Any:
    path = Path(where)
    if where.endswith(".py") or "/" in where or "\\" in where:
        if not path.is_file():
            raise ConfigError(f"controller file {where!r} (from {spec!r}) does not exist")
        # The same name in every process (hash() of a str is salted per process): numba's
        # on-disk cache of a plugin's kernels re-imports their module by this name.
        digest = hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:16]
        name = f"{PLUGIN_MODULE_PREFIX}{path.stem}_{digest}"
        if name in sys.modules:
            return sys.modules[name]
        module_spec = importlib.util.spec_from_file_location(name, path)
        if module_spec is None or module_spec.loader is None:  # pragma: no cover
            raise ConfigError(f"cannot import controller file {where!r}")
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[name] = module
        try:
            module_spec.loader.exec_module(module)
        except BaseException as exc:  # exit() or CancelledError too; a Ctrl-C stays a Ctrl-C
            del sys.modules[name]
            if isinstance(exc, KeyboardInterrupt):
                raise
            raise ConfigError(  # chained: --debug shows the plugin's own traceback
                f"importing controller file {where!r} failed: {type(exc).__name__}: {exc}"
                + _missing_module_hint(exc, path)
            ) from exc
        return module
    try:
        return importlib.import_module(where)
    except ImportError as exc:
        raise ConfigError(
            f"cannot import controller module {where!r} (from {spec!r}): {exc}. "
            "Give an importable module or a path to a .py file"
        ) from exc
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # the module itself fails while it is imported (exit() too)
        raise ConfigError(
            f"importing controller module {where!r} failed: {type(exc).__name__}: {exc}"
        ) from exc


def _missing_module_hint(exc: BaseException, file: Path) -> str:
    """How to make the module a controller file imports findable: its folder on PYTHONPATH.

    A controller file is imported alone: its folder is never put on ``sys.path`` (a file's
    neighbours are not imported unless the user says so), so ``import plugins`` beside it fails
    until the user names that folder. Empty for any other error.
    """
    if not isinstance(exc, ModuleNotFoundError) or not exc.name:
        return ""
    top = exc.name.partition(".")[0]
    folder = str(file.parent)
    if (file.parent / f"{top}.py").is_file() or (file.parent / top).is_dir():
        how = label(
            f"run with PYTHONPATH={shlex.quote(folder)}",
            f"sys.path.insert(0, {folder!r}) first (or PYTHONPATH={shlex.quote(folder)})",
        )
        return (
            f"; {top!r} is beside it in {folder!r}, but a controller file's folder is not "
            f"searched: {how}"
        )
    how = label("run with PYTHONPATH=FOLDER", "sys.path.insert(0, FOLDER) first")
    return f"; if {top!r} is a module of yours, {how} (FOLDER: the one holding it), else install it"


def check_controller_table(
    section: Mapping[str, Any],
    selected: Iterable[type[Controller]],
    *,
    bare: str = "declared",
) -> None:
    """Refuse a key of a ``[controller]`` table that no controller it names declares.

    Every ``[controller.NAME]`` sub-table and ``NAME.key`` entry is checked against NAME's
    ``PARAMS``, whether or not NAME runs (a wrong key would otherwise wait for the run, or
    the sweep, that uses NAME). A plain ``key``: with ``bare="declared"`` (a sidecar: a
    parameter for every controller that declares it) any registered or ``selected``
    controller may declare it; with ``bare="selected"`` (a ``--config`` file, like ``--set``)
    one of the ``selected`` controllers must.

    Args:
        section: The ``[controller]`` table: plain keys, ``name.key`` keys, ``name`` tables.
        selected: The controllers of the invocation (the one that runs first).
        bare: ``"declared"`` or ``"selected"``, the rule for plain keys.

    Raises:
        ConfigError: The first key refused, naming the valid ones ("Did you mean").
    """
    selected = tuple(selected)
    classes = {controller_name(c): c for c in (*CONTROLLERS.values(), *selected)}
    plain_ok = {s.name for c in (classes.values() if bare == "declared" else selected)
                for s in c.PARAMS}  # fmt: skip
    for key, value in section.items():
        if isinstance(value, Mapping):
            if key not in classes:
                raise ConfigError(unknown_choice("[controller.NAME] table", key, classes))
            _check_own_keys(key, value, classes[key])
            continue
        name, dot, param = key.rpartition(".")
        if dot:
            if name not in classes:
                raise ConfigError(unknown_choice(f"controller in key {key!r}", name, classes))
            _check_own_keys(name, {param: value}, classes[name])
        elif key in LAW_KEYS:
            raise ConfigError(law_key_message(key, value))
        elif key not in plain_ok and bare == "selected":
            names = ", ".join(dict.fromkeys(controller_name(c) for c in selected))
            raise ConfigError(
                unknown_choice("controller parameter", key, plain_ok)
                + f" (the parameters of {names}, which run; a key of another law goes in "
                "its [controller.NAME] table)"
            )
        elif key not in plain_ok:
            raise ConfigError(unknown_choice("controller parameter", key, plain_ok))


def _check_own_keys(name: str, table: Mapping[str, Any], cls: type[Controller]) -> None:
    """Refuse a key of ``[controller.name]`` that ``cls`` does not declare."""
    own_keys = {s.name for s in cls.PARAMS}
    for key in table:
        if key not in own_keys:
            raise ConfigError(unknown_choice(f"{name} parameter", key, own_keys))


def controller_params(
    cls: type[Controller],
    *sections: Mapping[str, Any],
    known: Iterable[type[Controller]] = (),
) -> dict[str, Any]:
    """The overrides in ``[controller]`` tables that apply to ``cls``, later tables winning.

    Within one table a ``name.key`` entry (or a ``[controller.name]`` sub-table) wins over a
    plain ``key``; across tables (sidecar, then ``--config``, then ``--set``) the later wins.

    Args:
        cls: The controller class being built.
        *sections: ``[controller]`` tables, lowest precedence first: plain keys, ``name.key``
            keys and ``name`` sub-tables.
        known: Other controller classes whose keys are legitimate here (a plain key declared
            by none of ``cls``, ``known`` and the registry is an error).

    Raises:
        ConfigError: A plain key no known controller declares, or a key of a
            ``[controller.NAME]`` table that NAME does not declare
            (:func:`check_controller_table`).
    """
    own = controller_name(cls)
    own_keys = {s.name for s in cls.PARAMS}
    out: dict[str, Any] = {}
    for section in sections:
        check_controller_table(section, (cls, *known))
        plain: dict[str, Any] = {}
        specific: dict[str, Any] = {}
        for key, value in section.items():
            if isinstance(value, Mapping):
                if key == own:
                    specific.update(value)
                continue
            name, dot, param = key.rpartition(".")
            if dot and name == own:
                specific[param] = value
            elif not dot and key in own_keys:
                plain[key] = value
        out.update(plain)
        out.update(specific)
    return out
