"""Any scikit-learn classifier as a window-protocol error detector."""

import numpy as np
from sklearn.base import clone
from sklearn.linear_model import LogisticRegression
from sklearn.utils._param_validation import HasMethods, StrOptions

from ._base import BaseWindowClassifier

__all__ = ["WindowClassifier", "window_summary_features"]


def window_summary_features(windows):
    """Simple per-window features: per-channel mean, std, min, max and net change.

    Parameters
    ----------
    windows : ndarray of shape (n_windows, n_channels, window)
        Windows.

    Returns
    -------
    features : ndarray of shape (n_windows, 5 * n_channels)
        Per-channel statistics, grouped by statistic.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import window_summary_features
    >>> window_summary_features(np.arange(6.0).reshape(1, 2, 3)).tolist()
    [[1.0, 4.0, 0.816..., 0.816..., 0.0, 3.0, 2.0, 5.0, 2.0, 2.0]]
    """
    return np.concatenate(
        [
            windows.mean(axis=2),
            windows.std(axis=2),
            windows.min(axis=2),
            windows.max(axis=2),
            windows[:, :, -1] - windows[:, :, 0],
        ],
        axis=1,
    )


class WindowClassifier(BaseWindowClassifier):
    """Turn any scikit-learn classifier into a window-protocol detector.

    Each window becomes one sample: either its flattened values or a few
    per-channel summary statistics. Every window inherits its row's label in
    ``fit``; ``predict`` aggregates a row's windows.

    Parameters
    ----------
    estimator : classifier, default=None
        Any scikit-learn classifier with ``predict_proba``. ``None`` means
        ``LogisticRegression(max_iter=1000)``. It is cloned in ``fit``.
    features : {"flatten", "summary"}, callable or None, default="flatten"
        How a window becomes a feature vector: ``"flatten"`` uses all
        ``n_channels * window`` values, ``"summary"`` uses
        :func:`window_summary_features`, a callable maps
        ``(n_windows, n_channels, window)`` to ``(n_windows, n_features)``;
        ``None`` uses the side features only. Side features (the
        ``side_features`` column made by
        :class:`~sksiam.transformations.WindowContext`,
        :class:`~sksiam.transformations.WindowStatistics`, ...) are appended
        to these features whenever `X` carries them.
    aggregate : {"mean", "majority", "any"}, default="mean"
        How window probabilities become a row probability; see
        :func:`~sksiam.classification.aggregate_rows`.
    pos_label : int, bool or str, default=1
        The erroneous class, which ``aggregate="any"`` flags in a row as soon
        as one of its windows is; nothing else reads it. With
        ``aggregate="any"``, binary labels without it are refused with an
        error naming ``pos_label``.

    Attributes
    ----------
    estimator_ : classifier
        The fitted clone of `estimator`.
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    n_channels_ : int
        Channels of the windows seen in ``fit``.
    window_length_ : int
        Length of the windows seen in ``fit``.

    See Also
    --------
    sksiam.transformations.SlidingWindows : Makes the window stacks.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import WindowClassifier
    >>> rng = np.random.RandomState(0)
    >>> X = [rng.normal(size=(3, 2, 5)) + i % 2 for i in range(20)]
    >>> y = np.arange(20) % 2
    >>> clf = WindowClassifier().fit(X, y)
    >>> clf.predict(X[:4])
    array([0, 1, 0, 1])
    >>> clf.predict_windows(X[:1]).shape
    (3,)

    With ``aggregate="any"``, one erroneous window flags its row; string
    labels name the erroneous class with `pos_label`:

    >>> labels = np.where(y == 1, "error", "normal")
    >>> X_mixed = [np.concatenate([X[0][:2], X[1][:1]])]  # 2 normal, 1 erroneous
    >>> clf = WindowClassifier(aggregate="any", pos_label="error").fit(X, labels)
    >>> clf.predict_windows(X_mixed).tolist(), clf.predict(X_mixed).tolist()
    (['normal', 'normal', 'error'], ['error'])
    """

    _parameter_constraints: dict = {
        **BaseWindowClassifier._parameter_constraints,
        "estimator": [HasMethods(["fit", "predict_proba"]), None],
        "features": [StrOptions({"flatten", "summary"}), callable, None],
    }

    _supports_side = True

    def __init__(
        self, estimator=None, *, features="flatten", aggregate="mean", pos_label=1
    ):
        self.estimator = estimator
        self.features = features
        self.aggregate = aggregate
        self.pos_label = pos_label

    def _featurize(self, windows, side):
        if self.features is None:
            parts = []
        elif self.features == "flatten":
            parts = [windows.reshape(len(windows), -1)]
        elif self.features == "summary":
            parts = [window_summary_features(windows)]
        else:
            parts = [np.asarray(self.features(windows))]
        if side is not None:
            parts.append(side)
        if not parts:
            raise ValueError(
                "WindowClassifier(features=None) uses the side features only, but X "
                "carries none; put WindowContext or WindowStatistics before it, or "
                "choose features='summary'."
            )
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)

    def _fit_windows(self, windows, y, rows, side=None):
        est = (
            LogisticRegression(max_iter=1000)
            if self.estimator is None
            else clone(self.estimator)
        )
        self.estimator_ = est.fit(self._featurize(windows, side), y)

    def _predict_proba_windows(self, windows, side=None):
        inner = self.estimator_.classes_.astype(int)
        out = np.zeros((len(windows), len(self.classes_)))
        if len(inner) == 1:
            # Fitted on one class (an inner fold of a small key, say): that
            # class, whatever the model's predict_proba shape (scikit-learn's
            # gradient boosting gives two columns even then).
            out[:, inner[0]] = 1.0
            return out
        proba = self.estimator_.predict_proba(self._featurize(windows, side))
        # The inner model may have seen a subset of the encoded classes only.
        out[:, inner] = proba
        return out
