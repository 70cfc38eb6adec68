"""The window protocol shared by every final estimator of a sksiam pipeline."""

from abc import abstractmethod
from numbers import Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.preprocessing import LabelEncoder
from sklearn.utils._param_validation import StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ..utils import KINEMATICS, SIDE_FEATURES, check_side_features, check_windows
from ..utils._fitting import restore_on_error
from ..utils._windows import _check_row_labels, _holds_stacks

__all__ = ["BaseWindowClassifier", "aggregate_rows"]


def _unfrozen(estimator):
    """The estimator inside a FrozenEstimator (sklearn >= 1.6), else itself."""
    inner = getattr(estimator, "estimator", None)
    if type(estimator).__name__ == "FrozenEstimator" and inner is not None:
        return inner
    return estimator


def check_stream_input(owner, est, shape, n_side):
    """Raise, naming `owner`, if streamed windows do not fit the classifier `est`.

    `shape` is a window's ``(n_channels, window)``, `n_side` its side-feature
    count; `est` is a fitted window-protocol classifier.
    """
    name = type(est).__name__
    fitted = (est.n_channels_, est.window_length_)
    if tuple(shape) != fitted:
        raise ValueError(
            f"{owner}: the pipeline makes windows of shape {tuple(shape)} but its "
            f"{name} was fitted on windows of shape {fitted}."
        )
    n_fit = getattr(est, "n_side_features_", 0)
    if n_side != n_fit:
        raise ValueError(
            f"{owner}: the pipeline's steps make {n_side} side features per window "
            f"but its {name} was fitted with {n_fit}."
        )


def window_proba_function(estimator, *, owner):
    """A fast ``(stack, side=None, context=None) -> proba`` for one row's windows.

    For streaming callers (the runtime monitor, the streaming forms of
    side-feature steps): a fitted window-protocol classifier (also inside a
    ``FrozenEstimator``) is called on its arrays directly, with the shape and
    side-feature checks done here once; anything else with
    ``predict_proba_windows`` (a Pipeline, a GestureRouter) gets a one-row
    DataFrame holding the stack, its side features and the `context` columns
    (task, gesture, ...) it may route by. `owner` names the caller in errors.
    A classifier with a ``_window_proba_function(owner=)`` method (the
    network classifiers) supplies its own, faster function.
    """
    est = _unfrozen(estimator)
    fast = getattr(est, "_window_proba_function", None)
    if fast is not None:
        return fast(owner=owner)
    if isinstance(est, BaseWindowClassifier):
        fitted = (est.n_channels_, est.window_length_)
        n_fit = getattr(est, "n_side_features_", 0)

        def proba(stack, side=None, context=None):
            n_side = 0 if side is None else side.shape[1]
            if stack.shape[1:] != fitted or n_side != n_fit:
                check_stream_input(owner, est, stack.shape[1:], n_side)
            w = np.asarray(stack, dtype=np.float32)
            if side is not None:
                side = np.asarray(side, dtype=np.float32)
            return est._predict_side_proba(w, side)

        return proba
    if hasattr(est, "predict_proba_windows"):
        from ..utils._predict import predict_proba_windows

        def proba(stack, side=None, context=None):
            row = {k: [v] for k, v in (context or {}).items()}
            row[KINEMATICS] = [stack]
            if side is not None:
                row[SIDE_FEATURES] = [side]
            return np.asarray(predict_proba_windows(est, pd.DataFrame(row))[0])

        return proba
    raise TypeError(
        f"{owner}: the pipeline's final estimator {type(est).__name__} "
        "does not follow the window protocol (no predict_proba_windows); use a "
        "sksiam classifier or a GestureRouter of them."
    )


def aggregate_rows(proba, rows, n_rows, how="mean", *, pos_index=1, votes=None):
    """Aggregate per-window class probabilities into per-row probabilities.

    Parameters
    ----------
    proba : ndarray of shape (n_windows, n_classes)
        Window probabilities.
    rows : ndarray of shape (n_windows,)
        Non-decreasing row position of every window; every row has a window.
    n_rows : int
        Number of rows.
    how : {"mean", "majority", "any"}, default="mean"
        ``"mean"`` averages the window probabilities; ``"majority"`` returns
        the fraction of windows voting for each class (a tie goes to the first
        class, ``classes_[0]``, through ``argmax``); ``"any"`` (binary only)
        flags a row as positive as soon as one window is: its positive
        probability is the largest window probability.
    pos_index : int, default=1
        Column of the positive (erroneous) class, read by ``"any"``.
    votes : ndarray of int of shape (n_windows,), default=None
        The column each window votes for under ``"majority"``, where a
        classifier labels windows by its own rule; None is the most probable
        class.

    Returns
    -------
    row_proba : ndarray of shape (n_rows, n_classes)

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import aggregate_rows
    >>> p = np.array([[0.9, 0.1], [0.3, 0.7], [0.2, 0.8]])
    >>> aggregate_rows(p, np.array([0, 0, 1]), 2, "any")
    array([[0.3, 0.7],
           [0.2, 0.8]])
    >>> aggregate_rows(p, np.array([0, 0, 1]), 2, "any", pos_index=0)
    array([[0.9, 0.1],
           [0.2, 0.8]])
    """
    rows = np.asarray(rows)
    counts = np.bincount(rows, minlength=n_rows)
    if len(counts) != n_rows or not counts.all() or np.any(np.diff(rows) < 0):
        empty = np.flatnonzero(counts[:n_rows] == 0)
        raise ValueError(
            f"aggregate_rows: rows must be non-decreasing positions in "
            f"[0, {n_rows}) with a window for every row"
            + (f"; row {int(empty[0])} has none" if len(empty) else "")
            + "."
        )
    starts = np.searchsorted(rows, np.arange(n_rows))
    if how == "mean":
        return np.add.reduceat(proba, starts, axis=0) / counts[:, None]
    if how == "majority":
        choice = proba.argmax(axis=1) if votes is None else np.asarray(votes)
        onehot = np.zeros_like(proba)
        onehot[np.arange(len(proba)), choice] = 1.0
        # A window without probabilities casts no vote for the first class.
        onehot[np.isnan(proba).any(axis=1)] = np.nan
        return np.add.reduceat(onehot, starts, axis=0) / counts[:, None]
    if how == "any":
        if proba.shape[1] != 2:
            raise ValueError(
                f"aggregate='any' needs a binary problem; got {proba.shape[1]} classes."
            )
        pos = np.maximum.reduceat(proba[:, pos_index], starts)
        out = np.empty((n_rows, 2))
        out[:, pos_index], out[:, 1 - pos_index] = pos, 1.0 - pos
        return out
    raise ValueError(f"Unknown aggregation {how!r}; use 'mean', 'majority' or 'any'.")


def _is_window_array(X):
    """A numeric 3-D array: one window per row, validated by check_windows only."""
    return isinstance(X, np.ndarray) and X.ndim == 3 and X.dtype.kind in "fiu"


class BaseWindowClassifier(ClassifierMixin, BaseEstimator):
    """Base class of the window protocol.

    Rows (gesture instances) hold stacks of windows. ``fit`` trains on every
    window, each inheriting its row's label; ``predict`` and ``predict_proba``
    answer per row, aggregating its windows as ``aggregate`` says;
    ``predict_windows`` and ``predict_proba_windows`` answer per window, row
    after row (:func:`sksiam.utils.window_rows` tells which row each window
    came from).

    Subclasses implement ``_fit_windows(windows, y, rows)`` with integer-encoded
    labels and ``_predict_proba_windows(windows)``, and must have an
    ``aggregate`` parameter. A subclass that reads side features (the
    ``side_features`` column of a DataFrame, see :mod:`sksiam.utils`) sets
    ``_supports_side = True`` and takes them as ``side=`` (an array
    ``(n_windows, n_side)`` or None) in both methods; the others refuse rows
    that carry side features, with an error naming the class.

    The positive (erroneous) class is the ``pos_label`` parameter (1 unless a
    subclass takes it); what needs it (``aggregate="any"``, a loss weight, a
    detector that trains against the normal class) finds its column with
    ``_positive_index``, which refuses, naming ``pos_label``, labels that do
    not contain it (string labels such as ``"error"`` / ``"normal"`` with the
    default ``pos_label=1``).

    Examples
    --------
    A detector that calls a window erroneous when its mean is positive:

    >>> import numpy as np
    >>> from sksiam.classification import BaseWindowClassifier
    >>> class MeanSign(BaseWindowClassifier):
    ...     def __init__(self, aggregate="mean"):
    ...         self.aggregate = aggregate
    ...     def _fit_windows(self, windows, y, rows):
    ...         return self
    ...     def _predict_proba_windows(self, windows):
    ...         p = (windows.mean(axis=(1, 2)) > 0).astype(float)
    ...         return np.column_stack([1 - p, p])
    >>> X = [np.full((2, 3, 4), -1.0), np.full((1, 3, 4), 1.0)]
    >>> clf = MeanSign().fit(X, [0, 1])
    >>> clf.predict(X), clf.predict_windows(X)
    (array([0, 1]), array([0, 0, 1]))
    """

    _parameter_constraints: dict = {
        "aggregate": [StrOptions({"mean", "majority", "any"})],
        # Read only by the subclasses that take a pos_label parameter.
        "pos_label": [str, Real, np.bool_],
    }

    #: Whether ``_fit_windows`` / ``_predict_proba_windows`` take ``side=``.
    _supports_side = False

    #: The erroneous class of subclasses without a ``pos_label`` parameter.
    pos_label = 1

    def _positive_index(self, purpose):
        """Column of ``pos_label`` in ``classes_``; `purpose` says what needs it."""
        classes = self.classes_.tolist()
        # Python equality: 1 finds True among booleans, a str never finds an int.
        hits = [i for i, c in enumerate(classes) if c == self.pos_label]
        if len(hits) != 1:
            raise ValueError(
                f"{type(self).__name__}: {purpose} needs the erroneous (positive) "
                f"class, but pos_label={self.pos_label!r} is not among the classes "
                f"{classes}; set pos_label to the erroneous one."
            )
        return hits[0]

    def _aggregate_pos_index(self):
        """The positive column ``aggregate="any"`` reads (1 when unused).

        Called in ``fit`` before training, so that ``"any"`` with more than
        two classes, or a `pos_label` not among them, fails at once.
        """
        if self.aggregate != "any":
            return 1
        if len(self.classes_) != 2:
            raise ValueError(
                f"{type(self).__name__}: aggregate='any' (a row is erroneous when "
                f"any of its windows is) needs two classes; y has "
                f"{len(self.classes_)}: {self.classes_.tolist()}. Use "
                "aggregate='mean' or 'majority'."
            )
        return self._positive_index("aggregate='any'")

    def _labels(self, proba):
        """Labels from probabilities (window or row): the most probable class."""
        return self.classes_[proba.argmax(axis=1)]

    def _side_kwargs(self, side):
        """``{"side": side}`` for a subclass that reads side features, else {}."""
        if side is None and not self._supports_side:
            return {}
        if not self._supports_side:
            raise ValueError(
                f"{type(self).__name__} does not read side features, but X carries "
                f"{side.shape[1]} per window (the 'side_features' column made by "
                "WindowContext, WindowStatistics, ...). Use a detector that reads "
                "them (WindowClassifier, CNNClassifier, LSTMClassifier, "
                "ResNetClassifier, InceptionTimeClassifier) or drop those steps."
            )
        return {"side": side}

    def _validate_windows(self, X, *, reset):
        if not (_holds_stacks(X) or _is_window_array(X)):
            # Plain feature matrices (what scikit-learn's tools pass): one window
            # per row; validate_data gives the usual errors and n_features_in_.
            # Window arrays skip it: check_windows checks their shape and values
            # for a fraction of the cost, which matters on the runtime path.
            X = validate_data(self, X, reset=reset, allow_nd=True, dtype=np.float32)
        elif reset and hasattr(self, "n_features_in_"):
            del self.n_features_in_
        if reset:
            windows, rows, n_rows = check_windows(X)
            self.n_channels_, self.window_length_ = windows.shape[1:]
            side = check_side_features(X, rows)
            self.n_side_features_ = 0 if side is None else side.shape[1]
        else:
            windows, rows, n_rows = check_windows(
                X, n_channels=self.n_channels_, window=self.window_length_
            )
            side = check_side_features(
                X, rows, n_side=getattr(self, "n_side_features_", 0)
            )
        return windows, rows, n_rows, side

    def _predict_side_proba(self, windows, side):
        """Window probabilities, side features passed where the class reads them."""
        return self._predict_proba_windows(windows, **self._side_kwargs(side))

    def _fit_prepare(self, X, y):
        """Validate and expand `X`, `y` to windows; set ``classes_``."""
        windows, rows, n_rows, side = self._validate_windows(X, reset=True)
        y = _check_row_labels(y, n_rows, type(self).__name__)
        self._label_encoder = LabelEncoder().fit(y)
        self.classes_ = self._label_encoder.classes_
        y_enc = self._label_encoder.transform(y)
        return windows, y_enc[rows], rows, side

    @restore_on_error
    def fit(self, X, y):
        """Fit on every window of `X`, each labelled with its row's label.

        Parameters
        ----------
        X : window-protocol input
            Rows of window stacks (DataFrame with a ``kinematics`` column,
            list of 3-D arrays, or a 2-D / 3-D numeric array).
        y : array-like of shape (n_rows,)
            One label per row.

        Returns
        -------
        self : object
            Fitted estimator.

        Notes
        -----
        A fit that raises leaves the estimator as it was: a fitted one keeps
        its classes, window shape and model (a refit with one class, new
        labels or, under ``warm_start``, other channels is refused without
        changing them), an unfitted one stays unfitted. (Under ``warm_start``
        a network that fails part way through its training keeps the weights
        that training gave it.)
        """
        self._validate_params()
        windows, y_windows, rows, side = self._fit_prepare(X, y)
        self._aggregate_pos_index()  # an unknown pos_label fails before training
        self._fit_windows(windows, y_windows, rows, **self._side_kwargs(side))
        return self

    @abstractmethod
    def _fit_windows(self, windows, y, rows):
        """Fit on windows with integer labels in ``range(len(classes_))``."""

    @abstractmethod
    def _predict_proba_windows(self, windows):
        """Return (n_windows, n_classes) probabilities."""

    def predict_proba_windows(self, X):
        """Class probabilities of every window.

        Parameters
        ----------
        X : window-protocol input
            Rows of window stacks.

        Returns
        -------
        proba : ndarray of shape (n_windows, n_classes)
            Window probabilities, row after row.
        """
        check_is_fitted(self)
        windows, _, _, side = self._validate_windows(X, reset=False)
        return self._predict_side_proba(windows, side)

    def predict_windows(self, X):
        """Class label of every window.

        Parameters
        ----------
        X : window-protocol input
            Rows of window stacks.

        Returns
        -------
        y_windows : ndarray of shape (n_windows,)
            Predicted label of every window, row after row.
        """
        return self._labels(self.predict_proba_windows(X))

    def predict_proba(self, X):
        """Class probabilities of every row, aggregated over its windows.

        Parameters
        ----------
        X : window-protocol input
            Rows of window stacks.

        Returns
        -------
        proba : ndarray of shape (n_rows, n_classes)
            Row probabilities (see ``aggregate``).
        """
        check_is_fitted(self)
        windows, rows, n_rows, side = self._validate_windows(X, reset=False)
        proba = self._predict_side_proba(windows, side)
        # Each window votes for its own label, by the classifier's rule (a
        # Siamese tie is normal, wherever the normal class sorts).
        votes = (
            np.searchsorted(self.classes_, self._labels(proba))
            if self.aggregate == "majority"
            else None
        )
        return aggregate_rows(
            proba,
            rows,
            n_rows,
            self.aggregate,
            pos_index=self._aggregate_pos_index(),
            votes=votes,
        )

    def predict(self, X):
        """Class label of every row.

        Parameters
        ----------
        X : window-protocol input
            Rows of window stacks.

        Returns
        -------
        y_pred : ndarray of shape (n_rows,)
            Predicted row labels.
        """
        return self._labels(self.predict_proba(X))

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        return tags
