"""The ``sksiam`` console command.

Subcommands live in a registry: to add one, write a function that takes the
parsed arguments and returns an exit code, and register it with
:func:`register_command` (optionally with a function that adds its
arguments)::

    def _add_demo_arguments(parser):
        parser.add_argument("--epochs", type=int, default=3)

    @register_command("demo", help="...", add_arguments=_add_demo_arguments)
    def _demo(args):
        ...
        return 0

Exceptions listed in :data:`USER_ERRORS` raised by a subcommand are printed as
one line on stderr with exit code 2, without a traceback.
"""

import argparse
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass

from . import __version__
from .datasets import MissingKinematicsWarning, load_jigsaws, summarize
from .datasets._common import gesture_key
from .experiments._cli import COMMANDS as _EXPERIMENT_COMMANDS
from .experiments._cli import add_data_home_argument

__all__ = ["main", "register_command"]

#: Exceptions reported as "sksiam <command>: error: <message>" with exit code 2.
USER_ERRORS = (FileNotFoundError, NotADirectoryError, PermissionError, ValueError)


@dataclass(frozen=True)
class _Command:
    name: str
    help: str
    run: Callable[[argparse.Namespace], int]
    add_arguments: Callable[[argparse.ArgumentParser], None] | None


_COMMANDS = {}


def register_command(name, *, help, add_arguments=None, replace=False):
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
        _COMMANDS[name] = _Command(name, help, run, add_arguments)
        return run

    return decorator


def _build_parser():
    parser = argparse.ArgumentParser(
        prog="sksiam",
        description=(
            "Runtime detection of executional errors in robot-assisted surgery "
            "from robot kinematics."
        ),
    )
    parser.add_argument("--version", action="version", version=f"sksiam {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in _COMMANDS.values():
        p = sub.add_parser(command.name, help=command.help, description=command.help)
        if command.add_arguments is not None:
            command.add_arguments(p)
    return parser


def main(argv=None):
    """Run the ``sksiam`` command.

    Parameters
    ----------
    argv : list of str, default=None
        Arguments without the program name; None reads ``sys.argv[1:]``.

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
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return _COMMANDS[args.command].run(args)
    except USER_ERRORS as exc:
        message = " ".join(str(exc).split())
        print(f"sksiam {args.command}: error: {message}", file=sys.stderr)
        return 2


# ----------------------------------------------------------------------- info


def _add_info_arguments(parser):
    add_data_home_argument(parser)


# The gestures of Table I of Li et al. (2022); its totals leave out G5, G8, G9.
_TABLE1_GESTURES = ("G1", "G2", "G3", "G4", "G6")


def _counts(table):
    """'instances / erroneous' of a summary (sub)table."""
    return f"{int(table['instances'].sum())} / {int(table['erroneous'].sum())}"


def _format_info(bunch):
    table = summarize(bunch)
    tasks = sorted(set(table.index.get_level_values("task")))
    gestures = sorted(set(table.index.get_level_values("gesture")), key=gesture_key)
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


# ---------------------------------------------------------- reproduce, demo

# Defined in sksiam.experiments._cli, which imports no torch until they run.
for _name, _help, _add_arguments, _run in _EXPERIMENT_COMMANDS:
    register_command(_name, help=_help, add_arguments=_add_arguments)(_run)


# ----------------------------------------------------------------- end-to-end


def _add_end_to_end_arguments(parser):
    # Choices are checked by the command, so that building the parser imports
    # no torch.
    add_data_home_argument(parser)
    parser.add_argument(
        "--synthetic",
        action="store_true",
        help="use make_surgical_kinematics instead of a JIGSAWS folder (a demo)",
    )
    parser.add_argument(
        "--tasks",
        default="Suturing,Needle_Passing",
        metavar="LIST",
        help="comma-separated tasks to load (default: Suturing,Needle_Passing)",
    )
    parser.add_argument(
        "--gestures", default=None, metavar="LIST", help="labelled gestures (all)"
    )
    parser.add_argument(
        "--setup", default="GST*", help="GSTS, GST*, G*TS or G*T* (default: GST*)"
    )
    parser.add_argument(
        "--detector",
        default="cnn",
        help="cnn, lstm, siamese-cnn, siamese-lstm or logreg (sized by --quick), "
        "or a detector of sksiam.experiments.make_detector sized by --profile "
        "(e.g. context, hgb-rich, recommended, hgb-summary, resnet); detectors "
        "with side-feature steps are scored in monitor mode (default: cnn)",
    )
    parser.add_argument(
        "--profile",
        default=None,
        help="hyper-parameter profile of the make_detector detectors: quick, "
        "paper or demo (default: quick with --quick, else paper)",
    )
    parser.add_argument(
        "--gesture-network", default="cnn", help="cnn or lstm (default: cnn)"
    )
    parser.add_argument(
        "--epochs",
        type=int,
        default=None,
        metavar="N",
        help="training epochs of a network detector (default: its own)",
    )
    parser.add_argument(
        "--gesture-epochs",
        type=int,
        default=None,
        metavar="N",
        help="training epochs of the gesture classifier (default: its own)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="small networks, for a fast run"
    )
    parser.add_argument(
        "--threshold",
        default="0.5",
        metavar="P|recall",
        help="alarm threshold on the error probability, or 'recall' to set it per "
        "fold from the training trials (inner leave-one-supertrial-out) so that "
        "--alarm-recall of their erroneous instances alarm (default: 0.5)",
    )
    parser.add_argument(
        "--alarm-recall",
        type=float,
        default=0.8,
        metavar="R",
        help="share of erroneous training instances that must alarm, with "
        "--threshold recall (default: 0.8)",
    )
    parser.add_argument("--cv", default="loso", help="loso or louo (default: loso)")
    parser.add_argument(
        "--device", default="cpu", help="torch device of the networks (default: cpu)"
    )
    parser.add_argument(
        "--random-state",
        type=int,
        default=0,
        help="seed of the models and of the synthetic data (default: 0)",
    )
    parser.add_argument(
        "--output", metavar="DIR", default=None, help="write the tables as CSV here"
    )


@register_command(
    "end-to-end",
    help="Gesture recognition then error detection on whole trials, "
    "cross-validated (accuracy, F1 with oracle vs predicted gestures, delays).",
    add_arguments=_add_end_to_end_arguments,
)
def _end_to_end(args):
    from .experiments._end_to_end import run_end_to_end_command

    return run_end_to_end_command(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
