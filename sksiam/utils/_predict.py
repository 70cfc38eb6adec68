"""Window predictions from any fitted estimator, pipeline or search."""

import numpy as np
from sklearn.pipeline import Pipeline

from ._windows import window_rows

__all__ = ["predict_proba_windows", "predict_windows"]


def _resolve_window_estimator(estimator, X):
    """Return the window-protocol estimator inside `estimator` and `X` as it sees it.

    A window-protocol estimator (one with ``predict_windows``) is returned as
    is; a Pipeline transforms `X` through all its steps but the last and
    recurses into the last; a fitted search (anything with ``best_estimator_``)
    recurses into its best estimator.
    """
    est = estimator
    while True:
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
            "whose last step has them, and has no best_estimator_ (a search "
            "fitted with refit=True)."
        )


def predict_windows(estimator, X):
    """Predicted label of every window, from any fitted window-protocol model.

    Works with an estimator that follows the window protocol, a
    :class:`~sklearn.pipeline.Pipeline` whose last step does (`X` is
    transformed through all other steps first, so `X` may hold raw
    sequences), and a fitted search such as
    :class:`~sklearn.model_selection.GridSearchCV` (through its
    ``best_estimator_``), nested in any order.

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
