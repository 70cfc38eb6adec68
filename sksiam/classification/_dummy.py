"""Trivial window-protocol baselines: the scores any detector must beat."""

import numpy as np
from sklearn.utils._param_validation import StrOptions

from ._base import BaseWindowClassifier

__all__ = ["TrivialWindowClassifier"]


class TrivialWindowClassifier(BaseWindowClassifier):
    """A detector that ignores the kinematics: the baseline of every score.

    It answers the same for every window, following the window protocol, so
    that it is scored exactly like a real detector (same pipeline, same
    cross-validation, same window metrics).

    The class frequencies are counted over the training *windows* (each
    window inheriting its row's label), not over rows, because the metric is
    window-level: on JIGSAWS erroneous gestures are longer, so the share of
    erroneous windows is higher than the share of erroneous instances.

    Parameters
    ----------
    strategy : {"prior", "majority", "all_erroneous"}, default="prior"
        ``"all_erroneous"`` flags every window as `pos_label` (it scores the
        highest F1 a constant detector can: ``2p / (1 + p)`` for a share
        ``p`` of erroneous windows, and recall 1); ``"majority"`` predicts the
        most frequent class of the training windows (ties go to the smallest
        label) with probability 1; ``"prior"`` predicts the same class but
        returns the class frequencies of the training windows as
        probabilities, so that threshold-free scores (ROC AUC) are those of
        chance.
    pos_label : int, bool or str, default=1
        The erroneous class, used by ``"all_erroneous"`` and
        ``aggregate="any"``; it must then be among the training labels.
    aggregate : {"mean", "majority", "any"}, default="mean"
        How window probabilities become a row probability; see
        :func:`~sksiam.classification.aggregate_rows`.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    class_prior_ : ndarray of shape (n_classes,)
        Share of each class among the training windows.
    n_channels_ : int
        Channels of the windows seen in ``fit``.
    window_length_ : int
        Length of the windows seen in ``fit``.

    See Also
    --------
    sklearn.dummy.DummyClassifier : The same idea for one sample per row.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import TrivialWindowClassifier
    >>> X = [np.zeros((3, 2, 5)), np.zeros((1, 2, 5)), np.zeros((1, 2, 5))]
    >>> y = [1, 0, 0]
    >>> clf = TrivialWindowClassifier(strategy="majority").fit(X, y)
    >>> clf.class_prior_
    array([0.4, 0.6])
    >>> clf.predict_windows(X[1:]).tolist()
    [1, 1]
    >>> TrivialWindowClassifier("all_erroneous").fit(X, y).predict(X).tolist()
    [1, 1, 1]
    """

    _parameter_constraints: dict = {
        **BaseWindowClassifier._parameter_constraints,
        "strategy": [StrOptions({"prior", "majority", "all_erroneous"})],
    }

    def __init__(self, strategy="prior", *, pos_label=1, aggregate="mean"):
        self.strategy = strategy
        self.pos_label = pos_label
        self.aggregate = aggregate

    # A constant reads nothing; it takes side features and ignores them, so
    # that it can stand in for a side-feature detector (a GestureRouter's
    # single-class keys).
    _supports_side = True

    def _fit_windows(self, windows, y, rows, side=None):
        counts = np.bincount(y, minlength=len(self.classes_))
        self.class_prior_ = counts / counts.sum()
        if self.strategy == "all_erroneous":
            self._constant = self._positive_index("strategy='all_erroneous'")
        else:
            self._constant = int(np.argmax(counts))

    def _predict_proba_windows(self, windows, side=None):
        n = len(windows)
        if self.strategy == "prior":
            return np.tile(self.class_prior_, (n, 1))
        proba = np.zeros((n, len(self.classes_)))
        proba[:, self._constant] = 1.0
        return proba

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.poor_score = True
        return tags
