"""The numba dispatcher of an inner kernel: LLVM IR for its callers, no code of its own.

numba compiles, for every signature of a kernel, the kernel and two wrappers: one that Python
calls (unboxing every argument from a Python object, boxing the result) and one callable from
C (``cfunc``). A kernel that only other kernels call needs neither: its callers call the
kernel's own function. The package's kernels other than the loop's entry points are such
inner kernels (:func:`tdefx_pin.engine.jit.kernel`, ``entry``), compiled without the wrappers.

Nor do they need machine code of their own. numba gives every kernel a code library, and
finalises each one on its own: its callees' IR linked in, the module optimised, machine code
emitted. Every caller then links that IR into its own library and optimises and emits it
again, so an inner kernel k levels below an entry kernel was optimised k + 1 times and
emitted into machine code k + 1 times, of which only the entry's copy ever runs. An inner
kernel's library here is a :class:`LinkOnlyLibrary`: finalising it links its callees' IR and
stops. The entry kernel that links it optimises the whole call tree once and emits it once
(measured on the paper's run: LLVM's share of the first run's compile went from ~6.5 to
~2.5 CPU s; ``scripts/startup_time.py``).

An inner kernel still needs what numba's runtime looks up by name: the *environment* global
each compiled function reads (``set_env`` writes its address when the kernel is compiled or
loaded). So a link-only library adds to numba's execution engine a module holding only those
globals, a few bytes and no function; entry modules that link the kernel's IR resolve their
copies of the globals to it (common symbols, the first definition wins), as they resolve
them to the kernel's own module under numba's usual scheme. It is cached on disk in numba's
own ``object`` form: the "object code" is that globals module's, the linkable bitcode is the
kernel's IR, so loading it from the cache costs no code generation either.

The engine's inner kernels but the laws' and the SOE step's are compiled *for size*: LLVM's
``optsize`` on their functions (:attr:`LinkOnlyLibrary.for_size`, set after numba's function
passes, before the entry kernels link them). Their loops run over the arm's joints (2–7 on
the arms here), where a loop's vector code, with the run-time checks that the rows of one
workspace array do not overlap, rarely runs a vector iteration, and optsize keeps LLVM from
writing it (and inlines less); the laws' kernels, whose fractional operators loop over the
SOE's poles, and :func:`tdefx_pin.engine.soe.advance` are compiled for speed
(:data:`tdefx_pin.engine.jit.SPEED_MODULES`). Measured on the paper's first run
(2026-12-25): the entry kernels' optimised IR 962 → 541 kB and their LLVM time 1.52 → 0.95
CPU s (medians of 3 in-process pairs), the arrays bit for bit on seven paths (friction,
elastic joints, the drive chain, payload and faults, continuous joints, a model-based law);
the loop's CPU per step over Pinocchio's floor 1.52 and 1.53 against 1.53 and 1.56 before
on the paper's arm, 1.52 and 1.43 against 1.53 and 1.51 on panda (medians of 9, two
processes each): no change this machine's noise (up to 6 % between processes) resolves.

numba itself would crash the process on a Python call of a kernel compiled without its
wrapper (and a link-only kernel has no code at all), so :class:`InnerKernel` answers a call
from Python (a test, a user's session) with a *twin*: the same function compiled by numba's
usual pipeline with its wrapper, not cached on disk (numba's cache is keyed by the function
and signature, not by these options, so the twin would load the inner kernel's library),
compiled on its first call from Python. It gives the same numbers.

:class:`LinkOnlyLibrary` builds on private members of numba's CPU code library (written
against numba 0.68): :func:`link_only_supported` checks that they are there, and where they
are not, or with ``TDEFX_PIN_LINK_ONLY=0`` (:func:`link_only`), the inner kernels go through
numba's usual pipeline (each finalised on its own: the same numbers, a slower first run). A
library whose module calls a kernel through numba's run-time linker (mutual recursion) is
finalised the usual way too. An inner kernel that is pickled comes back through numba's
usual pipeline (numba's dispatcher does not pickle its pipeline); nothing pickles one.

This module imports numba: :mod:`.jit` imports it only in the compiled mode.
"""

from __future__ import annotations

import logging
import os
from typing import Any

import llvmlite.binding as llvm
import numba
from numba.core import compiler, typed_passes, untyped_passes
from numba.core.codegen import JITCodeLibrary, RuntimeLinker
from numba.core.compiler_machinery import PassManager

from .kernel_cache import CachingDispatcher, dispatcher

log = logging.getLogger("tdefx_pin.engine.jit")

#: The prefix of numba's environment globals (``NumbaEnv`` in its Itanium-style mangling).
ENV_PREFIX = "_ZN08NumbaEnv"

#: The members of numba's code library :class:`LinkOnlyLibrary` overrides or calls: numba's
#: ``finalize`` links the callees' IR, then calls the two it overrides.
_LIBRARY_MEMBERS = (
    "finalize", "_optimize_final_module", "_finalize_final_module", "_finalize_dynamic_globals",
    "_final_module", "_finalized", "_ensure_finalized", "_get_module_for_linking",
    "add_llvm_module", "enable_object_caching", "serialize_using_object_code",
    "_optimize_functions", "_get_compiled_object",
)  # fmt: skip


class LinkOnlyLibrary(JITCodeLibrary):
    """The code library of an inner kernel: its IR, linked by its callers, never emitted alone.

    numba's ``finalize`` links the callees' IR into the library's module, then optimises the
    module and makes it ready to run; here those two steps do nothing but define the
    environment globals (the entry kernel that links the IR optimises and emits it).
    """

    _globals_object: bytes | None = None
    _environment: Any = None
    #: Compile the kernel's functions for size (LLVM's ``optsize``; see the module docstring).
    for_size = False

    def _optimize_functions(self, ll_module: Any) -> None:
        """The function passes numba runs, then ``optsize`` on the kernel's own functions."""
        super()._optimize_functions(ll_module)
        if self.for_size:
            for fn in ll_module.functions:
                if not fn.is_declaration:
                    fn.add_function_attribute("optsize")

    def _resolved_at_run_time(self) -> bool:
        """Whether the module calls a kernel through numba's run-time linker (mutual recursion).

        numba lowers a call into a kernel still being compiled through a placeholder pointer
        that its run-time linker fills when the library defining that kernel is made ready to
        run; a link-only library never is, so such a library is finalised the usual way.
        """
        prefix = RuntimeLinker.PREFIX
        return any(g.name.startswith(prefix) for g in self._final_module.global_variables)

    def _optimize_final_module(self) -> None:
        """Nothing (the entry kernel optimises the whole call tree once), but for run-time links."""
        if self._resolved_at_run_time():
            super()._optimize_final_module()

    def _finalize_final_module(self) -> None:
        """Define the environment globals; no machine code (the entry kernel's job)."""
        if self._resolved_at_run_time():
            super()._finalize_final_module()
            return
        self._finalize_dynamic_globals()
        self._globals_object = self._define_env_globals()
        self._finalized = True

    def _define_env_globals(self) -> bytes:
        """The library's environment globals, as a library of their own in numba's engine.

        Returns:
            Their object code (what the disk cache keeps in place of the kernel's).
        """
        module_globals = self._final_module.global_variables
        names = [g.name for g in module_globals if g.name.startswith(ENV_PREFIX)]
        module = llvm.parse_assembly("".join(f'@"{n}" = common global i8* null\n' for n in names))
        module.triple = self._final_module.triple
        module.data_layout = self._final_module.data_layout
        env = GlobalsLibrary(self.codegen, f"{self.name}.environment")
        env.add_llvm_module(module)
        env.finalize()
        self._environment = env  # alive as long as this library: numba may drop a collected one
        return env.object_code()

    def get_pointer_to_function(self, name: str) -> int:
        """0 (numba's "not defined"): a link-only library has no machine code of its own."""
        self._ensure_finalized()
        if self._globals_object is None:  # finalised the usual way
            return int(super().get_pointer_to_function(name))
        return 0

    def serialize_using_object_code(self) -> tuple[str, str, tuple[bytes, bytes]]:
        """The cached form (numba's ``object`` kind): the globals' object code, the linkable IR."""
        self._ensure_finalized()
        if self._globals_object is None:  # finalised the usual way
            return super().serialize_using_object_code()
        ir = self._get_module_for_linking().as_bitcode()
        return (self.name, "object", (self._globals_object, ir))


class GlobalsLibrary(JITCodeLibrary):
    """A code library of global variables alone (no function): added to numba's engine as is.

    numba's own library would run its function and module passes on it, for nothing; its
    object code is the one numba's engine emits for it (object caching on), not emitted again.
    """

    def __init__(self, codegen: Any, name: str) -> None:
        super().__init__(codegen, name)
        self.enable_object_caching()

    def _optimize_functions(self, ll_module: Any) -> None:
        """Nothing: the module has no function."""

    def _optimize_final_module(self) -> None:
        """Nothing: the module has no function."""

    def object_code(self) -> bytes:
        """The object code numba's engine emitted for the module (the library is finalised)."""
        self._ensure_finalized()
        return bytes(self._get_compiled_object())


#: numba's passes for what the package's kernels never hold: closures (comprehensions,
#: lambdas, nested functions), ``with`` blocks, numba-inlined callees (``inline="always"`` of
#: a jit function: :func:`tdefx_pin.engine.jit.kernel`'s ``inline`` acts in entry kernels
#: only), ``literally`` and ``literal_unroll``, and the rewrites after typing (array
#: expressions: a kernel creates no array, :mod:`.jit`; string-literal and constant-array
#: indexing). An ``@overload`` numba inlines (:func:`tdefx_pin.engine.loop.law_by_number`)
#: keeps its pass.
_UNUSED_PASS_NAMES = (
    (untyped_passes, "WithLifting"), (untyped_passes, "InlineClosureLikes"),
    (untyped_passes, "MakeFunctionToJitFunction"), (untyped_passes, "InlineInlinables"),
    (untyped_passes, "FindLiterallyCalls"), (untyped_passes, "LiteralUnroll"),
    (typed_passes, "NopythonRewrites"),
)  # fmt: skip
_UNUSED_PASSES = tuple(
    p for module, name in _UNUSED_PASS_NAMES if (p := getattr(module, name, None)) is not None
)


class InnerCompiler(compiler.Compiler):
    """numba's pipeline, lowering an inner kernel into a :class:`LinkOnlyLibrary`.

    Without the passes of :data:`_UNUSED_PASSES` (their exclusive times were 0.26–0.39 CPU s
    of the paper's first run, two runs; its arrays bit for bit). A kernel holding such a
    construct (a comprehension is a closure too) would fail to compile link-only, while its
    twin, numba's whole pipeline, would not: tests/test_kernel_constructs.py refuses them in
    the package's kernels; ``TDEFX_PIN_LINK_ONLY=0`` gives numba's whole pipeline.
    """

    #: The library's :attr:`LinkOnlyLibrary.for_size`.
    FOR_SIZE = False

    def define_pipelines(self) -> list[Any]:
        """The nopython pipeline numba builds, less :data:`_UNUSED_PASSES`."""
        full = compiler.DefaultPassBuilder.define_nopython_pipeline(self.state)
        kept = PassManager(full.pipeline_name)
        for pass_class, description in full.passes:
            if pass_class not in _UNUSED_PASSES:
                kept.add_pass(pass_class, description)
        kept.finalize()
        return [kept]

    def compile_extra(self, func: Any) -> Any:
        """Compile ``func`` with a link-only library (numba makes a usual one when none is set)."""
        if self.state.library is None:
            library = LinkOnlyLibrary(self.state.targetctx.codegen(), func.__qualname__)
            library.for_size = self.FOR_SIZE
            library.enable_object_caching()
            self.state.library = library
        return super().compile_extra(func)


class SizeInnerCompiler(InnerCompiler):
    """:class:`InnerCompiler` of a kernel compiled for size (LLVM's ``optsize``)."""

    FOR_SIZE = True


def link_only_supported() -> bool:
    """Whether numba's code library has the members :class:`LinkOnlyLibrary` builds on."""
    from numba.core.registry import cpu_target

    library = cpu_target.target_context.codegen().create_library("tdefx_pin.engine.inner.probe")
    return isinstance(library, JITCodeLibrary) and all(
        hasattr(library, m) for m in _LIBRARY_MEMBERS
    )


class InnerKernel(CachingDispatcher):
    """A kernel compiled without numba's Python wrapper; a call from Python runs its twin."""

    _twin: Any = None

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        """The kernel called from Python: its twin (compiled on the first such call) runs."""
        twin = self._twin
        if twin is None:
            drop = {"no_cpython_wrapper", "nopython"}  # njit sets nopython itself
            options = {k: v for k, v in self.targetoptions.items() if k not in drop}
            log.debug("kernel %s called from Python: compiling its twin", self.py_func.__qualname__)
            twin = self._twin = numba.njit(**options)(self.py_func)
        return twin(*args, **kwargs)


_SUPPORTED: list[bool] = []


#: Set to ``0`` (or ``off``, ``false``, ``no``) to compile the inner kernels numba's usual way.
LINK_ONLY_ENV_VAR = "TDEFX_PIN_LINK_ONLY"


def link_only() -> bool:
    """Whether this process compiles the inner kernels link-only (decided on the first kernel).

    Yes unless numba lacks the members :class:`LinkOnlyLibrary` builds on or the environment
    variable ``TDEFX_PIN_LINK_ONLY`` is ``0``: then each inner kernel is finalised on its own,
    numba's usual way (the same numbers; the first run compiles about 1.5× as long). Either
    way numba caches the kernels in its own ``object`` form, which both ways load.
    """
    if not _SUPPORTED:
        asked = os.environ.get(LINK_ONLY_ENV_VAR, "1").strip().lower()
        _SUPPORTED.append(asked not in {"0", "off", "false", "no"} and link_only_supported())
        if not _SUPPORTED[0]:
            log.debug("numba %s: inner kernels finalised on their own", numba.__version__)
    return _SUPPORTED[0]


def without_refcounts() -> dict[str, Any]:
    """The numba option that compiles a kernel without array reference counting, if any."""
    from numba.core import cpu

    return {"_nrt": False} if hasattr(cpu.CPUTargetOptions, "_nrt") else {}


def inner_options(for_size: bool = False) -> dict[str, Any]:
    """The ``numba.jit`` options of a function only kernels call: no wrappers, link-only.

    For what numba compiles on its own for a kernel's call (an ``@overload``'s
    implementation, :func:`tdefx_pin.engine.loop.law_by_number`): with numba's usual
    pipeline it would be optimised and emitted for nothing (about 0.25 CPU s for the law's
    implementation on the paper's run), as its callers inline it. ``for_size``: its
    functions compiled for size (the module docstring), where it is link-only.
    """
    pipeline: type[compiler.Compiler] = compiler.Compiler
    if link_only():
        pipeline = SizeInnerCompiler if for_size else InnerCompiler
    return {"no_cpython_wrapper": True, "no_cfunc_wrapper": True, "pipeline_class": pipeline,
            **without_refcounts()}  # fmt: skip


def inner_kernel(fn: Any, options: dict[str, Any], for_size: bool = False) -> InnerKernel:
    """``numba.njit(**options)(fn)`` as an :class:`InnerKernel`, cached on disk as njit's is.

    ``for_size``: the kernel's functions compiled for size (the module docstring).
    """
    pipeline = inner_options(for_size)["pipeline_class"]
    inner = {**options, "no_cpython_wrapper": True, "pipeline_class": pipeline}
    return dispatcher(fn, inner, InnerKernel)
