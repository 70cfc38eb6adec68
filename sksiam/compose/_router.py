"""GestureRouter: one model per gesture (and/or task), the paper's four setups."""

import warnings

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from sklearn.base import (
    BaseEstimator,
    ClassifierMixin,
    MetaEstimatorMixin,
    _fit_context,
    clone,
)
from sklearn.pipeline import Pipeline
from sklearn.utils import _safe_indexing, get_tags
from sklearn.utils._metadata_requests import (
    MetadataRouter,
    MethodMapping,
    _manual_routing,
    _routing_enabled,
    process_routing,
)
from sklearn.utils._param_validation import HasMethods, StrOptions
from sklearn.utils.metaestimators import available_if
from sklearn.utils.validation import (
    _check_method_params,
    _num_samples,
    check_is_fitted,
)

from ..classification import BaseWindowClassifier, TrivialWindowClassifier
from ..utils import SIDE_FEATURES, natural_sort_key, window_rows
from ..utils._fitting import restore_on_error
from ..utils._predict import _resolve_window_estimator
from ..utils._windows import _check_row_labels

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


def _fit_one(estimator, X, y, params, key=None):
    try:
        return estimator.fit(X, y, **params)
    except ValueError as exc:
        if key is None:
            raise
        # Which key's rows the model could not be fitted on.
        raise ValueError(f"GestureRouter, the model of key {key!r}: {exc}") from exc


def _estimator_has(attr):
    """Whether `estimator` has `attr` (for ``available_if``)."""
    return lambda self: hasattr(self.estimator, attr)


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
        A refit that raises leaves the router as it was, but under
        `warm_start` the key models refitted before the failure keep that
        training.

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

    Notes
    -----
    :attr:`key_columns`, :meth:`route_keys` and :meth:`estimator_for` are
    the router's lookup, for callers that route rows themselves (e.g. a
    runtime monitor, one window at a time): ``estimator_for(key)`` for each
    key of ``route_keys(X)`` is the model ``predict`` uses for those rows.

    With `by` naming columns, X must be a DataFrame holding them; a plain
    array raises a ``TypeError``. The router's tags say so
    (``input_tags.two_d_array`` is False), so scikit-learn's common checks,
    which pass only plain arrays, skip it with one ``SkipTestWarning``;
    with ``by=None`` it takes what `estimator` takes and passes them.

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
    @property
    def key_columns(self):
        """The columns of X that make a row's key, as a tuple.

        ``()`` when `by` is None, ``(by,)`` for one column name, ``by``
        itself (as a tuple) for several.

        Examples
        --------
        >>> from sksiam.classification import WindowClassifier
        >>> from sksiam.compose import GestureRouter, SETUPS
        >>> GestureRouter(WindowClassifier(), by=SETUPS["GSTS"]).key_columns
        ('task', 'gesture')
        >>> GestureRouter(WindowClassifier(), by=None).key_columns
        ()
        """
        if self.by is None:
            return ()
        return (self.by,) if isinstance(self.by, str) else tuple(self.by)

    def _column_keys(self, X):
        """The key of every row, read from the `by` columns of X as it is."""
        cols = self.key_columns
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
        for col in cols:
            absent = pd.isna(X[col]).to_numpy()
            if absent.any():
                raise ValueError(
                    f"GestureRouter(by={self.by!r}): X row {int(np.argmax(absent))} "
                    f"has no {col!r} ({int(absent.sum())} row(s) in all); every row "
                    "needs a key to be routed."
                )
        if len(cols) == 1:
            return X[cols[0]].to_numpy(dtype=object)
        keys = np.empty(len(X), dtype=object)
        keys[:] = list(zip(*(X[c].to_numpy(dtype=object) for c in cols), strict=True))
        return keys

    def _routed_frame(self, X, gestures=None):
        """X with the ``gesture`` column the routed models see at predict time.

        The given `gestures`, else the gesture classifier's prediction, else
        X unchanged.
        """
        if gestures is None and self.gesture_classifier is None:
            return X
        if not isinstance(X, pd.DataFrame):
            raise TypeError(
                "GestureRouter: routing by given or predicted gestures needs a "
                f"DataFrame X; got {type(X).__name__}."
            )
        if gestures is None:
            gestures = self.gesture_classifier_.predict(_without_side(X))
        else:
            gestures = np.asarray(gestures, dtype=object)
            if gestures.shape != (len(X),):
                raise ValueError(
                    f"GestureRouter: gestures has shape {gestures.shape}; give one "
                    f"gesture per row of X ({len(X)} rows)."
                )
        X = X.copy(deep=False)
        X["gesture"] = gestures
        return X

    def route_keys(self, X, *, gestures=None):
        """The key every row of X is routed by in ``predict``.

        The values of the :attr:`key_columns` of each row (a tuple of them
        when `by` is a tuple, None when `by` is None). When `by` uses the
        gesture, it is the given `gestures`, else, when the router has a
        `gesture_classifier`, the gesture it predicts (as in ``predict``),
        else the ``gesture`` column. Keys not seen in ``fit`` are returned as
        they are; :meth:`estimator_for` says which model answers them.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows holding the `by` columns (but ``gesture`` when `gestures` is
            given or predicted).
        gestures : array-like of shape (n_rows,), default=None
            The gesture of every row, instead of the predicted one or the
            ``gesture`` column, e.g. the true gestures to route a stream by.

        Returns
        -------
        keys : ndarray of object of shape (n_rows,)
            The key of every row.

        Examples
        --------
        >>> import numpy as np, pandas as pd
        >>> from sksiam.classification import WindowClassifier
        >>> from sksiam.compose import GestureRouter
        >>> rng = np.random.RandomState(0)
        >>> X = pd.DataFrame({
        ...     "task": ["Suturing"] * 8,
        ...     "gesture": ["G1", "G2"] * 4,
        ...     "kinematics": [rng.normal(size=(2, 3, 4)) for _ in range(8)],
        ... })
        >>> router = GestureRouter(WindowClassifier(), by=("task", "gesture"))
        >>> router = router.fit(X, np.arange(8) % 4 // 2)
        >>> router.route_keys(X.head(2)).tolist()
        [('Suturing', 'G1'), ('Suturing', 'G2')]
        >>> router.route_keys(X.head(2), gestures=["G3", "G1"]).tolist()
        [('Suturing', 'G3'), ('Suturing', 'G1')]
        """
        check_is_fitted(self, "estimators_")
        if "gesture" not in self.key_columns:
            return self._column_keys(X)
        return self._column_keys(self._routed_frame(X, gestures))

    def estimator_for(self, key):
        """The fitted estimator that answers rows of `key`.

        Parameters
        ----------
        key : object
            A routing key, as :meth:`route_keys` gives it (None when `by` is
            None).

        Returns
        -------
        estimator : fitted estimator
            ``estimators_[key]`` for a key seen in ``fit`` (a
            :class:`~sksiam.classification.TrivialWindowClassifier` for a key
            with one class only); for a key not seen in ``fit``, the
            ``fallback_estimator_`` when ``unknown_key="fallback"``.

        Raises
        ------
        KeyError
            If `key` was not seen in ``fit`` and ``unknown_key="error"``
            (there is no fallback model).

        Examples
        --------
        >>> import numpy as np, pandas as pd
        >>> from sksiam.classification import WindowClassifier
        >>> from sksiam.compose import GestureRouter
        >>> rng = np.random.RandomState(0)
        >>> X = pd.DataFrame({
        ...     "gesture": ["G1", "G2"] * 4,
        ...     "kinematics": [rng.normal(size=(2, 3, 4)) for _ in range(8)],
        ... })
        >>> y = np.arange(8) % 4 // 2
        >>> router = GestureRouter(WindowClassifier(), unknown_key="fallback")
        >>> router = router.fit(X, y)
        >>> router.estimator_for("G1") is router.estimators_["G1"]
        True
        >>> router.estimator_for("G9") is router.fallback_estimator_
        True
        """
        check_is_fitted(self, "estimators_")
        try:
            return self.estimators_[key]
        except (KeyError, TypeError):
            # TypeError: an unhashable key (e.g. a list) cannot have been seen.
            pass
        if self.unknown_key == "fallback":
            return self.fallback_estimator_
        raise KeyError(
            f"GestureRouter: key {key!r} was not seen in fit (known keys: "
            f"{self.keys_}) and unknown_key='error' leaves no fallback model."
        )

    # -- fit ---------------------------------------------------------------
    @restore_on_error
    @_fit_context(
        # The estimator and the gesture classifier are validated in their fit.
        prefer_skip_nested_validation=False
    )
    def fit(self, X, y, **fit_params):
        """Fit one clone of `estimator` per key found in `X`.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows; must hold the `by` columns.
        y : array-like of shape (n_rows,)
            Row labels.
        **fit_params : dict
            Metadata such as ``sample_weight``; an array with one entry per
            row is indexed so that each key's model gets its rows' entries.
            Only for an `estimator` whose ``fit`` takes them: sksiam's window
            classifiers take no fit parameters (no ``sample_weight``), so
            with them any fit parameter is refused by their ``fit``.

            - If ``enable_metadata_routing=False`` (default): passed to the
              ``fit`` of every key's model (and of the fallback model), not
              to the gesture classifier.
            - If ``enable_metadata_routing=True``: routed to `estimator` and
              `gesture_classifier` as they request it (see the
              scikit-learn's metadata routing user guide).

            Keys with one class only get a constant model, fitted without
            them.

        Returns
        -------
        self : object
            Fitted router.
        """
        if _n_rows(X) == 0:
            raise ValueError("GestureRouter: X holds 0 sample(s); nothing to fit.")
        y = _check_row_labels(y, _n_rows(X), "GestureRouter")
        if _routing_enabled():
            routed = process_routing(self, "fit", **fit_params)
        else:
            routed = _manual_routing(
                {"estimator": {"fit": fit_params}, "gesture_classifier": {}}
            )
        self.classes_ = np.unique(y)
        if self.gesture_classifier is not None:
            if not isinstance(X, pd.DataFrame) or "gesture" not in X.columns:
                raise ValueError(
                    "gesture_classifier needs a DataFrame X with a 'gesture' column "
                    "of labelled gestures to learn from."
                )
            self.gesture_classifier_ = clone(self.gesture_classifier).fit(
                _without_side(X),
                X["gesture"].to_numpy(),
                **routed.gesture_classifier.fit,
            )
        keys = self._column_keys(X)
        previous = {}
        if self.warm_start and hasattr(self, "estimators_"):
            single = set(getattr(self, "single_class_keys_", ()))
            previous = {k: e for k, e in self.estimators_.items() if k not in single}
        self.keys_ = sorted(set(keys), key=natural_sort_key)
        jobs, self.single_class_keys_ = [], []
        for key in self.keys_:
            if self.by is None:
                # One model on X as given (a sparse or non-array X then meets
                # the estimator's own validation).
                idx, params = slice(None), routed.estimator.fit
            else:
                idx = np.flatnonzero(_mask(keys, {key}))
                params = _check_method_params(X, routed.estimator.fit, idx)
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
                est, params = _constant_model(self.estimator), {}
                self.single_class_keys_.append(key)
            elif key in previous:
                est = previous[key]
            else:
                est = clone(self.estimator)
            jobs.append((key, est, _rows(X, idx), y_key, params))
        fitted = Parallel(n_jobs=self.n_jobs)(
            delayed(_fit_one)(est, Xk, yk, pk, key) for key, est, Xk, yk, pk in jobs
        )
        self.estimators_ = {
            key: est for (key, *_), est in zip(jobs, fitted, strict=True)
        }
        n_features = {getattr(e, "n_features_in_", None) for e in fitted}
        if len(n_features) == 1 and None not in n_features:
            self.n_features_in_ = n_features.pop()
        elif hasattr(self, "n_features_in_"):
            del self.n_features_in_
        # Column names as the models saw them, where they agree (by=None: one).
        names = [getattr(e, "feature_names_in_", None) for e in fitted]
        if names and all(n is not None and np.array_equal(n, names[0]) for n in names):
            self.feature_names_in_ = names[0]
        elif hasattr(self, "feature_names_in_"):
            del self.feature_names_in_
        if self.unknown_key == "fallback":
            self.fallback_estimator_ = clone(self.estimator).fit(
                X, y, **routed.estimator.fit
            )
        elif hasattr(self, "fallback_estimator_"):
            del self.fallback_estimator_
        return self

    def get_metadata_routing(self):
        """Get metadata routing of this object.

        See scikit-learn's metadata routing user guide for how the routing
        mechanism works.

        Returns
        -------
        routing : MetadataRouter
            ``fit`` routes to the ``fit`` of `estimator` (every key's model
            and the fallback) and of `gesture_classifier`.
        """
        router = MetadataRouter(owner=self).add(
            estimator=self.estimator,
            method_mapping=MethodMapping().add(caller="fit", callee="fit"),
        )
        if self.gesture_classifier is not None:
            router.add(
                gesture_classifier=self.gesture_classifier,
                method_mapping=MethodMapping().add(caller="fit", callee="fit"),
            )
        return router

    # -- routing -----------------------------------------------------------
    def _route(self, X):
        """Yield (estimator, row positions, X as the models see it) per model."""
        if _n_rows(X) == 0:
            # Like the routed models: no key to route would return nothing.
            raise ValueError("GestureRouter: X holds no rows; nothing to predict.")
        # The routed models see the predicted gestures too (e.g. WindowContext).
        X = self._routed_frame(X)
        if self.by is None:
            yield self.estimators_[None], slice(None), X
            return
        keys = self._column_keys(X)
        unknown = sorted(set(keys) - set(self.estimators_), key=natural_sort_key)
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
            est = self.estimator_for(key)
            groups.setdefault(id(est), [est, []])[1].append(key)
        for est, group_keys in groups.values():
            yield est, np.flatnonzero(_mask(keys, set(group_keys))), X

    def _expand_proba(self, est, proba):
        out = np.zeros((len(proba), len(self.classes_)))
        cols = np.searchsorted(self.classes_, est.classes_)
        out[:, cols] = proba
        return out

    @available_if(_estimator_has("predict_proba"))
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
            out[idx] = self._expand_proba(est, est.predict_proba(_rows(Xr, idx)))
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
            out[idx] = est.predict(_rows(Xr, idx))
        return out

    def _routed_windows(self, X):
        """Every routed model resolved on its rows of `X`, in one pass."""
        check_is_fitted(self)
        return _RouterWindows(self, X, list(self._route(X)))

    def _window_view(self, X):
        """The window answers on `X` and the windows they belong to.

        A routed pipeline may cut its own windows from `X` (it holds
        :class:`~sksiam.transformations.SlidingWindows`), so the windows are
        those each key's model sees, put back in row order; this is how
        :func:`sksiam.metrics.predict_proba_windows` and the window scorers
        find them. Window classifiers read the windows of `X` as they are:
        the router answers for them itself.
        """
        check_is_fitted(self)
        if isinstance(self.estimator, BaseWindowClassifier):
            return self, X
        view = self._routed_windows(X)
        return view, view.windows()

    @available_if(_estimator_has("predict_proba"))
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

        return self._routed_windows(X).predict_proba_windows()

    @available_if(_estimator_has("predict_proba"))
    def predict_windows(self, X):
        """Class label of every window, from its row's key's model.

        Each key's model labels its windows as it labels rows: a threshold
        classifier (:class:`~sksiam.compose.WindowThresholdClassifierCV`,
        scikit-learn's ``FixedThresholdClassifier`` or
        ``TunedThresholdClassifierCV``) by its threshold, another model by
        its most probable class.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows of window stacks.

        Returns
        -------
        y_windows : ndarray of shape (n_windows,)
            Predicted window labels, row after row.
        """
        return self._routed_windows(X).predict_windows()

    @available_if(_estimator_has("predict_proba"))
    def predict_log_proba(self, X):
        """Logarithm of the class probabilities of every row.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows.

        Returns
        -------
        log_proba : ndarray of shape (n_rows, n_classes)
            ``log`` of :meth:`predict_proba` (``-inf`` for a class a key's
            model never saw).
        """
        with np.errstate(divide="ignore"):
            return np.log(self.predict_proba(X))

    @available_if(_estimator_has("decision_function"))
    def decision_function(self, X):
        """Decision function of every row, from its key's model.

        Parameters
        ----------
        X : DataFrame (or array when ``by=None``)
            Rows.

        Returns
        -------
        scores : ndarray of shape (n_rows,) or (n_rows, n_classes)
            As the routed models return them; every key's model must know
            all the classes of ``fit``.

        Raises
        ------
        ValueError
            If a row's key's model was fitted on fewer classes (a key with one
            class only, or a multi-class key without some class): its scores
            would not be comparable.
        """
        check_is_fitted(self)
        out = None
        for est, idx, Xr in self._route(X):
            classes = np.asarray(getattr(est, "classes_", [])).tolist()
            if classes != self.classes_.tolist():
                raise ValueError(
                    "GestureRouter.decision_function: a key's model was fitted on "
                    f"the classes {classes}, not all of {self.classes_.tolist()}; "
                    "use predict_proba, which puts each model's classes in their "
                    "columns."
                )
            scores = np.asarray(est.decision_function(_rows(Xr, idx)))
            if out is None:
                out = np.zeros((_n_rows(X), *scores.shape[1:]))
            out[idx] = scores
        return out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        inner = get_tags(self.estimator)
        tags.input_tags.three_d_array = inner.input_tags.three_d_array
        tags.input_tags.allow_nan = inner.input_tags.allow_nan
        tags.non_deterministic = inner.non_deterministic
        tags.classifier_tags.poor_score = inner.classifier_tags.poor_score
        if self.by is None:
            tags.input_tags.sparse = inner.input_tags.sparse
            tags.input_tags.two_d_array = inner.input_tags.two_d_array
        else:
            # Keys are read from DataFrame columns: no plain 2-D array will do.
            # sklearn's common checks, which pass only such arrays, then skip
            # this estimator with one SkipTestWarning.
            tags.input_tags.two_d_array = False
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


def _constant_model(estimator):
    """The model of a key with one class: that class, on `estimator`'s windows.

    A routed pipeline may cut its own windows (or transform them), so the
    constant classifier comes after a clone of the pipeline's steps and
    answers for the windows they make, as the key's model would.
    """
    constant = TrivialWindowClassifier(strategy="majority")
    if isinstance(estimator, Pipeline) and len(estimator.steps) > 1:
        pipe = clone(estimator)
        pipe.steps[-1] = (pipe.steps[-1][0], constant)
        return pipe
    return constant


class _RouterWindows:
    """A fitted router's window answers on one `X`, each model resolved once.

    Each key's model is resolved on its rows (a routed pipeline may cut the
    windows itself); the answers are put back in row order. The methods take
    the windows ``Xt`` for the window protocol's signature and answer for the
    `X` given at construction.
    """

    def __init__(self, router, X, routes):
        self.router, self.classes_ = router, router.classes_
        self.n_rows = _n_rows(X)
        self.parts, rows = [], []
        for est, idx, Xr in routes:
            inner, Xt = _resolve_window_estimator(est, _rows(Xr, idx))
            positions = np.arange(self.n_rows)[idx]
            self.parts.append((est, inner, Xt, positions))
            rows.append(positions[window_rows(Xt)])
        self.order = np.argsort(np.concatenate(rows), kind="stable")

    def _answers(self, answer):
        return np.concatenate([answer(*part) for part in self.parts])[self.order]

    def predict_proba_windows(self, Xt=None):
        return self._answers(
            lambda est, inner, Xk, _: self.router._expand_proba(
                est, np.asarray(inner.predict_proba_windows(Xk))
            )
        )

    def predict_windows(self, Xt=None):
        return self._answers(
            lambda est, inner, Xk, _: np.asarray(inner.predict_windows(Xk))
        )

    def windows(self):
        """The windows the models see, as rows of `X` in row order."""
        parts = [Xt for _, _, Xt, _ in self.parts]
        order = np.argsort(np.concatenate([p for *_, p in self.parts]), kind="stable")
        if len(parts) == 1 and np.array_equal(order, np.arange(self.n_rows)):
            return parts[0]
        if all(isinstance(p, pd.DataFrame) for p in parts):
            return (
                pd.concat(parts, ignore_index=True).iloc[order].reset_index(drop=True)
            )
        stacks = [stack for part in parts for stack in part]
        return [stacks[i] for i in order]


def _rows(X, idx):
    """The rows `idx` of X (X itself for ``slice(None)``, the by=None shortcut)."""
    return X if isinstance(idx, slice) else _safe_indexing(X, idx)
