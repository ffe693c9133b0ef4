"""Sphinx configuration of the flexctl documentation.

Build (from the repository root; about half a minute, nothing is executed)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html                       # public site
    python -m sphinx -t instructor -W --keep-going -b html docs docs/_build/instructor   # + solutions

The API reference is generated from ``flexctl.__all__`` (autosummary, numpydoc docstrings);
the labs are rendered by myst-nb from their committed outputs (``nb_execution_mode = "off"``: no
notebook runs during the build) — by default the **student edition** (every cell tagged
``solution`` removed, as ``notebooks/make_student.py`` does), with the tag ``instructor`` the
**instructor edition** (the committed notebooks, solutions included); the gallery collects
``notebooks/figures/*.png`` and every figure stored in the labs of that edition. The generated
sources go to ``docs/_generated/`` (ignored by git), written by the local extension
``_ext/flexctl_docs.py``.
"""

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
# The flexctl of this source tree, not another installed copy.
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

import flexctl  # noqa: E402

project = "flexctl"
author = "flexctl developers"
copyright = "2026, flexctl developers"
release = version = flexctl.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_nb",
    "flexctl_docs",
]

root_doc = "index"
templates_path = ["_templates"]   # autosummary/module.rst: a public submodule page lists no members twice
exclude_patterns = ["_build", "**.ipynb_checkpoints", "_ext"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}

# -- API --------------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": True, "inherited-members": False, "show-inheritance": False}
autodoc_typehints = "none"            # the numpydoc Parameters sections carry the types
numpydoc_show_class_members = False   # autosummary lists the members; no duplicate tables
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# -- notebooks --------------------------------------------------------------
nb_execution_mode = "off"             # render the committed outputs; never run a lab here
nb_output_stderr = "remove"           # warnings printed by a cell are not part of a lab
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3

# -- HTML -------------------------------------------------------------------
html_theme = "alabaster"
#: -t instructor: the edition with the labs' solutions (docs/_ext/flexctl_docs.py)
INSTRUCTOR = tags.has("instructor")  # noqa: F821 - Sphinx provides ``tags`` to conf.py
html_title = f"flexctl {release}" + (" (instructor edition)" if INSTRUCTOR else "")
html_static_path = []
html_theme_options = {"description": "a single flexible-link manipulator on python-control",
                      "page_width": "1100px", "sidebar_width": "230px"}
