"""Window-level scorers for ``cross_val_score``, ``cross_validate`` and searches.

A scorer is called as ``scorer(estimator, X, y)`` with a fitted model, the
test rows and their labels. The window scorers here get the window
predictions of the model through :func:`~sksiam.metrics.predict_windows`
(so the model may be a window-protocol estimator, a Pipeline ending in one,
or a fitted search), give every window its row's label and compute the
metric over windows.

The window scorers are scikit-learn scorers (subclasses of its private
``_BaseScorer``, with ``_score_func``, ``_sign``, ``_kwargs`` and
``_response_method`` set), so the tools that read those work with them. One
of them, :class:`~sklearn.model_selection.TunedThresholdClassifierCV`, builds
its own curve scorer from ``_score_func``: with ``scoring=window_f1_scorer``
it tunes the threshold on the row-level (instance) probabilities, scoring F1
over rows, not windows. To tune on windows, use
:class:`~sksiam.compose.WindowThresholdClassifierCV`.

Instance-level (one prediction per row) scoring needs nothing from sksiam:
use scikit-learn's own scorer names, ``"f1"``, ``"roc_auc"``,
``"average_precision"``, ``"balanced_accuracy"``, ``"matthews_corrcoef"``,
which call the model's ``predict`` / ``predict_proba`` (rows aggregated
from their windows as the final estimator's ``aggregate`` says). Both kinds
mix in one ``scoring`` dict: ``{"f1": "f1", **window_scoring()}``.
"""

import warnings
from inspect import signature
from numbers import Integral

import numpy as np
import pandas as pd
from sklearn.metrics import (
    accuracy_score,
    average_precision_score,
    balanced_accuracy_score,
    f1_score,
    matthews_corrcoef,
    precision_score,
    recall_score,
    roc_auc_score,
)
from sklearn.metrics._scorer import _BaseScorer, _threshold_scores_to_class_labels
from sklearn.utils.validation import _num_samples

from ..utils import window_rows
from ..utils._predict import _resolve_window_estimator
from ._window import _binarize, _window_sample_weight

__all__ = [
    "make_window_multi_scorer",
    "make_window_scorer",
    "window_average_precision_scorer",
    "window_balanced_accuracy_scorer",
    "window_f1_scorer",
    "window_mcc_scorer",
    "window_precision_scorer",
    "window_recall_scorer",
    "window_roc_auc_scorer",
    "window_scoring",
]

# name -> (metric function, response it needs, how it uses pos_label):
# "kwarg" passes pos_label on, "binarize" turns y_true into y_true == pos_label,
# None ignores it (the metric is symmetric in the classes).
_METRICS = {
    "f1": (f1_score, "predict", "kwarg"),
    "precision": (precision_score, "predict", "kwarg"),
    "recall": (recall_score, "predict", "kwarg"),
    "accuracy": (accuracy_score, "predict", None),
    "balanced_accuracy": (balanced_accuracy_score, "predict", None),
    "mcc": (matthews_corrcoef, "predict", None),
    "roc_auc": (roc_auc_score, "proba", "binarize"),
    "average_precision": (average_precision_score, "proba", "binarize"),
}
_ALIASES = {"matthews_corrcoef": "mcc"}

DEFAULT_WINDOW_METRICS = (
    "f1",
    "precision",
    "recall",
    "roc_auc",
    "average_precision",
    "balanced_accuracy",
    "mcc",
)


class _WindowPredictions:
    """Window predictions of one model on one `X`, each computed at most once."""

    def __init__(self, estimator, X):
        self.estimator, self.Xt = _resolve_window_estimator(estimator, X)
        self.rows = window_rows(self.Xt)
        self.n_rows = _num_samples(self.Xt)
        self._labels = self._proba = None

    @property
    def labels(self):
        if self._labels is None:
            self._labels = np.asarray(self.estimator.predict_windows(self.Xt))
        return self._labels

    def positive_score(self, pos_label):
        if self._proba is None:
            self._proba = np.asarray(self.estimator.predict_proba_windows(self.Xt))
        classes = np.asarray(self.estimator.classes_)
        col = np.flatnonzero(classes == pos_label)
        if len(col) != 1:
            raise ValueError(
                f"pos_label={pos_label!r} is not among the classes "
                f"{classes.tolist()} that {type(self.estimator).__name__} learned; "
                "its probability cannot be scored."
            )
        return self._proba[:, col[0]]


def _name(metric):
    """A callable metric's name (a ``functools.partial`` has none of its own)."""
    return getattr(metric, "__name__", None) or repr(metric)


def _takes_pos_label(metric):
    try:
        return "pos_label" in signature(metric).parameters
    except (TypeError, ValueError):  # a builtin without a signature
        return False


class _WindowScorer(_BaseScorer):
    """Scorer computing a metric over windows; see :func:`make_window_scorer`.

    As a scikit-learn scorer, ``_score_func`` is the metric function,
    ``_kwargs`` its keyword arguments (with ``pos_label`` for the metrics that
    take it) and ``_response_method`` ``"predict"`` or ``"predict_proba"``:
    what scikit-learn's tools that rebuild a scorer from these (such as
    ``TunedThresholdClassifierCV``) use on rows.
    """

    def __init__(self, metric, *, response, pos_label, subset, sign, kwargs):
        self.metric = metric
        self.response = response
        self.pos_label = pos_label
        self.subset = subset
        self.sign = sign
        self.kwargs = kwargs
        if callable(metric):
            func, sk_kwargs = metric, dict(kwargs)
            if (
                response == "predict"
                and "pos_label" not in sk_kwargs
                and _takes_pos_label(metric)
            ):
                sk_kwargs["pos_label"] = pos_label
        else:
            func, _, pos_mode = _METRICS[metric]
            sk_kwargs = dict(kwargs)
            if "pos_label" in signature(func).parameters and pos_mode is not None:
                sk_kwargs["pos_label"] = pos_label
        super().__init__(
            score_func=func,
            sign=sign,
            kwargs=sk_kwargs,
            response_method="predict" if response == "predict" else "predict_proba",
        )

    def __repr__(self):
        name = self.metric if isinstance(self.metric, str) else _name(self.metric)
        args = [repr(name), f"response={self.response!r}"]
        args.append(f"pos_label={self.pos_label!r}")
        if self.subset:
            args.append(f"subset={self.subset!r}")
        if self.sign < 0:
            args.append("greater_is_better=False")
        args += [f"{k}={v!r}" for k, v in self.kwargs.items()]
        return f"make_window_scorer({', '.join(args)})"

    def __call__(self, estimator, X, y_true, **kwargs):
        """Score `estimator` on the windows of `X`, labelled by `y_true` per row.

        Parameters
        ----------
        estimator : fitted window-protocol estimator, Pipeline or meta-estimator
            The model (see :func:`~sksiam.metrics.predict_windows`).
        X : DataFrame or other window-protocol input
            The rows to score on.
        y_true : array-like of shape (n_rows,)
            True label of every row.
        **kwargs : dict
            ``sample_weight`` (one per row, given to each of its windows;
            finite, non-negative and not all zero) and other metric
            arguments, routed as scikit-learn's scorers route them.

        Returns
        -------
        score : float
            The metric over the windows (``nan`` when `subset` selects no
            row of `X`).
        """
        return super().__call__(estimator, X, y_true, **kwargs)

    def _score(self, method_caller, estimator, X, y_true, **kwargs):
        return self._score_windows(
            _WindowPredictions(estimator, X), X, y_true, **kwargs
        )

    def _row_mask(self, X, n_rows):
        if not self.subset:
            return None
        if not isinstance(X, pd.DataFrame):
            raise ValueError(
                f"{self!r} scores a subset of rows, which needs X as a DataFrame "
                f"with the columns {sorted(self.subset)}; got {type(X).__name__}."
            )
        missing = [c for c in self.subset if c not in X.columns]
        if missing:
            raise ValueError(
                f"{self!r} needs the columns {missing} in X to select its rows; "
                f"X has columns {list(X.columns)[:10]}."
            )
        mask = np.ones(n_rows, dtype=bool)
        for col, value in self.subset.items():
            mask &= X[col].to_numpy() == value
        return mask

    def _window_targets(self, preds, X, y, kwargs):
        """True window labels, the window mask of `subset` and per-window kwargs."""
        if y is None:
            raise ValueError(f"{self!r} needs the true labels y of the rows of X.")
        y = np.asarray(y)
        if y.ndim == 2 and y.shape[1] == 1:
            y = y[:, 0]  # a column vector, as scikit-learn's scorers accept it
        if y.ndim != 1 or len(y) != preds.n_rows:
            raise ValueError(
                f"{self!r}: y must hold one label per row of X ({preds.n_rows} "
                f"rows); got shape {y.shape}."
            )
        kwargs = dict(kwargs)
        if kwargs.get("sample_weight") is not None:
            kwargs["sample_weight"] = _window_sample_weight(
                kwargs["sample_weight"],
                preds.rows,
                preds.n_rows,
                rows_of="X",
                owner=repr(self),
            )
        mask = self._row_mask(X, preds.n_rows)
        window_mask = None if mask is None else mask[preds.rows]
        return y[preds.rows], window_mask, kwargs

    def _score_windows(self, preds, X, y, y_windows=None, **kwargs):
        """The metric over windows; `y_windows` replaces the model's answers."""
        y_true, window_mask, kwargs = self._window_targets(preds, X, y, kwargs)
        if y_windows is None:
            if self.response == "predict":
                y_windows = preds.labels
            else:
                y_windows = preds.positive_score(self.pos_label)
        if window_mask is not None:
            if not window_mask.any():
                return np.nan
            y_true, y_windows = y_true[window_mask], y_windows[window_mask]
            if kwargs.get("sample_weight") is not None:
                kwargs["sample_weight"] = kwargs["sample_weight"][window_mask]
        return self.sign * float(self._metric(y_true, y_windows, **kwargs))

    def _check_pos_label(self, y_true, kwargs):
        """Binary labels of `y_true` must hold pos_label, where the metric reads it."""
        if kwargs.get("average", "binary") != "binary":
            return  # a multi-class average ignores pos_label
        labels = np.unique(y_true).tolist()
        if len(labels) == 2 and not any(c == self.pos_label for c in labels):
            raise ValueError(
                f"{self!r}: pos_label={self.pos_label!r} is not among the labels "
                f"{labels} of y; pass the erroneous class as pos_label (to "
                "make_window_scorer or window_scoring)."
            )

    def _metric(self, y_true, y_windows, **kwargs):
        kwargs = {**self.kwargs, **kwargs}
        if callable(self.metric):
            if self.response != "predict":
                # The scores are the probability of pos_label: the metric
                # must see pos_label as the positive class, 1 against 0.
                y_true = _binarize(y_true, self.pos_label, _name(self.metric))
            elif "pos_label" not in kwargs and _takes_pos_label(self.metric):
                kwargs["pos_label"] = self.pos_label
            return self.metric(y_true, y_windows, **kwargs)
        func, _, pos_mode = _METRICS[self.metric]
        if pos_mode is not None:
            self._check_pos_label(y_true, kwargs)
        if pos_mode == "kwarg":
            return func(y_true, y_windows, pos_label=self.pos_label, **kwargs)
        if pos_mode == "binarize":
            y_true = _binarize(y_true, self.pos_label, self.metric)
            if self.response == "predict":
                # Hard labels as 0/1 scores, whatever the labels are.
                y_windows = (y_windows == self.pos_label).astype(int)
        return func(y_true, y_windows, **kwargs)


class _WindowCurveScorer(_BaseScorer):
    """Score a window scorer at every decision threshold, over windows.

    The curve scorer of :class:`~sksiam.compose.WindowThresholdClassifierCV`:
    called as ``curve_scorer(estimator, X, y)`` it gets the window
    probabilities of `estimator` once, labels every window positive when its
    probability of ``pos_label`` is at least the threshold (as scikit-learn's
    threshold classifiers do), and returns ``(scores, thresholds)``.
    """

    def __init__(self, scorer, thresholds):
        super().__init__(
            score_func=scorer._score_func,
            sign=scorer._sign,
            kwargs=scorer._kwargs,
            response_method="predict_proba",
        )
        self._scorer = scorer
        self._thresholds = thresholds
        # The window scorer's metadata request (set_score_request), as
        # scikit-learn's _CurveScorer.from_scorer transfers it.
        self._metadata_request = scorer.get_metadata_routing()

    def __repr__(self):
        return f"_WindowCurveScorer({self._scorer!r}, thresholds={self._thresholds!r})"

    def _get_pos_label(self):
        return self._scorer.pos_label

    def _score(self, method_caller, estimator, X, y_true, **kwargs):
        preds = _WindowPredictions(estimator, X)
        pos_label = self._get_pos_label()
        y_score = preds.positive_score(pos_label)
        if isinstance(self._thresholds, Integral):
            thresholds = np.linspace(y_score.min(), y_score.max(), self._thresholds)
        else:
            thresholds = np.asarray(self._thresholds)
        classes = np.asarray(preds.estimator.classes_)
        scores = [
            self._scorer._score_windows(
                preds,
                X,
                y_true,
                y_windows=_threshold_scores_to_class_labels(
                    y_score, th, classes, pos_label
                ),
                **kwargs,
            )
            for th in thresholds
        ]
        return np.array(scores), thresholds


def make_window_scorer(
    metric,
    *,
    response=None,
    pos_label=1,
    subset=None,
    greater_is_better=True,
    **kwargs,
):
    """Make a scorer that computes `metric` over windows.

    The scorer, called as ``scorer(estimator, X, y)``, gets the window
    predictions of `estimator` on `X` (see
    :func:`~sksiam.metrics.predict_windows`), gives every window the label of
    its row in `y`, and returns the metric over windows. Use it as
    ``scoring=`` in :func:`~sklearn.model_selection.cross_val_score`,
    :func:`~sklearn.model_selection.cross_validate` or
    :class:`~sklearn.model_selection.GridSearchCV`.

    Parameters
    ----------
    metric : str or callable
        One of ``"f1"``, ``"precision"``, ``"recall"``, ``"accuracy"``,
        ``"balanced_accuracy"``, ``"mcc"`` (alias ``"matthews_corrcoef"``),
        ``"roc_auc"``, ``"average_precision"``; or a callable
        ``metric(y_true_windows, y_windows, **kwargs)``.
    response : {"predict", "proba"}, default=None
        What the metric is computed from: the window labels
        (``predict_windows``) or the probability of `pos_label`
        (``predict_proba_windows``). ``None`` takes ``"proba"`` for
        ``"roc_auc"`` and ``"average_precision"``, ``"predict"`` otherwise.
    pos_label : int or str, default=1
        The positive class (1, erroneous, in JIGSAWS). Passed to F1,
        precision and recall (and to a callable `metric` that takes it, for
        ``"predict"``); the probability column scored for ``"proba"``, where
        a callable `metric` gets the true labels as 1 (`pos_label`) and 0.
    subset : dict, default=None
        Score only the rows whose columns equal these values, e.g.
        ``{"gesture": "G3"}`` (per-gesture F1, as in Table I of the paper);
        `X` must then be a DataFrame with those columns. A fold with no such
        row scores ``nan`` (use :func:`numpy.nanmean` over folds).
    greater_is_better : bool, default=True
        Whether a higher value of a callable `metric` is better; if not, the
        scorer returns its negation, as scikit-learn's scorers do.
    **kwargs
        Passed to the metric, e.g. ``zero_division=0.0`` for F1.

    Returns
    -------
    scorer : callable
        ``scorer(estimator, X, y) -> float``.

    See Also
    --------
    window_scoring : A dict of window scorers for ``cross_validate``.
    make_window_multi_scorer : Several window metrics from one prediction.
    sksiam.compose.WindowThresholdClassifierCV : Tune a threshold on windows.

    Notes
    -----
    The scorer is a scikit-learn scorer (``_score_func``, ``_kwargs``,
    ``_response_method`` set). scikit-learn's
    :class:`~sklearn.model_selection.TunedThresholdClassifierCV` rebuilds its
    own curve scorer from these, so with ``scoring=window_f1_scorer`` it tunes
    the threshold on F1 over the rows' (instances') probabilities, not over
    windows; :class:`~sksiam.compose.WindowThresholdClassifierCV` tunes it over
    windows. The window predictions see through FrozenEstimator,
    CalibratedClassifierCV and the threshold classifiers (see
    :func:`~sksiam.metrics.predict_windows`).

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.metrics import make_window_scorer
    >>> rng = np.random.RandomState(0)
    >>> stacks = [rng.normal(size=(3, 2, 5)) + 3 * (i % 2) for i in range(20)]
    >>> X = pd.DataFrame({"kinematics": stacks, "gesture": ["G1", "G2"] * 10})
    >>> y = np.arange(20) % 2
    >>> clf = WindowClassifier().fit(X, y)
    >>> make_window_scorer("roc_auc")(clf, X, y)
    1.0
    >>> make_window_scorer("f1", subset={"gesture": "G2"})(clf, X, y)
    1.0
    """
    if isinstance(metric, str):
        name = _ALIASES.get(metric, metric)
        if name not in _METRICS:
            raise ValueError(
                f"Unknown window metric {metric!r}; use one of "
                f"{sorted(_METRICS) + sorted(_ALIASES)} or a callable."
            )
        metric = name
        default_response = _METRICS[name][1]
    elif callable(metric):
        default_response = "predict"
    else:
        raise TypeError(
            f"metric must be a metric name or a callable; got {type(metric).__name__}."
        )
    if response is None:
        response = default_response
    if response not in ("predict", "proba"):
        raise ValueError(f"response must be 'predict' or 'proba'; got {response!r}.")
    if not isinstance(greater_is_better, bool | np.bool_):
        from sklearn.utils._param_validation import InvalidParameterError

        raise InvalidParameterError(
            f"The 'greater_is_better' parameter of make_window_scorer must be an "
            f"instance of bool; got {greater_is_better!r}."
        )
    if subset is not None and not isinstance(subset, dict):
        raise TypeError(
            "subset must be a dict {column: value}, e.g. {'gesture': 'G1'}; got "
            f"{type(subset).__name__}."
        )
    return _WindowScorer(
        metric,
        response=response,
        pos_label=pos_label,
        subset=dict(subset) if subset else None,
        sign=1 if greater_is_better else -1,
        kwargs=kwargs,
    )


def window_scoring(metrics=None, *, gestures=None, pos_label=1, prefix="window_"):
    """A dict of window scorers for ``cross_validate(scoring=...)``.

    Parameters
    ----------
    metrics : list of str, default=None
        Metric names (see :func:`make_window_scorer`). ``None`` means F1,
        precision, recall, ROC AUC, average precision, balanced accuracy and
        Matthews correlation.
    gestures : list of str, default=None
        Also score each metric on the rows of each of these gestures (the
        ``gesture`` column of `X`), under the key ``"{prefix}{metric}_{gesture}"``.
    pos_label : int or str, default=1
        The positive class.
    prefix : str, default="window\\_"
        Prefix of every key.

    Returns
    -------
    scoring : dict
        ``{"window_f1": scorer, "window_precision": scorer, ...}``. Each scorer
        predicts on its own; when prediction is costly, combine them with
        :func:`make_window_multi_scorer`. Instance-level scorers mix in:
        ``{"f1": "f1", "roc_auc": "roc_auc", **window_scoring()}``.

    Examples
    --------
    >>> from sksiam.metrics import window_scoring
    >>> sorted(window_scoring(["f1", "mcc"], gestures=["G1"]))
    ['window_f1', 'window_f1_G1', 'window_mcc', 'window_mcc_G1']
    """
    metrics = DEFAULT_WINDOW_METRICS if metrics is None else metrics
    if isinstance(metrics, str):
        metrics = [metrics]
    if isinstance(gestures, str):
        gestures = [gestures]  # one gesture, not its characters
    scoring = {}
    for metric in metrics:
        scoring[f"{prefix}{metric}"] = make_window_scorer(metric, pos_label=pos_label)
    for gesture in gestures if gestures is not None else ():
        for metric in metrics:
            scoring[f"{prefix}{metric}_{gesture}"] = make_window_scorer(
                metric, pos_label=pos_label, subset={"gesture": gesture}
            )
    return scoring


class _MultiWindowScorer:
    """Several window scorers sharing one prediction; see make_window_multi_scorer."""

    def __init__(self, scorers, error_score):
        self.scorers = scorers
        self.error_score = error_score

    def __repr__(self):
        return f"make_window_multi_scorer({self.scorers!r})"

    def get_metadata_routing(self):
        """The routing of every scorer's ``score`` (their ``set_score_request``).

        Returns
        -------
        routing : MetadataRouter
        """
        from sklearn.utils._metadata_requests import MetadataRouter, MethodMapping

        return MetadataRouter(owner=self).add(
            **self.scorers,
            method_mapping=MethodMapping().add(caller="score", callee="score"),
        )

    def __call__(self, estimator, X, y, **kwargs):
        """Return ``{name: score}`` for every scorer, predicting once.

        `kwargs` (``sample_weight``) go to every scorer; with scikit-learn's
        metadata routing on, to the scorers that request them
        (``set_score_request``), as its multi-metric scorer routes them.
        """
        from sklearn.utils._metadata_requests import _routing_enabled, process_routing

        if _routing_enabled():
            routed = process_routing(self, "score", **kwargs)
            params = {name: routed[name].score for name in self.scorers}
        else:
            params = {name: kwargs for name in self.scorers}
        preds = _WindowPredictions(estimator, X)
        out = {}
        for name, scorer in self.scorers.items():
            try:
                out[name] = scorer._score_windows(preds, X, y, **params[name])
            except ValueError as exc:
                if self.error_score == "raise":
                    raise
                warnings.warn(
                    f"Window scorer {name!r} failed and scores {self.error_score}: "
                    f"{exc}",
                    UserWarning,
                )
                out[name] = self.error_score
        return out


def make_window_multi_scorer(scoring=None, *, error_score=np.nan):
    """Combine window scorers into one that predicts the windows once.

    Each scorer of a ``scoring`` dict predicts on its own, which is costly
    for models such as the Siamese networks; the combined scorer computes the
    window labels and probabilities once per ``(estimator, X)`` and returns a
    dict of scores, which ``cross_validate`` and ``GridSearchCV`` (with
    ``refit="window_f1"``) accept as ``scoring``.

    Parameters
    ----------
    scoring : dict, default=None
        ``{name: window scorer}`` as made by :func:`make_window_scorer` or
        :func:`window_scoring`. ``None`` means ``window_scoring()``.
    error_score : "raise" or float, default=np.nan
        Value of a metric that raises a ``ValueError`` (for instance F1 with a
        `pos_label` that the fold's labels lack), with a warning naming it;
        "raise" lets the error through. (ROC AUC on a fold with a single
        class does not raise: it is ``nan`` with scikit-learn's warning.)

    Returns
    -------
    scorer : callable
        ``scorer(estimator, X, y) -> dict``.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.metrics import make_window_multi_scorer, window_scoring
    >>> rng = np.random.RandomState(0)
    >>> X = [rng.normal(size=(3, 2, 5)) + 3 * (i % 2) for i in range(20)]
    >>> y = np.arange(20) % 2
    >>> clf = WindowClassifier().fit(X, y)
    >>> scorer = make_window_multi_scorer(window_scoring(["f1", "roc_auc"]))
    >>> scorer(clf, X, y)
    {'window_f1': 1.0, 'window_roc_auc': 1.0}
    """
    scoring = window_scoring() if scoring is None else dict(scoring)
    for name, scorer in scoring.items():
        if not isinstance(scorer, _WindowScorer):
            raise TypeError(
                f"make_window_multi_scorer combines window scorers only; "
                f"{name!r} is {scorer!r}. To add instance-level metrics, pass a "
                "plain dict such as {'f1': 'f1', **window_scoring()} as scoring."
            )
    if not (error_score == "raise" or isinstance(error_score, (int, float))):
        raise ValueError(
            f"error_score must be 'raise' or a number; got {error_score!r}."
        )
    return _MultiWindowScorer(scoring, error_score)


# The predefined scorers are shared objects: a metadata request set on one
# (set_score_request) holds for every user of the name. Route on a scorer of
# one's own: make_window_scorer("f1").set_score_request(sample_weight=True).
window_f1_scorer = make_window_scorer("f1")
window_precision_scorer = make_window_scorer("precision")
window_recall_scorer = make_window_scorer("recall")
window_roc_auc_scorer = make_window_scorer("roc_auc")
window_average_precision_scorer = make_window_scorer("average_precision")
window_balanced_accuracy_scorer = make_window_scorer("balanced_accuracy")
window_mcc_scorer = make_window_scorer("mcc")
