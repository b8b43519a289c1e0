"""No package kernel holds a construct the inner kernels' numba pipeline leaves out.

The inner kernels compile without numba's passes for closures, ``with`` blocks, numba-inlined
callees, ``literally``/``literal_unroll`` and array expressions (``_UNUSED_PASSES`` of
:mod:`tdefx_pin.engine.inner`). A closure (on Python 3.11 every comprehension and generator
expression is one), a lambda, a nested function or a ``with`` block in a kernel would then
fail to compile link-only, while the tests that call kernels from Python (their twins, numba's
whole pipeline) pass: so an AST walk over ``tdefx_pin/`` refuses them in ``@kernel`` bodies.
"""

from __future__ import annotations

import ast

from .test_kernel_signatures import PACKAGE, _is_kernel

#: The syntax the link-only pipeline does not compile, by what it is.
REFUSED: dict[type[ast.AST], str] = {
    ast.ListComp: "a list comprehension", ast.SetComp: "a set comprehension",
    ast.DictComp: "a dict comprehension", ast.GeneratorExp: "a generator expression",
    ast.Lambda: "a lambda", ast.FunctionDef: "a nested function",
    ast.AsyncFunctionDef: "a nested function", ast.With: "a with block",
}  # fmt: skip
REFUSED_CALLS = {"literal_unroll", "literally"}


def refused(source: str, where: str) -> list[str]:
    """Every refused construct inside a ``@kernel`` function of ``source``, by line."""
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if not (isinstance(node, ast.FunctionDef) and any(map(_is_kernel, node.decorator_list))):
            continue
        for inner in ast.walk(node):
            what = REFUSED.get(type(inner)) if inner is not node else None
            if isinstance(inner, ast.Call):
                name = ast.unparse(inner.func).rsplit(".", 1)[-1]
                what = f"a call of {name}" if name in REFUSED_CALLS else what
            if what:
                found.append(
                    (inner.lineno, f"{where}:{inner.lineno} kernel {node.name} holds {what}")
                )
    return [text for _, text in sorted(found)]


def test_the_walk_flags_each_construct_in_a_kernel_alone():
    src = (
        "@kernel\ndef k(a):\n    b = [x for x in a]\n    with c:\n        pass\n"
        "    f = lambda y: y\n    for v in literal_unroll(a):\n        pass\n"
        "def plain(a):\n    return [x for x in a]\n"
    )
    assert refused(src, "toy.py") == [
        "toy.py:3 kernel k holds a list comprehension", "toy.py:4 kernel k holds a with block",
        "toy.py:6 kernel k holds a lambda", "toy.py:7 kernel k holds a call of literal_unroll",
    ]  # fmt: skip


def test_no_package_kernel_holds_a_construct_the_link_only_pipeline_leaves_out():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        found += refused(path.read_text(encoding="utf-8"), path.relative_to(PACKAGE).as_posix())
    assert not found, "\n".join(found)
