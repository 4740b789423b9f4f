"""Sphinx configuration of the plyds-sklearn documentation."""

import os

import plyds_sklearn

project = "plyds-sklearn"
author = "plyds-sklearn developers"
release = plyds_sklearn.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

autosummary_generate = True
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
autodoc_default_options = {
    "members": True,
    # scikit-learn's own methods are documented by scikit-learn
    "exclude-members": "score, set_fit_request, set_score_request, set_predict_request, "
    "set_params, get_params, get_metadata_routing",
}
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py",
                    "auto_examples/*.zip", "auto_examples/*.md5"]
templates_path = ["_templates"]
html_theme = "alabaster"
html_static_path = []

intersphinx_mapping = {}  # no network on the build machines

sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"plot_",
    # PLYDS_DOCS_QUICK=1 builds the pages without running the examples (CI)
    "plot_gallery": "False" if os.environ.get("PLYDS_DOCS_QUICK") else "True",
    "download_all_examples": False,
}
