"""The ``sksiam reproduce``, ``sksiam benchmark`` and ``sksiam demo`` subcommands.

:mod:`sksiam.cli` registers the entries of :data:`COMMANDS`. Only light
modules are imported here; the runner (and torch) load when a command runs.
"""

import importlib.util
import shlex
import sys

from ._constants import (
    BASELINES,
    CV_NAMES,
    LEADERBOARD_DETECTORS,
    LEADERBOARD_SETUPS,
    NETWORKS,
    PROFILE_NAMES,
    SETUP_NAMES,
)

__all__ = ["COMMANDS"]

_BACKENDS = ("loky", "threading", "multiprocessing", "dask")


def add_data_home_argument(parser):
    """Add the ``--data-home`` option every data-reading subcommand takes."""
    parser.add_argument(
        "--data-home",
        metavar="DIR",
        default=None,
        help="JIGSAWS folder (default: $SKSIAM_DATA_HOME, else ~/sksiam_data/JIGSAWS)",
    )


def _add_common(parser):
    parser.add_argument(
        "--n-jobs",
        type=int,
        default=1,
        metavar="N",
        help="units (setup x detector x fold) run in parallel (default: 1; -1: "
        "every core)",
    )
    parser.add_argument(
        "--random-state",
        type=int,
        default=0,
        metavar="SEED",
        help="base seed; every unit's seed derives from it and the unit (default: 0)",
    )
    parser.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar and no table: print only the output folder",
    )


def _add_reproduce_arguments(parser):
    parser.description = (
        "Run Table I of Li et al. (ICRA 2022) on a JIGSAWS copy: every setup x "
        "detector x Leave-One-SuperTrial-Out fold with a fresh model per fold, "
        "baselines in the same folds, and write results.csv, summary.md/.csv "
        "(Table I beside the paper's values), report.md and figures. Quote "
        "setup names in a shell: --setups 'GST*'."
    )
    add_data_home_argument(parser)
    parser.add_argument(
        "--out",
        metavar="DIR",
        default="sksiam_results",
        help="output folder (default: ./sksiam_results)",
    )
    parser.add_argument(
        "--setups",
        nargs="+",
        choices=SETUP_NAMES,
        default=list(SETUP_NAMES),
        metavar="SETUP",
        help=f"setups to run, among {', '.join(SETUP_NAMES)} (default: all)",
    )
    parser.add_argument(
        "--networks",
        nargs="+",
        choices=NETWORKS,
        default=list(NETWORKS),
        metavar="NETWORK",
        help=f"networks to run, among {', '.join(NETWORKS)} (default: all)",
    )
    parser.add_argument(
        "--baselines",
        nargs="*",
        choices=BASELINES,
        default=list(BASELINES),
        metavar="BASELINE",
        help=f"baselines run in the same folds, among {', '.join(BASELINES)} "
        "(default: all; give the option with no name for none)",
    )
    parser.add_argument(
        "--profile",
        choices=PROFILE_NAMES,
        default="quick",
        help="hyper-parameters: 'quick' (the whole table in minutes on a CPU), "
        "'paper' (the paper's sizes and epochs; hours on a CPU), 'demo' (tiny) "
        "(default: quick)",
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
    parser.add_argument(
        "--folds",
        nargs="+",
        type=int,
        default=None,
        metavar="K",
        help="held-out supertrials to run (default: all)",
    )
    _add_execution_arguments(parser)
    _add_common(parser)


def _add_execution_arguments(parser):
    """Where and how units run: device, backend, resume, figures."""
    parser.add_argument(
        "--device",
        default="cpu",
        help="where the networks train: cpu or cuda (default: cpu)",
    )
    parser.add_argument(
        "--backend",
        choices=_BACKENDS,
        default=None,
        help="joblib backend for --n-jobs (default: joblib's, loky); dask needs "
        "sksiam[dask]",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="address of a dask.distributed scheduler, with --backend dask",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue a run in --out: skip the units already finished with the "
        "same configuration",
    )
    parser.add_argument(
        "--no-figures", action="store_true", help="do not write the figures"
    )


def _command_line(args):
    """The command that reproduces this run, every option spelt out."""
    parts = ["sksiam", "reproduce"]
    if args.data_home is not None:
        parts += ["--data-home", str(args.data_home)]
    parts += ["--out", str(args.out), "--setups", *args.setups]
    parts += ["--networks", *args.networks, "--baselines", *args.baselines]
    parts += ["--profile", args.profile, "--random-state", str(args.random_state)]
    parts += ["--device", args.device, "--n-jobs", str(args.n_jobs)]
    for flag in ("tune", "resume", "quiet", "no_figures"):
        if getattr(args, flag):
            parts.append("--" + flag.replace("_", "-"))
    for option in ("audit", "backend", "scheduler"):
        if getattr(args, option) is not None:
            parts += ["--" + option, str(getattr(args, option))]
    if args.folds is not None:
        parts += ["--folds", *map(str, args.folds)]
    return shlex.join(parts)


def _check_backend(args):
    if args.scheduler is not None and args.backend != "dask":
        raise ValueError(
            "--scheduler is the address of a dask scheduler; add --backend dask."
        )
    if args.backend == "dask" and importlib.util.find_spec("distributed") is None:
        raise ValueError(
            "--backend dask needs dask.distributed: pip install 'sksiam[dask]'."
        )


def _run_reproduce(args):
    _check_backend(args)
    from ._report import reproduce
    from ._table import overview_table, summarize_results

    try:
        results = reproduce(
            args.data_home,
            args.out,
            setups=args.setups,
            networks=args.networks,
            baselines=args.baselines,
            profile=args.profile,
            tune=args.tune,
            audit=args.audit,
            folds=args.folds,
            random_state=args.random_state,
            device=args.device,
            n_jobs=args.n_jobs,
            backend=args.backend,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=not args.quiet,
            figures=not args.no_figures,
            command=_command_line(args),
        )
    except KeyboardInterrupt:
        print(
            f"sksiam reproduce: interrupted; the finished units are in "
            f"{args.out}/units: run the same command with --resume to continue.",
            file=sys.stderr,
        )
        return 130
    if args.quiet:
        print(args.out)
        return 0
    table = overview_table(summarize_results(results))
    print("Pooled micro window F1 [paper] (leak-free):")
    print(table.to_string())
    print(f"\nWrote results.csv, summary.md, summary.csv and report.md to {args.out}")
    return 0


def _add_benchmark_arguments(parser):
    parser.description = (
        "A leaderboard of error detectors on a JIGSAWS copy: every detector x "
        "setup x Leave-One-SuperTrial-Out and Leave-One-User-Out fold, the same "
        "folds for all, a fresh model per fold and a decision threshold tuned on "
        "the training rows; writes leaderboard.csv/.md (window and instance ROC "
        "AUC, average precision, F1, MCC with bootstrap intervals over trials), "
        "paired.csv (each detector against hgb-summary and context) and ROC / "
        "precision-recall figures. Quote setup names in a shell: --setups 'GST*'."
    )
    add_data_home_argument(parser)
    parser.add_argument(
        "--out",
        metavar="DIR",
        default="sksiam_benchmark",
        help="output folder (default: ./sksiam_benchmark)",
    )
    parser.add_argument(
        "--detectors",
        nargs="+",
        default=list(LEADERBOARD_DETECTORS),
        metavar="NAME",
        help="detectors (names of sksiam.experiments.make_detector; default: "
        f"{' '.join(LEADERBOARD_DETECTORS)})",
    )
    parser.add_argument(
        "--setups",
        nargs="+",
        choices=SETUP_NAMES,
        default=list(LEADERBOARD_SETUPS),
        metavar="SETUP",
        help=f"setups, among {', '.join(SETUP_NAMES)} (default: "
        f"{' '.join(LEADERBOARD_SETUPS)})",
    )
    parser.add_argument(
        "--cv",
        nargs="+",
        choices=CV_NAMES,
        default=list(CV_NAMES),
        help="cross-validation: loso (leave one supertrial out), louo (leave one "
        "user out) (default: both)",
    )
    parser.add_argument(
        "--profile",
        choices=PROFILE_NAMES,
        default="quick",
        help="hyper-parameters, as for reproduce (default: quick)",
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
        type=int,
        default=1000,
        metavar="B",
        help="bootstrap resamples of the trials for the intervals (default: 1000)",
    )
    _add_execution_arguments(parser)
    _add_common(parser)


def _benchmark_command_line(args):
    """The command that reproduces this run, every option spelt out."""
    parts = ["sksiam", "benchmark"]
    if args.data_home is not None:
        parts += ["--data-home", str(args.data_home)]
    parts += ["--out", str(args.out), "--detectors", *args.detectors]
    parts += ["--setups", *args.setups, "--cv", *args.cv, "--profile", args.profile]
    if args.tune_threshold is not None:
        parts += ["--tune-threshold", args.tune_threshold]
    parts += ["--n-bootstraps", str(args.n_bootstraps)]
    parts += ["--random-state", str(args.random_state), "--device", args.device]
    parts += ["--n-jobs", str(args.n_jobs)]
    for flag in ("resume", "quiet", "no_figures"):
        if getattr(args, flag):
            parts.append("--" + flag.replace("_", "-"))
    for option in ("backend", "scheduler"):
        if getattr(args, option) is not None:
            parts += ["--" + option, str(getattr(args, option))]
    return shlex.join(parts)


def _run_benchmark(args):
    _check_backend(args)
    from ._leaderboard import benchmark, format_leaderboard

    try:
        board = benchmark(
            args.data_home,
            args.out,
            detectors=args.detectors,
            setups=args.setups,
            cv=args.cv,
            profile=args.profile,
            tune_threshold=args.tune_threshold,
            n_bootstraps=args.n_bootstraps,
            random_state=args.random_state,
            device=args.device,
            n_jobs=args.n_jobs,
            backend=args.backend,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=not args.quiet,
            figures=not args.no_figures,
            command=_benchmark_command_line(args),
        )
    except KeyboardInterrupt:
        print(
            f"sksiam benchmark: interrupted; the finished units are in "
            f"{args.out}/units: run the same command with --resume to continue.",
            file=sys.stderr,
        )
        return 130
    if args.quiet:
        print(args.out)
        return 0
    both = board[board["task"] == "both"]
    print(format_leaderboard(both, board.attrs["paired"]))
    print(f"Wrote leaderboard.csv, leaderboard.md and paired.csv to {args.out}")
    return 0


def _add_demo_arguments(parser):
    parser.description = (
        "The whole Table I pipeline on synthetic data (no download), in about a "
        "minute: four setups x four networks with tiny sizes, beside baselines."
    )
    parser.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="also write results.csv, summary.md and report.md there (default: "
        "nothing is kept)",
    )
    _add_common(parser)


def _run_demo(args):
    from ._report import run_demo

    table = run_demo(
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


#: (name, help, add_arguments, run) of each subcommand.
COMMANDS = (
    (
        "reproduce",
        "Reproduce Table I of the paper on a JIGSAWS copy (leak-free, resumable).",
        _add_reproduce_arguments,
        _run_reproduce,
    ),
    (
        "benchmark",
        "A leaderboard of error detectors (LOSO and LOUO, thresholds tuned on "
        "training rows, bootstrap intervals, paired comparisons).",
        _add_benchmark_arguments,
        _run_benchmark,
    ),
    (
        "demo",
        "Run the whole pipeline on synthetic data in about a minute.",
        _add_demo_arguments,
        _run_demo,
    ),
)
