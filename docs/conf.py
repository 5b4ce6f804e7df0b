"""Sphinx configuration: numpydoc reference pages from the code, executed examples."""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")  # the examples' figures, without a display

import pipeline  # noqa: E402

project = "rugby-tunnel-pipeline"
author = "the rugby-tunnel-pipeline developers"
copyright = "2026, " + author
release = version = pipeline.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "matplotlib.sphinxext.plot_directive",
]
exclude_patterns = ["_build", "reliability.md", "*.png"]
source_suffix = {".rst": "restructuredtext"}
autosummary_generate = False
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types and units
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
plot_include_source = True
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 110)]
plot_rcparams = {"figure.autolayout": False}
html_theme = "alabaster"
html_theme_options = {"description": "Wind-tunnel reduction and flight of a seamed rugby ball", "fixed_sidebar": True}
html_static_path = []
