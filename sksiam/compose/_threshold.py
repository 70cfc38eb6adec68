"""WindowThresholdClassifierCV: a decision threshold tuned on window scores."""

import numpy as np
from sklearn.metrics._scorer import _threshold_scores_to_class_labels
from sklearn.model_selection import TunedThresholdClassifierCV
from sklearn.utils import get_tags
from sklearn.utils._param_validation import HasMethods, StrOptions
from sklearn.utils._response import _get_response_values_binary
from sklearn.utils.validation import check_is_fitted

from ..metrics._scorers import (
    _ALIASES,
    _METRICS,
    _WindowCurveScorer,
    _WindowScorer,
    make_window_scorer,
)
from ..model_selection import LeaveOneSupertrialOut
from ..utils._fitting import restore_on_error
from ..utils._predict import predict_proba_windows as _predict_proba_windows
from ..utils._predict import predict_windows as _predict_windows

__all__ = ["WindowThresholdClassifierCV"]

# Metrics of window labels: those a threshold changes.
_LABEL_METRICS = {name for name, (_, resp, _) in _METRICS.items() if resp == "predict"}


class WindowThresholdClassifierCV(TunedThresholdClassifierCV):
    """Tune the decision threshold of a window-protocol model on window scores.

    scikit-learn's :class:`~sklearn.model_selection.TunedThresholdClassifierCV`
    tunes the threshold on the rows' (gesture instances') probabilities; this
    subclass tunes it as the detectors are scored: on every window, each
    labelled with its row's label. `cv` splits the training rows; on each
    split a clone of `estimator` is fitted on the inner training rows, its
    window probabilities on the inner validation rows are thresholded at
    every candidate threshold and scored with `scoring` over windows, and the
    threshold with the best mean score over the splits is kept. Only the rows
    given to ``fit`` are ever used, so inside an outer cross-validation the
    threshold never sees the outer test fold. With ``refit=True`` (the
    default) `estimator` is then fitted on all of them (``estimator_``).

    A window (and a row) is positive when its probability of the positive
    class is at least ``best_threshold_``, as in scikit-learn's threshold
    classifiers; the positive class is the `pos_label` of `scoring` (1, the
    erroneous class, by default).

    Parameters
    ----------
    estimator : estimator following the window protocol
        A window-protocol classifier, a Pipeline ending in one (raw rows then
        go through its transformers) or any model
        :func:`~sksiam.metrics.predict_proba_windows` resolves, with
        ``predict_proba``. Binary problems only.
    scoring : str or window scorer, default="f1"
        The window metric to maximise: a name of a metric of window labels
        (``"f1"``, ``"precision"``, ``"recall"``, ``"accuracy"``,
        ``"balanced_accuracy"``, ``"mcc"``) or a scorer made by
        :func:`~sksiam.metrics.make_window_scorer` with ``response="predict"``
        (e.g. with ``subset={"gesture": "G3"}`` to tune on one gesture's
        windows, or ``pos_label``). Probability metrics (ROC AUC, average
        precision) do not depend on the threshold and are refused.
    thresholds : int or array-like, default=100
        Number of thresholds spread between the lowest and highest window
        probability of each validation fold, or the thresholds themselves.
    cv : int, cross-validation generator, iterable, float or "prefit", default=None
        How the training rows are split. ``None`` means
        :class:`~sksiam.model_selection.LeaveOneSupertrialOut` (reads the
        ``supertrial`` column of `X`); other values as in
        :class:`~sklearn.model_selection.TunedThresholdClassifierCV`
        (``"prefit"``: `estimator` is fitted already and scored on the rows
        given to ``fit``, which should then not be its training rows).
    refit : bool, default=True
        Whether to fit `estimator` on all training rows after tuning; if
        False, ``estimator_`` is the model of the single split of `cv` (which
        must then have one split).
    n_jobs : int, default=None
        Splits fitted in parallel (``None`` means 1).
    random_state : int, RandomState instance or None, default=None
        Seed of the split when `cv` is a float.
    store_cv_results : bool, default=False
        Whether to store the thresholds and their mean scores in
        ``cv_results_``.

    Attributes
    ----------
    estimator_ : estimator
        The fitted `estimator`.
    best_threshold_ : float
        The tuned threshold on the positive class's probability.
    best_score_ : float
        Mean window score over the splits at ``best_threshold_``.
    classes_ : ndarray of shape (2,)
        Class labels.
    cv_results_ : dict
        ``{"thresholds": ..., "scores": ...}``, with ``store_cv_results``.

    See Also
    --------
    sklearn.model_selection.TunedThresholdClassifierCV : Tuning on row scores.

    sksiam.metrics.make_window_scorer : Window scorers to tune on.

    Notes
    -----
    The threshold is tuned on window probabilities and applied to rows
    through their probability, the window classifier's ``aggregate`` of its
    windows: with ``"mean"`` (the default) a row is positive when its
    windows' mean probability reaches it, with ``"any"`` when one of its
    windows does. With ``"majority"`` a row's probability is the share of its
    windows whose most probable class is the positive one, another scale, so
    the row labels can disagree with the majority of the thresholded window
    labels.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.compose import WindowThresholdClassifierCV
    >>> rng = np.random.RandomState(0)
    >>> y = np.arange(40) % 2
    >>> X = pd.DataFrame({
    ...     "kinematics": [rng.normal(size=(3, 2, 5)) + 2 * y[i] for i in range(40)],
    ...     "supertrial": np.arange(40) // 10 + 1,
    ... })
    >>> clf = WindowThresholdClassifierCV(WindowClassifier(), thresholds=20)
    >>> clf = clf.fit(X, y)
    >>> round(float(clf.best_threshold_), 2), float(clf.best_score_)
    (0.32, 1.0)
    >>> clf.predict(X[:4]).tolist(), clf.predict_windows(X[:2]).tolist()
    ([0, 1, 0, 1], [0, 0, 0, 1, 1, 1])
    """

    _parameter_constraints: dict = {
        **{
            key: value
            for key, value in TunedThresholdClassifierCV._parameter_constraints.items()
            if key not in ("response_method", "scoring", "estimator")
        },
        "estimator": [HasMethods(["fit", "predict_proba"])],
        "scoring": [StrOptions(_LABEL_METRICS | set(_ALIASES)), _WindowScorer],
    }

    def __init__(
        self,
        estimator,
        *,
        scoring="f1",
        thresholds=100,
        cv=None,
        refit=True,
        n_jobs=None,
        random_state=None,
        store_cv_results=False,
    ):
        self.estimator = estimator
        self.scoring = scoring
        self.thresholds = thresholds
        self.cv = cv
        self.refit = refit
        self.n_jobs = n_jobs
        self.random_state = random_state
        self.store_cv_results = store_cv_results

    def _get_response_method(self):
        # Windows have probabilities only: no decision_function to tune on.
        return "predict_proba"

    def _get_curve_scorer(self):
        scorer = self.scoring
        if isinstance(scorer, str):
            scorer = make_window_scorer(scorer)
        if scorer.response != "predict":
            raise ValueError(
                f"scoring={scorer!r} scores probabilities, which a threshold does "
                "not change; tune on a metric of window labels such as 'f1'."
            )
        return _WindowCurveScorer(scorer, self.thresholds)

    @restore_on_error
    def _fit(self, X, y, **params):
        cv = self.cv
        try:
            # TunedThresholdClassifierCV._fit reads self.cv (and routes metadata
            # to it), where None means 5-fold; here it means one fold per
            # supertrial.
            if cv is None:
                self.cv = LeaveOneSupertrialOut()
            super()._fit(X, y, **params)
        finally:
            self.cv = cv
        if not np.isfinite(self.best_score_):
            # scikit-learn averages the folds' curves with np.mean: one fold
            # without a score makes every threshold's NaN, and argmax then
            # picks the lowest threshold.
            raise ValueError(
                "WindowThresholdClassifierCV: the scorer gave no score (NaN) on "
                "some inner fold of cv, so no threshold can be chosen; a scorer "
                "with a subset (make_window_scorer(..., subset=...)) scores NaN "
                "on a fold without rows of its subset: use folds that all hold "
                "it, or a scorer without subset."
            )
        # The curve scorer follows from the parameters: not kept, so that the
        # fitted state is plain data (sksiam.io.save stores it).
        del self._curve_scorer
        return self

    def predict(self, X):
        """Label of every row: positive when its probability of the positive
        class is at least ``best_threshold_``.

        Parameters
        ----------
        X : DataFrame or other window-protocol input
            Rows as `estimator` expects them.

        Returns
        -------
        y_pred : ndarray of shape (n_rows,)
            Row labels.
        """
        check_is_fitted(self, "estimator_")
        pos_label = self._get_curve_scorer()._get_pos_label()
        y_score, _ = _get_response_values_binary(
            self.estimator_, X, "predict_proba", pos_label=pos_label
        )
        return _threshold_scores_to_class_labels(
            y_score, self.best_threshold_, self.classes_, pos_label
        )

    def predict_proba_windows(self, X):
        """Class probabilities of every window, from ``estimator_``.

        Parameters
        ----------
        X : DataFrame or other window-protocol input
            Rows as `estimator` expects them.

        Returns
        -------
        proba : ndarray of shape (n_windows, 2)
            Window probabilities, row after row.
        """
        check_is_fitted(self, "estimator_")
        return _predict_proba_windows(self.estimator_, X)[0]

    def predict_windows(self, X):
        """Label of every window: positive when its probability of the
        positive class is at least ``best_threshold_``.

        Parameters
        ----------
        X : DataFrame or other window-protocol input
            Rows as `estimator` expects them.

        Returns
        -------
        y_windows : ndarray of shape (n_windows,)
            Window labels, row after row.
        """
        check_is_fitted(self, "estimator_")
        return _predict_windows(self, X)[0]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        inner = get_tags(self.estimator).input_tags
        tags.input_tags.three_d_array = inner.three_d_array
        tags.input_tags.two_d_array = inner.two_d_array
        tags.input_tags.allow_nan = inner.allow_nan
        return tags
