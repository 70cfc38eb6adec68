"""Window predictions from any fitted estimator, pipeline or search."""

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.calibration import CalibratedClassifierCV, _CalibratedClassifier
from sklearn.frozen import FrozenEstimator
from sklearn.metrics._scorer import _threshold_scores_to_class_labels
from sklearn.model_selection import TunedThresholdClassifierCV
from sklearn.model_selection._classification_threshold import (
    BaseThresholdClassifier,
)
from sklearn.pipeline import Pipeline
from sklearn.utils.validation import check_is_fitted

from ._windows import window_rows

__all__ = ["predict_proba_windows", "predict_windows"]


class _ProbaPassthrough(ClassifierMixin, BaseEstimator):
    """A "classifier" whose ``predict_proba`` returns its input, so that
    scikit-learn's calibration code can be applied to window probabilities."""

    def __init__(self, classes):
        self.classes = classes
        self.classes_ = classes

    def predict_proba(self, proba):
        return proba


def _positive_column(classes, pos_label, owner):
    """Column of `pos_label` in `classes` (``classes[-1]`` when None), as
    scikit-learn's ``_get_response_values`` picks it."""
    classes = np.asarray(classes)
    if pos_label is None:
        return len(classes) - 1
    col = np.flatnonzero(classes == pos_label)
    if len(col) != 1:
        raise ValueError(
            f"pos_label={pos_label!r} of {type(owner).__name__} is not among its "
            f"classes {classes.tolist()}."
        )
    return col[0]


def _refuse_decision_function(meta, why):
    raise TypeError(
        f"Cannot get window predictions from {type(meta).__name__}: it decides "
        f"on decision_function values ({why}), and the window protocol gives "
        "window probabilities only."
    )


class _ThresholdWindows:
    """Window answers of a fitted FixedThresholdClassifier or
    TunedThresholdClassifierCV: the probabilities of its estimator, and labels
    by ``positive probability >= threshold`` as it decides for rows."""

    def __init__(self, inner, threshold, pos_label):
        self.inner = inner
        self.threshold = threshold
        self.pos_label = pos_label
        self.classes_ = inner.classes_

    def predict_proba_windows(self, Xt):
        return np.asarray(self.inner.predict_proba_windows(Xt))

    def predict_windows(self, Xt):
        proba = self.predict_proba_windows(Xt)
        col = _positive_column(self.classes_, self.pos_label, self)
        return _threshold_scores_to_class_labels(
            proba[:, col], self.threshold, np.asarray(self.classes_), self.pos_label
        )


class _CalibratedWindows:
    """Window answers of a fitted CalibratedClassifierCV, bound to one `X`.

    Each calibrated member maps its estimator's window probabilities through
    its calibrators (scikit-learn's own ``_CalibratedClassifier``); the window
    probabilities are their mean and the window labels their argmax, as the
    calibrated classifier does for rows. Each member transforms `X` through
    its own pipeline, so the methods answer for the `X` given at construction;
    they take its windows ``Xt`` (those of the first member) for the window
    protocol's signature.
    """

    def __init__(self, calibrated, X):
        self.classes_ = calibrated.classes_
        self.members = []
        for member in calibrated.calibrated_classifiers_:
            # Calibrators were fitted on decision_function when there is one.
            if hasattr(member.estimator, "decision_function"):
                _refuse_decision_function(
                    calibrated, "its estimator has a decision_function"
                )
            inner, Xt = _resolve_window_estimator(member.estimator, X)
            self.members.append((member, inner, Xt))
        self.Xt = self.members[0][2]
        rows = window_rows(self.Xt)
        for _, _, Xt in self.members[1:]:
            if not np.array_equal(window_rows(Xt), rows):
                raise ValueError(
                    "The calibrated members of CalibratedClassifierCV cut the rows "
                    "of X into different windows; their window probabilities "
                    "cannot be averaged."
                )

    def predict_proba_windows(self, Xt=None):
        mean = 0.0
        for member, inner, member_Xt in self.members:
            proba = np.asarray(inner.predict_proba_windows(member_Xt))
            view = _CalibratedClassifier(
                _ProbaPassthrough(np.asarray(inner.classes_)),
                member.calibrators,
                classes=member.classes,
                method=member.method,
            )
            mean = mean + view.predict_proba(proba)
        return mean / len(self.members)

    def predict_windows(self, Xt=None):
        return np.asarray(self.classes_)[self.predict_proba_windows(Xt).argmax(axis=1)]


def _resolve_window_estimator(estimator, X):
    """Return the window-protocol estimator inside `estimator` and `X` as it sees it.

    A window-protocol estimator (one with ``predict_windows``) is returned as
    is; a Pipeline transforms `X` through all its steps but the last and
    recurses into the last; a fitted search (anything with ``best_estimator_``)
    recurses into its best estimator, a
    :class:`~sklearn.frozen.FrozenEstimator` into its estimator. A fitted
    :class:`~sklearn.calibration.CalibratedClassifierCV`,
    :class:`~sklearn.model_selection.FixedThresholdClassifier` or
    :class:`~sklearn.model_selection.TunedThresholdClassifierCV` (and so
    :class:`~sksiam.compose.WindowThresholdClassifierCV`) is answered by a view
    that decides per window as the meta-estimator decides per row.
    """
    est = estimator
    while True:
        if isinstance(est, FrozenEstimator):
            est = est.estimator
            continue
        if isinstance(est, BaseThresholdClassifier):
            return _threshold_view(est, X)
        if isinstance(est, CalibratedClassifierCV):
            check_is_fitted(est, "calibrated_classifiers_")
            view = _CalibratedWindows(est, X)
            return view, view.Xt
        if hasattr(est, "_window_view"):
            # A meta-estimator whose members cut their own windows from X
            # (sksiam.compose's window ensembles) says which windows it answers.
            return est._window_view(X)
        if hasattr(est, "predict_windows") and hasattr(est, "predict_proba_windows"):
            return est, X
        if isinstance(est, Pipeline):
            for _, step in est.steps[:-1]:
                if step is None or (isinstance(step, str) and step == "passthrough"):
                    continue
                X = step.transform(X)
            est = est.steps[-1][1]
            continue
        if hasattr(est, "best_estimator_"):
            est = est.best_estimator_
            continue
        raise TypeError(
            f"Cannot get window predictions from {type(est).__name__}: it has no "
            "predict_windows / predict_proba_windows (the window protocol of "
            "sksiam.classification.BaseWindowClassifier), is not a Pipeline "
            "whose last step has them, nor a FrozenEstimator, "
            "CalibratedClassifierCV or threshold classifier around one, and has "
            "no best_estimator_ (a search fitted with refit=True)."
        )


def _threshold_view(est, X):
    """Window view of a fitted FixedThresholdClassifier / TunedThresholdClassifierCV."""
    methods = est._get_response_method()
    if methods == "decision_function":
        _refuse_decision_function(est, "response_method='decision_function'")
    if isinstance(est, TunedThresholdClassifierCV):
        check_is_fitted(est, "estimator_")
        inner_est = est.estimator_
        threshold = est.best_threshold_
        # sklearn keeps its curve scorer; WindowThresholdClassifierCV rebuilds it.
        scorer = getattr(est, "_curve_scorer", None) or est._get_curve_scorer()
        pos_label = scorer._get_pos_label()
    else:
        inner_est = getattr(est, "estimator_", est.estimator)
        check_is_fitted(inner_est)
        threshold = 0.5 if est.threshold == "auto" else est.threshold
        pos_label = est.pos_label
    if not hasattr(inner_est, "predict_proba"):
        _refuse_decision_function(est, "its estimator has no predict_proba")
    inner, Xt = _resolve_window_estimator(inner_est, X)
    return _ThresholdWindows(inner, threshold, pos_label), Xt


def predict_windows(estimator, X):
    """Predicted label of every window, from any fitted window-protocol model.

    Works with an estimator that follows the window protocol, a
    :class:`~sklearn.pipeline.Pipeline` whose last step does (`X` is
    transformed through all other steps first, so `X` may hold raw
    sequences), a fitted search such as
    :class:`~sklearn.model_selection.GridSearchCV` (through its
    ``best_estimator_``), a :class:`~sklearn.frozen.FrozenEstimator`, and
    scikit-learn's meta-estimators that decide from probabilities, answered
    per window as they decide per row: a
    :class:`~sklearn.calibration.CalibratedClassifierCV` (mean over its
    calibrated members of the calibrated window probabilities) and the
    threshold classifiers :class:`~sklearn.model_selection.FixedThresholdClassifier`
    and :class:`~sklearn.model_selection.TunedThresholdClassifierCV` (a window
    is positive when its probability is at least the threshold); nested in
    any order.

    Parameters
    ----------
    estimator : fitted estimator, Pipeline or search
        The model.
    X : DataFrame or other window-protocol input
        Rows as the model's first step expects them.

    Returns
    -------
    y_pred_windows : ndarray of shape (n_windows,)
        Predicted label of every window, row after row.
    rows : ndarray of shape (n_windows,)
        Row position (in `X`) of every window.

    See Also
    --------
    predict_proba_windows : The window probabilities.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.pipeline import make_pipeline
    >>> from sklearn.preprocessing import FunctionTransformer
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.metrics import predict_windows
    >>> rng = np.random.RandomState(0)
    >>> X = [rng.normal(size=(i % 3 + 1, 2, 5)) + i % 2 for i in range(20)]
    >>> y = np.arange(20) % 2
    >>> pipe = make_pipeline(FunctionTransformer(), WindowClassifier()).fit(X, y)
    >>> y_pred, rows = predict_windows(pipe, X[:3])
    >>> y_pred.tolist(), rows.tolist()
    ([0, 1, 1, 0, 0, 0], [0, 1, 1, 2, 2, 2])
    """
    est, Xt = _resolve_window_estimator(estimator, X)
    return np.asarray(est.predict_windows(Xt)), window_rows(Xt)


def predict_proba_windows(estimator, X):
    """Class probabilities of every window, from any fitted window-protocol model.

    See :func:`predict_windows` for the kinds of model accepted. The columns
    follow ``estimator.classes_``.

    Parameters
    ----------
    estimator : fitted estimator, Pipeline or search
        The model.
    X : DataFrame or other window-protocol input
        Rows as the model's first step expects them.

    Returns
    -------
    proba_windows : ndarray of shape (n_windows, n_classes)
        Probabilities of every window, row after row.
    rows : ndarray of shape (n_windows,)
        Row position (in `X`) of every window.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.metrics import predict_proba_windows
    >>> rng = np.random.RandomState(0)
    >>> X = [rng.normal(size=(2, 2, 5)) + i % 2 for i in range(20)]
    >>> clf = WindowClassifier().fit(X, np.arange(20) % 2)
    >>> proba, rows = predict_proba_windows(clf, X[:2])
    >>> proba.shape, rows.tolist()
    ((4, 2), [0, 0, 1, 1])
    """
    est, Xt = _resolve_window_estimator(estimator, X)
    return np.asarray(est.predict_proba_windows(Xt)), window_rows(Xt)
