"""What the experiment subcommands of ``sksiam`` run.

``reproduce``, ``benchmark``, ``demo`` and ``end-to-end``: their options are
defined in :mod:`sksiam.cli`, which imports these functions when a command
runs; the runner (and torch) load only then.
"""

import importlib.util
import shlex
import sys
import warnings
from pathlib import Path

__all__ = ["run_benchmark", "run_demo", "run_end_to_end", "run_reproduce"]


def _command_line(command, args, options, flags=(), optional=()):
    """The command that reproduces this run of `command`, every option spelt out.

    `options` (a list of words) stand between ``--out`` and the options of
    the units (``--random-state``, ``--device``, ``--n-jobs``); the flags and
    the optional options (attribute names of `args`) given come before the
    shared ones.
    """
    parts = ["sksiam", command]
    if args.data_home is not None:
        parts += ["--data-home", str(args.data_home)]
    parts += ["--out", str(args.out), *options]
    parts += ["--random-state", str(args.random_state), "--device", args.device]
    parts += ["--n-jobs", str(args.n_jobs)]
    for flag in (*flags, "resume", "quiet", "no_figures"):
        if getattr(args, flag):
            parts.append("--" + flag.replace("_", "-"))
    for option in (*optional, "backend", "scheduler"):
        if getattr(args, option) is not None:
            parts += ["--" + option, str(getattr(args, option))]
    return parts


def _check_backend(args):
    if args.scheduler is not None and args.backend != "dask":
        raise ValueError(
            "--scheduler is the address of a dask scheduler; add --backend dask."
        )
    if args.backend == "dask" and importlib.util.find_spec("distributed") is None:
        raise ValueError(
            "--backend dask needs dask.distributed: pip install 'sksiam[dask]'."
        )


def _run_units(run, report, args, command_line, params):
    """Run ``run(data_home, out, ...)`` with the units' options of `args`.

    `params` names the other attributes of `args` passed on as they are.
    Ctrl-C says how to resume (exit code 130); ``--quiet`` prints only the
    output folder, otherwise ``report(result)`` prints the summary.
    """
    command = command_line[1]
    try:
        result = run(
            args.data_home,
            args.out,
            **{name: getattr(args, name) for name in params},
            random_state=args.random_state,
            device=args.device,
            n_jobs=args.n_jobs,
            backend=args.backend,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=not args.quiet,
            figures=not args.no_figures,
            command=shlex.join(command_line),
        )
    except KeyboardInterrupt:
        units = Path(args.out) / "units"
        print(
            f"sksiam {command}: interrupted; "
            + (
                f"the finished units are in {units}: run the same command with "
                "--resume to continue."
                if units.is_dir()
                else "no unit had started; run the command again."
            ),
            file=sys.stderr,
        )
        return 130
    if args.quiet:
        print(args.out)
    else:
        report(result)
    return 0


def run_reproduce(args):
    _check_backend(args)
    from ._report import reproduce
    from ._table import overview_table, summarize_results

    def report(results):
        table = overview_table(summarize_results(results))
        print("Pooled micro window F1 [paper] (leak-free):")
        print(table.to_string())
        print(
            f"\nWrote results.csv, summary.md, summary.csv and report.md to {args.out}"
        )

    # No network at all is written "--networks ,": the option needs a value.
    options = ["--setups", *args.setups, "--networks", *(args.networks or [","])]
    options += ["--baselines", *args.baselines, "--profile", args.profile]
    command_line = _command_line(
        "reproduce", args, options, flags=("tune",), optional=("audit",)
    )
    if args.folds is not None:
        command_line += ["--folds", *map(str, args.folds)]
    return _run_units(
        reproduce,
        report,
        args,
        command_line,
        ("setups", "networks", "baselines", "profile", "tune", "audit", "folds"),
    )


def run_benchmark(args):
    _check_backend(args)
    from ._leaderboard import benchmark, format_leaderboard

    def report(board):
        both = board[board["task"] == "both"]
        print(format_leaderboard(both, board.attrs["paired"]))
        print(
            "Wrote predictions.csv, leaderboard.csv, leaderboard.md, paired.csv"
            + ("" if args.no_figures else " and (with matplotlib) the ROC / PR figures")
            + f" to {args.out}"
        )

    options = [] if args.detectors is None else ["--detectors", *args.detectors]
    options += ["--setups", *args.setups, "--cv", *args.cv, "--profile", args.profile]
    if args.tune_threshold is not None:
        options += ["--tune-threshold", args.tune_threshold]
    options += ["--n-bootstraps", str(args.n_bootstraps)]
    return _run_units(
        benchmark,
        report,
        args,
        _command_line("benchmark", args, options),
        ("detectors", "setups", "cv", "profile", "tune_threshold", "n_bootstraps"),
    )


def run_demo(args):
    from ._report import run_demo as demo

    table = demo(
        args.out,
        n_jobs=args.n_jobs,
        random_state=args.random_state,
        progress=not args.quiet,
    )
    if args.quiet:
        if args.out is not None:
            print(args.out)
        return 0
    print(
        "Pooled window F1 on synthetic data (make_surgical_kinematics, 3 LOSO "
        "folds; detector x setup):"
    )
    print(table.to_string(float_format=lambda v: f"{v:.2f}"))
    print(
        "\nOn synthetic data the numbers say nothing about JIGSAWS; "
        "run `sksiam reproduce --data-home DIR` on real data."
    )
    return 0


# --------------------------------------------------------------- end-to-end

#: The sizes that shrink the gesture classifier, unless the profile is "paper".
_SMALL_GESTURE_NETWORK = {
    "cnn": {"conv_channels": (16, 32)},
    "lstm": {"hidden_sizes": (32,)},
}


def _make_gesture_classifier(network, *, profile, epochs, device, random_state):
    """The gesture classifier of ``sksiam end-to-end``: smaller unless "paper"."""
    from ..classification import GestureClassifier

    params = {"device": device, "random_state": random_state}
    if epochs is not None:
        params["max_epochs"] = epochs
    if profile != "paper":
        params.update(_SMALL_GESTURE_NETWORK[network], head_hidden=(32,))
    return GestureClassifier(network, **params)


_TABLES = (
    "end_to_end_windows.csv",
    "end_to_end_instances.csv",
    "end_to_end_per_gesture.csv",
    "end_to_end_per_fold.csv",
    "end_to_end_summary.csv",
)


def _clear_tables(out):
    for name in _TABLES:
        (Path(out) / name).unlink(missing_ok=True)


def _write_tables(result, out):
    """The tables of an end-to-end result as CSV files in the folder `out`."""
    from pathlib import Path

    import pandas as pd

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result.windows.to_csv(out / "end_to_end_windows.csv", index=False)
    result.instances.to_csv(out / "end_to_end_instances.csv", index=False)
    result.per_gesture.to_csv(out / "end_to_end_per_gesture.csv")
    result.per_fold.to_csv(out / "end_to_end_per_fold.csv", index=False)
    pd.Series(result.summary).to_csv(out / "end_to_end_summary.csv", header=False)


def run_end_to_end(args):
    """``sksiam end-to-end``: evaluate, print the report, write the tables.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments of the subcommand.

    Returns
    -------
    code : int
        0 on success.
    """
    from ..datasets import (
        MissingKinematicsWarning,
        load_jigsaws,
        make_surgical_kinematics,
    )
    from ..model_selection import LeaveOneSupertrialOut, LeaveOneUserOut
    from ._end_to_end import evaluate_end_to_end, format_end_to_end
    from ._profiles import make_detector
    from ._runner import run_lock

    if args.resume and args.out is None:
        raise ValueError(
            "--resume continues a run in --out, which holds its finished folds; "
            "give --out DIR."
        )
    if args.alarm_recall is not None and args.threshold != "recall":
        raise ValueError(
            "--alarm-recall sets the share of erroneous training instances that "
            "alarm under --threshold recall; add --threshold recall (the threshold "
            f"is {args.threshold} now)."
        )
    if args.synthetic and args.data_home is not None:
        raise ValueError(
            "--synthetic runs on generated data and reads no --data-home; give "
            "one of them."
        )
    cvs = {"loso": LeaveOneSupertrialOut, "louo": LeaveOneUserOut}
    options = dict(
        profile=args.profile, device=args.device, random_state=args.random_state
    )
    detector = make_detector(args.detector, max_epochs=args.epochs, **options)
    gesture_classifier = _make_gesture_classifier(
        args.gesture_network, epochs=args.gesture_epochs, **options
    )
    # Held from before loading to the last table: a folder in use is refused
    # at once, and --resume's clearing of the tables waits for no other run.
    with run_lock(args.out, "end-to-end"):
        if args.synthetic:
            data = make_surgical_kinematics(
                tasks=args.tasks, random_state=args.random_state
            )
        else:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", MissingKinematicsWarning)
                data = load_jigsaws(args.data_home, tasks=args.tasks)
            for w in caught:
                print(f"sksiam end-to-end: note: {w.message}", file=sys.stderr)
        if args.out is not None and args.resume:
            # The tables of the run resumed are rewritten at the end: an
            # interrupted resume with other settings must not leave them behind.
            _clear_tables(args.out)
        try:
            result = evaluate_end_to_end(
                data,
                detector=detector,
                gesture_classifier=gesture_classifier,
                setup=args.setup,
                cv=cvs[args.cv](),
                threshold=args.threshold,
                # The function's default unless given (the CLI only checks its use).
                **(
                    {}
                    if args.alarm_recall is None
                    else {"alarm_recall": args.alarm_recall}
                ),
                gestures=args.gestures,
                verbose=1,
                n_jobs=args.n_jobs,
                out_dir=args.out,
                resume=args.resume,
            )
        except KeyboardInterrupt:
            folds = (
                "" if args.out is None else f" the finished folds are in {args.out}:"
            )
            print(
                f"sksiam end-to-end: interrupted;{folds} run the same command"
                + (
                    " with --resume to continue." if args.out is not None else " again."
                ),
                file=sys.stderr,
            )
            return 130
        print(format_end_to_end(result))
        if args.out is not None:
            _write_tables(result, args.out)
            print(f"Tables written to {args.out}.", file=sys.stderr)
        return 0
