"""The API reference renders: a site of the real conf.py and reference/api.md, built with -W.

The full docs build executes the tutorials (minutes); this builds only the API page (and the
generated parameter tables) and checks it with scripts/check_docs_site.py, which .ci/run also
runs on the full site. Skipped without the docs extra (``pip install '.[docs]'``).
"""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


@pytest.fixture(scope="module")
def checker():
    name = "tdefx_pin_check_docs_site"
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / "check_docs_site.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop(name, None)


def _api_site(src: Path, api_text: str) -> Path:
    """A docs source tree of the real conf.py and extensions with only the API page."""
    shutil.copy(DOCS / "conf.py", src / "conf.py")
    shutil.copytree(DOCS / "_ext", src / "_ext")
    (src / "reference").mkdir()
    (src / "reference" / "api.md").write_text(api_text, encoding="utf-8")
    (src / "index.md").write_text(
        "# tdefx_pin\n\n```{toctree}\nreference/parameters\nreference/api\n```\n", encoding="utf-8"
    )
    return src


def _build(src: Path, out: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(src), str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.slow
def test_the_api_page_renders_every_public_object_without_warnings(tmp_path, checker):
    pytest.importorskip("myst_nb")
    pytest.importorskip("furo")
    src = tmp_path / "src"
    src.mkdir()
    _api_site(src, (DOCS / "reference" / "api.md").read_text(encoding="utf-8"))
    built = _build(src, tmp_path / "html")
    assert built.returncode == 0, built.stderr[-4000:]
    assert checker.check(tmp_path / "html") == []
    page = (tmp_path / "html" / "reference" / "api.html").read_text(encoding="utf-8")
    # autodoc's own markup for a rendered signature, not the directive's text
    assert 'id="tdefx_pin.simulator.simulate"' in page
    assert 'id="tdefx_pin.result.SimulationResult.to_xarray"' in page


def test_the_check_reports_a_raw_directive_and_a_missing_inventory(tmp_path, checker):
    (tmp_path / "reference").mkdir()
    (tmp_path / "reference" / "api.html").write_text(
        "<p>.. py:class:: SimulationResult(summary, arrays)</p>", encoding="utf-8"
    )
    no_inventory = f"{tmp_path}: no objects.inv (is this a built Sphinx html site?)"
    assert checker.check(tmp_path) == [no_inventory]
    raw = "reference/api.html: raw directive"
    assert checker.raw_directives(tmp_path) == [f"{raw} '.. py:class::'"]
    (tmp_path / "reference" / "api.html").write_text("<p>.. automodule:: x</p>", encoding="utf-8")
    assert checker.raw_directives(tmp_path) == [f"{raw} '.. automodule::'"]


def test_the_required_objects_cover_the_issue_list_and_every_export(checker):
    import tdefx_pin as tp

    needed = checker.required()
    for name in ("simulate", "run_spec", "compare", "load_robot", "load_sweep", "Progress"):
        assert f"tdefx_pin.{name}" in needed
    assert "tdefx_pin.sweep.run_sweep" in needed
    assert "tdefx_pin.exceptions.ViewerError" in needed
    assert "tdefx_pin.exceptions.RunInterrupted" in needed
    assert "tdefx_pin.result.SimulationResult.to_xarray" in needed
    # a name users import is an entry under that name (an alias of the documented object)
    assert needed["tdefx_pin.simulate"] == ["tdefx_pin.simulate"]
    assert needed["tdefx_pin.SimulationResult.plot"] == ["tdefx_pin.SimulationResult.plot"]
    # an exception is documented under the module that defines it
    assert "tdefx_pin.exceptions.ConfigError" in needed["tdefx_pin.exceptions.ConfigError"]
    assert tp.simulate.__module__ == "tdefx_pin.simulator"
    assert "tdefx_pin.TDEFxFSMC.reset" in needed
