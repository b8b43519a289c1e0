"""Sphinx configuration of the tdefx_pin docs site.

Build (warnings are errors; the tutorials are executed during the build):

    pip install '.[docs]'
    python -m sphinx -W -b html docs /tmp/tdefx-docs
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))

import tdefx_pin  # noqa: E402

project = "tdefx_pin"
author = "the tdefx_pin developers"
release = version = tdefx_pin.__version__
copyright = "2026, the tdefx_pin developers"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "paramtables",
    "public_names",
]

source_suffix = {".md": "myst-nb", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "**/.ipynb_checkpoints", "jupyter_execute"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# The tutorials are notebooks in MyST Markdown, executed at every build (their figures and
# numbers are what this build's code produced).
nb_execution_mode = "force"
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "show-inheritance": True}
napoleon_google_docstring = True
napoleon_numpy_docstring = False

html_theme = "furo"
html_title = f"tdefx_pin {release}"
