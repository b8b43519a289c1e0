"""numba's typing of builtin calls is memoised inside the engine's warm-ups, and changes nothing.

:mod:`tdefx_pin.engine.typing_memo` answers a resolution numba already made in the block from
a memo. Checked: on the paper's first run (an empty kernel cache, a fresh process) every hit,
resolved again by numba, gives the same signature and implementation; the arrays are bit for
bit those of a first run with the memo off; numba's own resolution is back after the
outermost block; a hit whose implementation record numba has since changed is resolved by
numba again; and ``TDEFX_PIN_TYPING_MEMO=0`` leaves numba alone.
"""

from __future__ import annotations

import json
import operator
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdefx_pin.engine.jit import compiled

from .conftest import ROOT

pytestmark = pytest.mark.skipif(not compiled(), reason="needs the compiled engine (numba)")

#: The paper's arm briefly (friction on), from an empty kernel cache: argv[2] "check" inside a
#: checking memo block of its own, "engine" inside the engine's own block alone. Prints the
#: memo's counts (the engine's from its debug line) as JSON; saves the time series into argv[1].
_RUN = """
import json, logging, sys
import numpy as np
import tdefx_pin as tp
from tdefx_pin.engine import typing_memo
from numba.core.types.functions import BaseFunction

class Lines(logging.Handler):
    def emit(self, record):
        if record.msg.startswith("typing memo:"):
            seen.append(record.args)
seen = []
memo_log = logging.getLogger("tdefx_pin.engine.typing_memo")
memo_log.setLevel("DEBUG")
memo_log.addHandler(Lines())
numbas = BaseFunction.get_call_type
run = lambda: tp.simulate(tp.load_robot("two_link"), tp.TDEFxFSMC(), "friction", duration=0.02)
if sys.argv[2] == "check":
    with typing_memo.memoised_typing(check=True) as stats:
        r = run()
    counts = {"hits": stats.hits, "misses": stats.misses, "checked": stats.checked}
else:
    r = run()
    counts = {"engine_blocks": seen}
for key, value in r.arrays.items():
    np.save(f"{sys.argv[1]}/{key}.npy", np.asarray(value))
print(json.dumps({**counts, "restored": BaseFunction.get_call_type is numbas}))
"""


def _python(code: str, cache: Path, *args: str, memo: str = "1") -> str:
    """Run ``code`` in a fresh interpreter on the kernel cache ``cache``; its last stdout line."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "TDEFX_PIN_TYPING_MEMO": memo}
    proc = subprocess.run(
        [sys.executable, "-c", code, *args], env=env, cwd=ROOT, capture_output=True, text=True,
        timeout=900, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout.splitlines()[-1]


def _first_run(folder: Path, mode: str, memo: str = "1") -> dict:
    """The run of :data:`_RUN` in ``mode`` on an empty cache; its arrays land in ``folder``."""
    return json.loads(_python(_RUN, folder / "cache", str(folder), mode, memo=memo))


def _arrays(folder: Path) -> dict[str, bytes]:
    return {p.name: np.load(p).tobytes() for p in sorted(folder.glob("*.npy"))}


def test_every_hit_of_a_first_run_is_numbas_own_answer(tmp_path: Path) -> None:
    counts = _first_run(tmp_path, "check")
    assert counts["hits"] > 1000, counts  # the paper's run repeats most of its ~4 700 calls
    assert counts["checked"] == counts["hits"]  # each resolved again by numba: the same
    assert counts["restored"]


def test_the_engines_own_memo_leaves_the_arrays_bit_for_bit(tmp_path: Path) -> None:
    """The memo as the engine uses it (its warm-up's block, no check) against the memo off."""
    on, off = tmp_path / "on", tmp_path / "off"
    on.mkdir(), off.mkdir()
    engine = _first_run(on, "engine")
    (hits, misses), *others = engine["engine_blocks"]  # the warm-up's one block (logged)
    assert hits > 1000 and misses > 0 and not others and engine["restored"]
    assert _first_run(off, "engine", memo="0")["engine_blocks"] == []  # no block: memo off
    arrays = _arrays(on)
    assert len(arrays) > 5 and arrays == _arrays(off)


def _add_type() -> tuple[object, object]:
    """numba's typing context and its function type of ``operator.add``."""
    from numba.core.registry import cpu_target

    context = cpu_target.typing_context
    context.refresh()
    return context, context.resolve_value_type(operator.add)


def test_nested_blocks_share_one_memo_and_numba_gets_its_resolution_back() -> None:
    from numba.core import types
    from numba.core.types.functions import BaseFunction

    from tdefx_pin.engine.typing_memo import memoised_typing

    numbas = BaseFunction.get_call_type
    context, add = _add_type()
    args = (types.int64, types.float64)
    with memoised_typing() as outer:
        first = add.get_call_type(context, args, {})
        with memoised_typing() as inner:
            assert inner is outer
            again = add.get_call_type(context, args, {})
        assert BaseFunction.get_call_type is not numbas  # still the outer block's
    assert BaseFunction.get_call_type is numbas
    assert first == again == add.get_call_type(context, args, {})
    assert (outer.misses, outer.hits) == (1, 1)
    assert first.return_type == types.float64


def test_a_changed_implementation_record_is_resolved_by_numba_again() -> None:
    from numba.core import types

    from tdefx_pin.engine.typing_memo import memoised_typing

    context, add = _add_type()
    args = (types.int32, types.int32)
    with memoised_typing() as stats:
        sig = add.get_call_type(context, args, {})
        recorded = add.get_impl_key(sig)
        add._impl_keys[sig.args] = "another implementation"  # a later resolution's record
        assert add.get_call_type(context, args, {}) == sig
        assert add.get_impl_key(sig) == recorded  # numba's resolution recorded it again
        assert (stats.misses, stats.hits) == (2, 0)
        add.get_call_type(context, args, {})
        assert stats.hits == 1


def test_the_environment_variable_turns_the_memo_off(monkeypatch: pytest.MonkeyPatch) -> None:
    from numba.core import types
    from numba.core.types.functions import BaseFunction

    from tdefx_pin.engine import typing_memo

    monkeypatch.setenv(typing_memo.ENV_VAR, "0")
    numbas = BaseFunction.get_call_type
    context, add = _add_type()
    with typing_memo.memoised_typing() as stats:
        assert BaseFunction.get_call_type is numbas
        add.get_call_type(context, (types.int64, types.int64), {})
    assert (stats.hits, stats.misses) == (0, 0) and not typing_memo.enabled()


def test_a_block_that_raises_gives_numba_its_resolution_back() -> None:
    from numba.core import types
    from numba.core.types.functions import BaseFunction

    from tdefx_pin.engine.typing_memo import memoised_typing

    numbas = BaseFunction.get_call_type
    context, add = _add_type()
    with pytest.raises(KeyboardInterrupt), memoised_typing():
        add.get_call_type(context, (types.int16, types.int16), {})
        raise KeyboardInterrupt
    assert BaseFunction.get_call_type is numbas
    with memoised_typing() as stats:  # a new outermost block: a new, empty memo
        add.get_call_type(context, (types.int16, types.int16), {})
    assert (stats.misses, stats.hits) == (1, 0)
