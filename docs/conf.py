"""Sphinx configuration of the uvms_wbc pages: ``pip install -r docs/requirements.txt`` in an environment where
uvms_wbc is installed, then ``sphinx-build -W -b html docs docs/_build/html``."""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
# The uvms_wbc documented is the installed one (an editable install documents this checkout): the
# checkout's own folder is not put on the path, as it holds no compiled core after `pip install .`.
sys.path.insert(0, str(HERE / "_ext"))

import uvms_wbc  # noqa: E402

project = "uvms_wbc"
author = "uvms_wbc developers"
copyright = "uvms_wbc developers, BSD-3-Clause"
release = version = uvms_wbc.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "uvms_docs",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3                      # #section-slugs in Markdown links, as GitHub makes them

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "signature"
autoclass_content = "both"                    # the class docstring and its __init__'s
napoleon_use_ivar = True                      # "Attributes:" as a field list: no duplicate of a property

html_theme = "alabaster"
html_title = f"uvms_wbc {release}"
html_static_path: list[str] = []
