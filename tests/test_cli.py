"""Tests of the ``sksiam`` console command."""

import warnings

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


def test_console_shows_warnings_as_lines_and_main_leaves_them(monkeypatch):
    # The console command's warnings were Python's "<file>:<line>: UserWarning:
    # ..." with a line of source; main() from Python keeps that format.
    monkeypatch.setattr(warnings, "formatwarning", warnings.formatwarning)
    original = warnings.formatwarning
    shown = []

    def run(args):
        shown.append(warnings.formatwarning("a\n  b", UserWarning, "f.py", 1))
        shown.append(warnings.formatwarning("c", DeprecationWarning, "f.py", 2))
        return 0

    monkeypatch.setitem(
        cli._COMMANDS, "warn", cli._Command("warn", "", run, None, None)
    )
    assert cli.main(["warn"]) == 0
    assert "f.py:1: UserWarning: a" in shown[0]
    assert warnings.formatwarning is original
    assert cli.main(["warn"], console=True) == 0
    assert shown[2:] == [
        "sksiam warn: warning: a b\n",
        "sksiam warn: warning (DeprecationWarning): c\n",
    ]
    with pytest.raises(SystemExit) as info:
        monkeypatch.setattr("sys.argv", ["sksiam", "warn"])
        cli.console()
    assert info.value.code == 0 and shown[4] == "sksiam warn: warning: a b\n"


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


# ------------------------------------------------------- one command line


def _subparsers():
    parser, sub = cli._build_parser()
    return sub.choices


def test_every_option_of_every_subcommand_has_help():
    commands = _subparsers()
    assert {"info", "reproduce", "benchmark", "demo", "end-to-end"} <= set(commands)
    assert "monitor" in commands  # registered from sksiam.runtime._cli
    for name, parser in commands.items():
        for action in parser._actions:
            assert action.help and action.help.strip(), (name, action.option_strings)


def test_the_same_words_everywhere():
    for name, parser in _subparsers().items():
        options = {o for a in parser._actions for o in a.option_strings}
        # One word for an output folder, one form for the hyper-parameters.
        assert not options & {"--output", "--output-dir", "--quick"}, name


@pytest.mark.parametrize(
    "argv, dest, expected",
    [
        (["reproduce", "--setups", "GSTS", "G*T*"], "setups", ["GSTS", "G*T*"]),
        (["reproduce", "--setups", "GSTS,G*T*"], "setups", ["GSTS", "G*T*"]),
        (["reproduce", "--baselines"], "baselines", []),
        (["reproduce", "--folds", "1", "3"], "folds", [1, 3]),
        (["benchmark", "--cv", "louo"], "cv", ["louo"]),
        (["end-to-end", "--tasks", "Suturing"], "tasks", ["Suturing"]),
        (["end-to-end", "--gestures", "G1,G2", "G3"], "gestures", ["G1", "G2", "G3"]),
    ],
)
def test_lists_follow_the_option(argv, dest, expected):
    parser, _ = cli._build_parser()
    assert getattr(parser.parse_args(argv), dest) == expected


def test_list_defaults_are_not_extended():
    parser, _ = cli._build_parser()
    assert parser.parse_args(["reproduce"]).setups == ["GSTS", "GST*", "G*TS", "G*T*"]
    assert parser.parse_args(["reproduce", "--networks", "cnn"]).networks == ["cnn"]


def test_benchmark_defaults_to_the_leaderboard_profile_and_set():
    parser, _ = cli._build_parser()
    args = parser.parse_args(["benchmark"])
    # None: run_leaderboard's default set (rocket only where sktime is there).
    assert args.profile == "leaderboard" and args.detectors is None
    assert parser.parse_args(["benchmark", "--detectors", "cnn"]).detectors == ["cnn"]


@pytest.mark.parametrize("command", ["reproduce", "benchmark", "demo"])
def test_n_jobs_zero_names_the_option_and_writes_nothing(command, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main([command, "--n-jobs", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usage: sksiam {command} ")
    assert f"sksiam {command}: error: argument --n-jobs: 0 runs nothing" in err
    assert not out.exists()


@pytest.mark.parametrize("command", ["reproduce", "benchmark", "demo", "end-to-end"])
@pytest.mark.parametrize("seed", ["-1", "4294967296"])
def test_random_state_out_of_numpy_range_names_the_option(
    command, seed, tmp_path, capsys
):
    out = tmp_path / "out"
    assert cli.main([command, "--random-state", seed, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"argument --random-state: must be in [0, 4294967295]; got {seed}" in err
    assert not out.exists()


@pytest.mark.parametrize(
    "command, required",
    [
        ("info", []),
        ("reproduce", []),
        ("benchmark", []),
        ("demo", []),
        ("end-to-end", []),
        ("monitor", ["--model", "m.skm"]),
    ],
)
def test_a_mistyped_option_prints_the_subcommand_usage(command, required, capsys):
    assert cli.main([command, *required, "--frobnicate"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usage: sksiam {command} ")
    last = err.strip().splitlines()[-1]
    assert last == f"sksiam {command}: error: unrecognized arguments: --frobnicate"


@pytest.mark.parametrize(
    "command", ["info", "reproduce", "benchmark", "demo", "end-to-end", "monitor"]
)
def test_every_subcommand_has_help(command, capsys):
    assert cli.main([command, "--help"]) == 0
    assert capsys.readouterr().out.startswith(f"usage: sksiam {command} ")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["benchmark", "--detectors", "svm"], "argument --detectors: invalid choice"),
        (["benchmark", "--n-bootstraps", "0"], "--n-bootstraps: must be >= 1; got 0"),
        (["reproduce", "--folds", "one"], "argument --folds: invalid int value"),
        (["end-to-end", "--profile", "fast"], "argument --profile: invalid choice"),
    ],
)
def test_bad_values_are_usage_errors(argv, message, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usage: sksiam {argv[0]} ") and message in err


def _commands_with_out():
    _, sub = cli._build_parser()
    return sorted(
        name
        for name, parser in sub.choices.items()
        if any("--out" in a.option_strings for a in parser._actions)
    )


def test_an_out_folder_taken_by_a_file_is_refused_before_anything_runs(
    tmp_path, capsys
):
    taken = tmp_path / "taken"
    taken.write_text("")
    commands = _commands_with_out()
    assert {"reproduce", "benchmark", "demo", "end-to-end"} <= set(commands)
    for command in commands:
        assert cli.main([command, "--out", str(taken)]) == 2
        assert f"argument --out: {taken} is a file, not a folder" in (
            capsys.readouterr().err
        )
        # Under a file, the folder cannot be made: said before anything runs
        # (it was the operating system's "[Errno 20] Not a directory").
        under = taken / "run" / "1"
        assert cli.main([command, "--out", str(under)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"usage: sksiam {command} ")
        assert (
            f"argument --out: {under} lies under {taken}, which is a file, not a "
            "folder" in err
        )


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--alarm-recall", "0.5"], "add --threshold recall (the threshold is 0.5"),
        (["--data-home", "x"], "--synthetic runs on generated data and reads no"),
    ],
)
def test_end_to_end_options_without_effect_are_refused(argv, message, capsys):
    assert cli.main(["end-to-end", "--synthetic", *argv]) == 2
    assert message in capsys.readouterr().err


def test_register_parser_runs_what_the_parser_sets():
    def add_parser(subparsers):
        parser = subparsers.add_parser("echo-seed", help="Print a seed.")
        parser.add_argument("--seed", type=int, default=1, help="the seed")
        parser.set_defaults(run=lambda args: args.seed)

    cli.register_parser(add_parser)
    try:
        assert cli.main(["echo-seed", "--seed", "7"]) == 7
    finally:
        cli._PARSERS.remove(add_parser)
    assert "echo-seed" not in _subparsers()


def test_demo_progress_bar_is_labelled_demo(monkeypatch):
    from sksiam.experiments import _report, _runner

    class Stop(Exception):
        pass

    def progress(*args, name="reproduce", **kwargs):
        raise Stop(name)  # what the bar would be labelled; nothing runs

    monkeypatch.setattr(_runner, "_Progress", progress)
    with pytest.raises(Stop, match="^demo$"):
        _report.run_demo(setups=["G*T*"], networks=[], baselines=["all-erroneous"])


def test_an_out_folder_at_or_under_a_broken_link_is_refused(tmp_path, capsys):
    # It was a traceback once the run started: mkdir's "[Errno 17] File exists".
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "gone")
    for command in _commands_with_out():
        assert cli.main([command, "--out", str(link)]) == 2
        assert (
            f"argument --out: {link} is a symbolic link to {tmp_path / 'gone'}, "
            "which does not exist" in capsys.readouterr().err
        )
        under = link / "run"
        assert cli.main([command, "--out", str(under)]) == 2
        assert (
            f"argument --out: {under} lies under {link}, which is a symbolic "
            f"link to {tmp_path / 'gone'}, which does not exist"
            in capsys.readouterr().err
        )
    assert not (tmp_path / "gone").exists()
