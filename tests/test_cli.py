"""Tests of the ``sksiam`` console command."""

import pytest

import sksiam
from sksiam import cli
from sksiam.datasets import make_surgical_kinematics


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"sksiam {sksiam.__version__}"


def test_help_lists_subcommands(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "usage: sksiam" in out and "info" in out


def test_no_command_is_a_usage_error(capsys):
    assert cli.main([]) == 2
    assert "usage: sksiam" in capsys.readouterr().err


def test_unknown_command_is_a_usage_error(capsys):
    assert cli.main(["frobnicate"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_info_missing_data_home_is_one_line_on_stderr(tmp_path, capsys):
    where = tmp_path / "nowhere"
    assert cli.main(["info", "--data-home", str(where)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("sksiam info: error: ") and str(where) in lines[0]
    assert "Traceback" not in captured.err


def test_info_formats_counts(monkeypatch, capsys):
    bunch = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0)
    # Pretend one trial lacks kinematics, as Suturing_G001 in JIGSAWS.
    gone = bunch.frame.trial == "Suturing_C002"
    bunch.missing = bunch.frame.loc[gone].drop(columns="kinematics")
    bunch.frame = bunch.frame.loc[~gone].reset_index(drop=True)
    del bunch.trials["Suturing_C002"]
    seen = {}

    def fake_load(data_home):
        seen["data_home"] = data_home
        return bunch

    monkeypatch.setattr(cli, "load_jigsaws", fake_load)
    assert cli.main(["info", "--data-home", "somewhere"]) == 0
    assert seen["data_home"] == "somewhere"
    out = capsys.readouterr().out
    assert "Suturing: 3 with kinematics, 1 labelled without" in out
    assert "Needle_Passing: 4 with kinematics, 0 labelled without" in out
    for task in ("Suturing", "Needle_Passing"):
        rows = bunch.frame[bunch.frame.task == task]
        extra = bunch.missing[bunch.missing.task == task]
        n = len(rows) + len(extra)
        e = int(rows.error.sum() + extra.error.sum())
        line = next(li for li in out.splitlines() if li.strip().startswith(task + " "))
        assert f"{n} / {e}" in line
    g1 = bunch.frame[bunch.frame.gesture == "G1"]
    g1_missing = bunch.missing[bunch.missing.gesture == "G1"]
    both = next(li for li in out.splitlines() if li.strip().startswith("both tasks"))
    n_g1 = len(g1) + len(g1_missing)
    e_g1 = int(g1.error.sum() + g1_missing.error.sum())
    assert both.split()[2:5] == [str(n_g1), "/", str(e_g1)]
    assert f"Suturing_C002: {gone.sum()} labelled gesture instances" in out


def test_register_command_refuses_duplicates():
    with pytest.raises(ValueError, match="already registered"):
        cli.register_command("info", help="again")(lambda args: 0)


def test_info_on_the_real_copy(data_home, capsys):
    assert cli.main(["info", "--data-home", str(data_home)]) == 0
    out = capsys.readouterr().out
    rows = {li.split()[0]: li for li in out.splitlines() if li.startswith("  ")}
    # Table I totals over G1, G2, G3, G4, G6 (README of the data copy).
    assert rows["Suturing"].rstrip().endswith("641 / 304")
    assert rows["Needle_Passing"].rstrip().endswith("453 / 152")
    assert rows["both"].rstrip().endswith("1094 / 456")
    assert "Suturing: 38 with kinematics, 1 labelled without" in out
    assert "Suturing_G001" in out
