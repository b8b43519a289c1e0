"""The one decorator of every engine kernel: compiled by numba when it can be, plain otherwise.

Every kernel of the engine (laws, plant arithmetic, sensing, scoring) is written once, as a
function over float64 arrays and scalars in the subset of Python that numba compiles. With
numba installed (``pip install 'tdefx-pin[fast]'``) :func:`kernel` returns ``numba.njit`` of
it, cached on disk (``cache=True``), so only the first run on a machine pays the compile time.
Without numba, or with the environment variable ``TDEFX_PIN_FAST=0``, it returns the function
itself: the same source then runs as plain Python and gives the same numbers (up to the
rounding of ``math`` against numba's libm calls, ~1e-16 relative).

The choice is made once per process, when the first kernel module is imported
(:func:`compiled`). numba's on-disk cache checks only the source file of a kernel itself, not
the files of the kernels it calls or inlines: a kernel whose callee changed would load its old
machine code. So when the compiled mode is chosen, :func:`drop_stale_cache` first deletes the
package's cached kernels if any source that defines a kernel changed since they were written.

Compiled kernels run without numba's reference counting of arrays (its ``_nrt`` option off)
unless they declare ``allocates=True``. Every slice a kernel takes or passes on is then a
plain view: with reference counting each one costs an atomic increment and decrement, and
the sensor's eleven views alone took 0.5 µs of a 2-DOF step (0.09 µs without). The rule
this sets: a kernel never creates an array (``np.empty``, ``np.zeros``, a copy); it works in
the arrays its caller passes.

A run compiles only the parts of the engine it uses. The kernels that reach an optional part
(joint friction, elastic joints, the drive stages) take a *path argument* for it: :data:`WITH`
(the default: the part may be on, the workspace says at run time) or :data:`WITHOUT` (the run
has none), and guard the part's branch with ``if part is not None``. numba compiles a kernel
per argument type, and it removes such a branch before typing when the argument is None (its
dead-branch pruning, which resolves ``x is not None`` of a None-typed argument), so the part's
kernels are never typed nor compiled for that run. Plain Python takes the same branches at run
time. :func:`tdefx_pin.engine.loop.path_entries` gives the loop its entry kernels for a run's
path.

Only the kernels Python calls (``entry=True``: the loop's and the batch's entry kernels, the
SOE step) get numba's Python wrapper and machine code of their own; the package's other
kernels, which only kernels call, are compiled without the wrapper and kept as LLVM IR that
the entry kernels link, optimise and emit once (:mod:`.inner`). No kernel gets numba's
C-callable wrapper: each wrapper is one more function per signature to type, lower and emit
on a first run. Kernels are not numba-inlined (``inline``): LLVM inlines the linked IR into
the entry kernel, while numba's inlining types and lowers a callee again at every call site.
"""

from __future__ import annotations

import hashlib
import importlib
import logging
import os
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar

__all__ = [
    "ENV_VAR",
    "SPEED_MODULES",
    "WITH",
    "WITHOUT",
    "compiled",
    "compiled_module",
    "disabled_by_env",
    "drop_stale_cache",
    "kernel",
    "memoised_typing",
    "notice_compiles",
    "path_of",
]

log = logging.getLogger(__name__)

#: Set to ``0`` (or ``off``, ``false``, ``no``) to run the kernels as plain Python.
ENV_VAR = "TDEFX_PIN_FAST"

F = TypeVar("F", bound=Callable[..., Any])
_mode: list[bool] = []

#: The modules whose inner kernels are compiled for speed: the laws (their fractional
#: operators loop over the SOE's poles) and the SOE step. The engine's other inner kernels,
#: whose loops run over the arm's joints, are compiled for size (:mod:`.inner`).
SPEED_MODULES = ("tdefx_pin.laws.", "tdefx_pin.engine.soe")

#: A path argument for a part of the engine the run may have (its kernels are compiled; the
#: workspace says at run time whether it is on).
WITH = True
#: A path argument for a part the run does not have: its branches are pruned before typing.
WITHOUT = None


def path_of(on: bool) -> bool | None:
    """The path argument for a part of the engine that is ``on`` (:data:`WITH`) or not."""
    return WITH if on else WITHOUT


def disabled_by_env() -> bool:
    """Whether ``TDEFX_PIN_FAST`` asks for plain Python (``0``, ``off``, ``false``, ``no``)."""
    return os.environ.get(ENV_VAR, "1").strip().lower() in {"0", "off", "false", "no"}


#: The former private name of :func:`disabled_by_env` (kept for callers not yet moved).
_disabled_by_env = disabled_by_env


def compiled() -> bool:
    """Whether this process runs the kernels compiled (decided on the first call)."""
    if not _mode:
        if disabled_by_env():
            _mode.append(False)
        else:
            try:
                import numba  # noqa: F401
            except ImportError:
                log.debug(
                    "numba is not installed; kernels run as plain Python "
                    "(pip install 'tdefx-pin[fast]' for the compiled engine)"
                )
                _mode.append(False)
            else:
                drop_stale_cache()
                _mode.append(True)
    return _mode[0]


@contextmanager
def notice_compiles(notify: Callable[[], None]) -> Iterator[None]:
    """Call ``notify()`` once, when numba starts compiling a kernel inside the block.

    A kernel loaded from numba's disk cache is no compile (numba announces only real ones,
    its ``numba:compile`` event), so a run whose kernels are all cached hears nothing. Plain
    Python (no numba, ``TDEFX_PIN_FAST=0``): nothing is ever compiled.
    """
    if not compiled():
        yield
        return
    from numba.core import event

    told: list[bool] = []

    class _FirstCompile(event.Listener):
        def on_start(self, ev: Any) -> None:
            if not told:
                told.append(True)
                notify()

        def on_end(self, ev: Any) -> None:
            pass

    with event.install_listener("numba:compile", _FirstCompile()):
        yield


@contextmanager
def memoised_typing() -> Iterator[None]:
    """Compiles inside the block type builtin calls through a memo (:mod:`.typing_memo`).

    Plain Python (no numba, ``TDEFX_PIN_FAST=0``): nothing is compiled, nothing to do.
    """
    if not compiled():
        yield
        return
    try:
        from .typing_memo import memoised_typing as memoised
    except ImportError as exc:  # a numba without the members the memo imports
        log.debug("typing memo unavailable: %s", exc)
        yield
        return
    with memoised():
        yield


_failed: dict[str, str] = {}


def compiled_module(module: str) -> ModuleType | None:
    """Return the compiled kernel module ``module`` (a dotted name), or None.

    None when the kernels run as plain Python (no numba, or ``TDEFX_PIN_FAST=0``), or when
    the module failed to import (logged once as a warning). The engine's and the laws' kernel
    modules are loaded through here (:func:`tdefx_pin.engine.kernels`,
    :func:`tdefx_pin.laws.load`), after :func:`compiled` dropped any stale cached kernels.
    """
    if disabled_by_env() or not compiled() or module in _failed:
        return None
    try:
        return importlib.import_module(module)
    except ImportError as exc:  # e.g. a numba that does not support the installed numpy
        _failed[module] = str(exc)
        logging.getLogger("tdefx_pin.engine").warning(
            "compiled kernels %s unavailable (%s); using numpy", module.rsplit(".", 1)[-1], exc
        )
        return None


#: A source that defines or decorates an engine kernel.
_KERNEL_SOURCE = re.compile(rb"@kernel\b|\bkernel\(")
#: The digest of the kernel sources the cached kernels were compiled from.
_STAMP = "kernels.sha256"


#: Sources that decide how the kernels are compiled and cached (relative to the package).
_COMPILER_SOURCES = frozenset(
    {"engine/inner.py", "engine/kernel_cache.py", "engine/typing_memo.py"}
)


def kernel_sources_digest(package: Path) -> str:
    """SHA-256 of every ``.py`` file under ``package`` that defines, decorates, compiles kernels."""
    digest = hashlib.sha256()
    for src in sorted(package.rglob("*.py")):
        text = src.read_bytes()
        if _KERNEL_SOURCE.search(text) or src.relative_to(package).as_posix() in _COMPILER_SOURCES:
            digest.update(str(src.relative_to(package)).encode() + b"\0" + text)
    return digest.hexdigest()


def _cache_folders(package: Path) -> tuple[Path, list[Path]]:
    """Where numba keeps the package's cached kernels: ``(folder of the stamp, folders)``.

    By default beside the sources (every ``__pycache__`` under ``package``); with
    ``NUMBA_CACHE_DIR`` set, numba keeps them there instead, one folder per source folder
    named ``<folder name>_<sha1 of its absolute path>`` (numba's ``UserProvidedCacheLocator``).
    """
    root = os.environ.get("NUMBA_CACHE_DIR", "")
    if not root:
        return package / "__pycache__", list(package.rglob("__pycache__"))
    sources = sorted({src.parent for src in package.rglob("*.py")} | {package})

    def mirrored(folder: Path) -> Path:
        path = os.path.abspath(folder)
        return Path(root) / f"{folder.name}_{hashlib.sha1(path.encode()).hexdigest()}"

    return mirrored(package), [mirrored(folder) for folder in sources]


def drop_stale_cache(package: Path | None = None) -> bool:
    """Delete numba's cached kernels of ``package`` if any kernel source changed since.

    The digest of the kernel sources is kept in ``kernels.sha256`` in the package's cache
    folder (``package/__pycache__``, or its folder under ``NUMBA_CACHE_DIR`` when that is
    set); when it differs, every ``*.nbi``/``*.nbc`` file of the package's cache folders goes
    and the new digest is written. A read-only install cannot be cleaned here: numba then
    caches in its user-wide folder, keyed by the source files' timestamps.

    Args:
        package: The package folder (default: ``tdefx_pin``).

    Returns:
        True when cached kernels were dropped (or there were none to keep).
    """
    package = package or Path(__file__).resolve().parents[1]
    home, folders = _cache_folders(package)
    stamp = home / _STAMP
    digest = kernel_sources_digest(package)
    try:
        if stamp.is_file() and not stamp.is_symlink() and stamp.read_text() == digest:
            return False
        for folder in folders:
            if folder.is_symlink() or not folder.is_dir():
                continue
            for old in [*folder.glob("*.nbi"), *folder.glob("*.nbc")]:
                old.unlink()
        home.mkdir(parents=True, exist_ok=True)
        tmp = stamp.with_name(f"{_STAMP}.{os.getpid()}.tmp")
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError as exc:  # a read-only install (see the docstring)
        log.debug("kernel cache not checked: %s", exc)
    return True


def kernel(
    fn: F | None = None,
    *,
    inline: bool = False,
    fastmath: Any = None,
    plain: Callable[..., Any] | None = None,
    allocates: bool = False,
    entry: bool | None = None,
) -> Any:
    """Decorate an engine kernel: ``numba.njit(cache=True)`` of it, or the function itself.

    Args:
        fn: The kernel (when used as ``@kernel``).
        inline: Ask numba to inline the kernel into its compiled callers (``inline="always"``):
            rarely worth it (see the module docstring); the package's kernels do not, and an
            inner kernel's pipeline leaves the inlining out (:mod:`.inner`): entry kernels
            and a plugin's inline it.
        fastmath: numba's ``fastmath`` flags (e.g. ``{"reassoc"}`` for a SIMD sum).
        plain: The body to run as plain Python instead of ``fn``: the same arithmetic as
            whole-array numpy operations, for the kernels whose scalar loops would be too slow
            uncompiled (the SOE step, :func:`tdefx_pin.engine.soe.advance`, and the symmetric
            eigenvalues of :func:`tdefx_pin.engine.truth.tde_condition`); tested equal.
        allocates: The kernel creates arrays, so it keeps numba's reference counting (slower
            views; see the module docstring). Call it from Python, not from another kernel.
        entry: The kernel is called from Python (the loop's entry kernels, the batch's, the
            SOE step of :mod:`tdefx_pin.fractional`), so numba builds its Python wrapper. By
            default the package's own kernels are inner kernels, which only other kernels
            call: compiled without it (:mod:`.inner`; a call from Python still works, through
            a twin compiled on that call), and every other kernel (a plugin's) is an entry.
            No kernel gets numba's C-callable wrapper (``cfunc``): nothing calls one from C.
    """

    def wrap(f: F) -> F:
        if not compiled():
            return plain if plain is not None else f  # type: ignore[return-value]

        options: dict[str, Any] = {"cache": True, "no_cfunc_wrapper": True}
        if inline:
            options["inline"] = "always"
        if fastmath is not None:
            options["fastmath"] = fastmath
        if not allocates:
            from .inner import without_refcounts

            options.update(without_refcounts())
        called_from_python = entry
        if called_from_python is None:  # the package's own kernels are inner, a plugin's not
            called_from_python = allocates or not f.__module__.startswith("tdefx_pin.")
        if not called_from_python:
            from .inner import inner_kernel

            for_size = not f.__module__.startswith(SPEED_MODULES)
            return inner_kernel(f, options, for_size)  # type: ignore[return-value]
        from .kernel_cache import dispatcher

        return dispatcher(f, options)

    return wrap if fn is None else wrap(fn)
