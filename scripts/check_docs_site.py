"""Check a built docs site: the API reference rendered and documents every public object.

    python scripts/check_docs_site.py BUILD_DIR

``sphinx -W`` passes on a page whose autodoc directives were parsed as Markdown (the page then
shows raw ``.. py:class::`` text and documents nothing), so this looks at what was built:

* no HTML page contains a raw reStructuredText directive (``.. py:...::``, ``.. auto...::``);
* ``objects.inv`` holds a Python entry for every public object: the names of ``tdefx_pin``'s and
  ``tdefx_pin.sweep``'s ``__all__`` under those very names (``tdefx_pin.simulate``, an alias
  of the documented ``tdefx_pin.simulator.simulate``), every public method and property of the
  classes among them, every exception and the plotting functions.

* the executed notebook pages show what the reader is promised (tutorial 06: a figure, a
  table, the inline 3-D view) and no tutorial shows an error or a traceback.

Exit 0 when the site is complete, 1 with one line per problem otherwise (.ci/run runs it
after the docs build).
"""

from __future__ import annotations

import inspect
import re
import sys
import types
from collections.abc import Iterable
from pathlib import Path

#: The packages users import from: each name of their ``__all__`` is an entry under it.
PUBLIC = ("tdefx_pin", "tdefx_pin.sweep")
RAW_DIRECTIVE = re.compile(r"\.\. (?:py:[a-z]+|auto[a-z]+)::")
# The objects the issue names, beside everything the top-level package exports.
NAMED = [
    "tdefx_pin.simulator.simulate",
    "tdefx_pin.simulator.run_spec",
    "tdefx_pin.compare.compare",
    "tdefx_pin.robot.load_robot",
    "tdefx_pin.sweep.load_sweep",
    "tdefx_pin.sweep.run_sweep",
    "tdefx_pin.result.SimulationResult",
    "tdefx_pin.result.SimulationResult.to_dataframe",
    "tdefx_pin.result.SimulationResult.to_xarray",
    "tdefx_pin.result.SimulationResult.plot",
    "tdefx_pin.progress.Progress",
    "tdefx_pin.plotting.ResultPlot",
    "tdefx_pin.plotting.ResultPlot.savefig",
    "tdefx_pin.fractional.FractionalOperator",
]

#: Executed pages and what the reader must see on each: what, and the HTML that shows it.
NOTEBOOK_OUTPUTS = {
    "tutorials/06_notebook_session.html": {
        "a figure": re.compile(r'<img [^>]*src="[^"]*_images/[^"]+\.png"'),
        "a table": re.compile(r'<table [^>]*class="dataframe'),
        "the inline 3-D view": re.compile(r'<iframe srcdoc="[^"]*tdefx-commands[^"]*"'),
    },
}
#: An error shown as a cell's output (a traceback, or myst-nb's error output).
ERROR_OUTPUT = re.compile(r'class="output (?:error|traceback)|Traceback \(most recent call last\)')


def notebook_problems(build: Path) -> list[str]:
    """Missing outputs of the pages of NOTEBOOK_OUTPUTS, and tutorials that show an error."""
    found = []
    for name, outputs in NOTEBOOK_OUTPUTS.items():
        page = build / name
        if not page.is_file():
            found.append(f"{name}: not built (is it in a toctree?)")
            continue
        text = page.read_text(encoding="utf-8", errors="replace")
        found += [f"{name}: no {what} in the page" for what, shown in outputs.items()
                  if not shown.search(text)]  # fmt: skip
    for page in sorted((build / "tutorials").glob("*.html")):
        match = ERROR_OUTPUT.search(page.read_text(encoding="utf-8", errors="replace"))
        if match:
            found.append(f"{page.relative_to(build)}: an error output ({match.group(0)!r})")
    return found


def raw_directives(build: Path) -> list[str]:
    """Pages of the site that show a raw reST directive, with the first one found."""
    found = []
    for page in sorted(build.rglob("*.html")):
        match = RAW_DIRECTIVE.search(page.read_text(encoding="utf-8", errors="replace"))
        if match:
            found.append(f"{page.relative_to(build)}: raw directive {match.group(0)!r}")
    return found


def python_entries(build: Path) -> set[str]:
    """The names of the Python objects in the site's ``objects.inv``."""
    from sphinx.util.inventory import InventoryFile

    with open(build / "objects.inv", "rb") as f:
        inventory = InventoryFile.load(f, "", lambda base, uri: uri)
    return {name for kind, names in inventory.items() if kind.startswith("py:") for name in names}


def _modules() -> list[types.ModuleType]:
    return [m for n, m in sorted(sys.modules.items()) if n.startswith("tdefx_pin") and m]


def _homes(obj: object, name: str) -> list[str]:
    """Every dotted name under which some tdefx_pin module exports ``obj`` as ``name``."""
    return [f"{m.__name__}.{name}" for m in _modules() if getattr(m, name, None) is obj]


def _members(cls: type) -> Iterable[str]:
    """Public methods and properties a class defines itself (what a user calls on it)."""
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(value, (property, classmethod, staticmethod)) or inspect.isfunction(value):
            yield name


def required() -> dict[str, list[str]]:
    """Each required object, with the inventory names any one of which documents it."""
    import tdefx_pin
    import tdefx_pin.exceptions
    import tdefx_pin.plotting
    import tdefx_pin.sweep

    needed: dict[str, list[str]] = {name: [name] for name in NAMED}
    public = [(tdefx_pin, n) for n in tdefx_pin.__all__ if n != "__version__"]
    public += [(tdefx_pin.sweep, n) for n in tdefx_pin.sweep.__all__]
    public += [(tdefx_pin.plotting, n) for n in ("plot_result", "plot_comparison", "plot_tde")]
    errors = tdefx_pin.exceptions
    public += [
        (errors, n)
        for n, v in vars(errors).items()
        if isinstance(v, type) and issubclass(v, BaseException) and v.__module__ == errors.__name__
    ]
    for module, name in public:
        obj = getattr(module, name)
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue  # constants (CONTROLLERS, SCENARIOS) are data, not API objects
        public_name = f"{module.__name__}.{name}"
        # the names users import (tdefx_pin.X, tdefx_pin.sweep.X) must be entries themselves
        homes = [public_name] if module.__name__ in PUBLIC else _homes(obj, name)
        needed[public_name] = homes
        if inspect.isclass(obj):
            for member in _members(obj):
                needed[f"{public_name}.{member}"] = [f"{h}.{member}" for h in homes]
    # SimulationResult's whole public surface (view() and whatever comes next), by name.
    for member in _members(tdefx_pin.SimulationResult):
        needed[f"tdefx_pin.result.SimulationResult.{member}"] = [
            f"tdefx_pin.result.SimulationResult.{member}"
        ]
    return needed


def missing_entries(build: Path) -> list[str]:
    """Required objects that no ``objects.inv`` entry documents."""
    entries = python_entries(build)
    return [
        f"objects.inv: no entry for {name} (looked for {', '.join(homes)})"
        for name, homes in sorted(required().items())
        if not entries.intersection(homes)
    ]


def check(build: Path) -> list[str]:
    """The API reference's problems (empty when it is complete)."""
    if not (build / "objects.inv").is_file():
        return [f"{build}: no objects.inv (is this a built Sphinx html site?)"]
    return raw_directives(build) + missing_entries(build)


def main(argv: list[str]) -> int:
    """Print one line per problem; exit 1 if any, 2 on a bad command line."""
    if len(argv) != 1:
        print("usage: python scripts/check_docs_site.py BUILD_DIR", file=sys.stderr)
        return 2
    problems = check(Path(argv[0])) + notebook_problems(Path(argv[0]))
    for line in problems:
        print(line, file=sys.stderr)
    if not problems:
        print(f"{argv[0]}: the API reference documents all {len(required())} public objects; "
              "the notebook pages show their outputs")  # fmt: skip
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
