"""Transfer from gesture recognition: a gesture CNN's features for the detector.

A probe for issue 10, with its reading declared before it ran: a gain only if
the LOSO window-AUC fold mean rises by more than .01 over ``recommended`` and
LOUO does not drop. Every window has a gesture label, where only instances
have error labels, so a network that learns the gesture might learn features
of the kinematics that the error detector lacks. In every outer fold:

* the package's :class:`~sksiam.classification.GestureClassifier` (the small
  CNN ``sksiam end-to-end`` uses for every profile but ``paper``) learns the
  gesture of every training window;
* the 32 activations before its softmax layer join the side features of the
  recommended detector's many-feature member, between the window statistics
  and the context, so that the context member reads what it reads in
  ``recommended``;
* for the training windows those activations come from gesture classifiers
  fitted on the other training supertrials (an inner leave-one-supertrial-
  out), so that no window's features come from a network that saw it; the
  test windows get them from the classifier fitted on all training rows.

It runs as the leaderboard's detector ``gesture-embedding`` beside
``recommended`` and the baselines on the same folds (no tuned thresholds: the
floors in question are AUCs). Example (about 10 minutes with ``--n-jobs 2`` on
a 2-core machine; ``--resume`` continues a stopped run)::

    OMP_NUM_THREADS=1 python benchmarks/bench_gesture_embedding.py \\
        --data-home ../shared/jigsaws --out /tmp/gesture_embedding --n-jobs 2
"""

import argparse
import time

import numpy as np
import torch
from bench_nested_selection import BASELINES, report, run_board
from sklearn.base import BaseEstimator, TransformerMixin, clone
from sklearn.pipeline import Pipeline

from sksiam.classification import GestureClassifier
from sksiam.classification._torch_utils import eval_mode, run_batched
from sksiam.experiments import make_detector
from sksiam.model_selection import LeaveOneSupertrialOut
from sksiam.utils import add_side_features, check_windows


def _gesture_classifier():
    # sksiam end-to-end's gesture classifier for every profile but "paper".
    return GestureClassifier(
        "cnn", conv_channels=(16, 32), head_hidden=(32,), random_state=0
    )


def _windows_only(X):
    # The gesture classifier reads the windows, not the side features.
    return X.drop(columns=["side_features"], errors="ignore")


def _embedding(classifier, X):
    """The input of the head's last linear layer, per row of `X`."""
    windows, rows, _ = check_windows(_windows_only(X))
    module = classifier.net_.module_
    hidden = module.head.layers[:-1]
    with eval_mode(module):
        z = run_batched(
            lambda x: hidden(module.encoder(x)), windows, classifier.net_.device
        )
    z = z.numpy().astype(np.float64)
    return np.split(z, np.cumsum(np.bincount(rows, minlength=len(X)))[:-1])


class GestureEmbedding(TransformerMixin, BaseEstimator):
    """Append a gesture CNN's last hidden layer to the side features.

    ``fit_transform`` gives each training row the embedding of a classifier
    fitted on the other training supertrials; ``transform`` that of the one
    fitted on all of them.
    """

    def fit(self, X, y=None):
        self.classifier_ = _gesture_classifier().fit(
            _windows_only(X), X["gesture"].to_numpy()
        )
        return self

    def fit_transform(self, X, y=None):
        self.fit(X, y)
        gestures = X["gesture"].to_numpy()
        per_row = [None] * len(X)
        for train, test in LeaveOneSupertrialOut().split(X):
            inner = clone(_gesture_classifier()).fit(
                _windows_only(X.iloc[train]), gestures[train]
            )
            for i, z in zip(test, _embedding(inner, X.iloc[test]), strict=True):
                per_row[i] = z
        return add_side_features(X, per_row)

    def transform(self, X):
        return add_side_features(X, _embedding(self.classifier_, X))


def gesture_embedding(profile, random_state=0):
    """``recommended`` with the embedding after its window statistics."""
    steps = list(make_detector("recommended", profile, random_state=random_state).steps)
    at = [name for name, _ in steps].index("windowstatistics") + 1
    steps.insert(at, ("gestureembedding", GestureEmbedding()))
    return Pipeline(steps)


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
    torch.set_num_threads(1)

    detectors = {"gesture-embedding": gesture_embedding(args.profile)}
    for name in (*BASELINES, "recommended"):
        detectors[name] = name
    start = time.perf_counter()
    board = run_board(args, detectors)
    report(board, args.cv, "gesture-embedding", time.perf_counter() - start)


if __name__ == "__main__":
    main()
