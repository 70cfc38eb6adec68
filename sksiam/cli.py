"""The ``sksiam`` console command.

Every subcommand's options are defined in this module, with the options
several share (``--data-home``, ``--out``, ``--n-jobs``, ``--random-state``,
``--device``, ``--profile``, ``--quiet``) written once, so that they read the
same everywhere. Lists of names follow the option, separated by spaces
(``--setups GSTS 'GST*'``); commas also separate them (``--setups
GSTS,GST*``). What a subcommand runs lives beside its code (the experiments'
in :mod:`sksiam.experiments._cli`) and is imported when it runs, so that
``sksiam --help`` imports no torch.

To add a subcommand, write a function that takes the parsed arguments and
returns an exit code, and register it with :func:`register_command`
(optionally with a function that adds its arguments)::

    def _add_demo_arguments(parser):
        parser.add_argument("--epochs", type=int, default=3, help="...")

    @register_command("demo", help="...", add_arguments=_add_demo_arguments)
    def _demo(args):
        ...
        return 0

A subcommand whose parser is built elsewhere registers a function
``add_parser(subparsers)`` with :func:`register_parser`: it adds its parser
with ``subparsers.add_parser(name, help=..., description=...)`` and sets what
runs with ``parser.set_defaults(run=function)``.

A mistyped option prints the usage of its subcommand. Exceptions listed in
:data:`USER_ERRORS` raised by a subcommand are printed as one line on stderr
with exit code 2, without a traceback.
"""

import argparse
import os
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from . import __version__
from ._cli_types import number_type, positive_int
from .datasets import MissingKinematicsWarning, load_jigsaws, summarize
from .experiments._constants import (
    BASELINES,
    CV_NAMES,
    DETECTORS,
    LEADERBOARD_DETECTORS,
    LEADERBOARD_SETUPS,
    NETWORKS,
    PROFILE_NAMES,
    SETUP_NAMES,
)
from .runtime._cli import add_monitor_parser
from .utils import natural_sort_key

__all__ = ["main", "register_command", "register_parser"]

#: Exceptions reported as "sksiam <command>: error: <message>" with exit code 2.
USER_ERRORS = (FileNotFoundError, NotADirectoryError, PermissionError, ValueError)


@dataclass(frozen=True)
class _Command:
    name: str
    help: str
    run: Callable[[argparse.Namespace], int]
    add_arguments: Callable[[argparse.ArgumentParser], None] | None
    description: str | None


_COMMANDS = {}
_PARSERS = []


def register_command(
    name, *, help, add_arguments=None, description=None, replace=False
):
    """Register a ``sksiam`` subcommand (decorator).

    Parameters
    ----------
    name : str
        Subcommand name, e.g. ``"info"``.
    help : str
        One-line description shown by ``sksiam --help``.
    add_arguments : callable, default=None
        Called with the subcommand's :class:`argparse.ArgumentParser` to add
        its arguments.
    description : str, default=None
        Longer description shown by ``sksiam NAME --help``; None repeats
        `help`.
    replace : bool, default=False
        Whether to replace a subcommand already registered under `name`
        (otherwise that is a ``ValueError``).

    Returns
    -------
    decorator : callable
        Registers ``run(args) -> int`` and returns it unchanged.

    Examples
    --------
    >>> from sksiam.cli import main, register_command
    >>> @register_command("hello", help="Say hello.", replace=True)
    ... def _hello(args):
    ...     print("hello")
    ...     return 0
    >>> main(["hello"])
    hello
    0
    >>> from sksiam.cli import _COMMANDS
    >>> del _COMMANDS["hello"]  # keep the doctest from leaking into --help
    """

    def decorator(run):
        if name in _COMMANDS and not replace:
            raise ValueError(f"sksiam subcommand {name!r} is already registered.")
        _COMMANDS[name] = _Command(name, help, run, add_arguments, description)
        return run

    return decorator


def register_parser(add_parser):
    """Register a subcommand whose parser a function builds.

    Parameters
    ----------
    add_parser : callable
        Called as ``add_parser(subparsers)`` with the ``sksiam`` command's
        subparsers (what :meth:`argparse.ArgumentParser.add_subparsers`
        returns); it adds one parser with ``subparsers.add_parser(name,
        help=..., description=...)``, its arguments (each with help text),
        and what the subcommand runs, a function of the parsed arguments that
        returns an exit code: ``parser.set_defaults(run=function)``.

    Returns
    -------
    add_parser : callable
        Unchanged, so that this works as a decorator.

    Examples
    --------
    >>> from sksiam.cli import _PARSERS, main, register_parser
    >>> @register_parser
    ... def add_hello_parser(subparsers):
    ...     parser = subparsers.add_parser("hello", help="Say hello.")
    ...     parser.add_argument("--name", default="world", help="who to greet")
    ...     parser.set_defaults(run=lambda args: print(f"hello {args.name}") or 0)
    >>> main(["hello", "--name", "JIGSAWS"])
    hello JIGSAWS
    0
    >>> _PARSERS.remove(add_hello_parser)  # keep the doctest out of --help
    """
    if add_parser not in _PARSERS:
        _PARSERS.append(add_parser)
    return add_parser


def _build_parser():
    parser = argparse.ArgumentParser(
        prog="sksiam",
        description=(
            "Runtime detection of executional errors in robot-assisted surgery "
            "from robot kinematics."
        ),
    )
    parser.add_argument(
        "--version",
        action="version",
        version=f"sksiam {__version__}",
        help="print the version and exit",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in _COMMANDS.values():
        p = sub.add_parser(
            command.name,
            help=command.help,
            description=command.description or command.help,
        )
        if command.add_arguments is not None:
            command.add_arguments(p)
        p.set_defaults(run=command.run)
    for add_parser in _PARSERS:
        add_parser(sub)
    return parser, sub


def main(argv=None, *, console=False):
    """Run the ``sksiam`` command.

    Parameters
    ----------
    argv : list of str, default=None
        Arguments without the program name; None reads ``sys.argv[1:]``.
    console : bool, default=False
        Whether the command owns the process (see :func:`console`): its
        warnings are then shown as one line each, and
        ``warnings.formatwarning`` is not restored.

    Returns
    -------
    code : int
        Exit code: 0 on success, 2 on a usage or data error.

    Examples
    --------
    >>> from sksiam.cli import main
    >>> main(["--version"])
    sksiam ...
    0
    """
    parser, sub = _build_parser()
    try:
        args, extras = parser.parse_known_args(argv)
        if extras:
            # Reported by the subcommand's parser, with its usage.
            where = sub.choices.get(args.command, parser)
            where.error(f"unrecognized arguments: {' '.join(extras)}")
    except SystemExit as exc:  # --help, --version, usage errors
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    if console:
        # The command owns this process: its warnings read like its errors.
        # Recording them (catch_warnings(record=True)) formats nothing.
        warnings.formatwarning = _warning_line(args.command)
    try:
        return args.run(args)
    except USER_ERRORS as exc:
        message = " ".join(str(exc).split())
        print(f"sksiam {args.command}: error: {message}", file=sys.stderr)
        return 2


def console():
    """Run the ``sksiam`` console command (and ``python -m sksiam``) and exit.

    :func:`main` in a process of its own: the warnings shown while the
    command runs are one line each, ``sksiam <command>: warning: ...``, like
    its errors, instead of Python's ``<file>:<line>: UserWarning: ...`` with
    a line of source. :func:`main` called from Python leaves
    ``warnings.formatwarning`` alone.
    """
    sys.exit(main(console=True))


def _warning_line(command):
    """``warnings.formatwarning`` for `command`: one line, without source."""

    def format_warning(message, category, filename, lineno, line=None):
        kind = "" if category is UserWarning else f" ({category.__name__})"
        text = " ".join(str(message).split())
        return f"sksiam {command}: warning{kind}: {text}\n"

    return format_warning


# ------------------------------------------------------------ shared options


class _Names(argparse.Action):
    """One or more names after the option, separated by spaces or commas.

    Checks them against `choices` with argparse's message; repeating the
    option adds to the names given before.
    """

    def __init__(self, option_strings, dest, choices=None, convert=str, **kwargs):
        # argparse would check each raw token against `choices` (commas and
        # all), so they are checked here instead.
        self.names = None if choices is None else tuple(choices)
        self.convert = convert
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        names = [n.strip() for v in values for n in v.split(",") if n.strip()]
        try:
            names = [self.convert(n) for n in names]
        except ValueError:
            raise argparse.ArgumentError(
                self, f"invalid {self.convert.__name__} value in {values}"
            ) from None
        if self.names is not None:
            for name in names:
                if name not in self.names:
                    valid = ", ".join(map(repr, self.names))
                    raise argparse.ArgumentError(
                        self, f"invalid choice: {name!r} (choose from {valid})"
                    )
        before = getattr(namespace, self.dest, None)
        if before is None or before is self.default:
            before = []
        setattr(namespace, self.dest, [*before, *dict.fromkeys(names)])


def _add_names(parser, option, *, choices=None, default=None, metavar, help, **kw):
    parser.add_argument(
        option,
        action=_Names,
        nargs=kw.pop("nargs", "+"),
        choices=choices,
        default=None if default is None else list(default),
        metavar=metavar,
        help=help,
        **kw,
    )


_n_jobs = number_type(
    int,
    lambda v: v != 0,
    "0 runs nothing: give the number of parallel jobs, or -1 for every core "
    "(-2: all but one)",
)
# numpy's seeds, which every command's seeds derive from: 0 to 2**32 - 1.
_seed = number_type(int, lambda v: 0 <= v < 2**32, "must be in [0, 4294967295]")
_share = number_type(float, lambda v: 0 < v <= 1, "must be in (0, 1]")


def _threshold(text):
    """A probability in [0, 1], or ``"recall"``."""
    if text.strip().lower() == "recall":
        return "recall"
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(
            f"must be a probability in [0, 1] or 'recall'; got {text!r}"
        )
    return value


def _add_data_home(parser):
    parser.add_argument(
        "--data-home",
        metavar="DIR",
        default=None,
        help="JIGSAWS folder (default: $SKSIAM_DATA_HOME, else ~/sksiam_data/JIGSAWS)",
    )


def _out_dir(text):
    """A folder to write in: refused early when a file is in its place or above it.

    Under a file (``--out notes.txt/run``) the folder cannot be made, and the
    operating system would only say "Not a directory" once the run starts; nor
    at or under a symbolic link to nothing (a traceback, "File exists").
    """
    path = Path(text)
    for folder in (path, *path.parents):
        if folder.is_symlink() and not folder.exists():
            where = "is" if folder == path else f"lies under {folder}, which is"
            raise argparse.ArgumentTypeError(
                f"{text} {where} a symbolic link to {os.readlink(folder)}, "
                "which does not exist"
            )
        if folder.exists():  # the nearest one that exists
            if folder.is_dir():
                break
            if folder == path:
                raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
            raise argparse.ArgumentTypeError(
                f"{text} lies under {folder}, which is a file, not a folder"
            )
    return text


def _add_out(parser, *, default, help):
    parser.add_argument(
        "--out", metavar="DIR", type=_out_dir, default=default, help=help
    )


def _add_profile(parser, *, default, help):
    parser.add_argument(
        "--profile",
        choices=PROFILE_NAMES,
        default=default,
        help=f"{help} (default: {default})",
    )


def _add_device(parser):
    parser.add_argument(
        "--device",
        default="cpu",
        help="where the networks train and run: cpu or cuda (default: cpu)",
    )


def _add_random_state(parser, *, help):
    parser.add_argument(
        "--random-state",
        type=_seed,
        default=0,
        metavar="SEED",
        help=f"{help} (default: 0)",
    )


def _add_n_jobs(parser, *, what, note=""):
    parser.add_argument(
        "--n-jobs",
        type=_n_jobs,
        default=1,
        metavar="N",
        help=f"{what} run in parallel (default: 1; -1: every core){note}",
    )


def _add_resume(parser, *, what):
    parser.add_argument(
        "--resume",
        action="store_true",
        help=f"continue a run in --out: skip the {what} already finished with the "
        "same configuration",
    )


def _add_units(parser):
    """Options of the commands that run units (setup x detector x fold)."""
    _add_n_jobs(parser, what="units (setup x detector x fold)")
    _add_random_state(
        parser, help="base seed; every unit's seed derives from it and the unit"
    )
    parser.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar and no table: print only the output folder",
    )


def _add_execution(parser):
    """Where and how units run: device, backend, resume, figures."""
    _add_device(parser)
    parser.add_argument(
        "--backend",
        choices=("loky", "threading", "multiprocessing", "dask"),
        default=None,
        help="joblib backend for --n-jobs (default: joblib's, loky); dask needs "
        "sksiam[dask]",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="address of a dask.distributed scheduler, with --backend dask "
        "(default: a local cluster of --n-jobs single-threaded workers)",
    )
    _add_resume(parser, what="units")
    parser.add_argument(
        "--no-figures", action="store_true", help="do not write the figures"
    )


#: The names of sksiam.experiments.make_detector.
_DETECTOR_NAMES = (*NETWORKS, *BASELINES, *DETECTORS)


def _among(names):
    return ", ".join(names)


def _run(name):
    """The function ``name`` of :mod:`sksiam.experiments._cli`, imported late."""

    def run(args):
        from .experiments import _cli

        return getattr(_cli, name)(args)

    return run


# ----------------------------------------------------------------------- info


def _add_info_arguments(parser):
    _add_data_home(parser)


# The gestures of Table I of Li et al. (2022); its totals leave out G5, G8, G9.
_TABLE1_GESTURES = ("G1", "G2", "G3", "G4", "G6")


def _counts(table):
    """'instances / erroneous' of a summary (sub)table."""
    return f"{int(table['instances'].sum())} / {int(table['erroneous'].sum())}"


def _format_info(bunch):
    table = summarize(bunch)
    tasks = sorted(set(table.index.get_level_values("task")))
    gestures = sorted(
        set(table.index.get_level_values("gesture")), key=natural_sort_key
    )
    paper = [g for g in _TABLE1_GESTURES if g in gestures]
    missing = bunch.missing
    lines = ["Trials per task:"]
    for task in tasks:
        n_kin = sum(t.startswith(task + "_") for t in bunch.trials)
        n_lacking = missing.loc[missing.task == task, "trial"].nunique()
        lines.append(f"  {task}: {n_kin} with kinematics, {n_lacking} labelled without")

    lines += ["", "Gesture instances / erroneous, per label files (as in Table I):"]
    header = ["task", *gestures, "all", f"{'+'.join(paper)}"]
    rows = []
    for task, sub in [*((t, table.loc[[t]]) for t in tasks), ("both tasks", table)]:
        per_g = sub.groupby(level="gesture")
        cells = [
            _counts(per_g.get_group(g)) if g in per_g.groups else "-" for g in gestures
        ]
        in_paper = sub[sub.index.get_level_values("gesture").isin(paper)]
        rows.append([task, *cells, _counts(sub), _counts(in_paper)])
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    for r in [header, *rows]:
        cells = [
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        ]
        lines.append("  " + "  ".join(cells))

    lines.append("")
    if len(missing):
        lines.append(
            "Trials without kinematics (counted above, not in the loaded rows):"
        )
        for trial, n in missing.groupby("trial").size().items():
            lines.append(f"  {trial}: {n} labelled gesture instances")
    else:
        lines.append("Trials without kinematics: none")
    lines.append(
        f"Loaded: {len(bunch.frame)} gesture instances with kinematics from "
        f"{len(bunch.trials)} trials."
    )
    return "\n".join(lines)


@register_command(
    "info",
    help="Summarise a JIGSAWS copy: trials, gesture instances and errors.",
    add_arguments=_add_info_arguments,
)
def _info(args):
    with warnings.catch_warnings():
        # Reported in the output itself.
        warnings.simplefilter("ignore", MissingKinematicsWarning)
        bunch = load_jigsaws(args.data_home)
    print(_format_info(bunch))
    return 0


# -------------------------------------------------------------- show-versions


@register_command(
    "show-versions",
    help="Print the versions of sksiam, its dependencies and the machine "
    "(for bug reports).",
)
def _show_versions(args):
    from ._show_versions import show_versions

    show_versions()
    return 0


# ---------------------------------------------------------------- reproduce


def _add_reproduce_arguments(parser):
    _add_data_home(parser)
    _add_out(
        parser,
        default="sksiam_results",
        help="output folder (default: ./sksiam_results)",
    )
    _add_names(
        parser,
        "--setups",
        choices=SETUP_NAMES,
        default=SETUP_NAMES,
        metavar="SETUP",
        help=f"setups to run, among {_among(SETUP_NAMES)} (default: all)",
    )
    _add_names(
        parser,
        "--networks",
        choices=NETWORKS,
        default=NETWORKS,
        metavar="NETWORK",
        help=f"networks to run, among {_among(NETWORKS)} (default: all)",
    )
    _add_names(
        parser,
        "--baselines",
        nargs="*",
        choices=BASELINES,
        default=BASELINES,
        metavar="BASELINE",
        help=f"baselines run in the same folds, among {_among(BASELINES)} "
        "(default: all; give the option with no name for none)",
    )
    _add_profile(
        parser,
        default="quick",
        help="hyper-parameters: 'quick' (the whole table in minutes on a CPU), "
        "'paper' (the paper's sizes and epochs; hours on a CPU), 'leaderboard' "
        "(halved networks, 2 epochs: sksiam benchmark's default), 'demo' (tiny)",
    )
    parser.add_argument(
        "--tune",
        action="store_true",
        help="nested tuning: GridSearchCV with an inner LOSO on the training "
        "supertrials over lr / batch size / epochs (the profile's grid), scored "
        "by window F1",
    )
    parser.add_argument(
        "--audit",
        choices=["carry-over"],
        default=None,
        help="also run the original code's protocol, labelled 'carry-over': one "
        "model per setup and detector trained on fold after fold (so later folds "
        "are scored by a model that saw them); never the default",
    )
    _add_names(
        parser,
        "--folds",
        convert=int,
        metavar="K",
        help="held-out supertrials to run, e.g. --folds 1 3 (default: all)",
    )
    _add_execution(parser)
    _add_units(parser)


register_command(
    "reproduce",
    help="Reproduce Table I of the paper on a JIGSAWS copy (leak-free, resumable).",
    description=(
        "Run Table I of Li et al. (ICRA 2022) on a JIGSAWS copy: every setup x "
        "detector x Leave-One-SuperTrial-Out fold with a fresh model per fold, "
        "baselines in the same folds, and write results.csv, summary.md/.csv "
        "(Table I beside the paper's values), report.md and figures. Quote "
        "setup names in a shell: --setups 'GST*'."
    ),
    add_arguments=_add_reproduce_arguments,
)(_run("run_reproduce"))


# ---------------------------------------------------------------- benchmark


def _add_benchmark_arguments(parser):
    _add_data_home(parser)
    _add_out(
        parser,
        default="sksiam_benchmark",
        help="output folder (default: ./sksiam_benchmark)",
    )
    _add_names(
        parser,
        "--detectors",
        choices=_DETECTOR_NAMES,
        metavar="NAME",
        help=f"detectors, among {_among(_DETECTOR_NAMES)} (make_detector's names; "
        f"default: {' '.join(LEADERBOARD_DETECTORS)}; rocket only where sktime "
        "is installed)",
    )
    _add_names(
        parser,
        "--setups",
        choices=SETUP_NAMES,
        default=LEADERBOARD_SETUPS,
        metavar="SETUP",
        help=f"setups, among {_among(SETUP_NAMES)} (default: "
        f"{' '.join(LEADERBOARD_SETUPS)})",
    )
    _add_names(
        parser,
        "--cv",
        choices=CV_NAMES,
        default=CV_NAMES,
        metavar="CV",
        help="cross-validation: loso (leave one supertrial out), louo (leave one "
        "user out) (default: both)",
    )
    _add_profile(
        parser,
        default="leaderboard",
        help="hyper-parameters: leaderboard (the leaderboard's quick profile: "
        "smaller networks, 3 inner folds), or a reproduce profile",
    )
    parser.add_argument(
        "--tune-threshold",
        choices=("inner", "none"),
        default=None,
        help="tune every detector's threshold on window F1 by inner folds of the "
        "training rows (inner), or none (none); default: the profile's choice "
        "(inner for the baselines, none for the networks)",
    )
    parser.add_argument(
        "--n-bootstraps",
        type=positive_int,
        default=1000,
        metavar="B",
        help="bootstrap resamples of the trials for the intervals (default: 1000)",
    )
    _add_execution(parser)
    _add_units(parser)


register_command(
    "benchmark",
    help="A leaderboard of error detectors (LOSO and LOUO, thresholds tuned on "
    "training rows, bootstrap intervals, paired comparisons).",
    description=(
        "A leaderboard of error detectors on a JIGSAWS copy: every detector x "
        "setup x Leave-One-SuperTrial-Out and Leave-One-User-Out fold, the same "
        "folds for all, a fresh model per fold and a decision threshold tuned on "
        "the training rows; writes leaderboard.csv/.md (window and instance ROC "
        "AUC, average precision, F1, MCC with bootstrap intervals over trials), "
        "paired.csv (each detector against hgb-summary, context and context-skill) "
        "and ROC / precision-recall figures. Quote setup names in a shell: "
        "--setups 'GST*'."
    ),
    add_arguments=_add_benchmark_arguments,
)(_run("run_benchmark"))


# --------------------------------------------------------------------- demo


def _add_demo_arguments(parser):
    _add_out(
        parser,
        default=None,
        help="also write results.csv, summary.md and report.md there (default: "
        "nothing is kept)",
    )
    _add_units(parser)


register_command(
    "demo",
    help="Run the whole pipeline on synthetic data in about a minute.",
    description=(
        "The whole Table I pipeline on synthetic data (no download), in about a "
        "minute: four setups x four networks with tiny sizes, beside baselines."
    ),
    add_arguments=_add_demo_arguments,
)(_run("run_demo"))


# --------------------------------------------------------------- end-to-end


def _add_end_to_end_arguments(parser):
    _add_data_home(parser)
    parser.add_argument(
        "--synthetic",
        action="store_true",
        help="use make_surgical_kinematics instead of a JIGSAWS folder (a demo)",
    )
    _add_names(
        parser,
        "--tasks",
        default=("Suturing", "Needle_Passing"),
        metavar="TASK",
        help="tasks to load (default: Suturing Needle_Passing)",
    )
    _add_names(
        parser,
        "--gestures",
        metavar="GESTURE",
        help="gestures whose instances count as labelled, e.g. --gestures G1 G2 "
        "(default: all)",
    )
    parser.add_argument(
        "--setup",
        choices=SETUP_NAMES,
        default="GST*",
        help=f"context setup, one of {_among(SETUP_NAMES)} (default: GST*)",
    )
    parser.add_argument(
        "--detector",
        choices=_DETECTOR_NAMES,
        default="cnn",
        metavar="NAME",
        help=f"error detector, one of {_among(_DETECTOR_NAMES)} (make_detector's "
        "names), sized by --profile; detectors with side-feature steps (e.g. "
        "context, recommended) are scored in monitor mode (default: cnn)",
    )
    _add_profile(
        parser,
        default="paper",
        help="hyper-parameters of the detector, make_detector's profile: 'paper' "
        "(the paper's sizes and epochs), 'quick' (smaller LSTMs, fewer Siamese "
        "pairs), 'leaderboard' (halved networks, 2 epochs), 'demo' (tiny); every "
        "profile but 'paper' also shrinks the gesture classifier (convolutions of "
        "16 and 32 channels, or one LSTM layer of 32)",
    )
    parser.add_argument(
        "--gesture-network",
        choices=("cnn", "lstm"),
        default="cnn",
        help="network of the gesture classifier: cnn or lstm (default: cnn)",
    )
    parser.add_argument(
        "--epochs",
        type=positive_int,
        default=None,
        metavar="N",
        help="training epochs of a network detector (default: its own)",
    )
    parser.add_argument(
        "--gesture-epochs",
        type=positive_int,
        default=None,
        metavar="N",
        help="training epochs of the gesture classifier (default: its own)",
    )
    parser.add_argument(
        "--threshold",
        type=_threshold,
        default=0.5,
        metavar="P|recall",
        help="alarm threshold on the error probability, or 'recall' to set it per "
        "fold from the training trials (inner leave-one-supertrial-out) so that "
        "--alarm-recall of their erroneous instances alarm (default: 0.5)",
    )
    parser.add_argument(
        "--alarm-recall",
        type=_share,
        default=None,
        metavar="R",
        help="share of erroneous training instances that must alarm, with "
        "--threshold recall (default: 0.8)",
    )
    parser.add_argument(
        "--cv",
        choices=CV_NAMES,
        default="loso",
        help="cross-validation: loso (leave one supertrial out) or louo (leave "
        "one user out) (default: loso)",
    )
    _add_device(parser)
    _add_random_state(parser, help="seed of the models and of the synthetic data")
    _add_out(
        parser,
        default=None,
        help="write the tables as CSV here, and each fold as soon as it is done "
        "(folds/), so that --resume continues a stopped run (default: none are "
        "written)",
    )
    _add_n_jobs(
        parser,
        what="folds",
        note="; runs agree to the bit with the same torch threads per job "
        "(OMP_NUM_THREADS)",
    )
    _add_resume(parser, what="folds")


register_command(
    "end-to-end",
    help="Gesture recognition then error detection on whole trials, "
    "cross-validated (accuracy, F1 with oracle vs predicted gestures, delays).",
    add_arguments=_add_end_to_end_arguments,
)(_run("run_end_to_end"))


# ------------------------------------------------------------------ monitor

# Its parser is built in sksiam.runtime._cli, beside what it runs.
register_parser(add_monitor_parser)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
