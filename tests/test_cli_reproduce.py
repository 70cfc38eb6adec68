"""The ``sksiam reproduce`` and ``sksiam demo`` commands."""

import importlib.util

import pandas as pd
import pytest
import torch

from sksiam import cli
from sksiam.datasets import make_surgical_kinematics
from sksiam.experiments import _report


@pytest.fixture
def synthetic_jigsaws(monkeypatch):
    """reproduce() reads a small synthetic dataset instead of a JIGSAWS folder."""
    bunch = make_surgical_kinematics(
        n_surgeons=2, n_trials=2, signal=1.0, random_state=0
    )
    seen = {}

    def fake_load(data_home, *, gestures):
        seen["data_home"], seen["gestures"] = data_home, gestures
        return bunch

    monkeypatch.setattr(_report, "load_jigsaws", fake_load)
    return seen


def _usage_error(capsys, argv):
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return captured.err


def test_help_lists_the_commands(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "reproduce" in out and "demo" in out
    assert cli.main(["reproduce", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--setups", "--networks", "--tune", "--audit", "--resume"):
        assert option in out


@pytest.mark.parametrize(
    "argv, valid",
    [
        (["--setups", "GSTS", "GSTX"], "'GSTS', 'GST*', 'G*TS', 'G*T*'"),
        (["--networks", "cnn", "transformer"], "'cnn', 'lstm', 'siamese-cnn'"),
        (["--baselines", "oracle"], "'all-erroneous', 'majority'"),
        (["--profile", "fast"], "'quick', 'paper'"),
        (["--audit", "leaky"], "'carry-over'"),
    ],
)
def test_unknown_names_list_the_valid_choices(capsys, argv, valid):
    err = _usage_error(capsys, ["reproduce", *argv])
    assert "invalid choice" in err and valid in err


def test_missing_data_home_is_one_line(tmp_path, capsys):
    where = tmp_path / "nowhere"
    err = _usage_error(
        capsys, ["reproduce", "--data-home", str(where), "--out", str(tmp_path / "o")]
    )
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("sksiam reproduce: error: ") and str(where) in lines[0]


def test_scheduler_needs_the_dask_backend(capsys):
    err = _usage_error(capsys, ["reproduce", "--scheduler", "tcp://127.0.0.1:8786"])
    assert "--backend dask" in err


def test_dask_backend_without_dask_is_a_clear_error(monkeypatch, capsys):
    from sksiam.experiments import _cli

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        _cli.importlib.util,
        "find_spec",
        lambda name, *a: None if name == "distributed" else find_spec(name, *a),
    )
    err = _usage_error(capsys, ["reproduce", "--backend", "dask"])
    assert "sksiam[dask]" in err


@pytest.mark.skipif(torch.cuda.is_available(), reason="CUDA is available here")
def test_cuda_without_a_gpu_is_a_clear_error(synthetic_jigsaws, tmp_path, capsys):
    err = _usage_error(
        capsys, ["reproduce", "--device", "cuda", "--out", str(tmp_path)]
    )
    assert "CUDA is not available" in err
    assert "data_home" not in synthetic_jigsaws  # refused before loading the data


def test_reproduce_writes_the_outputs_and_resumes(synthetic_jigsaws, tmp_path, capsys):
    out = tmp_path / "results"
    argv = [
        "reproduce",
        "--data-home",
        "somewhere",
        "--out",
        str(out),
        "--setups",
        "G*T*",
        "GST*",
        "--networks",
        "cnn",
        "--baselines",
        "all-erroneous",
        "--profile",
        "demo",
        "--no-figures",
    ]
    assert cli.main([*argv, "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == str(out) and captured.err == ""
    assert synthetic_jigsaws["data_home"] == "somewhere"
    assert synthetic_jigsaws["gestures"] == ["G1", "G2", "G3", "G4", "G6"]
    for name in ("results.csv", "summary.csv", "summary.md", "report.md"):
        assert (out / name).exists(), name
    results = pd.read_csv(out / "results.csv")
    assert set(results["network"]) == {"cnn", "all-erroneous"}
    assert set(results["setup"]) == {"G*T*", "GST*"}
    report = (out / "report.md").read_text()
    assert "profile `demo`" in report
    command = f"Command: `sksiam reproduce --data-home somewhere --out {out} --setups"
    assert command in report
    # Again without --resume: refused, nothing overwritten.
    err = _usage_error(capsys, [*argv, "--quiet"])
    assert "--resume" in err
    # With --resume: nothing left to run, the same results, the table printed.
    assert cli.main([*argv, "--resume"]) == 0
    out_text = capsys.readouterr().out
    assert "Pooled micro window F1" in out_text and "CNN" in out_text
    assert "8 units, 0 run now" in (out / "report.md").read_text()
    again = pd.read_csv(out / "results.csv")
    pd.testing.assert_frame_equal(results, again)


def test_the_recorded_command_runs_without_networks(synthetic_jigsaws, tmp_path):
    import re
    import shlex

    out = tmp_path / "baselines"
    argv = ["reproduce", "--data-home", "somewhere", "--out", str(out), "--setups"]
    argv += ["G*T*", "--networks", ",", "--baselines", "all-erroneous", "--quiet"]
    assert cli.main([*argv, "--profile", "demo", "--no-figures"]) == 0
    recorded = re.search(r"Command: `sksiam (.*?)`", (out / "report.md").read_text())
    again = shlex.split(recorded.group(1))
    assert again[again.index("--networks") + 1] == ","
    assert cli.main([*again, "--resume", "--quiet"]) == 0


def test_reproduce_audit_is_labelled(synthetic_jigsaws, tmp_path, capsys):
    out = tmp_path / "audit"
    argv = ["reproduce", "--out", str(out), "--setups", "G*T*", "--networks", "cnn"]
    argv += ["--baselines", "--profile", "demo", "--audit", "carry-over", "--quiet"]
    assert cli.main(argv) == 0
    results = pd.read_csv(out / "results.csv")
    assert set(results["protocol"]) == {"leak-free", "carry-over"}
    assert set(results["network"]) == {"cnn"}
    summary = (out / "summary.md").read_text()
    assert "## Protocol: carry-over" in summary and "Audit, not a result" in summary
    assert "Carry-over audit, G*T* both tasks CNN" in (out / "report.md").read_text()


def test_demo_prints_its_table(monkeypatch, capsys):
    calls = {}
    run_demo = _report.run_demo

    def small_demo(out_dir, **kwargs):
        calls.update(kwargs)
        return run_demo(
            out_dir,
            setups=["G*T*"],
            networks=["cnn"],
            baselines=["all-erroneous"],
            **kwargs,
        )

    monkeypatch.setattr(_report, "run_demo", small_demo)
    assert cli.main(["demo", "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    assert cli.main(["demo", "--random-state", "3"]) == 0
    out = capsys.readouterr().out
    assert calls["random_state"] == 3
    assert "CNN" in out and "all-erroneous" in out and "G*T*" in out
