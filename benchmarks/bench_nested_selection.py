"""The detector chosen on the training folds: an honest figure for "our best".

The recommended detector was adopted after its rivals had been scored on the
leaderboard's outer folds, so its figure carries that choice. This script
scores the choice itself, leak-free: in every outer fold, a ``GridSearchCV``
over the package's side-feature detectors (the candidates, fixed in advance:
every detector of :data:`sksiam.experiments.DETECTORS` that trains no network
and needs no optional extra, so not ``rocket``) picks one by window ROC AUC
over an inner leave-one-supertrial-out of the training supertrials only,
refits it on them and predicts the test fold. It runs as the leaderboard's
detector ``select`` (``run_leaderboard`` with a dict of detectors), beside the
candidates and the baselines on the same folds, and prints per scheme the fold
means of window and instance ROC AUC against issue 10's floors, the pooled
window AUC with its bootstrap interval and paired difference
with ``context-skill``, and which candidate each fold chose with its inner score.

The thresholds are not tuned (``--tune-threshold none`` for every detector):
the floors in question are ROC AUCs, and an inner threshold search around an
inner detector search would multiply the cost by about five. Example (about 25
minutes for LOSO and 55 more for LOUO with ``--n-jobs 2`` on a 2-core machine;
``--resume`` continues a stopped run)::

    OMP_NUM_THREADS=1 python benchmarks/bench_nested_selection.py \\
        --data-home ../shared/jigsaws --out /tmp/nested --n-jobs 2
"""

import argparse
import json
import time
from pathlib import Path

import pandas as pd
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import Pipeline

from sksiam.experiments import DETECTORS, benchmark, make_detector
from sksiam.metrics import make_window_scorer
from sksiam.model_selection import LeaveOneSupertrialOut

#: The candidates: the side-feature detectors that train no network.
CANDIDATES = tuple(
    d for d in DETECTORS if d not in ("resnet", "inceptiontime", "vote", "rocket")
)
#: Beside them on the same folds.
BASELINES = ("all-erroneous", "hgb-summary", "context", "context-skill")
#: Issue 10's floors (LOSO, both tasks, mean over the folds).
FLOORS = {"window_roc_auc_fold_mean": 0.82, "instance_roc_auc_fold_mean": 0.87}


def selection(profile, candidates=CANDIDATES, random_state=0):
    """The unfitted search: one of `candidates`, chosen by inner LOSO window AUC."""
    detectors = [
        make_detector(n, profile, random_state=random_state) for n in candidates
    ]
    return GridSearchCV(
        Pipeline([("detector", detectors[0])]),
        {"detector": detectors},
        # The supertrial column of the training rows: the outer fold's held-out
        # rows are not among them (for LOUO, neither are the held-out surgeon's).
        cv=LeaveOneSupertrialOut(),
        scoring=make_window_scorer("roc_auc"),
        error_score="raise",
    )


def _choices(out, candidates):
    rows = []
    for path in sorted((Path(out) / "units").glob("*__select__fold*.json")):
        info = json.loads(path.read_text(encoding="utf-8"))
        cv, _setup, _det, fold = path.stem.split("__")
        for record in info["searches"].values():
            scores = record["mean_test_scores"]
            rows.append(
                {
                    "cv": cv,
                    "fold": fold.removeprefix("fold"),
                    "chosen": candidates[record["best_index"]],
                    "inner_auc": record["best_score"],
                    "runner_up": sorted(
                        zip(scores, candidates, strict=True), reverse=True
                    )[1][1],
                    "seconds": info["seconds"],
                }
            )
    return pd.DataFrame(rows)


def run_board(args, detectors, *, out=None, cv=None):
    """The leaderboard run of the issue-10 scripts: G*T*, no tuned thresholds,
    no figures; `out` and `cv` default to ``args.out`` and ``args.cv``."""
    return benchmark(
        args.data_home,
        args.out if out is None else out,
        detectors=detectors,
        setups=["G*T*"],
        cv=args.cv if cv is None else cv,
        profile=args.profile,
        tune_threshold="none",
        n_bootstraps=args.n_bootstraps,
        n_jobs=args.n_jobs,
        resume=args.resume,
        progress=True,
        figures=False,
    )


def report(board, cvs, detector, wall):
    """Print, per scheme, every detector's window and instance AUC (fold means,
    pooled window AUC with its interval), `detector`'s figures against the
    floors and its paired differences with the baselines."""
    both = board[board["task"] == "both"].set_index(["cv", "detector"])
    paired = board.attrs["paired"]
    print(
        f"\nG*T*, both tasks; {wall:.0f} s wall, {board.attrs['n_run']} units run now"
    )
    for cv in cvs:
        print(
            f"\n{cv.upper()}  (floors, fold means: window AUC >= .82, "
            "instance AUC >= .87)"
        )
        print(f"{'detector':<18}{'window':>8}{'pooled [95% CI]':>24}{'instance':>10}")
        table = both.loc[cv].sort_values("window_roc_auc_fold_mean", ascending=False)
        for det, r in table.iterrows():
            print(
                f"{det:<18}{r['window_roc_auc_fold_mean']:>8.3f}"
                f"{r['window_roc_auc']:>10.3f} [{r['window_roc_auc_ci_low']:.3f}, "
                f"{r['window_roc_auc_ci_high']:.3f}]"
                f"{r['instance_roc_auc_fold_mean']:>10.3f}"
            )
        row = table.loc[detector]
        for col, floor in FLOORS.items():
            met = "met" if row[col] >= floor else "missed"
            print(f"{detector} {col}: {row[col]:.3f} against {floor:.2f}: {met}")
        line = paired[
            (paired["cv"] == cv)
            & (paired["detector"] == detector)
            & (paired["task"] == "both")
            & (paired["metric"] == "window_roc_auc")
        ]
        for _, r in line.iterrows():
            print(
                f"pooled window AUC, {detector} - {r['reference']}: "
                f"{r['difference']:+.3f} [{r['ci_low']:+.3f}, {r['ci_high']:+.3f}] "
                f"({100 * r['fraction_better']:.1f} % of resamples higher)"
            )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data-home", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--cv", nargs="+", default=["loso", "louo"])
    parser.add_argument("--profile", default="leaderboard")
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--n-bootstraps", type=int, default=1000)
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args(argv)

    detectors = {"select": selection(args.profile)}
    for name in BASELINES + CANDIDATES:
        detectors[name] = name
    start = time.perf_counter()
    board = run_board(args, detectors)
    wall = time.perf_counter() - start
    report(board, args.cv, "select", wall)
    print("\nchosen in each outer fold (by inner LOSO window ROC AUC):")
    print(_choices(args.out, CANDIDATES).to_string(index=False))


if __name__ == "__main__":
    main()
