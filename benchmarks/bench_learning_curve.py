"""Learning curve: would more labelled trials lift the detector to issue 10's floors?

Issue 10's window and instance AUC floors are missed by every detector and
every probe scored so far. This script asks whether the limit is the amount of
labelled data, with its reading declared before it ran: on the leaderboard's
outer folds, each detector is trained on only ``k`` of the training
supertrials (LOSO) or surgeons (LOUO), for every ``k`` up to all of them, and
scored on the same full test fold. If the window-AUC fold mean of
``recommended`` still rises by .005 or more per added supertrial at the last
step, and a straight line in log(k) through the last two points reaches .82
by twice today's data (8 supertrials), more labelled trials are a plausible
route to the floor; otherwise the limit is what the kinematics and labels
carry, not their amount.

Each curve point is the mean, over the outer folds and over the subsets of
the training groups (every subset of ``k`` of the 4 training supertrials for
LOSO; for LOUO up to ``--louo-subsets`` of the ``k``-of-7 surgeon subsets,
drawn once with a fixed seed), of the leaderboard's per-fold window and
instance ROC AUC. The subset is drawn from the outer fold's training rows only,
and everything fitted (side-feature steps, both gradient-boosting models) sees
only its rows; the leaderboard's channel scaler before the detector still
sees all training rows (the gradient-boosting models are invariant to the
per-channel scale of nearly all their features). ``k`` equal to all of them
is the leaderboard's own unit and reproduces its figures. Example (about 2
minutes for LOSO, 6 for LOUO, with ``--n-jobs 2`` on a 2-core machine;
``--resume`` continues a stopped run)::

    OMP_NUM_THREADS=1 python benchmarks/bench_learning_curve.py \\
        --data-home ../shared/jigsaws --out /tmp/learning_curve --n-jobs 2
"""

import argparse
import itertools
import math
import time

import numpy as np
import pandas as pd
from bench_nested_selection import run_board
from sklearn.base import BaseEstimator, ClassifierMixin, MetaEstimatorMixin, clone
from sklearn.utils.validation import check_is_fitted

from sksiam.experiments import make_detector
from sksiam.utils._predict import _resolve_window_estimator

#: The detectors whose curves are drawn: the recommended one and its context.
CURVES = ("recommended", "context-skill")
#: How many training groups an outer fold has (JIGSAWS: 5 supertrials, 8 surgeons).
N_TRAIN = {"loso": 4, "louo": 7}
COLUMN = {"loso": "supertrial", "louo": "surgeon"}
FLOOR = 0.82


class TrainOnGroups(MetaEstimatorMixin, ClassifierMixin, BaseEstimator):
    """Fit `estimator` on the rows of `k` of the training rows' groups.

    The groups (values of `column`) of the rows given to ``fit`` are sorted;
    their subsets of size `k` are listed in ``itertools.combinations`` order,
    shuffled once by ``random_state`` when `shuffle` is True, and the
    `index`-th (modulo their number) is kept.
    """

    def __init__(
        self,
        estimator,
        *,
        k,
        index=0,
        column="supertrial",
        shuffle=False,
        random_state=0,
    ):
        self.estimator = estimator
        self.k = k
        self.index = index
        self.column = column
        self.shuffle = shuffle
        self.random_state = random_state

    def fit(self, X, y):
        groups = np.asarray(X[self.column]).astype(str)
        names = sorted(set(groups))
        if not 1 <= self.k <= len(names):
            raise ValueError(
                f"k={self.k} is not between 1 and the {len(names)} groups of "
                f"column {self.column!r} in the training rows."
            )
        subsets = list(itertools.combinations(names, self.k))
        if self.shuffle:
            order = np.random.RandomState(self.random_state).permutation(len(subsets))
            subsets = [subsets[i] for i in order]
        self.groups_ = list(subsets[self.index % len(subsets)])
        keep = np.isin(groups, self.groups_)
        self.estimator_ = clone(self.estimator).fit(X[keep], np.asarray(y)[keep])
        self.classes_ = self.estimator_.classes_
        return self

    def predict_proba(self, X):
        check_is_fitted(self)
        return self.estimator_.predict_proba(X)

    def predict(self, X):
        check_is_fitted(self)
        return self.estimator_.predict(X)

    def _window_view(self, X):
        # The leaderboard reads window probabilities through this hook.
        return _resolve_window_estimator(self.estimator_, X)


def _points(cv, louo_subsets):
    """(k, index) of every curve point below all groups, for `cv`."""
    n = N_TRAIN[cv]
    for k in range(1, n):
        count = math.comb(n, k)
        if cv == "louo":
            count = min(count, louo_subsets)
        for index in range(count):
            yield k, index


def _name(det, k, index):
    return f"{det}-k{k}-{index}"


def detectors_for(cv, profile, louo_subsets):
    detectors = {det: det for det in CURVES}
    for det in CURVES:
        for k, index in _points(cv, louo_subsets):
            detectors[_name(det, k, index)] = TrainOnGroups(
                make_detector(det, profile),
                k=k,
                index=index,
                column=COLUMN[cv],
                shuffle=cv == "louo",
            )
    return detectors


def curve(board, cv, louo_subsets):
    """Per detector and k: the mean of the fold means over the subsets."""
    both = board[(board["task"] == "both") & (board["cv"] == cv)]
    both = both.set_index("detector")
    rows = []
    for det in CURVES:
        points = [*_points(cv, louo_subsets), (N_TRAIN[cv], None)]
        for k, group in itertools.groupby(points, key=lambda p: p[0]):
            names = [det if i is None else _name(det, k, i) for _, i in group]
            sub = both.loc[names]
            rows.append(
                {
                    "cv": cv,
                    "detector": det,
                    "k": k,
                    "subsets": len(names),
                    "window_auc": sub["window_roc_auc_fold_mean"].mean(),
                    "window_auc_sd": sub["window_roc_auc_fold_mean"].std(ddof=0),
                    "instance_auc": sub["instance_roc_auc_fold_mean"].mean(),
                }
            )
    return pd.DataFrame(rows)


def reading(table, cv):
    """The declared reading: last step's gain and the log-linear reach."""
    rec = table[(table["cv"] == cv) & (table["detector"] == "recommended")]
    rec = rec.set_index("k")["window_auc"]
    n = N_TRAIN[cv]
    gain = rec[n] - rec[n - 1]
    slope = gain / math.log(n / (n - 1))
    at_double = rec[n] + slope * math.log(2)
    per_group = "supertrial" if cv == "loso" else "surgeon"
    print(
        f"{cv.upper()}: recommended gains {gain:+.4f} window AUC from the last "
        f"added {per_group} ({n - 1} -> {n}); a line in log(k) through them gives "
        f"{at_double:.3f} at {2 * n} {per_group}s (floor {FLOOR:.2f})."
    )
    if cv == "loso":
        why = [
            *(["the last gain is under .005"] if gain < 0.005 else []),
            *([f"the line stays under {FLOOR:.2f}"] if at_double < FLOOR else []),
        ]
        print(
            "reading: more labelled trials are "
            + (f"not a plausible route to the floor ({'; '.join(why)})." if why else "")
            + ("" if why else "a plausible route to the floor.")
        )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data-home", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--cv", nargs="+", default=["loso"], choices=["loso", "louo"])
    parser.add_argument("--profile", default="leaderboard")
    parser.add_argument("--louo-subsets", type=int, default=4)
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--n-bootstraps", type=int, default=200)
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args(argv)

    start = time.perf_counter()
    tables = []
    for cv in args.cv:
        detectors = detectors_for(cv, args.profile, args.louo_subsets)
        board = run_board(args, detectors, out=f"{args.out}/{cv}", cv=[cv])
        tables.append(curve(board, cv, args.louo_subsets))
    table = pd.concat(tables, ignore_index=True)
    print(f"\nG*T*, both tasks; {time.perf_counter() - start:.0f} s wall")
    print(
        "k: training supertrials (LOSO) or surgeons (LOUO); AUCs are fold means, "
        "averaged over the subsets (sd: over the subsets)\n"
    )
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print()
    for cv in args.cv:
        reading(table, cv)


if __name__ == "__main__":
    main()
