"""numba's typing of calls to builtin functions, memoised while the engine's kernels compile.

numba types a call such as ``w[i]``, ``x * y`` or ``max(a, b)`` in a kernel by trying the
templates registered for the function one after another until one accepts the argument
types: ``w[i]`` on a float64 array first meets seven ``@overload`` templates (for strings,
character sequences, lists, tuples, typed lists and dicts) that each look up their cache,
keyed by the compile flags in force, before refusing. Lowering then resolves every call
again to find its implementation. On the paper's first run that is about 4 700 resolutions,
about 4 500 of which repeat an earlier one: about a fifth of the first run's compile.

Inside :func:`memoised_typing` numba's ``BaseFunction.get_call_type`` (the typing of a call
to a function type that is not a kernel: operators, builtins, numpy functions, ``@overload``
functions) answers a call it has answered before in the block from a memo. The key is all a
resolution reads: the function type (numba makes a new type object when a registry adds
templates to a function), the typing context, the target, the argument and keyword types
(literal values included), and the compile flags in force (an ``@overload`` may choose its
implementation by them). Only successful resolutions are kept: a failing one raises and is
tried again. The one side effect of a resolution that numba reads later is the implementation
it records on the function type for the signature's argument types (lowering looks it up by
them): a hit is taken only while that record is still the memo's, and otherwise resolved
again by numba (which records it), so lowering finds the implementation it finds without
the memo.
Kernels (numba's ``Dispatcher`` types) have their own typing and are never memoised, nor
are ``@overload`` functions that numba inlines (it keeps their typed IR per resolution).

The memo lives for the outermost block only: installed when it is entered, removed and
emptied when it is left (also when the block raises), so nothing outlives the compiles of one
warm-up. While a block is open the method is numba's for the whole process: a compile in
another thread resolves through the memo too (numba's compiler lock keeps compiles apart),
with the same answers; a nested block shares the outer one's memo and its ``check``. The engine's
warm-ups (:meth:`tdefx_pin.engine.runner.Engine.warm_up`, the batch's) compile inside one.
``TDEFX_PIN_TYPING_MEMO=0`` turns it off (numba's own resolution, the same kernels);
:func:`supported` checks that numba has the members it builds on (written against numba
0.68), and without them the block does nothing. ``check=True`` (for the tests) resolves every
hit again without the memo and raises :class:`MemoMismatchError` if the two answers differ.

Measured (the whole cold process of the main job, memo off against on, median of 4
interleaved repeats, 2026-12-25): 10.1 against 8.5 CPU s; the kernels' arrays are bit for bit
the same.

This module imports numba: :mod:`.jit` imports it only in the compiled mode.
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from numba.core import targetconfig
from numba.core.cpu_options import AbstractOptionValue
from numba.core.errors import InternalError
from numba.core.target_extension import get_local_target
from numba.core.types.functions import BaseFunction

__all__ = ["ENV_VAR", "MemoMismatchError", "MemoStats", "enabled", "memoised_typing", "supported"]

log = logging.getLogger(__name__)

#: Set to ``0`` (or ``off``, ``false``, ``no``) for numba's own resolution of every call.
ENV_VAR = "TDEFX_PIN_TYPING_MEMO"


class MemoMismatchError(RuntimeError):
    """A memoised resolution differs from numba's own (raised only with ``check=True``)."""


@dataclass
class MemoStats:
    """What the memo did in one outermost block."""

    hits: int = 0  #: resolutions answered from the memo
    misses: int = 0  #: resolutions numba computed (and the memo kept, when they succeeded)
    unkeyed: int = 0  #: resolutions of types numba cannot hash, left to numba
    checked: int = 0  #: hits resolved again by numba and found equal (``check=True``)


def supported() -> bool:
    """Whether numba has the members the memo builds on."""
    return (
        callable(getattr(BaseFunction, "get_call_type", None))
        and hasattr(targetconfig.ConfigStack, "top_or_none")
        and callable(getattr(BaseFunction, "get_impl_key", None))
        and callable(getattr(targetconfig.TargetConfig, "values", None))
    )


def enabled() -> bool:
    """Whether the memo is asked for (``TDEFX_PIN_TYPING_MEMO``) and numba supports it."""
    asked = os.environ.get(ENV_VAR, "1").strip().lower() not in {"0", "off", "false", "no"}
    return asked and supported()


def _hashable(value: Any) -> Any:
    """A compile flag's value as a key: numba's option objects by their ``encode()`` string.

    numba's option values (fastmath, inline, parallel options) are unhashable objects whose
    ``encode()`` gives their settings; equal strings are equal options.
    """
    if isinstance(value, AbstractOptionValue):
        return type(value).__name__, value.encode()
    return value


class _Memo:
    """The answers of one outermost block, and numba's resolution they stand in front of."""

    def __init__(self, original: Any, check: bool) -> None:
        self.original = original
        self.check = check
        self.answers: dict[Any, tuple[Any, Any]] = {}
        self.flag_keys: dict[int, tuple[Any, Any]] = {}  # id → (flags, key): flags kept alive
        self.stats = MemoStats()
        self.depth = 0  # blocks open on this memo
        self.method = _memoised(self)  # what stands in for numba's get_call_type

    def flags_key(self) -> Any:
        """The compile flags in force (numba's config stack) as a key: all their values.

        numba's own caches keep the flags object in their keys and so never change one in
        use; its key is computed once per object.
        """
        flags = targetconfig.ConfigStack.top_or_none()
        if flags is None:
            return None
        kept = self.flag_keys.get(id(flags))
        if kept is None or kept[0] is not flags:
            key = tuple(sorted((name, _hashable(v)) for name, v in flags.values().items()))
            kept = self.flag_keys[id(flags)] = (flags, key)
        return kept[1]

    def key(self, fnty: Any, context: Any, args: Any, kws: dict[str, Any]) -> Any:
        """Everything a resolution of ``fnty(*args, **kws)`` reads (the module docstring)."""
        target = get_local_target(context)
        return fnty, context, target, tuple(args), tuple(kws.items()), self.flags_key()


def _recorded(fnty: Any, sig: Any) -> Any:
    """The implementation numba recorded on ``fnty`` for ``sig``'s argument types, or None."""
    try:
        return fnty.get_impl_key(sig)
    except KeyError:
        return None


def _inlined(impl_key: Any) -> bool:
    """Whether numba records no implementation but the call's IR to inline (``inline=...``).

    An ``@overload`` that is inlined keeps, per resolution, the typed IR its call sites copy,
    and records a placeholder (an ``InternalError``) as the implementation: left to numba.
    """
    return isinstance(impl_key, InternalError)


def _compare(memo: _Memo, fnty: Any, call: tuple[Any, Any, Any], kept: tuple[Any, Any]) -> None:
    """Resolve ``call`` again as numba does; :class:`MemoMismatchError` unless ``kept``."""
    sig = memo.original(fnty, *call)
    if sig != kept[0] or _recorded(fnty, sig) != kept[1]:
        raise MemoMismatchError(f"{fnty}{tuple(call[1])}: memo {kept}, numba's {sig}")
    memo.stats.checked += 1


def _memoised(memo: _Memo) -> Any:
    """``BaseFunction.get_call_type`` in front of numba's, answering from ``memo``."""

    def get_call_type(self: Any, context: Any, args: Any, kws: dict[str, Any]) -> Any:
        try:
            key = memo.key(self, context, args, kws)
            kept = memo.answers.get(key)
        except TypeError:  # a type numba cannot hash: resolved as numba does
            memo.stats.unkeyed += 1
            return memo.original(self, context, args, kws)
        if kept is not None and _recorded(self, kept[0]) == kept[1]:
            memo.stats.hits += 1
            if memo.check:
                _compare(memo, self, (context, args, kws), kept)
            return kept[0]
        # not answered yet, or the implementation numba recorded for the signature's argument
        # types is another one now (a later resolution of other types gave the same ones)
        memo.stats.misses += 1
        sig = memo.original(self, context, args, kws)
        if sig is not None and not _inlined(impl_key := self.get_impl_key(sig)):
            memo.answers[key] = (sig, impl_key)
        return sig

    return get_call_type


_lock = threading.Lock()
_open: list[_Memo] = []  # the outermost block's memo while a block is open


def _install(check: bool) -> _Memo:
    """Open a block: the first one puts the memo in front of numba's resolution."""
    with _lock:
        if not _open:
            memo = _Memo(BaseFunction.get_call_type, check)
            BaseFunction.get_call_type = memo.method  # type: ignore[method-assign]
            _open.append(memo)
        _open[0].depth += 1
        return _open[0]


def _remove() -> None:
    """Close a block: the last one gives numba its own resolution back and drops the memo.

    Unless someone else replaced the method meanwhile: theirs is left in place (a warning).
    """
    with _lock:
        memo = _open[0]
        memo.depth -= 1
        if memo.depth:
            return
        _open.pop()
        if BaseFunction.get_call_type is memo.method:
            BaseFunction.get_call_type = memo.original  # type: ignore[method-assign]
        else:
            log.warning("numba's BaseFunction.get_call_type was replaced during a typing "
                        "memo block; left as it is")  # fmt: skip
        log.debug("typing memo: %d hits, %d misses", memo.stats.hits, memo.stats.misses)


@contextmanager
def memoised_typing(check: bool = False) -> Iterator[MemoStats]:
    """Memoise numba's typing of builtin calls inside the block (nothing if not :func:`enabled`).

    Args:
        check: Resolve every hit again without the memo and raise :class:`MemoMismatchError`
            when the answers differ (slower; for the tests). Taken from the outermost block.

    Yields:
        The outermost block's :class:`MemoStats` (all zero when the memo is off).
    """
    if not enabled():
        yield MemoStats()
        return
    memo = _install(check)
    try:
        yield memo.stats
    finally:
        _remove()
