"""Sphinx configuration of the API reference (``docs/api``).

Build it from the repository root::

    python -m sphinx -W -b html docs/api docs/api/_build

``-W`` turns every warning (a broken docstring, a dangling reference) into an
error; ``tests/test_docs.py`` runs that build.  The modules documented are
listed in ``modules.rst``, one ``automodule`` each.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

# Document the checkout this file is in, not whatever copy is installed.
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

project = "active-tube"
author = "the active-tube developers"
copyright = "2018 paper by Julien & Alim; code by " + author  # noqa: A001 - Sphinx's name

extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]

# numpy-style docstrings only; attributes as variables so a dataclass field
# listed under "Attributes" is not documented twice.
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_preserve_defaults = True  # show `Parameters()`, not its repr

exclude_patterns = ["_build"]
html_theme = "alabaster"
