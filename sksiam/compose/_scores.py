"""CrossFitScores: a detector's window scores as a side feature, cross-fitted."""

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context, clone
from sklearn.model_selection import check_cv
from sklearn.utils import _safe_indexing
from sklearn.utils._metadata_requests import (
    MetadataRouter,
    MethodMapping,
    _routing_enabled,
    process_routing,
)
from sklearn.utils._param_validation import HasMethods
from sklearn.utils.validation import (
    _check_method_params,
    _num_samples,
    check_is_fitted,
)

from ..model_selection import LeaveOneSupertrialOut
from ..transformations._base import _RowsOutputMixin
from ..utils import (
    add_side_features,
    check_side_features,
    side_feature_names,
    window_rows,
)
from ..utils._fitting import restore_on_error
from ..utils._predict import predict_proba_windows
from ._streams import detector_stream

__all__ = ["CrossFitScores"]


def _positive(estimator, proba, pos_label):
    classes = np.asarray(estimator.classes_)
    col = np.flatnonzero(classes == pos_label)
    if len(col) != 1:
        # A model that saw one class (e.g. no erroneous window in a fold).
        return np.full(len(proba), float(classes[0] == pos_label))
    return proba[:, col[0]]


def _scores_per_row(estimator, X, pos_label):
    """The positive-class probability of every window, one (n_windows, 1) per row."""
    proba, rows = predict_proba_windows(estimator, X)
    scores = _positive(estimator, proba, pos_label)[:, None]
    counts = np.bincount(rows, minlength=_num_samples(X))
    return np.split(scores, np.cumsum(counts)[:-1])


class CrossFitScores(_RowsOutputMixin, TransformerMixin, BaseEstimator):
    """Append a window detector's error probability to the side features.

    A step of a pipeline, after the window and side-feature steps: its
    detector scores every window, and the score becomes a side feature that
    later steps can use, e.g. :class:`~sksiam.transformations.InstanceHistory`
    for the running mean and maximum of the score over the gesture instance
    so far (causal window-score pooling), then a final detector that learns
    from the pooled scores and the context.

    In ``fit_transform`` (what a Pipeline calls while fitting) the training
    rows get *cross-fitted* scores: each from a clone of `estimator` fitted
    on the other folds of `cv`, so the next step learns from scores the
    detector gives rows it has not seen, as at test time; ``estimator_``,
    fitted on all training rows, scores in ``transform``. scikit-learn's
    ``TargetEncoder`` and ``StackingClassifier`` work the same way. Only the
    rows given to ``fit`` are ever used.

    Parameters
    ----------
    estimator : window-protocol classifier
        The detector (a sksiam classifier, or a Pipeline ending in one).
    cv : int, cross-validation generator or iterable, default=None
        Folds for the cross-fitted scores, whose test folds must hold out
        every row exactly once; ``None`` means
        :class:`~sksiam.model_selection.LeaveOneSupertrialOut` (rows of one
        supertrial together), which needs a ``supertrial`` column in X; an
        int, that many stratified folds.
    pos_label : int or str, default=1
        The class whose probability is the score.

    Attributes
    ----------
    estimator_ : estimator
        `estimator` fitted on all rows given to ``fit``.
    n_side_in_ : int
        Side features the rows carried in ``fit``.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> from sklearn.model_selection import KFold
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.compose import CrossFitScores
    >>> rng = np.random.RandomState(0)
    >>> X = [rng.normal(size=(2, 1, 4)) + i % 2 for i in range(12)]
    >>> y = np.arange(12) % 2
    >>> step = CrossFitScores(WindowClassifier(), cv=KFold(3))
    >>> Xt = step.fit_transform(X, y)
    >>> Xt["side_features"][0].shape
    (2, 1)
    >>> bool(step.transform(X)["side_features"][1][0, 0] > 0.5)
    True
    """

    _parameter_constraints: dict = {
        "estimator": [HasMethods(["fit", "predict_proba"])],
        "cv": ["cv_object"],
        "pos_label": [str, int, np.integer, bool],
    }

    def __init__(self, estimator, *, cv=None, pos_label=1):
        self.estimator = estimator
        self.cv = cv
        self.pos_label = pos_label

    def __init_subclass__(cls, auto_wrap_output_keys=None, **kwargs):
        super().__init_subclass__(auto_wrap_output_keys=auto_wrap_output_keys, **kwargs)

    def _start(self, X, y):
        if y is None:
            raise ValueError("CrossFitScores needs y, the row labels, to fit.")
        side = check_side_features(X, window_rows(X))
        self.n_side_in_ = 0 if side is None else side.shape[1]
        return np.asarray(y)

    def _splitter(self, y):
        cv = LeaveOneSupertrialOut() if self.cv is None else self.cv
        return check_cv(cv, y, classifier=True)

    def _routed(self, method, fit_params):
        """(params of estimator.fit, params of cv.split) for `method`'s call.

        With scikit-learn's metadata routing on, each goes where it was
        requested (``groups`` to the splitter, ``sample_weight`` to the
        estimator, say); without it, every parameter goes to the estimator's
        ``fit``, as before routing existed.
        """
        if not _routing_enabled():
            return fit_params, {}
        routed = process_routing(self, method, **fit_params)
        split = routed.splitter.split if method == "fit_transform" else {}
        return routed.estimator.fit, split

    def _fit_all(self, X, y, fit_params):
        self.estimator_ = clone(self.estimator).fit(X, y, **fit_params)
        classes = np.asarray(self.estimator_.classes_)
        if not np.any(classes == self.pos_label):
            raise ValueError(
                f"CrossFitScores: pos_label={self.pos_label!r} is not among the "
                f"classes {classes.tolist()} of y; set pos_label to the erroneous "
                "class."
            )

    @restore_on_error
    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y=None, **fit_params):
        """Fit `estimator` on all rows.

        Parameters
        ----------
        X : DataFrame
            Rows of window stacks (with side features, if any).
        y : array-like of shape (n_rows,)
            Row labels.
        **fit_params : dict
            Passed to ``estimator.fit``.

        Returns
        -------
        self : object
            Fitted step.
        """
        y = self._start(X, y)
        fit_params, _ = self._routed("fit", fit_params)
        self._fit_all(X, y, fit_params)
        return self

    @restore_on_error
    @_fit_context(prefer_skip_nested_validation=False)
    def fit_transform(self, X, y=None, **fit_params):
        """Fit on all rows; return `X` with cross-fitted scores appended.

        Parameters
        ----------
        X : DataFrame
            Rows of window stacks.
        y : array-like of shape (n_rows,)
            Row labels.
        **fit_params : dict
            Passed to ``estimator.fit``.

        Returns
        -------
        Xt : DataFrame
            `X` whose side features end with the cross-fitted score.
        """
        y = self._start(X, y)
        fit_params, split_params = self._routed("fit_transform", fit_params)
        cv = self._splitter(y)
        folds = list(cv.split(X, y, **split_params))
        n_rows = _num_samples(X)
        tested = np.bincount(
            np.concatenate([test for _, test in folds]).astype(int), minlength=n_rows
        )
        if np.any(tested != 1):
            never, twice = int((tested == 0).sum()), int((tested > 1).sum())
            raise ValueError(
                f"CrossFitScores: the test folds of cv={cv!r} must be a partition of "
                f"the rows (every row held out exactly once); {never} row(s) are "
                f"never held out and {twice} more than once. Use e.g. "
                "LeaveOneSupertrialOut or KFold."
            )
        # Before the folds: a pos_label that y lacks is refused at once.
        self._fit_all(X, y, fit_params)
        per_row = [None] * n_rows
        for k, (train, test) in enumerate(folds):
            try:
                est = clone(self.estimator).fit(
                    _safe_indexing(X, train),
                    y[train],
                    **_check_method_params(X, fit_params, train),
                )
            except ValueError as exc:
                classes = np.unique(y[train]).tolist()
                raise ValueError(
                    f"CrossFitScores: the model of fold {k} of cv (training rows "
                    f"with the classes {classes}) could not be fitted: {exc}"
                ) from exc
            X_test = _safe_indexing(X, test)
            for i, s in zip(
                test, _scores_per_row(est, X_test, self.pos_label), strict=True
            ):
                per_row[i] = s
        return add_side_features(X, per_row)

    def transform(self, X):
        """Append the score of ``estimator_`` to every window's side features.

        Parameters
        ----------
        X : DataFrame
            Rows of window stacks.

        Returns
        -------
        Xt : DataFrame
            `X` whose side features end with the score.
        """
        check_is_fitted(self)
        check_side_features(X, window_rows(X), n_side=self.n_side_in_)
        return add_side_features(X, _scores_per_row(self.estimator_, X, self.pos_label))

    def get_feature_names_out(self, input_features=None):
        """The incoming side-feature names, then ``"score"``.

        Parameters
        ----------
        input_features : array-like of str, default=None
            Names of the incoming side features.

        Returns
        -------
        names : ndarray of str objects
        """
        check_is_fitted(self)
        return side_feature_names(input_features, self.n_side_in_, ["score"])

    def stream(self):
        """The streaming form: the score of one window at a time.

        Returns
        -------
        stream : object
            With ``reset()`` and ``push(stack, side, *, new_instance,
            context)``, as the side-feature steps of
            :mod:`sksiam.transformations` have.
        """
        check_is_fitted(self)
        return _ScoreStream(self)

    def get_metadata_routing(self):
        """Get metadata routing of this object.

        See scikit-learn's metadata routing user guide for how the routing
        mechanism works.

        Returns
        -------
        routing : MetadataRouter
            ``fit`` and ``fit_transform`` route to the ``fit`` of
            `estimator` (the model on all rows and every fold's model);
            ``fit_transform`` also routes to the ``split`` of `cv`.
        """
        return (
            MetadataRouter(owner=self)
            .add(
                estimator=self.estimator,
                method_mapping=MethodMapping()
                .add(caller="fit", callee="fit")
                .add(caller="fit_transform", callee="fit"),
            )
            .add(
                splitter=self._splitter(None),
                method_mapping=MethodMapping().add(
                    caller="fit_transform", callee="split"
                ),
            )
        )

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.input_tags.three_d_array = True
        tags.target_tags.required = True
        return tags


class _ScoreStream:
    def __init__(self, step):
        self.pos_label = step.pos_label
        self.estimator = step.estimator_
        self.detector = detector_stream(step.estimator_, owner="CrossFitScores")

    def reset(self):
        self.detector.reset()

    def check_context(self, context):
        self.detector.check_context(context)

    def push(self, stack, side, *, new_instance, context):
        proba = self.detector.push(
            stack, side, new_instance=new_instance, context=context
        )
        score = _positive(self.estimator, proba, self.pos_label)[:, None]
        return score if side is None else np.concatenate([side, score], axis=1)
