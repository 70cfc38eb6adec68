"""The documentation: every public name is in the API reference; the site builds.

The full Sphinx build (which also runs the example gallery) is slow for a unit
test suite, so it runs only when ``SKSIAM_TEST_DOCS=1`` is set; the check that
``docs/api.rst`` lists every public name is cheap and always runs.
"""

import importlib
import os
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import sksiam

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
API = DOCS / "api.rst"


def _public_subpackages():
    """Subpackages of sksiam with a non-empty ``__all__``, by name."""
    out = {}
    for info in pkgutil.iter_modules(sksiam.__path__):
        if not info.ispkg or info.name.startswith("_"):
            continue
        module = importlib.import_module(f"sksiam.{info.name}")
        names = list(getattr(module, "__all__", []))
        if names:
            out[module.__name__] = names
    return out


def _documented_names(text):
    """``{module: set of names}`` listed in the autosummary tables of `text`."""
    documented = {}
    module = None
    in_table = False
    for line in text.splitlines():
        m = re.match(r"\.\. currentmodule:: (\S+)", line)
        if m:
            module, in_table = m[1], False
            continue
        if line.startswith(".. autosummary::"):
            in_table = True
            continue
        if in_table:
            stripped = line.strip()
            if not stripped or stripped.startswith(":"):
                continue
            if not line.startswith(" "):
                in_table = False
                continue
            documented.setdefault(module, set()).add(stripped)
    return documented


def test_documented_names_parser():
    text = (
        ".. currentmodule:: pkg.a\n\n.. autosummary::\n   :toctree: generated/\n\n"
        "   f\n   g\n\nSome text\n\n.. currentmodule:: pkg.b\n\n.. autosummary::\n\n"
        "   h\n"
    )
    assert _documented_names(text) == {"pkg.a": {"f", "g"}, "pkg.b": {"h"}}


def test_api_reference_lists_every_public_name():
    documented = _documented_names(API.read_text(encoding="utf-8"))
    subpackages = _public_subpackages()
    assert subpackages, "found no sksiam subpackage with an __all__"
    missing = {
        module: sorted(set(names) - documented.get(module, set()))
        for module, names in subpackages.items()
    }
    missing = {m: n for m, n in missing.items() if n}
    assert not missing, (
        f"docs/api.rst does not list these public names (add them to the "
        f"autosummary table under '.. currentmodule:: <module>'): {missing}"
    )
    stale = {
        module: sorted(names - set(subpackages.get(module, [])))
        for module, names in documented.items()
    }
    stale = {m: n for m, n in stale.items() if n}
    assert not stale, f"docs/api.rst lists names that are not public: {stale}"


def test_relative_data_home_is_made_absolute_for_the_session():
    # tests/conftest.py resolves the README's relative form where pytest started,
    # so that tests that change directory, and the docs build, still find it.
    home = os.environ.get("SKSIAM_DATA_HOME")
    if not home:
        pytest.skip("SKSIAM_DATA_HOME is not set")
    assert Path(home).is_absolute(), home


@pytest.mark.parametrize(
    "relative, expected",
    [("_templates", DOCS / "_templates"), ("examples", ROOT / "examples")],
)
def test_conf_makes_a_relative_data_home_absolute(relative, expected):
    # Sphinx from docs/ (make -C docs html): a folder there wins, else the
    # repository root's, where the README's commands run.
    pytest.importorskip("matplotlib")
    code = (
        "import os, runpy; runpy.run_path('conf.py'); "
        "print(os.environ['SKSIAM_DATA_HOME'])"
    )
    env = {**os.environ, "SKSIAM_DATA_HOME": relative, "MPLBACKEND": "Agg"}
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=DOCS,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == str(expected)


@pytest.mark.skipif(
    os.environ.get("SKSIAM_TEST_DOCS") != "1",
    reason="the docs build runs the example gallery (about a minute); set "
    "SKSIAM_TEST_DOCS=1 to run it",
)
def test_docs_build_without_warnings(tmp_path):
    for module in ("sphinx", "numpydoc", "sphinx_gallery", "matplotlib"):
        pytest.importorskip(
            module, reason=f"{module} is not installed: pip install -e '.[docs]'"
        )
    out = tmp_path / "html"
    cmd = [
        sys.executable,
        "-m",
        "sphinx",
        "-b",
        "html",
        "-W",
        "--keep-going",
        "-q",
        "-d",
        str(tmp_path / "doctrees"),
        str(DOCS),
        str(out),
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 0, (
        f"sphinx-build failed (exit {proc.returncode}):\n{proc.stderr[-5000:]}"
    )
    assert (out / "index.html").is_file()
    # One API page per public name, and one gallery page per example.
    for module, names in _public_subpackages().items():
        for name in names:
            page = out / "generated" / f"{module}.{name}.html"
            assert page.is_file(), f"no API page for {module}.{name}"
    for example in sorted((ROOT / "examples").glob("plot_*.py")):
        page = out / "auto_examples" / f"{example.stem}.html"
        assert page.is_file(), f"no gallery page for {example.name}"
        assert "Traceback" not in page.read_text(encoding="utf-8")
