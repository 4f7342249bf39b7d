"""Sphinx configuration of jacketctl's documentation.

Offline by design: no intersphinx, no remote inventories, a theme installed from PyPI
(furo, the ``docs`` extra). Build: ``sphinx-build -W -b html docs docs/_build/html``. The
tutorial notebook is executed during the build (myst-nb), failing it on any cell error.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
try:  # the package itself: installed (pip install .[docs]) or, from a source tree, src/
    import jacketctl
except ImportError:  # pragma: no cover - a source tree without an install
    sys.path.insert(0, str(HERE.parent / "src"))
    import jacketctl

project = "jacketctl"
author = "the jacketctl authors"
copyright = "the jacketctl authors"  # noqa: A001 - Sphinx's name
release = jacketctl.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "numpy_docstrings",  # napoleon's NumPy sections (docs/_ext/numpy_docstrings.py)
    "sphinx.ext.mathjax",
    "myst_nb",
    "jacketctl_api",
    "argparse_ref",
    "pydantic_schema",
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "results", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints"]
root_doc = "index"
# "--tau" stays "--tau" (no en dash), quotes stay straight: the text is the CLI's
smartquotes = False

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented"
autodoc_default_options = {"members": True, "show-inheritance": True}
# A reference to a jacketctl name that does not exist (a renamed function, a moved module)
# fails the build; names of other libraries are not linked (offline: no inventories).
nitpicky = True
nitpick_ignore_regex = [(r"py:.*", r"(?!jacketctl\b).*")]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# The tutorial runs on every build, from scratch (no cache in the repository): a cell that
# raises fails the build.
nb_execution_mode = "force"
nb_execution_timeout = 180
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True

html_theme = "furo"
html_title = f"jacketctl {release}"
html_static_path: list[str] = []
html_show_sourcelink = False
