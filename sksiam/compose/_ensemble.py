"""Ensembles of window-protocol detectors: soft voting and stacking on windows."""

from numbers import Integral, Real

import numpy as np
from joblib import Parallel, delayed
from sklearn.base import ClassifierMixin, MetaEstimatorMixin, clone
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import check_cv
from sklearn.model_selection._search import BaseSearchCV
from sklearn.pipeline import Pipeline
from sklearn.utils import Bunch, _safe_indexing, get_tags
from sklearn.utils._param_validation import HasMethods, StrOptions
from sklearn.utils.metaestimators import _BaseComposition
from sklearn.utils.validation import (
    _num_samples,
    check_is_fitted,
    validate_data,
)

from ..classification import BaseWindowClassifier, aggregate_rows
from ..model_selection import LeaveOneSupertrialOut
from ..utils import check_side_features
from ..utils._fitting import restore_on_error
from ..utils._predict import _resolve_window_estimator
from ..utils._predict import predict_proba_windows as _predict_proba_windows
from ..utils._windows import _check_row_labels, _holds_stacks
from ._streams import detector_stream

__all__ = ["WindowStackingClassifier", "WindowVotingClassifier"]


def _fit_one(estimator, X, y):
    return estimator.fit(X, y)


def _fit_predict_windows(estimator, X_train, y_train, X_test):
    """Fit on the training rows; window probabilities of the test rows."""
    estimator.fit(X_train, y_train)
    proba, rows = _predict_proba_windows(estimator, X_test)
    return proba, rows, np.asarray(estimator.classes_)


def _is_drop(estimator):
    return isinstance(estimator, str) and estimator == "drop"


def _check_window_member(owner, name, estimator):
    """Refuse, before any fit, a member that cannot answer per window."""
    est = estimator
    while True:
        if hasattr(est, "predict_windows") and hasattr(est, "predict_proba_windows"):
            return
        if isinstance(est, Pipeline) and est.steps:
            est = est.steps[-1][1]
        elif isinstance(est, BaseSearchCV):
            est = est.estimator
        else:
            raise TypeError(
                f"{owner}: member {name!r} ({type(estimator).__name__}) does not "
                "follow the window protocol: it has no predict_windows / "
                "predict_proba_windows and is not a Pipeline or search ending in "
                "an estimator that has them (a sksiam.classification detector or "
                "a GestureRouter)."
            )


class _EnsembleWindows:
    """Window answers of a fitted ensemble on one `X` (see ``_window_view``)."""

    def __init__(self, ensemble, X):
        self.ensemble = ensemble
        self.X = X
        self.classes_ = ensemble.classes_

    def predict_proba_windows(self, Xt=None):
        return self.ensemble.predict_proba_windows(self.X)

    def predict_windows(self, Xt=None):
        return self.ensemble.predict_windows(self.X)


class _BaseWindowEnsemble(MetaEstimatorMixin, ClassifierMixin, _BaseComposition):
    """What the window ensembles share: members, parameters, row predictions."""

    _parameter_constraints: dict = {
        "estimators": [list],
        "aggregate": [StrOptions({"mean", "majority", "any"})],
        "pos_label": [str, Real, np.bool_],
        "n_jobs": [Integral, None],
    }

    # The window classifiers' rule for the erroneous column, said once there.
    _positive_index = BaseWindowClassifier._positive_index
    _aggregate_pos_index = BaseWindowClassifier._aggregate_pos_index

    # -- parameters (name__param reaches a member, as in VotingClassifier) ---
    def get_params(self, deep=True):
        """Get parameters of this estimator and, with `deep`, of its members.

        Parameters
        ----------
        deep : bool, default=True
            If True, also return each member by name and its parameters as
            ``<name>__<parameter>``.

        Returns
        -------
        params : dict
            Parameter names mapped to their values.
        """
        return self._get_params("estimators", deep=deep)

    def set_params(self, **params):
        """Set parameters of this estimator or of its members.

        A member is replaced with ``<name>=estimator`` (``"drop"`` leaves it
        out) and tuned with ``<name>__<parameter>=value``.

        Parameters
        ----------
        **params : dict
            Parameters to set.

        Returns
        -------
        self : object
            This estimator.
        """
        self._set_params("estimators", **params)
        return self

    @property
    def named_estimators(self):
        """The members by name (unfitted, as given).

        Returns
        -------
        named_estimators : :class:`~sklearn.utils.Bunch`
        """
        return Bunch(**dict(self.estimators))

    @property
    def named_estimators_(self):
        """The fitted members by name (dropped members left out).

        Returns
        -------
        named_estimators_ : :class:`~sklearn.utils.Bunch`
        """
        check_is_fitted(self, "estimators_")
        return Bunch(**dict(zip(self.names_, self.estimators_, strict=True)))

    # -- fit helpers -------------------------------------------------------
    def _validate_members(self):
        """The (name, estimator) pairs that are not ``"drop"``, checked."""
        owner = type(self).__name__
        if not self.estimators:
            raise ValueError(
                f"{owner}: estimators is empty; give a list of (name, estimator) pairs."
            )
        try:
            names, members = zip(*self.estimators, strict=True)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"{owner}: estimators must be a list of (name, estimator) pairs; "
                f"got {self.estimators!r}."
            ) from exc
        self._validate_names(names)
        self._check_estimators_are_instances(members)
        kept = [(n, e) for n, e in self.estimators if not _is_drop(e)]
        if not kept:
            raise ValueError(f"{owner}: every member of estimators is 'drop'.")
        for name, est in kept:
            _check_window_member(owner, name, est)
        return kept

    def _check_y(self, X, y):
        return _check_row_labels(y, _num_samples(X), type(self).__name__)

    def _check_classes(self, name, classes, where=""):
        if not np.array_equal(np.asarray(classes), self.classes_):
            raise ValueError(
                f"{type(self).__name__}: member {name!r}{where} has classes_ "
                f"{np.asarray(classes).tolist()}, but y has classes "
                f"{self.classes_.tolist()}; every "
                "member must learn the same classes."
            )

    def _check_X(self, X, *, reset):
        """`X` as the members get it: rows of stacks as they are, else an array.

        A DataFrame with a ``kinematics`` column, or a list of per-row arrays,
        goes to the members untouched (their first steps validate it); anything
        else is a plain feature matrix, one window per row (what scikit-learn's
        tools pass): it is validated here, so that every member and the window
        rows agree on it.
        """
        if _holds_stacks(X):
            if reset and hasattr(self, "n_features_in_"):
                del self.n_features_in_
            return X
        return validate_data(self, X, reset=reset, allow_nd=True, dtype="numeric")

    def _set_members(self, names, fitted):
        self.names_ = list(names)
        self.estimators_ = list(fitted)
        for name, est in zip(self.names_, self.estimators_, strict=True):
            self._check_classes(name, est.classes_)

    def _same_windows(self, names, rows_list, what="X"):
        """The common window rows of the members; an error names the odd one."""
        ref_name, ref = names[0], rows_list[0]
        for name, rows in zip(names[1:], rows_list[1:], strict=True):
            if np.array_equal(rows, ref):
                continue
            n_rows = max(ref.max(initial=-1), rows.max(initial=-1)) + 1
            a = np.bincount(ref, minlength=n_rows)
            b = np.bincount(rows, minlength=n_rows)
            bad = np.flatnonzero(a != b)
            detail = (
                f"row {int(bad[0])} has {b[bad[0]]} windows from {name!r} and "
                f"{a[bad[0]]} from {ref_name!r}"
                if bad.size
                else "the windows come in another row order"
            )
            raise ValueError(
                f"{type(self).__name__}: member {name!r} cuts {len(rows)} windows "
                f"from {what} but member {ref_name!r} cuts {len(ref)} ({detail}); "
                "every member must make the same windows (the same windowing "
                "steps) so that their window predictions can be combined."
            )
        return ref

    def _member_windows(self, X):
        """Every fitted member's window probabilities on X, and the window rows."""
        check_is_fitted(self)
        X = self._check_X(X, reset=False)
        probas, rows_list = [], []
        for est in self.estimators_:
            proba, rows = _predict_proba_windows(est, X)
            probas.append(proba)
            rows_list.append(rows)
        return probas, self._same_windows(self.names_, rows_list)

    def _window_view(self, X):
        """The window answers on `X` and the windows they belong to.

        Members may cut their own windows from `X` (pipelines with
        :class:`~sksiam.transformations.SlidingWindows`), so the windows are
        those of the first member's input, not of `X`; this is how
        :func:`sksiam.metrics.predict_proba_windows` and the window scorers
        find them.
        """
        check_is_fitted(self)
        X = self._check_X(X, reset=False)
        _, Xt = _resolve_window_estimator(self.estimators_[0], X)
        return _EnsembleWindows(self, X), Xt

    # -- predictions -------------------------------------------------------
    def predict_proba_windows(self, X):
        """Class probabilities of every window.

        Parameters
        ----------
        X : window-protocol input
            Rows as the members' first steps expect them.

        Returns
        -------
        proba : ndarray of shape (n_windows, n_classes)
            Window probabilities, row after row.
        """
        return self._proba_windows(X)[0]

    def predict_windows(self, X):
        """Class label of every window.

        Parameters
        ----------
        X : window-protocol input
            Rows as the members' first steps expect them.

        Returns
        -------
        y_windows : ndarray of shape (n_windows,)
            Predicted label of every window, row after row.
        """
        proba = self.predict_proba_windows(X)
        return self.classes_[proba.argmax(axis=1)]

    def predict_proba(self, X):
        """Class probabilities of every row, aggregated over its windows.

        Parameters
        ----------
        X : window-protocol input
            Rows as the members' first steps expect them.

        Returns
        -------
        proba : ndarray of shape (n_rows, n_classes)
            Row probabilities (see ``aggregate``).
        """
        proba, rows = self._proba_windows(X)
        return aggregate_rows(
            proba,
            rows,
            _num_samples(X),
            self.aggregate,
            pos_index=self._aggregate_pos_index(),
        )

    def predict(self, X):
        """Class label of every row.

        Parameters
        ----------
        X : window-protocol input
            Rows as the members' first steps expect them.

        Returns
        -------
        y_pred : ndarray of shape (n_rows,)
            Predicted row labels.
        """
        proba = self.predict_proba(X)
        return self.classes_[proba.argmax(axis=1)]

    def stream(self):
        """The streaming form: one window at a time, as the runtime monitor needs.

        Every member streams in its own form (a Pipeline member runs its
        window steps, e.g. a :class:`~sksiam.transformations.WindowContext`
        that counts the windows of the gesture instance, then its detector),
        and the members' probabilities are combined as in
        :meth:`predict_proba_windows`.

        Returns
        -------
        stream : object
            With ``reset()``, ``check_context(context)`` and ``push(stack,
            side, *, new_instance, context)`` returning the class
            probabilities of the window, shape (1, n_classes).

        Examples
        --------
        >>> import numpy as np
        >>> from sksiam.classification import TrivialWindowClassifier, WindowClassifier
        >>> from sksiam.compose import WindowVotingClassifier
        >>> rng = np.random.RandomState(0)
        >>> y = np.arange(20) % 2
        >>> X = [rng.normal(size=(3, 2, 8)) + yi for yi in y]
        >>> vote = WindowVotingClassifier(
        ...     [("flat", WindowClassifier()), ("prior", TrivialWindowClassifier())]
        ... ).fit(X, y)
        >>> stream = vote.stream()
        >>> streamed = np.vstack([
        ...     stream.push(w[None], None, new_instance=k == 0, context={})
        ...     for k, w in enumerate(X[1])
        ... ])
        >>> bool(np.allclose(streamed, vote.predict_proba_windows([X[1]])))
        True
        """
        check_is_fitted(self)
        owner = type(self).__name__
        return _EnsembleStream(
            self, [detector_stream(est, owner=owner) for est in self.estimators_]
        )

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        # A member that needs a DataFrame (a router by a column) makes the
        # ensemble need one.
        tags.input_tags.two_d_array = all(
            get_tags(est).input_tags.two_d_array
            for _, est in self.estimators
            if not (isinstance(est, str) and est == "drop")
        )
        return tags


class _EnsembleStream:
    def __init__(self, ensemble, members):
        self.ensemble = ensemble
        self.members = members

    def reset(self):
        for member in self.members:
            member.reset()

    def check_context(self, context):
        for member in self.members:
            member.check_context(context)

    def push(self, stack, side, *, new_instance, context):
        probas = [
            np.asarray(
                m.push(stack, side, new_instance=new_instance, context=context),
                dtype=float,
            )
            for m in self.members
        ]
        return self.ensemble._combine(probas, side)


class WindowVotingClassifier(_BaseWindowEnsemble):
    """Soft voting of window-protocol detectors, window by window.

    Every member is fitted on the same rows; a window's probabilities are the
    weighted mean of the members' probabilities for that window, and a row's
    come from its windows as ``aggregate`` says, like any window-protocol
    detector. So window-level scorers (:mod:`sksiam.metrics`) score the vote
    per window, and instance-level scorers per row.

    Parameters
    ----------
    estimators : list of (str, estimator)
        The members, by name. Each is a sksiam detector, a Pipeline ending in
        one, a :class:`~sksiam.compose.GestureRouter` or a search over one;
        ``"drop"`` leaves a member out. All members must cut the same windows
        from X (the same number of windows for every row), so that their
        window probabilities line up. ``<name>__<parameter>`` reaches a
        member's parameters in ``set_params`` and searches.
    weights : array-like of shape (n_estimators,), default=None
        Weight of each member (dropped members' weights are ignored); None
        weighs them equally.
    aggregate : {"mean", "majority", "any"}, default="mean"
        How window probabilities become a row probability; see
        :func:`~sksiam.classification.aggregate_rows`.
    pos_label : int, str or bool, default=1
        The erroneous class, whose largest window probability
        ``aggregate="any"`` takes (a row is erroneous as soon as one of its
        windows is); read by nothing else.
    n_jobs : int, default=None
        Members fitted in parallel with joblib (``None`` means 1).

    Attributes
    ----------
    estimators_ : list of estimators
        The fitted members (clones), dropped members left out.
    names_ : list of str
        Their names.
    named_estimators_ : :class:`~sklearn.utils.Bunch`
        The fitted members by name.
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    n_features_in_ : int
        Features seen in ``fit``, when every member reports the same.

    See Also
    --------
    WindowStackingClassifier : A learnt combination instead of a mean.
    sklearn.ensemble.VotingClassifier : The same for one sample per row.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import TrivialWindowClassifier, WindowClassifier
    >>> from sksiam.compose import WindowVotingClassifier
    >>> rng = np.random.RandomState(0)
    >>> X = [rng.normal(size=(2, 3, 4)) + i % 2 for i in range(20)]
    >>> y = np.arange(20) % 2
    >>> vote = WindowVotingClassifier(
    ...     [("lr", WindowClassifier()), ("prior", TrivialWindowClassifier())],
    ...     weights=[3, 1],
    ... ).fit(X, y)
    >>> vote.predict(X[:4])
    array([0, 1, 0, 1])
    >>> vote.predict_proba_windows(X[:2]).shape
    (4, 2)
    """

    _parameter_constraints: dict = {
        **_BaseWindowEnsemble._parameter_constraints,
        "weights": ["array-like", None],
    }

    def __init__(
        self, estimators, *, weights=None, aggregate="mean", pos_label=1, n_jobs=None
    ):
        self.estimators = estimators
        self.weights = weights
        self.aggregate = aggregate
        self.pos_label = pos_label
        self.n_jobs = n_jobs

    def _kept_weights(self):
        if self.weights is None:
            return None
        weights = np.asarray(self.weights, dtype=float)
        if weights.shape != (len(self.estimators),):
            raise ValueError(
                f"WindowVotingClassifier: weights has {weights.size} entries but "
                f"there are {len(self.estimators)} estimators; give one weight per "
                "member."
            )
        kept = weights[[not _is_drop(e) for _, e in self.estimators]]
        if (kept < 0).any() or not np.isfinite(kept).all() or kept.sum() <= 0:
            raise ValueError(
                "WindowVotingClassifier: weights must be finite, non-negative and "
                f"not all zero over the kept members; got {list(kept)}."
            )
        return kept

    @restore_on_error
    def fit(self, X, y):
        """Fit a clone of every member on all rows of `X`.

        Parameters
        ----------
        X : window-protocol input
            Rows as the members' first steps expect them.
        y : array-like of shape (n_rows,)
            One label per row.

        Returns
        -------
        self : object
            Fitted ensemble.
        """
        self._validate_params()
        members = self._validate_members()
        self._weights = self._kept_weights()
        X = self._check_X(X, reset=True)
        y = self._check_y(X, y)
        self.classes_ = np.unique(y)
        fitted = Parallel(n_jobs=self.n_jobs)(
            delayed(_fit_one)(clone(est), X, y) for _, est in members
        )
        self._set_members([n for n, _ in members], fitted)
        return self

    def _proba_windows(self, X):
        probas, rows = self._member_windows(X)
        return self._combine(probas, None), rows

    def _combine(self, probas, side):
        return np.average(np.stack(probas), axis=0, weights=self._weights)


class WindowStackingClassifier(_BaseWindowEnsemble):
    """Stacking of window-protocol detectors, learnt on out-of-fold windows.

    ``fit`` splits the training rows with `cv` (rows, not windows, so every
    window of an instance stays on one side; by default one supertrial out
    at a time), fits a clone of every member on each inner training fold and
    predicts the windows of the held-out rows. These out-of-fold window
    probabilities (the positive class only for a binary problem) are the
    meta features of a final estimator fitted on every training window,
    labelled with its row's label. The members are then refitted on all
    training rows. At predict time the members' window probabilities go
    through the final estimator, and rows aggregate their windows as
    ``aggregate`` says.

    Parameters
    ----------
    estimators : list of (str, estimator)
        The members, as in :class:`WindowVotingClassifier` (``"drop"`` leaves
        one out; all must cut the same windows).
    final_estimator : classifier, default=None
        Fitted on the window meta features; needs ``predict_proba``. None
        means :class:`~sklearn.linear_model.LogisticRegression`.
    cv : int, cross-validation generator or iterable, default=None
        Inner folds over the training rows. None means
        :class:`~sksiam.model_selection.LeaveOneSupertrialOut`, which reads
        the ``supertrial`` column of X; an int means that many stratified
        folds. The test folds must be a partition of the rows.
    passthrough_side : bool, default=False
        Whether the final estimator also gets the side features of X (its
        ``side_features`` column as given to the ensemble, see
        :func:`sksiam.utils.check_side_features`), appended to the meta
        features.
    aggregate : {"mean", "majority", "any"}, default="mean"
        How window probabilities become a row probability; see
        :func:`~sksiam.classification.aggregate_rows`.
    pos_label : int, str or bool, default=1
        The erroneous class, whose largest window probability
        ``aggregate="any"`` takes (a row is erroneous as soon as one of its
        windows is); read by nothing else.
    n_jobs : int, default=None
        Member fits (every inner fold and the final refits) run in parallel
        with joblib (``None`` means 1).

    Attributes
    ----------
    estimators_ : list of estimators
        The members (clones) fitted on all training rows.
    names_ : list of str
        Their names.
    named_estimators_ : :class:`~sklearn.utils.Bunch`
        The fitted members by name.
    final_estimator_ : classifier
        The final estimator fitted on the out-of-fold meta features.
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    n_side_features_ : int
        Side features passed to the final estimator (0 unless
        ``passthrough_side``).
    n_features_in_ : int
        Features seen in ``fit``, when every member reports the same.

    See Also
    --------
    WindowVotingClassifier : A fixed weighted mean instead.
    sklearn.ensemble.StackingClassifier : The same for one sample per row.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> from sksiam.classification import TrivialWindowClassifier, WindowClassifier
    >>> from sksiam.compose import WindowStackingClassifier
    >>> rng = np.random.RandomState(0)
    >>> X = pd.DataFrame({
    ...     "supertrial": np.arange(30) % 3 + 1,
    ...     "kinematics": [rng.normal(size=(2, 3, 4)) + i % 2 for i in range(30)],
    ... })
    >>> y = np.arange(30) % 2
    >>> stack = WindowStackingClassifier(
    ...     [("lr", WindowClassifier()), ("prior", TrivialWindowClassifier())]
    ... ).fit(X, y)
    >>> stack.predict(X.head(4))
    array([0, 1, 0, 1])
    >>> stack.final_estimator_.coef_.shape
    (1, 2)
    """

    _parameter_constraints: dict = {
        **_BaseWindowEnsemble._parameter_constraints,
        "final_estimator": [HasMethods(["fit", "predict_proba"]), None],
        "cv": ["cv_object"],
        "passthrough_side": ["boolean"],
    }

    def __init__(
        self,
        estimators,
        final_estimator=None,
        *,
        cv=None,
        passthrough_side=False,
        aggregate="mean",
        pos_label=1,
        n_jobs=None,
    ):
        self.estimators = estimators
        self.final_estimator = final_estimator
        self.cv = cv
        self.passthrough_side = passthrough_side
        self.aggregate = aggregate
        self.pos_label = pos_label
        self.n_jobs = n_jobs

    def _meta_features(self, probas):
        # Binary: the two columns of a member sum to one; keep the positive one.
        if len(self.classes_) == 2:
            probas = [p[:, 1:] for p in probas]
        return np.hstack(probas)

    def _with_side(self, meta, side, *, fitting):
        if not self.passthrough_side:
            return meta
        if side is not None and not fitting and side.shape[1] != self.n_side_features_:
            raise ValueError(
                f"WindowStackingClassifier: the windows carry {side.shape[1]} side "
                f"features, but it was fitted with {self.n_side_features_}."
            )
        if side is None:
            raise ValueError(
                "WindowStackingClassifier(passthrough_side=True): X carries no side "
                "features (no 'side_features' column); add a step that makes them "
                "before the ensemble, or set passthrough_side=False."
            )
        if fitting:
            self.n_side_features_ = side.shape[1]
        return np.hstack([meta, side])

    @restore_on_error
    def fit(self, X, y):
        """Fit the final estimator on out-of-fold windows, then every member.

        Parameters
        ----------
        X : window-protocol input
            Rows as the members' first steps expect them; a DataFrame with a
            ``supertrial`` column for the default `cv`.
        y : array-like of shape (n_rows,)
            One label per row.

        Returns
        -------
        self : object
            Fitted ensemble.
        """
        self._validate_params()
        members = self._validate_members()
        names = [n for n, _ in members]
        X = self._check_X(X, reset=True)
        y = self._check_y(X, y)
        self.classes_ = np.unique(y)
        cv = check_cv(
            LeaveOneSupertrialOut() if self.cv is None else self.cv, y, classifier=True
        )
        folds = list(cv.split(X, y))
        n_rows = _num_samples(X)
        tested = np.sort(np.concatenate([test for _, test in folds]))
        if not np.array_equal(tested, np.arange(n_rows)):
            raise ValueError(
                "WindowStackingClassifier: the test folds of cv must be a partition "
                "of the training rows (every row held out exactly once), so that "
                "every window gets one out-of-fold prediction."
            )
        for k, (train, _) in enumerate(folds):
            held = np.unique(y[train])
            if len(held) < len(self.classes_):
                raise ValueError(
                    f"WindowStackingClassifier: the training rows of inner fold {k} "
                    f"of cv hold the classes {held.tolist()} only, not all of "
                    f"{self.classes_.tolist()}, so its members cannot learn them; "
                    "give cv fewer folds or fit on more rows (under a GestureRouter, "
                    "a key with few instances)."
                )
        # Fold-major: job k is fold k // n_members, member k % n_members.
        jobs = [(est, train, test) for train, test in folds for _, est in members]
        results = Parallel(n_jobs=self.n_jobs)(
            delayed(_fit_predict_windows)(
                clone(est),
                _safe_indexing(X, train),
                y[train],
                _safe_indexing(X, test),
            )
            for est, train, test in jobs
        )
        probas, rows_list = [], []
        for m, name in enumerate(names):
            fold_probas, fold_rows = [], []
            for k, (_, test) in enumerate(folds):
                proba, rows, classes = results[k * len(members) + m]
                self._check_classes(name, classes, f" fitted on inner fold {k} of cv")
                fold_probas.append(proba)
                fold_rows.append(test[rows])
            # Back to row order: the windows of a row stay in order (stable sort).
            rows = np.concatenate(fold_rows)
            order = np.argsort(rows, kind="stable")
            probas.append(np.concatenate(fold_probas)[order])
            rows_list.append(rows[order])
        rows = self._same_windows(names, rows_list, "the held-out rows")
        side = check_side_features(X, rows) if self.passthrough_side else None
        meta = self._with_side(self._meta_features(probas), side, fitting=True)
        if not self.passthrough_side:
            self.n_side_features_ = 0
        final = self.final_estimator
        final = LogisticRegression() if final is None else clone(final)
        self.final_estimator_ = final.fit(meta, y[rows])
        fitted = Parallel(n_jobs=self.n_jobs)(
            delayed(_fit_one)(clone(est), X, y) for _, est in members
        )
        self._set_members(names, fitted)
        return self

    def _proba_windows(self, X):
        probas, rows = self._member_windows(X)
        side = (
            check_side_features(X, rows, n_side=self.n_side_features_)
            if self.passthrough_side
            else None
        )
        return self._combine(probas, side), rows

    def _combine(self, probas, side):
        meta = self._with_side(self._meta_features(probas), side, fitting=False)
        proba = self.final_estimator_.predict_proba(meta)
        out = np.zeros((len(proba), len(self.classes_)))
        out[:, np.searchsorted(self.classes_, self.final_estimator_.classes_)] = proba
        return out
