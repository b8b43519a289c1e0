"""Start-up cost of tdefx_pin against issue 22 item 6's targets, in fresh processes.

Usage: ``python scripts/startup_time.py [--repeats N] [--markdown FILE] [--no-write]``
or ``python scripts/startup_time.py --signatures`` or ``python scripts/startup_time.py --batch
[--repeats N]``

Every number is the CPU time (user + system) of one child process, read with
``resource.getrusage(RUSAGE_CHILDREN)`` around it, so that the load of a shared machine
(which stretches wall time) affects it little; wall time is printed beside it. Medians over
``--repeats`` runs (default 5), interleaved:

- **pinocchio**: ``python -c "import pinocchio, example_robot_data"``: the floor any user of
  Pinocchio pays.
- **import + load**: ``python -c "import tdefx_pin; tdefx_pin.load_robot('two_link')"``.
- **main job, cold**: ``python -m tdefx_pin two_link --out DIR`` (the README's main job) with
  ``NUMBA_CACHE_DIR`` set to an empty temporary folder: the first run on a machine, which
  compiles every kernel it uses. Run once per repeat, each time with a new empty folder.
- **main job, warm**: the same command with the folder the cold run filled.

``--signatures`` measures nothing of the above: it runs the main job once in this process
with an empty ``NUMBA_CACHE_DIR`` and lists, for every compiled kernel of the package, how
many signatures numba compiled for it and how many compiles it cost (numba's
``numba:compile`` events), then the kernels compiled for more than one signature and those
never compiled: the first look at where a first run's compile goes.

``--batch`` measures nothing of the above either: the batch backend's first compile, the CPU
of ``tdefx-sweep two_link --vary initial_error_scale=0.5,1 --duration 0.3 --backend batch``
with an empty ``NUMBA_CACHE_DIR`` less the same sweep on the cache it filled (``--repeats``
pairs, default 1: about 40 CPU s each), printed beside the figure the batch's compile notice
quotes (``BATCH_COMPILE_CPU_S``); it writes no page.

Targets: import + load ≤ 2.5 × pinocchio; cold ≤ 4 × warm. The script prints the numbers and
the ratios and writes them, with the machine and the date, into the section "Start-up time"
of ``docs/guide/performance.md`` (``--markdown`` for another file, ``--no-write`` for none).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import resource
import statistics
import subprocess
import sys
import tempfile
from collections import Counter
from importlib.metadata import version
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "guide" / "performance.md"
BEGIN, END = "<!-- startup-time:begin -->", "<!-- startup-time:end -->"
TARGET_IMPORT, TARGET_COLD = 2.5, 4.0


def child_cost(args: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """``(CPU s, wall s)`` of one child process running ``args`` (it must exit 0)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = datetime.datetime.now()
    proc = subprocess.run(args, env=env, capture_output=True, text=True, cwd=ROOT, check=False)
    wall = (datetime.datetime.now() - start).total_seconds()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(args)} exited {proc.returncode}: {proc.stderr.strip()[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall


def user_env(**extra: str) -> dict[str, str]:
    """This process's environment as a user's install runs: Python's bytecode cache on.

    ``pip install`` writes every module's ``.pyc``; an environment that sets
    ``PYTHONDONTWRITEBYTECODE`` (some CI images and sandboxes do) would make every child
    compile the package's sources again, a cost the first and the warm run share, which
    lowers their ratio. So the children run without it, after one untimed import that
    writes the caches (:func:`measure`).
    """
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, **extra}


def measure(repeats: int) -> dict[str, list[tuple[float, float]]]:
    """The four measurements, ``repeats`` times each, interleaved (bytecode cached first)."""
    py = sys.executable
    out: dict[str, list[tuple[float, float]]] = {"pin": [], "load": [], "cold": [], "warm": []}
    with tempfile.TemporaryDirectory(prefix="tdefx-startup-") as tmp:
        job = [py, "-m", "tdefx_pin", "two_link", "--quiet", "--out"]
        # writes the .pyc of what the job imports; the kernel cache here is thrown away
        child_cost([*job, f"{tmp}/bytecode", "--duration", "0.01"],
                   user_env(NUMBA_CACHE_DIR=f"{tmp}/bytecode-cache"))  # fmt: skip
        pin = [py, "-c", "import pinocchio, example_robot_data"]
        load = [py, "-c", "import tdefx_pin; tdefx_pin.load_robot('two_link')"]
        for r in range(repeats):
            out["pin"].append(child_cost(pin, user_env()))
            out["load"].append(child_cost(load, user_env()))
            cache = Path(tmp) / f"cache{r}"
            cache.mkdir()
            env = user_env(NUMBA_CACHE_DIR=str(cache))
            out["cold"].append(child_cost([*job, f"{tmp}/cold{r}"], env))
            out["warm"].append(child_cost([*job, f"{tmp}/warm{r}"], env))
    return out


def medians(samples: dict[str, list[tuple[float, float]]]) -> dict[str, tuple[float, float]]:
    return {k: (statistics.median(c for c, _ in v), statistics.median(w for _, w in v))
            for k, v in samples.items()}  # fmt: skip


def pair_ratios(samples: dict[str, list[tuple[float, float]]], num: str, den: str) -> list[float]:
    """``num / den`` CPU of each repeat: the two ran back to back, so a drift of this shared
    machine's speed (±20 % over minutes, seen) cancels in each pair, not in a ratio of medians."""
    return [a / b for (a, _), (b, _) in zip(samples[num], samples[den], strict=True)]


def machine() -> str:
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return (
        f"{platform.machine()} {platform.system()}, {os.cpu_count()} logical CPUs, load "
        f"average {load} at the end; Python {platform.python_version()}, pin "
        f"{version('pin')}, numba {version('numba')}, tdefx-pin {version('tdefx-pin')}"
    )


#: What the page says after the numbers: where the start-up goes and what was cut
#: (``{notice}``: the compile notice).
PROSE = """\
Loading a robot checks the URDF in Python (the XML, the tree, every number, the completeness
rules yourdfpy's validation applies) without importing yourdfpy, whose trimesh and scipy cost
about 0.7 CPU s. A run warms up only the loop's entry points its path calls, and says so
only when numba really compiles one (never on a cache load): one line, "{notice}".
In Python it is a WARNING of logger `tdefx_pin.compile`, which logging's last-resort handler
prints to stderr in a script or notebook with no logging set up
(`logging.getLogger("tdefx_pin").setLevel("ERROR")` silences it); `tdefx-sim` prints it as
`tdefx-sim: compiling ...` on stderr, a terminal or a pipe alike, except under `--quiet`;
`tdefx-sweep` as `tdefx-sweep: compiling ...`, once for all its worker processes.

A run compiles only the parts of the engine it uses. The loop's entry kernels are compiled
per run path (`tdefx_pin.engine.loop.path_entries`: the law, and whether the run has joint
friction, elastic joints, drive stages). A kernel that reaches a part takes a path argument
for it, None when the run has none, and numba removes the branch `if part is not None` before
typing, so that part's kernels are never compiled; the law's number reaches the law switch as
a literal, so only the run's law is compiled. Each path is cached on disk on its own: a
second run of a path, in any process, compiles nothing. The arrays of every run are bit for
bit those of the general path (tests/test_kernel_specialisation.py). Only the kernels Python
calls (the loop's and the batch's entry kernels, the SOE step: `kernel(entry=True)` in
`tdefx_pin/engine/jit.py`) get numba's Python wrapper, and no kernel its C-callable one.

The other kernels are *link-only* (`tdefx_pin/engine/inner.py`): numba finalises every
kernel's code library on its own (its callees linked in, the module optimised, machine code
emitted) and then again inside every caller that links it, so a kernel k calls below an
entry kernel was optimised and emitted k + 1 times. An inner kernel's library keeps its IR
(and the few globals numba's runtime looks up by name) and stops there; the entry kernel
optimises the whole call tree once and emits it once, and the disk cache keeps the IR, so a
new path compiled over cached kernels costs no code generation for them either. No kernel
is numba-inlined (numba types and lowers an inlined kernel again at every call site; LLVM
inlines the linked IR), and no kernel is typed once per value of a literal argument (the
RK4 stage number was, three times). With these the compile of the paper's first run went
from about 13.3 to about 9.3 CPU s (in one process, timers around numba's compiles) and the
cold main job from 16.6 to about 12 CPU s, the loop's speed unchanged (3 s of the paper's run
in one process, the fastest of 7: 0.285 s against 0.285 s before, 2026-12-24).

Builtin calls are typed once per warm-up (`tdefx_pin/engine/typing_memo.py`, 2026-12-25).
numba types a call such as `w[i]` by trying the templates registered for the function in turn
until one accepts the argument types (for `w[i]` on a float64 array, first seven `@overload`
templates for strings, lists, tuples and dicts, each looking up its cache by a key that hashes
and compares every compile flag), and its lowering resolves each call again. The paper's first
run makes about 4 700 such resolutions, of which about 4 500 repeat an earlier one. Inside
the engine's warm-ups a memo answers a repeat (keyed by the function type, the typing context
and target, the argument and keyword types, the compile flags in force); it is removed when
the warm-up ends, and `TDEFX_PIN_TYPING_MEMO=0` turns it off. The cold main job took 10.1
CPU s with the memo off against 8.5 with it (median of 4 interleaved repeats, another hour's
machine than the table's), the arrays bit for bit; the tests
resolve every hit of a first run again and find numba's own answer. RK4's stages 2 and 3 are
one entry kernel (`rk4.stage23`, its stage number read from the workspace, not passed): the
stage's call tree is compiled into one entry, not two, about 0.3 CPU s; the loop's CPU per
step over Pinocchio's floor 1.54 against 1.54 before (median of 9, two processes each).

Less for LLVM to optimise and emit (2026-12-25, later). The engine's inner kernels but the
laws' and the SOE step's are compiled for size (LLVM's `optsize`, `tdefx_pin/engine/inner.py`):
their loops run over the arm's 2–7 joints, where a loop's vector code, with its run-time
checks that rows of the one workspace array do not overlap, rarely runs a vector iteration;
the entry kernels' optimised IR went from 962 to 541 kB and their LLVM time from 1.52 to
0.95 CPU s (medians of 3 in-process pairs), the arrays bit for bit on seven paths, and no
change of the loop's CPU per step over Pinocchio's floor that this machine resolves
(1.52–1.53 against 1.53–1.56 on the paper's arm, 1.43–1.52 against 1.51–1.53 on panda; up
to 6 % between processes). The run's last step ends in its step
kernel (at k = the run's steps it only commits), so no entry kernel is compiled for that
one call; the kernels' running maxima and clamps are two kernels of the package
(`tdefx_pin/engine/scalar.py`) with Python's `max`/`min` rule, not numba's builtin `max` and
`min`, which numba compiles and emits as code libraries of their own (about 0.23 CPU s on
the paper's run); an environment-globals library is added to numba's engine without passes
and its object code taken from it, not emitted twice. The inner kernels compile without
numba's passes for what no kernel holds (closures, `with` blocks, numba-inlined callees,
`literally` and `literal_unroll`, array expressions: `_UNUSED_PASSES` of
`tdefx_pin/engine/inner.py`), whose exclusive times were 0.26–0.39 CPU s of the paper's first
run (two runs), the arrays bit for bit on the seven paths. The figures below this paragraph
are from before these changes.

Where the first run's CPU went (2026-12-25, the main job in one process with timers
around numba's compiler passes and LLVM's calls, about 8.4 CPU s after the imports): numba's
passes 6.6 s, of which LLVM 2.7 s (machine code 0.9, the entry kernels' module optimisation
0.7, the per-function passes 0.5, parsing, cloning and linking the IR the rest), numba's
lowering to LLVM IR in Python about 2.0 s, type inference 0.8 s and its other passes
(bytecode, rewrites, SSA) about 1.1 s; the control loop itself about 0.9 s. `--signatures`
lists what is compiled: 57 signatures, none compiled twice.

Levers measured and not kept (CPU s of the compile in one process, ±1 s between repeats on
this shared machine): LLVM's loop vectoriser off (`NUMBA_LOOP_VECTORIZE=0`) 8.8 against
9.8, but a process-wide numba setting and the loop 4% slower (0.300 against 0.285 s); the
same for the package's entry kernels only (a code library of their own, 2026-12-24): LLVM's
module optimisation 1.2 → 0.8 CPU s and its machine code 1.5 → 1.0, but the loop's CPU per
step over Pinocchio's floor 1.56 → 1.62 on the paper's arm and 1.46 → 1.57 on panda (median
of 7), a one-off 0.9 s against 4–7 % of every later run; `NUMBA_OPT=2` no clear gain;
skipping numba's cheap module pass before the full one (it serves reference-count pruning,
which these kernels do not use) 0.15 s; the per-function passes skipped for link-only
kernels no gain, and run at level 1 instead of 3 about 0.1 s, inside the noise (2026-12-25);
`noinline` and `optsize` on the rarely run kernels (the exact TDE condition, the Butterworth
start, the logged row) no change of LLVM's time; `error_model="numpy"` no gain; a fast path
for numba's comparison of compile flags (`TargetConfig.__eq__` rebuilds a dict of every
option per call) on top of the memo 0.15 s, inside the noise. What a line of kernel costs,
on generated kernels (before the memo): 60 lines `acc[base + i] += x` 0.43 CPU s (about
1.8 ms per typed operation), the same through module constants (`acc[c.A + c.B * n + i] +=
x`) 0.70 s. Of the statements of the sensor, actuation and RK4 modules, 21–30 % never run
on the paper's run (plain-Python coverage, 2026-12-24): options it has off (encoder
quantisation, the acceleration filter and the delay rings of the sensor, the drive's stages,
faults), which more path arguments could prune, at a few ms a line well under 1 s. What is
left is LLVM's share, about a third, and numba's own Python per line of kernel compiled.
"""


def report(m: dict[str, tuple[float, float]], repeats: int,
           ratios: dict[str, list[float]]) -> str:  # fmt: skip
    """The markdown section (without the markers); ``ratios``: each repeat's, by target."""
    from tdefx_pin.compile_notice import COMPILE_NOTICE

    ratio_load, ratio_cold = (statistics.median(ratios[k]) for k in ("load", "cold"))
    spread = {k: f"per repeat {min(v):.2f}–{max(v):.2f}" for k, v in ratios.items()}
    rows = [
        ("`import pinocchio, example_robot_data`", "pin"),
        ("`import tdefx_pin; load_robot('two_link')`", "load"),
        ("main job, empty kernel cache (first run on a machine)", "cold"),
        ("main job, kernels cached", "warm"),
    ]
    table = "\n".join(f"| {what} | {m[k][0]:.2f} | {m[k][1]:.2f} |" for what, k in rows)

    def ok(key: str, target: float) -> str:
        """Met or missed in the median, and how many repeats fell on the other side."""
        value, each = statistics.median(ratios[key]), ratios[key]
        above = sum(r > target for r in each)
        verdict = "meets" if value <= target else "misses"
        mixed = 0 < above < len(each)
        return (
            f"{verdict} it in the median, {above} of {len(each)} repeats above it"
            if mixed
            else f"{verdict} it"
        )

    today = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return f"""## Start-up time

Written by `python scripts/startup_time.py` on {today}: {machine()}. Each number is the CPU time
(user + system) of a fresh child process, the median of {repeats} interleaved repeats; the main
job is `python -m tdefx_pin two_link --quiet --out DIR`, cold with an empty `NUMBA_CACHE_DIR`,
warm with the one the cold run filled, every child with Python's bytecode cache written (as
an installed package has it; the script unsets `PYTHONDONTWRITEBYTECODE` for its children).
Wall times stretch with the machine's load.

| measured | CPU s | wall s |
|---|---|---|
{table}

The ratios are the medians of each repeat's own ratio (its two runs back to back, so a drift
of the machine's speed between repeats cancels):

- import + load / Pinocchio's import: **{ratio_load:.2f}×**, {spread["load"]} (target ≤
  {TARGET_IMPORT}×: {ok("load", TARGET_IMPORT)}).
- first run / warm run: **{ratio_cold:.2f}×**, {spread["cold"]} (target ≤ {TARGET_COLD}×:
  {ok("cold", TARGET_COLD)}).

{PROSE.format(notice=COMPILE_NOTICE)}"""


def package_dispatchers() -> dict[str, Any]:
    """Every numba dispatcher of the imported ``tdefx_pin`` modules, by qualified name."""
    from numba.core.registry import CPUDispatcher

    found: dict[str, Any] = {}
    for module in list(sys.modules.values()):
        if not getattr(module, "__name__", "").startswith("tdefx_pin"):
            continue
        for obj in vars(module).values():
            if isinstance(obj, CPUDispatcher):
                found[f"{obj.py_func.__module__}.{obj.py_func.__qualname__}"] = obj
    return found


def signature_report(dispatchers: dict[str, Any], compiles: Counter[str]) -> str:
    """One line per dispatcher (signatures, compiles, name), then the multiple and unused."""
    lines = [f"{'sigs':>4} {'compiles':>8}  kernel"]
    multiple, unused = [], []
    for name in sorted(dispatchers):
        sigs = dispatchers[name].signatures
        lines.append(f"{len(sigs):4d} {compiles[name]:8d}  {name}")
        if len(sigs) > 1:
            multiple.append(f"  {name}: " + "; ".join(str(s) for s in sigs))
        elif not sigs and not compiles[name]:
            unused.append(name)
    total = sum(len(d.signatures) for d in dispatchers.values())
    lines += [
        f"{len(dispatchers)} kernels, {total} signatures compiled, "
        f"{sum(compiles.values())} compiles (numba:compile events)",
        f"compiled for more than one signature ({len(multiple)}):",
        *multiple,
        f"never compiled on its own (inlined into callers, or unused) ({len(unused)}): "
        + ", ".join(n.removeprefix("tdefx_pin.") for n in unused),
    ]
    return "\n".join(lines)


def list_signatures() -> str:
    """Run the main job in this process on an empty kernel cache; :func:`signature_report`."""
    with tempfile.TemporaryDirectory(prefix="tdefx-signatures-") as tmp:
        os.environ["NUMBA_CACHE_DIR"] = f"{tmp}/cache"  # read when numba is first imported
        from numba.core import event

        compiles: Counter[str] = Counter()
        seen: dict[str, Any] = {}  # also the run's entry kernels (closures, no module name)

        class _Count(event.Listener):
            def on_start(self, ev: Any) -> None:
                pass

            def on_end(self, ev: Any) -> None:
                fn = ev.data["dispatcher"].py_func
                name = f"{fn.__module__}.{fn.__qualname__}"
                compiles[name] += 1
                seen[name] = ev.data["dispatcher"]

        from tdefx_pin import cli

        with event.install_listener("numba:compile", _Count()):
            if cli.main(["two_link", "--quiet", "--out", f"{tmp}/out"]) != 0:
                raise SystemExit("the main job failed")
        return signature_report({**package_dispatchers(), **seen}, compiles)


def write_section(page: Path, section: str) -> None:
    """Replace the marked section of ``page`` (or append it), written as a unit."""
    text = page.read_text(encoding="utf-8")
    block = f"{BEGIN}\n{section}{END}\n"
    pattern = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END) + r"\n?", re.DOTALL)
    text = pattern.sub(lambda _: block, text) if pattern.search(text) else (
        text.rstrip("\n") + "\n\n" + block)  # fmt: skip
    tmp = page.with_name(page.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, page)


def figure_check(compile_cpu: float) -> None:
    """Print whether the compile figure the notice and the README quote is the measured one."""
    from tdefx_pin.compile_notice import FIRST_RUN_COMPILE_CPU_S

    quoted = FIRST_RUN_COMPILE_CPU_S
    verdict = quoted_verdict(quoted, compile_cpu, "FIRST_RUN_COMPILE_CPU_S", " and the README")
    print(f"first-run compile (cold - warm) = {compile_cpu:.1f} CPU s; quoted {quoted}: {verdict}")


def quoted_verdict(quoted: float, measured: float, name: str, also: str = "") -> str:
    """``agrees`` if the quoted figure is within a quarter of the measured one, else what to do."""
    if abs(quoted - measured) <= 0.25 * measured:
        return "agrees"
    return f"is off by more than a quarter: update {name} (tdefx_pin/compile_notice.py){also}"


#: The batch sweep whose first compile ``--batch`` measures (BATCH_COMPILE_CPU_S quotes it).
BATCH_SWEEP = ["two_link", "--vary", "initial_error_scale=0.5,1", "--duration", "0.3",
               "--backend", "batch", "--quiet", "--out"]  # fmt: skip


def batch_compile(repeats: int) -> list[tuple[float, float]]:
    """``(cold, warm)`` CPU s of :data:`BATCH_SWEEP`, ``repeats`` times, each on a new cache."""
    py = sys.executable
    pairs = []
    with tempfile.TemporaryDirectory(prefix="tdefx-startup-batch-") as tmp:
        for r in range(repeats):
            cache = Path(tmp) / f"cache{r}"
            cache.mkdir()
            env = user_env(NUMBA_CACHE_DIR=str(cache))
            job = [py, "-m", "tdefx_pin.sweep", *BATCH_SWEEP]
            cold, _ = child_cost([*job, f"{tmp}/cold{r}"], env)
            warm, _ = child_cost([*job, f"{tmp}/warm{r}"], env)
            pairs.append((cold, warm))
    return pairs


def batch_report(pairs: list[tuple[float, float]]) -> str:
    """The cold and warm CPU of each pair, the median compile, and whether the notice's
    figure (BATCH_COMPILE_CPU_S) is within a quarter of it."""
    from tdefx_pin.compile_notice import BATCH_COMPILE_CPU_S

    lines = [f"batch sweep: cold {c:.2f} CPU s, warm {w:.2f} CPU s" for c, w in pairs]
    compile_cpu = statistics.median(c - w for c, w in pairs)
    quoted = BATCH_COMPILE_CPU_S
    verdict = quoted_verdict(quoted, compile_cpu, "BATCH_COMPILE_CPU_S")
    lines.append(f"batch first compile (cold - warm) = {compile_cpu:.1f} CPU s; quoted {quoted}: "
                 f"{verdict} ({machine()})")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=None,
                        help="repeats per measurement (default 5; 1 with --batch)")  # fmt: skip
    parser.add_argument("--markdown", type=Path, default=PAGE, help="page to write the section to")
    parser.add_argument("--no-write", action="store_true", help="print only")
    parser.add_argument(
        "--signatures", action="store_true", help="list the kernels' compiled signatures only"
    )
    parser.add_argument(
        "--batch", action="store_true", help="measure the batch backend's first compile only"
    )
    args = parser.parse_args(argv)
    if args.signatures:
        print(list_signatures())
        return 0
    if args.repeats is None:
        args.repeats = 1 if args.batch else 5
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    if args.batch:
        print(batch_report(batch_compile(args.repeats)))
        return 0
    samples = measure(args.repeats)
    m = medians(samples)
    ratios = {
        "load": pair_ratios(samples, "load", "pin"),
        "cold": pair_ratios(samples, "cold", "warm"),
    }
    for key, (cpu, wall) in m.items():
        print(f"{key:5s} {cpu:7.2f} CPU s {wall:7.2f} wall s")
    for key, what, target in (("load", "import + load / pinocchio", TARGET_IMPORT),
                              ("cold", "cold / warm main job     ", TARGET_COLD)):  # fmt: skip
        each = ", ".join(f"{r:.2f}" for r in ratios[key])
        print(f"{what} = {statistics.median(ratios[key]):.2f} (<= {target}; per repeat {each})")
    figure_check(m["cold"][0] - m["warm"][0])
    if not args.no_write:
        write_section(args.markdown, report(m, args.repeats, ratios))
        print(f"wrote the section 'Start-up time' of {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
