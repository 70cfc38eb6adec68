"""sksiam.show_versions() and ``sksiam show-versions``."""

import platform

import numpy as np
import sklearn
import skorch
import torch

import sksiam
from sksiam import _show_versions
from sksiam.cli import main


def _fields(text):
    """``{key: value}`` of the ``key: value`` lines of the output."""
    out = {}
    for line in text.splitlines():
        key, sep, value = line.partition(": ")
        if sep:
            out.setdefault(key.strip(), value.strip())
    return out


def test_show_versions_prints_the_environment(capsys):
    sksiam.show_versions()
    text = capsys.readouterr().out
    for section in (
        "System:",
        "Python dependencies:",
        "PyTorch:",
        "Built with OpenMP:",
        "threadpoolctl info:",
    ):
        assert section in text
    fields = _fields(text)
    assert fields["sksiam"] == sksiam.__version__
    assert fields["sklearn"] == sklearn.__version__
    assert fields["skorch"] == skorch.__version__
    assert fields["torch"] == torch.__version__
    assert fields["numpy"] == np.__version__
    assert fields["machine"] == platform.platform()
    assert fields["CUDA available"] == str(torch.cuda.is_available())
    assert fields["threads"] == str(torch.get_num_threads())
    assert fields["deterministic algorithms"] == str(
        torch.are_deterministic_algorithms_enabled()
    )
    for key in ("scipy", "pandas", "joblib", "threadpoolctl", "user_api"):
        assert key in fields


def test_missing_package_is_reported_as_none(monkeypatch, capsys):
    monkeypatch.setattr(
        _show_versions,
        "_DEPENDENCIES",
        [*_show_versions._DEPENDENCIES, ("surely-not-installed-pkg", "notapkg")],
    )
    sksiam.show_versions()
    assert _fields(capsys.readouterr().out)["notapkg"] == "None"


def test_show_versions_command(capsys):
    assert main(["show-versions"]) == 0
    cli = capsys.readouterr().out
    sksiam.show_versions()
    api = capsys.readouterr().out
    assert cli == api
    assert main(["--help"]) == 0
    assert "show-versions" in capsys.readouterr().out
