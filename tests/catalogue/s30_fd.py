"""Session 30 (outside tester's F4, F5): deeply nested TOML files, outputs on a full disk."""

from __future__ import annotations

from . import TWO_LINK, Case, ends_before_the_engine

_URDF = TWO_LINK.read_bytes()
#: 822 bytes: an array nested 400 deep (tomllib recursed into a RecursionError traceback).
_DEEP = ("[controller]\nalpha = " + "[" * 400 + "]" * 400 + "\n").encode()
_TOO_DEEP = "nests tables/arrays more than 16 deep (a settings file needs at most 5)"

_BEFORE = [
    Case(id="s30_fd-config-deep-array", what="--config whose [controller] alpha nests 400 deep",
         args=("two_link", "--config", "{tmp}/deep.toml", "--duration", "0.01"),
         files={"deep.toml": _DEEP}, message=f"deep.toml' {_TOO_DEEP}"),
    Case(id="s30_fd-config-deep-array-sweep", what="tdefx-sweep --config nesting 400 deep",
         program="tdefx-sweep",
         args=("two_link", "--config", "{tmp}/deep.toml", "--vary", "alpha=0.5", "--out",
               "{tmp}/sw", "--dry-run"),
         files={"deep.toml": _DEEP}, message=_TOO_DEEP),
    Case(id="s30_fd-sidecar-deep-array", what="arm.toml beside arm.urdf nesting 400 deep",
         args=("{tmp}/arm.urdf", "--duration", "0.01"),
         files={"arm.urdf": _URDF, "arm.toml": _DEEP},
         message=f"arm.toml' {_TOO_DEEP}"),
    Case(id="s30_fd-config-deep-dotted-key", what="--config with a key of 3000 dotted parts",
         args=("two_link", "--config", "{tmp}/dot.toml", "--duration", "0.01"),
         files={"dot.toml": ("[controller]\n" + ".".join(["a"] * 3000) + " = 1\n").encode()},
         message=_TOO_DEEP),
]  # fmt: skip
CASES = ends_before_the_engine(_BEFORE)
