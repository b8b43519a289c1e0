"""What a sweep varies: ``--vary`` axes, and their expansion into numbered, seeded runs.

An axis is either a *grid* axis (a list of values, or ``linspace:lo:hi:n`` /
``logspace:lo:hi:n``) or a *random* axis (``uniform:lo:hi`` / ``loguniform:lo:hi``). The runs
are the cartesian product of the grid axes (first axis slowest), each repeated ``samples``
times; random axes draw a fresh value for every run.

Everything random about run ``i`` of a sweep with seed ``S`` comes from
``numpy.random.SeedSequence(S, spawn_key=(i, ...))`` — the draws of its random axes and the seed
handed to the simulation — so a run is the same whichever backend, worker or order runs it,
and whatever the other runs are.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from ..parameters import parse_value
from ..settings import MAX_SEED, read_integer
from ..wording import label

__all__ = [
    "MAX_RUNS",
    "MAX_VARIED",
    "Axis",
    "Layout",
    "RunPoint",
    "expand",
    "layout",
    "parse_axis",
    "run_id",
    "run_seed",
]

GRID_KINDS = ("linspace", "logspace")
RANDOM_KINDS = ("uniform", "loguniform")

#: The most runs one sweep may have (planning validates each run: about 0.5 ms a run).
MAX_RUNS = 100_000
#: The most settings one sweep may vary (more than there are settings).
MAX_VARIED = 256


@dataclass(frozen=True)
class Axis:
    """One varied setting (or several settings varied together).

    Attributes:
        keys: Setting names; more than one for a linked axis whose values are tuples.
        values: Grid values (for a linked axis, one tuple per point); empty for a random axis.
        distribution: ``"uniform"`` or ``"loguniform"`` for a random axis, else ``None``.
        low: Lower end of a random axis.
        high: Upper end of a random axis.
        text: The ``--vary`` text it came from (for messages and ``sweep.json``).
    """

    keys: tuple[str, ...]
    values: tuple[Any, ...] = ()
    distribution: str | None = None
    low: float = 0.0
    high: float = 0.0
    text: str = ""

    @property
    def is_random(self) -> bool:
        """Whether values are drawn per run rather than listed."""
        return self.distribution is not None

    def draw(self, rng: np.random.Generator) -> float:
        """One value of a random axis."""
        if self.distribution == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))

    @classmethod
    def linked(cls, keys: Sequence[str], points: Sequence[Sequence[Any]]) -> Axis:
        """A grid axis that varies several settings together, e.g. ``dt`` and ``log_every``."""
        keys = tuple(keys)
        rows = tuple(tuple(p) for p in points)
        if not rows or any(len(r) != len(keys) for r in rows):
            raise ConfigError(f"a linked axis over {keys} needs points of {len(keys)} values each")
        return cls(keys=keys, values=rows, text=f"{','.join(keys)} linked ({len(rows)} points)")


@dataclass(frozen=True)
class RunPoint:
    """One run of a sweep: its number, id, setting values and simulation seed."""

    index: int
    run_id: str
    values: dict[str, Any] = field(default_factory=dict)
    seed: int = 0


def run_id(index: int, total: int) -> str:
    """The id of run ``index`` (0-based) of a sweep of ``total`` runs: ``r0000``, ``r0001``, ..."""
    return f"r{index:0{max(4, len(str(total - 1)))}d}"


def _number(text: str, what: str) -> float:
    """An end of a range, in ASCII digits (``float`` also reads ``"١"``)."""
    try:
        if not text.isascii():
            raise ValueError(text)
        return float(text)
    except ValueError:
        raise ConfigError(f"{what}: {text!r} is not a number (ASCII digits)") from None


def _split_top_level(text: str) -> list[str]:
    """Split on commas outside brackets: ``"0.5,[1,2],3"`` → ``["0.5", "[1,2]", "3"]``."""
    parts: list[str] = []
    current: list[str] = []
    depth = 0
    for ch in text:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
            if depth < 0:
                raise ConfigError(f"unbalanced ']' in {text!r}")
        if ch == "," and depth == 0:
            parts.append("".join(current).strip())
            current = []
            if len(parts) > MAX_RUNS:  # before a 20 MB list of values is split whole
                raise ConfigError(
                    f"{text[:40]!r}... has more values than a sweep may have runs ({MAX_RUNS})"
                )
        else:
            current.append(ch)
    if depth:
        raise ConfigError(f"unbalanced '[' in {text!r}")
    parts.append("".join(current).strip())
    return parts


def _value(token: str, what: str) -> Any:
    """A number, a per-joint tuple (``[a,b]``), or text (e.g. ``acceleration=exact``)."""
    if not token:
        raise ConfigError(f"{what}: empty value")
    try:
        return parse_value(token, what)
    except ConfigError:
        if token.startswith("["):
            raise
        return token


def _too_many_points(what: str, count: str) -> str:
    """The line for a grid axis of ``count`` points, more than :data:`MAX_RUNS`."""
    return (f"{what}: {count} points is more than a sweep may have ({MAX_RUNS} runs); use "
            "fewer points")  # fmt: skip


def parse_axis(text: str) -> Axis:
    """Parse one ``--vary`` argument.

    Forms: ``key=v1,v2,...`` (per-joint values in brackets: ``alpha=[0.5,0.6],0.4``),
    ``key=linspace:lo:hi:n``, ``key=logspace:lo:hi:n`` (n values, log-spaced between lo and
    hi), ``key=uniform:lo:hi`` and ``key=loguniform:lo:hi`` (one draw per run, needs
    ``--samples``).

    Raises:
        ConfigError: With a message naming the malformed part (in Python, not text).
    """
    if not isinstance(text, str):
        raise ConfigError(f"parse_axis takes text such as 'alpha=0.5,0.6', got "
                          f"{type(text).__name__} {text!r:.60}")  # fmt: skip
    key, sep, rhs = text.partition("=")
    key, rhs = key.strip(), rhs.strip()
    what = label(f"--vary {key}", f"axis {key!r}")
    if not sep or not key or not rhs:
        form = label("--vary expects KEY=VALUES", "parse_axis expects KEY=VALUES (e.g. "
                     "'alpha=0.5,0.6' or 'alpha=linspace:0.3:0.9:4')")  # fmt: skip
        raise ConfigError(f"{form}, got {text!r}")
    kind, _, rest = rhs.partition(":")
    if kind in GRID_KINDS + RANDOM_KINDS:
        parts = rest.split(":")
        want = 3 if kind in GRID_KINDS else 2
        if len(parts) != want:
            form = f"{kind}:lo:hi:n" if kind in GRID_KINDS else f"{kind}:lo:hi"
            raise ConfigError(f"{what}: expected {form}, got {rhs!r}")
        lo, hi = _number(parts[0], what), _number(parts[1], what)
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
            raise ConfigError(f"{what}: need finite lo < hi, got {lo:g} and {hi:g}")
        if kind.startswith("log") and lo <= 0:
            raise ConfigError(f"{what}: {kind} needs lo > 0, got {lo:g}")
        if kind in RANDOM_KINDS:
            return Axis(keys=(key,), distribution=kind, low=lo, high=hi, text=text)
        braced = what.replace("{", "{{").replace("}", "}}")  # read_integer formats `above`
        n = read_integer(f"{what}: the number of points", parts[2], 2, MAX_SEED,
                         above=_too_many_points(braced, "{}"))  # fmt: skip
        if n > MAX_RUNS:  # in an int64's range: said with the count in digits
            raise ConfigError(_too_many_points(what, str(n)))
        grid = np.linspace(lo, hi, int(n)) if kind == "linspace" else np.geomspace(lo, hi, int(n))
        values = tuple(float(v) for v in grid)
    else:
        values = tuple(_value(t, what) for t in _split_top_level(rhs))
    return Axis(keys=(key,), values=values, text=text)


def run_seed(sweep_seed: int, index: int) -> int:
    """Seed handed to the simulation of run ``index`` (a 32-bit integer)."""
    ss = np.random.SeedSequence(sweep_seed, spawn_key=(index, 1))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def _draw_rng(sweep_seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(sweep_seed, spawn_key=(index, 0)))


def expand(axes: Sequence[Axis], samples: int = 1, seed: int = 0) -> list[RunPoint]:
    """All runs of a sweep, numbered in a fixed order (:meth:`Layout.point` of each index).

    Args:
        axes: Grid and random axes; a key may appear in one axis only.
        samples: Runs per grid point (random axes draw a new value for each); must be given
            (> 1 makes sense) when there is a random axis.
        seed: Sweep seed (an integer >= 0).

    Raises:
        ConfigError: For a key varied twice, bad ``samples`` or ``seed``, more than
            :data:`MAX_RUNS` runs or :data:`MAX_VARIED` varied settings.
    """
    plan = layout(axes, samples, seed)
    return [plan.point(index) for index in range(plan.total)]


@dataclass(frozen=True)
class Layout:
    """A validated sweep shape: any run's values and seed from its index alone.

    Attributes:
        grid: The grid axes (first slowest).
        random_axes: The random axes (one draw each per run).
        samples: Runs per grid point.
        seed: Sweep seed.
        total: Runs.
    """

    grid: tuple[Axis, ...]
    random_axes: tuple[Axis, ...]
    samples: int
    seed: int
    total: int

    def point(self, index: int) -> RunPoint:
        """Run ``index`` (0-based, < :attr:`total`): the cartesian product's point, then draws."""
        rest = index // self.samples
        picks: list[Any] = []
        for axis in reversed(self.grid):  # the last axis varies fastest
            rest, at = divmod(rest, len(axis.values))
            picks.append(axis.values[at])
        values: dict[str, Any] = {}
        for axis, value in zip(self.grid, reversed(picks), strict=True):
            if len(axis.keys) == 1:
                values[axis.keys[0]] = value
            else:
                values.update(zip(axis.keys, value, strict=True))
        if self.random_axes:
            rng = _draw_rng(self.seed, index)
            for axis in self.random_axes:
                values[axis.keys[0]] = axis.draw(rng)
        return RunPoint(index, run_id(index, self.total), values, run_seed(self.seed, index))


def layout(axes: Sequence[Axis], samples: int = 1, seed: int = 0) -> Layout:
    """The :class:`Layout` of a sweep (see :func:`expand` for the arguments and errors)."""
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ConfigError(f"{label('--samples', 'samples=')} must be an integer >= 1, got "
                          f"{samples!r}")  # fmt: skip
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ConfigError(f"{label('--seed', 'seed=')} must be an integer >= 0 and <= "
                          f"{MAX_SEED} (what an int64 holds), got {seed!r}")  # fmt: skip
    seen: set[str] = set()
    for axis in axes:
        for key in axis.keys:
            if key in seen:
                raise ConfigError(label(
                    f"--vary {key} is given twice; give all its values in one --vary",
                    f"axis key {key!r} is given twice (in two axes); give all its values in "
                    "one parse_axis",
                ))  # fmt: skip
            seen.add(key)
    if len(seen) > MAX_VARIED:
        raise ConfigError(
            f"the sweep varies {len(seen)} settings; the limit is {MAX_VARIED} (more than there "
            "are settings): vary fewer"
        )
    grid = tuple(a for a in axes if not a.is_random)
    random_axes = tuple(a for a in axes if a.is_random)
    points = math.prod(len(a.values) for a in grid)
    total = points * samples
    if total > MAX_RUNS:
        parts = [" x ".join(str(len(a.values)) for a in grid) + " grid points"] if grid else []
        shape = " x ".join([*parts, *([f"{samples} samples"] if samples > 1 else [])])
        raise ConfigError(
            f"the sweep has {total} runs ({shape}); the limit is {MAX_RUNS} runs per sweep: "
            "use fewer values or samples, or split it into several sweeps (e.g. by "
            f"{label('--seed', 'seed=')})"
        )
    return Layout(grid, random_axes, samples, seed, total)
