"""Denser training windows: the cheapest form of "more data" for the detector.

A probe for issue 10, with its reading declared before it ran: a gain only if
the LOSO window-AUC fold mean rises by more than .01 over ``recommended`` and
the LOUO one does not drop. ``bench_learning_curve.py`` found the recommended
detector still gaining from each added training supertrial, so more training
windows might help. Here the detector's training windows start every
`--fit-stride` frames (after downsampling) instead of every 20; its test
windows, and so every score, are the protocol's own (window 30, stride 20).

* The windows of a row keep the row's label, as in ``recommended``.
* The context's position (windows since the instance began) counts the
  protocol's windows. A dense training window starting ``j * fit_stride``
  frames into its instance gets position ``j * fit_stride / 20``, the
  elapsed time in the same unit as at runtime.
* Nothing else changes: the same statistics, context and soft vote of two
  gradient-boosting models with their default hyper-parameters, fitted on
  the training supertrials (LOSO) or surgeons (LOUO) only. Early stopping
  stays off, as it is for ``recommended``'s windows (the default turns it
  on past 10000 training windows, which the dense ones pass).

``recommended`` itself, and the ``context-skill``, ``context`` and
``all-erroneous`` baselines, are refitted beside it in the same folds, by the same
code (the full pipeline on the rows of ``load_jigsaws``), so all are scored
alike: per outer fold the window ROC AUC of the test windows of both tasks,
and the instance ROC AUC of the rows' ``predict_proba`` (the mean of their
windows), averaged over the folds, as the leaderboard's fold means. Example
(about 1.5 minutes with ``--n-jobs 2`` on a 2-core machine)::

    OMP_NUM_THREADS=1 python benchmarks/bench_dense_training.py \\
        --data-home ../shared/jigsaws --n-jobs 2
"""

import argparse
import time
from functools import partial

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.metrics import roc_auc_score

import sksiam
from sksiam.datasets import load_jigsaws
from sksiam.metrics import predict_proba_windows, window_roc_auc_score
from sksiam.model_selection import LeaveOneSupertrialOut, LeaveOneUserOut
from sksiam.transformations import SlidingWindows, WindowContext

GESTURES = ("G1", "G2", "G3", "G4", "G6")
BASELINES = ("context-skill", "context", "all-erroneous")


class DenseFitWindows(SlidingWindows):
    """`SlidingWindows` whose ``fit_transform`` starts a window every `fit_stride`."""

    def __init__(self, window=30, stride=20, padding="edge", tail="drop", fit_stride=5):
        super().__init__(window, stride, padding=padding, tail=tail)
        self.fit_stride = fit_stride

    def fit_transform(self, X, y=None):
        self.fit(X)
        dense = SlidingWindows(
            self.window, self.fit_stride, padding=self.padding, tail=self.tail
        )
        return dense.fit_transform(X)


class ScaledFitPosition(WindowContext):
    """`WindowContext` whose ``fit_transform`` gives positions in stride units."""

    def __init__(self, position=True, indicators=(), categories="auto", fit_scale=1.0):
        super().__init__(position, indicators, categories)
        self.fit_scale = fit_scale

    def fit_transform(self, X, y=None):
        Xt = self.fit(X, y).transform(X)
        col = self.n_side_in_
        side = []
        for s in Xt["side_features"]:
            s = np.array(s, dtype=float)
            s[:, col] *= self.fit_scale
            side.append(s)
        Xt["side_features"] = side
        return Xt


def dense(fit_stride, random_state=0):
    """``recommended`` with training windows every `fit_stride` frames."""
    pipe = sksiam.make_detector("recommended", random_state=random_state)
    win = pipe.named_steps["slidingwindows"]
    ctx = pipe.named_steps["windowcontext"]
    steps = dict(pipe.steps)
    steps["slidingwindows"] = DenseFitWindows(
        win.window,
        win.stride,
        padding=win.padding,
        tail=win.tail,
        fit_stride=fit_stride,
    )
    steps["windowcontext"] = ScaledFitPosition(
        ctx.position,
        ctx.indicators,
        ctx.categories,
        fit_scale=fit_stride / win.stride,
    )
    pipe.steps = list(steps.items())
    # Gradient boosting's early_stopping="auto" turns on past 10000 samples:
    # never for ``recommended``'s windows here, for the dense ones in half of
    # the LOUO folds. Off, the model is the one ``recommended`` fits.
    pipe.set_params(
        **{
            f"{name}__early_stopping": False
            for name, step in pipe.get_params().items()
            if isinstance(step, HistGradientBoostingClassifier)
        }
    )
    return pipe


def _fold(name, make, X, y, train, test):
    start = time.perf_counter()
    model = make().fit(X.iloc[train], y[train])
    proba, rows = predict_proba_windows(model, X.iloc[test])
    pos = list(model.classes_).index(1)
    window = window_roc_auc_score(y[test], proba[:, pos], rows)
    instance = roc_auc_score(y[test], model.predict_proba(X.iloc[test])[:, pos])
    return name, window, instance, time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data-home", required=True)
    parser.add_argument("--fit-stride", type=int, default=5)
    parser.add_argument("--cv", nargs="+", default=["loso", "louo"])
    parser.add_argument("--n-jobs", type=int, default=1)
    args = parser.parse_args(argv)

    X, y = load_jigsaws(args.data_home, gestures=GESTURES, return_X_y=True)
    y = np.asarray(y)
    variants = {
        "recommended": partial(sksiam.make_detector, "recommended"),
        f"dense-{args.fit_stride}": partial(dense, args.fit_stride),
        # The yardsticks, fitted and scored alike.
        **{n: partial(sksiam.make_detector, n) for n in BASELINES},
    }
    start = time.perf_counter()
    rows = []
    for cv in args.cv:
        splitter = LeaveOneSupertrialOut() if cv == "loso" else LeaveOneUserOut()
        folds = list(splitter.split(X, y))
        results = Parallel(n_jobs=args.n_jobs)(
            delayed(_fold)(name, make, X, y, train, test)
            for train, test in folds
            for name, make in variants.items()
        )
        for name, window, instance, seconds in results:
            rows.append((cv, name, window, instance, seconds))
    table = pd.DataFrame(rows, columns=["cv", "detector", "window", "instance", "s"])
    means = table.groupby(["cv", "detector"], sort=False).mean()
    print(f"G*T*, both tasks, fold means; {time.perf_counter() - start:.0f} s wall")
    print(means.to_string(float_format=lambda v: f"{v:.3f}"))
    gain = {
        cv: means.loc[(cv, f"dense-{args.fit_stride}"), "window"]
        - means.loc[(cv, "recommended"), "window"]
        for cv in args.cv
    }
    print(
        "window AUC, dense minus recommended: "
        + ", ".join(f"{cv.upper()} {g:+.4f}" for cv, g in gain.items())
    )
    if {"loso", "louo"} <= set(gain):
        adopted = gain["loso"] > 0.01 and gain["louo"] >= 0
        print("reading: " + ("a gain." if adopted else "no gain (not adopted)."))


if __name__ == "__main__":
    main()
