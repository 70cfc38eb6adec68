"""GestureRouter: one model per gesture (and/or task), the paper's four setups."""

import warnings

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from sklearn.base import BaseEstimator, ClassifierMixin, MetaEstimatorMixin, clone
from sklearn.utils._param_validation import HasMethods, StrOptions
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import _num_samples, check_is_fitted, column_or_1d

from ..classification import TrivialWindowClassifier
from ..utils import SIDE_FEATURES
from ..utils._predict import predict_proba_windows as _predict_proba_windows

__all__ = ["GestureRouter", "UnknownKeyWarning", "SETUPS"]

#: The paper's four context setups as values of ``GestureRouter(by=...)``.
SETUPS = {
    "GSTS": ("task", "gesture"),
    "GST*": "gesture",
    "G*TS": "task",
    "G*T*": None,
}


class UnknownKeyWarning(UserWarning):
    """A row's key was not seen in ``fit``, or a key had one class only.

    Examples
    --------
    To make it an error, e.g. in a validation script:

    >>> import warnings
    >>> from sksiam.compose import UnknownKeyWarning
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("error", UnknownKeyWarning)
    ...     issubclass(UnknownKeyWarning, UserWarning)
    True
    """


def _fit_one(estimator, X, y):
    return estimator.fit(X, y)


class GestureRouter(MetaEstimatorMixin, ClassifierMixin, BaseEstimator):
    """Fit one clone of `estimator` per key and send each row to its key's model.

    The key of a row is the value of the column(s) named by `by`. The four
    context setups of Li et al. (2022) are four values of `by`:

    =============  =========================  ===========================
    setup          ``by``                     models on JIGSAWS (2 tasks)
    =============  =========================  ===========================
    GSTS           ``("task", "gesture")``    one per gesture and task
    GST*           ``"gesture"``              one per gesture
    G*TS           ``"task"``                 one per task
    G*T*           ``None``                   one
    =============  =========================  ===========================

    The router follows the window protocol itself, so window-level scorers
    work through it: ``predict_windows`` and ``predict_proba_windows`` answer
    per window, row after row, by delegating to the routed models.

    Parameters
    ----------
    estimator : estimator following the window protocol
        Cloned once per key in ``fit``. Any classifier works for ``predict``;
        ``predict_windows`` needs a window-protocol estimator or a pipeline
        ending in one (e.g. a per-key ``ChannelStandardScaler`` then a
        detector).
    by : str, tuple of str or None, default="gesture"
        Column(s) of X that make a row's key; ``None`` fits a single model.
    gesture_classifier : classifier, default=None
        When given, rows are routed by the gesture it predicts instead of the
        ``gesture`` column at predict time (at fit time the routed models
        still learn from the labelled gestures, and the classifier is fitted
        on them: ``X`` -> ``X["gesture"]``). It is cloned and fitted in
        ``fit``; to use one fitted elsewhere, wrap it in
        :class:`sklearn.frozen.FrozenEstimator`. Its predictions replace the
        ``gesture`` column, so it works with every `by` that uses gestures.
    unknown_key : {"error", "fallback"}, default="error"
        A key at predict time that was not seen in ``fit``: ``"error"`` raises
        a ``ValueError`` naming it; ``"fallback"`` routes it, with an
        :class:`UnknownKeyWarning`, to a model fitted on all training rows
        (``fallback_estimator_``, fitted only with this option).
    single_class : {"constant", "error"}, default="constant"
        A key whose training rows hold one class only cannot train a
        classifier: ``"constant"`` fits a
        :class:`~sksiam.classification.TrivialWindowClassifier` that predicts
        that class, with an :class:`UnknownKeyWarning`; ``"error"`` raises.
    n_jobs : int, default=None
        Keys fitted in parallel with joblib (``None`` means 1).
    warm_start : bool, default=False
        An audit tool, not for model selection: when True, a refit fits the
        fitted ``estimators_`` of keys already seen again (so that an
        estimator with its own ``warm_start=True`` continues training)
        instead of fresh clones of `estimator`; new keys, and keys with one
        class only in either fit, get fresh models. It reproduces protocols
        where one model keeps training from fold to fold (see
        ``sksiam reproduce --audit carry-over``), which leaks each fold's test
        data into later folds' models. Keep it False for cross-validation.

    Attributes
    ----------
    estimators_ : dict
        Key -> fitted estimator. Keys are column values (a tuple of values
        when `by` is a tuple; ``None`` when `by` is ``None``).
    keys_ : list
        The keys seen in ``fit``, sorted.
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    gesture_classifier_ : classifier
        The fitted gesture classifier, when `gesture_classifier` is given.
    fallback_estimator_ : estimator
        Model on all training rows (only with ``unknown_key="fallback"``).

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.compose import GestureRouter
    >>> rng = np.random.RandomState(0)
    >>> X = pd.DataFrame({
    ...     "gesture": ["G1", "G2"] * 10,
    ...     "kinematics": [rng.normal(size=(2, 3, 4)) + i % 4 // 2 for i in range(20)],
    ... })
    >>> y = np.arange(20) % 4 // 2
    >>> router = GestureRouter(WindowClassifier(), by="gesture").fit(X, y)
    >>> router.keys_
    ['G1', 'G2']
    >>> router.predict(X.head(4))
    array([0, 0, 1, 1])
    """

    _parameter_constraints: dict = {
        "estimator": [HasMethods(["fit", "predict"])],
        "by": [str, tuple, None],
        "gesture_classifier": [HasMethods(["fit", "predict"]), None],
        "unknown_key": [StrOptions({"error", "fallback"})],
        "single_class": [StrOptions({"constant", "error"})],
        "n_jobs": [int, None],
        "warm_start": ["boolean"],
    }

    def __init__(
        self,
        estimator,
        by="gesture",
        *,
        gesture_classifier=None,
        unknown_key="error",
        single_class="constant",
        n_jobs=None,
        warm_start=False,
    ):
        self.estimator = estimator
        self.by = by
        self.gesture_classifier = gesture_classifier
        self.unknown_key = unknown_key
        self.single_class = single_class
        self.n_jobs = n_jobs
        self.warm_start = warm_start

    # -- keys --------------------------------------------------------------
    def _columns(self):
        if self.by is None:
            return ()
        return (self.by,) if isinstance(self.by, str) else tuple(self.by)

    def _keys(self, X):
        cols = self._columns()
        if not cols:
            return np.full(_n_rows(X), None, dtype=object)
        if not isinstance(X, pd.DataFrame):
            raise TypeError(
                f"GestureRouter(by={self.by!r}) needs a DataFrame with the column(s) "
                f"{list(cols)}; got {type(X).__name__}. Use by=None for plain arrays."
            )
        missing = [c for c in cols if c not in X.columns]
        if missing:
            raise ValueError(
                f"GestureRouter(by={self.by!r}): X has no column(s) {missing}; "
                f"columns are {list(X.columns)}."
            )
        if len(cols) == 1:
            return X[cols[0]].to_numpy(dtype=object)
        keys = np.empty(len(X), dtype=object)
        keys[:] = list(zip(*(X[c].to_numpy() for c in cols), strict=True))
        return keys

    # -- fit ---------------------------------------------------------------
    def fit(self, X, y):
        """Fit one clone of `estimator` per key found in `X`.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows; must hold the `by` columns.
        y : array-like of shape (n_rows,)
            Row labels.

        Returns
        -------
        self : object
            Fitted router.
        """
        self._validate_params()
        if _n_rows(X) == 0:
            raise ValueError("GestureRouter: X holds 0 sample(s); nothing to fit.")
        y = column_or_1d(np.asarray(y), warn=True)
        if len(y) != _n_rows(X):
            raise ValueError(
                f"X has {_n_rows(X)} rows but y has {len(y)} labels; give one label "
                "per row."
            )
        check_classification_targets(y)
        self.classes_ = np.unique(y)
        if self.gesture_classifier is not None:
            if not isinstance(X, pd.DataFrame) or "gesture" not in X.columns:
                raise ValueError(
                    "gesture_classifier needs a DataFrame X with a 'gesture' column "
                    "of labelled gestures to learn from."
                )
            self.gesture_classifier_ = clone(self.gesture_classifier).fit(
                _without_side(X), X["gesture"].to_numpy()
            )
        keys = self._keys(X)
        previous = {}
        if self.warm_start and hasattr(self, "estimators_"):
            single = set(getattr(self, "single_class_keys_", ()))
            previous = {k: e for k, e in self.estimators_.items() if k not in single}
        self.keys_ = sorted(set(keys), key=_sort_key)
        jobs, self.single_class_keys_ = [], []
        for key in self.keys_:
            idx = slice(None) if key is None else np.flatnonzero(_mask(keys, {key}))
            y_key = y[idx]
            if len(np.unique(y_key)) < 2:
                if self.single_class == "error":
                    raise ValueError(
                        f"GestureRouter: the training rows of key {key!r} hold one "
                        f"class only ({y_key[0]!r}); cannot train a classifier. Use "
                        "single_class='constant' to predict that class."
                    )
                warnings.warn(
                    f"GestureRouter: the training rows of key {key!r} hold one class "
                    f"only ({y_key[0]!r}); its model predicts that class.",
                    UnknownKeyWarning,
                )
                est = TrivialWindowClassifier(strategy="majority")
                self.single_class_keys_.append(key)
            elif key in previous:
                est = previous[key]
            else:
                est = clone(self.estimator)
            jobs.append((key, est, _take(X, idx), y_key))
        fitted = Parallel(n_jobs=self.n_jobs)(
            delayed(_fit_one)(est, Xk, yk) for _, est, Xk, yk in jobs
        )
        self.estimators_ = {
            key: est for (key, *_), est in zip(jobs, fitted, strict=True)
        }
        n_features = {getattr(e, "n_features_in_", None) for e in fitted}
        if len(n_features) == 1 and None not in n_features:
            self.n_features_in_ = n_features.pop()
        elif hasattr(self, "n_features_in_"):
            del self.n_features_in_
        if self.unknown_key == "fallback":
            self.fallback_estimator_ = clone(self.estimator).fit(X, y)
        return self

    # -- routing -----------------------------------------------------------
    def _route(self, X):
        """Yield (estimator, row positions) for each key present in X."""
        if _n_rows(X) == 0:
            # Like the routed models: no key to route would return nothing.
            raise ValueError("GestureRouter: X holds no rows; nothing to predict.")
        if self.gesture_classifier is not None:
            X = X.copy(deep=False)
            X["gesture"] = self.gesture_classifier_.predict(_without_side(X))
        if self.by is None:
            yield self.estimators_[None], slice(None), X
            return
        keys = self._keys(X)
        unknown = sorted(set(keys) - set(self.estimators_), key=_sort_key)
        if unknown and self.unknown_key == "error":
            raise ValueError(
                f"GestureRouter: key(s) {unknown} were not seen in fit (known keys: "
                f"{self.keys_}). Use unknown_key='fallback' to route them to a model "
                "trained on all rows."
            )
        if unknown:
            warnings.warn(
                f"GestureRouter: key(s) {unknown} were not seen in fit; their rows "
                "go to the fallback model trained on all rows.",
                UnknownKeyWarning,
            )
        groups = {}
        for key in set(keys):
            est = self.estimators_.get(key, getattr(self, "fallback_estimator_", None))
            groups.setdefault(id(est), [est, []])[1].append(key)
        for est, group_keys in groups.values():
            yield est, np.flatnonzero(_mask(keys, set(group_keys))), X

    def _expand_proba(self, est, proba):
        out = np.zeros((len(proba), len(self.classes_)))
        cols = np.searchsorted(self.classes_, est.classes_)
        out[:, cols] = proba
        return out

    def predict_proba(self, X):
        """Class probabilities of every row, from its key's model.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows.

        Returns
        -------
        proba : ndarray of shape (n_rows, n_classes)
            Row probabilities.
        """
        check_is_fitted(self)
        out = np.zeros((_n_rows(X), len(self.classes_)))
        for est, idx, Xr in self._route(X):
            out[idx] = self._expand_proba(est, est.predict_proba(_take(Xr, idx)))
        return out

    def predict(self, X):
        """Class label of every row.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows.

        Returns
        -------
        y_pred : ndarray of shape (n_rows,)
            Predicted labels.
        """
        check_is_fitted(self)
        out = np.empty(_n_rows(X), dtype=self.classes_.dtype)
        for est, idx, Xr in self._route(X):
            out[idx] = est.predict(_take(Xr, idx))
        return out

    def predict_proba_windows(self, X):
        """Class probabilities of every window, from its row's key's model.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows of window stacks.

        Returns
        -------
        proba : ndarray of shape (n_windows, n_classes)
            Window probabilities, row after row.
        """
        check_is_fitted(self)
        probas, rows = [], []
        for est, idx, Xr in self._route(X):
            # A routed pipeline may make the windows itself: take each window's
            # row from the routed model, then put the windows back in row order.
            proba, key_rows = _predict_proba_windows(est, _take(Xr, idx))
            probas.append(self._expand_proba(est, proba))
            rows.append(key_rows if isinstance(idx, slice) else idx[key_rows])
        order = np.argsort(np.concatenate(rows), kind="stable")
        return np.concatenate(probas)[order]

    def predict_windows(self, X):
        """Class label of every window.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows of window stacks.

        Returns
        -------
        y_windows : ndarray of shape (n_windows,)
            Predicted window labels, row after row.
        """
        proba = self.predict_proba_windows(X)
        return self.classes_[proba.argmax(axis=1)]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        return tags


def _without_side(X):
    """`X` without side features: the gesture is told from the kinematics alone.

    Side features may hold the gesture itself (WindowContext indicators) or
    depend on the instance's segmentation, which the gesture classifier must
    not be given.
    """
    if isinstance(X, pd.DataFrame) and SIDE_FEATURES in X.columns:
        return X.drop(columns=SIDE_FEATURES)
    return X


def _mask(keys, key_set):
    # A comprehension, not np.isin: keys may be tuples or None.
    return np.fromiter((k in key_set for k in keys), dtype=bool, count=len(keys))


def _n_rows(X):
    return _num_samples(X)


def _take(X, idx):
    if isinstance(idx, slice):
        return X
    if isinstance(X, pd.DataFrame):
        return X.iloc[idx]
    if isinstance(X, (list, tuple)):
        return [X[i] for i in idx]
    return X[idx]


def _sort_key(key):
    return (str(type(key)), str(key))
