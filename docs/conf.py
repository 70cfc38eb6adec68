"""Sphinx configuration of the sksiam documentation.

Build with ``make -C docs html`` or
``python -m sphinx -b html -W --keep-going docs docs/_build/html``.
The build works offline: nothing is fetched from the network.
"""

import os
import sys
from pathlib import Path

import matplotlib

# The gallery renders figures headless, also on machines with a display.
matplotlib.use("Agg")

# Document the checkout this file sits in, even if another sksiam is installed.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import sksiam  # noqa: E402

# The gallery runs each example from its own folder, so a relative
# SKSIAM_DATA_HOME (the README's ../shared/jigsaws) is made absolute first:
# against the current directory, or, when it names no folder there, against
# the repository root (`make -C docs html` runs Sphinx from docs/).
_home = os.environ.get("SKSIAM_DATA_HOME")
if _home and not Path(_home).expanduser().is_absolute():
    _here = Path(_home).expanduser().resolve()
    _root = (Path(__file__).resolve().parents[1] / Path(_home).expanduser()).resolve()
    os.environ["SKSIAM_DATA_HOME"] = str(
        _root if not _here.is_dir() and _root.is_dir() else _here
    )

# -- Project -----------------------------------------------------------------
project = "sksiam"
author = "sksiam developers"
copyright = "sksiam developers"
release = sksiam.__version__
version = ".".join(release.split(".")[:2])

# -- General -----------------------------------------------------------------
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
root_doc = "index"
default_role = "obj"

# Every reference to sksiam's own objects must resolve (a broken one fails the
# -W build of tests/test_docs.py). Left unchecked: other libraries' objects
# (no inventory is fetched offline, see intersphinx below), torch's inherited
# docstrings, and numpydoc's `name` for a parameter (a plain identifier).
nitpicky = True
_OTHER_LIBRARIES = (
    r"(sklearn|numpy|np|scipy|pandas|pd|torch|skorch|joblib|sktime|onnxruntime"
    r"|dask|distributed|matplotlib|tqdm|functools|warnings|pathlib|os)(\..+)?"
)
nitpick_ignore_regex = [
    (r"py:.*", _OTHER_LIBRARIES),
    (r"py:obj", r"[A-Za-z_][A-Za-z0-9_]*"),
    (r"py:class", r"Module"),
]

# -- autodoc / autosummary / numpydoc ----------------------------------------
autosummary_generate = True
autodoc_default_options = {"members": True}
autodoc_typehints = "none"
numpydoc_show_class_members = False
# Parameter types stay plain text: the libraries they name (numpy,
# scikit-learn, torch) are not cross-referenced offline.
numpydoc_xref_param_type = False

# -- intersphinx -------------------------------------------------------------
# No network on the build machines: no inventory is fetched, so references to
# numpy / scikit-learn / torch objects stay plain text. Set
# SKSIAM_DOCS_INTERSPHINX=1 on a machine with network access to link them.
if os.environ.get("SKSIAM_DOCS_INTERSPHINX") == "1":
    intersphinx_mapping = {
        "python": ("https://docs.python.org/3", None),
        "numpy": ("https://numpy.org/doc/stable", None),
        "pandas": ("https://pandas.pydata.org/docs", None),
        "sklearn": ("https://scikit-learn.org/stable", None),
        "torch": ("https://docs.pytorch.org/docs/stable", None),
        "skorch": ("https://skorch.readthedocs.io/en/stable", None),
    }
else:
    intersphinx_mapping = {}

# -- sphinx-gallery ----------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    # "Examples using X" mini-galleries on the API pages.
    "doc_module": ("sksiam",),
    "backreferences_dir": "generated/backreferences",
    "reference_url": {"sksiam": None},
}

# -- HTML --------------------------------------------------------------------
html_theme = "alabaster"
html_title = f"sksiam {release}"
html_theme_options = {
    "description": "Runtime detection of executional errors in robot-assisted "
    "surgery, scikit-learn compatible",
    "fixed_sidebar": True,
    "page_width": "1100px",
    "sidebar_width": "230px",
}
html_static_path = []


# -- Members inherited from other libraries ------------------------------------
def _skip_foreign_members(app, what, name, obj, skip, options):
    """Leave out class members defined outside sksiam.

    Methods inherited from scikit-learn (``get_params``, ``set_output``,
    ``set_*_request``, ...) and torch (``nn.Module``) are documented by those
    projects, and their docstrings cross-reference pages that only exist
    there; sksiam's own inherited methods (``predict_windows``, ...) stay.
    """
    if skip or what not in ("class", "exception"):
        return None
    target = getattr(obj, "fget", obj)
    target = getattr(target, "__func__", target)
    module = getattr(target, "__module__", None)
    if isinstance(module, str) and not module.startswith("sksiam"):
        return True
    return None


def setup(app):
    app.connect("autodoc-skip-member", _skip_foreign_members)
