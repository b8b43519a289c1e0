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

#: The paper's arm briefly, from an empty kernel cache, inside a checking memo block; prints
#: the memo's counts as JSON and saves the time series as .npy files into argv[1].
_CHECKED_RUN = """
import json, sys
import numpy as np
import tdefx_pin as tp
from tdefx_pin.engine import typing_memo
from numba.core.types.functions import BaseFunction
numbas = BaseFunction.get_call_type
with typing_memo.memoised_typing(check=True) as stats:
    r = tp.simulate(tp.load_robot("two_link"), tp.TDEFxFSMC(), "friction", duration=0.02)
    inside = BaseFunction.get_call_type is not numbas
for key, value in r.arrays.items():
    np.save(f"{sys.argv[1]}/{key}.npy", np.asarray(value))
print(json.dumps({"hits": stats.hits, "misses": stats.misses, "checked": stats.checked,
                  "inside": inside, "restored": BaseFunction.get_call_type is numbas}))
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


@pytest.fixture(scope="module")
def checked_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("memo-on")
    counts = json.loads(_python(_CHECKED_RUN, out / "cache", str(out)))
    return counts, out


def test_every_hit_of_a_first_run_is_numbas_own_answer(checked_run: tuple[dict, Path]) -> None:
    counts, _ = checked_run
    assert counts["hits"] > 1000, counts  # the paper's run repeats most of its ~4 600 calls
    assert counts["checked"] == counts["hits"]  # each resolved again by numba: the same
    assert counts["inside"] and counts["restored"]


def test_the_memo_leaves_the_arrays_bit_for_bit(checked_run: tuple[dict, Path],
                                                tmp_path: Path) -> None:  # fmt: skip
    _, on = checked_run
    counts = json.loads(_python(_CHECKED_RUN, tmp_path / "cache", str(tmp_path), memo="0"))
    assert counts["hits"] == counts["misses"] == 0 and not counts["inside"]
    keys = sorted(p.name for p in on.glob("*.npy"))
    assert len(keys) > 5 and keys == sorted(p.name for p in tmp_path.glob("*.npy"))
    for key in keys:
        assert np.load(on / key).tobytes() == np.load(tmp_path / key).tobytes(), key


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
