"""The data containers that travel through a sksiam pipeline.

A sksiam pipeline moves *rows* (gesture instances) from step to step. Each row
carries one numeric array in the ``kinematics`` column of a pandas DataFrame:

* before windowing, a sequence of shape ``(n_frames, n_channels)``;
* after :class:`~sksiam.transformations.SlidingWindows`, a stack of windows of
  shape ``(n_windows, n_channels, window)``.

The other columns (``trial``, ``task``, ``gesture``, ``supertrial``, ...) pass
through every transformer untouched, so that splitters and the
:class:`~sksiam.compose.GestureRouter` can read them at the end of a pipeline.

*Side features* travel beside the windows: the ``side_features`` column holds,
for each row, a 2-D array ``(n_windows, n_side)`` with one line per window
(context, window statistics, random-kernel features, ...), made by the
transformers that add them (:class:`~sksiam.transformations.WindowContext`,
:class:`~sksiam.transformations.WindowStatistics`, ...). Each such step
appends its columns to those already there; the final estimator reads them
with the windows (:func:`check_side_features`).

Plain containers are accepted as well:

* a list (or 1-D object array) of such arrays, one per row;
* for window consumers, a 3-D numeric array ``(n_rows, n_channels, window)``
  (one window per row) or a 2-D numeric array ``(n_rows, n_features)`` (one
  single-channel window per row), which is what scikit-learn's own tools pass.
"""

import numpy as np
import pandas as pd
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import _num_samples, column_or_1d

__all__ = [
    "KINEMATICS",
    "SIDE_FEATURES",
    "add_side_features",
    "side_feature_names",
    "check_side_features",
    "get_sequences",
    "replace_sequences",
    "check_windows",
    "window_rows",
]

KINEMATICS = "kinematics"
SIDE_FEATURES = "side_features"


def get_sequences(X, *, name="X"):
    """Return the per-row arrays of `X` as a list.

    Parameters
    ----------
    X : DataFrame with a ``kinematics`` column, or list of arrays
        The rows.
    name : str, default="X"
        Name used in error messages.

    Returns
    -------
    sequences : list of ndarray
        One array per row, in row order.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.utils import get_sequences
    >>> [s.shape for s in get_sequences([np.zeros((4, 2)), np.zeros((3, 2))])]
    [(4, 2), (3, 2)]
    """
    if isinstance(X, pd.DataFrame):
        if KINEMATICS not in X.columns:
            raise ValueError(
                f"{name} is a DataFrame without a {KINEMATICS!r} column; got columns "
                f"{list(X.columns)[:10]}. Load data with sksiam.datasets.load_jigsaws "
                "or make_surgical_kinematics."
            )
        seqs = list(X[KINEMATICS].to_numpy())
    elif isinstance(X, np.ndarray) and X.dtype != object:
        raise TypeError(
            f"{name} is a numeric array of shape {X.shape}; expected a DataFrame "
            f"with a {KINEMATICS!r} column or a list of per-row arrays."
        )
    elif isinstance(X, (list, tuple, np.ndarray)):
        seqs = list(X)
    else:
        raise TypeError(
            f"{name} must be a DataFrame with a {KINEMATICS!r} column or a list of "
            f"arrays; got {type(X).__name__}."
        )
    out = []
    for i, s in enumerate(seqs):
        if np.iscomplexobj(s):
            # A float cast would drop the imaginary part with only a warning.
            raise ValueError(
                f"{name}: row {i} holds complex numbers; complex data is not supported."
            )
        try:
            a = np.asarray(s, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}: row {i} does not hold a numeric array.") from exc
        out.append(a)
    return out


def replace_sequences(X, sequences):
    """Return a container like `X` whose rows hold `sequences`.

    A DataFrame keeps its index and every other column; anything else becomes a
    list of arrays.

    Parameters
    ----------
    X : DataFrame or list of arrays
        The input container.
    sequences : list of ndarray
        One new array per row of `X`.

    Returns
    -------
    X_new : DataFrame or list of ndarray
        Same kind of container as `X`.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.utils import replace_sequences
    >>> out = replace_sequences([np.zeros((4, 2))], [np.ones((2, 2))])
    >>> out[0].shape
    (2, 2)
    """
    if isinstance(X, pd.DataFrame):
        X_new = X.copy(deep=False)
        col = pd.Series(list(sequences), index=X.index, dtype=object)
        X_new[KINEMATICS] = col
        return X_new
    return list(sequences)


def _holds_stacks(X):
    """Whether `X` is a container of per-row arrays (window stacks or not).

    A DataFrame with a ``kinematics`` column, or a list / object array whose
    items are numpy arrays of two or more dimensions, is a container of rows:
    ``check_windows`` then insists on (n_windows, n_channels, window) stacks and
    names the row that is not one, instead of reading a list of equal-length
    sequences as one 3-D array with its axes the wrong way round.
    """
    if isinstance(X, pd.DataFrame):
        return KINEMATICS in X.columns
    if isinstance(X, (list, tuple)) or (
        isinstance(X, np.ndarray) and X.dtype == object and X.ndim == 1
    ):
        return len(X) > 0 and all(isinstance(x, np.ndarray) and x.ndim >= 2 for x in X)
    return False


def _is_numeric_array(X):
    return isinstance(X, np.ndarray) and X.dtype != object and X.ndim in (2, 3)


def check_windows(X, *, n_channels=None, window=None, name="X", dtype=np.float32):
    """Validate window-protocol input and flatten it into one array of windows.

    Parameters
    ----------
    X : DataFrame, list of 3-D arrays, or 2-D / 3-D numeric array
        Rows of window stacks (see the module docstring).
    n_channels, window : int, default=None
        Expected channel count and window length (from a fitted model); a
        mismatch raises a ``ValueError`` saying what was expected and what came.
    name : str, default="X"
        Name used in error messages.
    dtype : numpy dtype, default=np.float32
        dtype of the returned windows.

    Returns
    -------
    windows : ndarray of shape (n_windows, n_channels, window)
        All windows, row after row.
    rows : ndarray of shape (n_windows,)
        Index (0-based position) of the row each window came from;
        non-decreasing.
    n_rows : int
        Number of rows.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.utils import check_windows
    >>> W, rows, n = check_windows([np.zeros((2, 3, 5)), np.zeros((1, 3, 5))])
    >>> W.shape, rows.tolist(), n
    ((3, 3, 5), [0, 0, 1], 2)
    """
    if hasattr(X, "__array__") and not isinstance(X, (pd.DataFrame, list, tuple)):
        X = np.asarray(X)
    if _is_numeric_array(X):
        W = X[:, None, :] if X.ndim == 2 else X
        W = np.asarray(W, dtype=dtype)
        rows = np.arange(W.shape[0])
        n_rows = W.shape[0]
        if n_rows == 0:
            raise ValueError(f"{name} holds no rows (shape {X.shape}).")
    else:
        stacks = get_sequences(X, name=name)
        if len(stacks) == 0:
            raise ValueError(f"{name} holds no rows.")
        for i, s in enumerate(stacks):
            if s.ndim != 3:
                raise ValueError(
                    f"{name}: row {i} holds an array of shape {s.shape}; the window "
                    "protocol expects a stack of shape (n_windows, n_channels, "
                    "window). Put sksiam.transformations.SlidingWindows before this "
                    "estimator."
                )
            if s.shape[0] == 0:
                raise ValueError(f"{name}: row {i} holds no window.")
        shapes = {s.shape[1:] for s in stacks}
        if len(shapes) > 1:
            raise ValueError(
                f"{name}: rows hold windows of different shapes {sorted(shapes)}; "
                "every window must have the same (n_channels, window)."
            )
        W = np.concatenate(stacks, axis=0).astype(dtype, copy=False)
        counts = np.array([s.shape[0] for s in stacks])
        rows = np.repeat(np.arange(len(stacks)), counts)
        n_rows = len(stacks)
    if n_channels is not None and W.shape[1] != n_channels:
        raise ValueError(
            f"{name} has windows with {W.shape[1]} channels, but this model was "
            f"fitted on windows with {n_channels} channels."
        )
    if window is not None and W.shape[2] != window:
        raise ValueError(
            f"{name} has windows of length {W.shape[2]}, but this model was fitted "
            f"on windows of length {window}."
        )
    if not np.isfinite(W).all():
        bad = int(rows[np.flatnonzero(~np.isfinite(W).reshape(len(W), -1).all(1))[0]])
        raise ValueError(
            f"{name} contains NaN or infinity (first in row {bad}); clean or impute "
            "the kinematics first."
        )
    return W, rows, n_rows


def window_rows(X):
    """Return, for each window of `X`, the position of the row it came from.

    Parameters
    ----------
    X : window-protocol input
        See :func:`check_windows`.

    Returns
    -------
    rows : ndarray of shape (n_windows,)
        Row position (0-based) of every window, in the order that
        ``predict_windows`` answers.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.utils import window_rows
    >>> window_rows([np.zeros((2, 3, 5)), np.zeros((1, 3, 5))]).tolist()
    [0, 0, 1]
    """
    if not _holds_stacks(X):
        # One window per row, as the window classifiers read such input
        # (numeric arrays, lists of lists, tabular DataFrames).
        return np.arange(_num_samples(X))
    stacks = get_sequences(X)
    counts = np.array([np.asarray(s).shape[0] for s in stacks], dtype=int)
    return np.repeat(np.arange(len(stacks)), counts)


def _check_row_labels(y, n_rows, owner):
    """`y` as a 1-d array of class labels, one per row of an input of `n_rows`.

    `owner` (the estimator's class name) says who needs the labels when `y`
    is None.
    """
    if y is None:
        raise ValueError(f"{owner} requires y to be passed, but the target y is None.")
    y = column_or_1d(np.asarray(y), warn=True)
    if len(y) != n_rows:
        raise ValueError(
            f"X has {n_rows} rows but y has {len(y)} labels; give one label per "
            "row (gesture instance)."
        )
    check_classification_targets(y)
    return y


def check_side_features(X, rows, *, n_side=None, name="X"):
    """Return the side features of every window of `X`, or None if it has none.

    Parameters
    ----------
    X : window-protocol input
        Rows of window stacks; only a DataFrame can carry side features (in
        its ``side_features`` column).
    rows : ndarray of shape (n_windows,)
        Row position of every window, as :func:`check_windows` returns.
    n_side : int, default=None
        Expected number of side features (from a fitted model): a mismatch,
        or side features missing where a model was fitted with some, raises
        a ``ValueError``. ``0`` expects none.
    name : str, default="X"
        Name used in error messages.

    Returns
    -------
    side : ndarray of shape (n_windows, n_side) or None
        Float32 side features, row after row, aligned with the windows.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> from sksiam.utils import check_side_features, check_windows
    >>> X = pd.DataFrame({"kinematics": [np.zeros((2, 1, 3))],
    ...                   "side_features": [np.array([[0.0], [1.0]])]})
    >>> _, rows, _ = check_windows(X)
    >>> check_side_features(X, rows).tolist()
    [[0.0], [1.0]]
    """
    side = None
    if isinstance(X, pd.DataFrame) and SIDE_FEATURES in X.columns:
        arrays = list(X[SIDE_FEATURES].to_numpy())
        counts = np.bincount(rows, minlength=len(arrays))
        for i, a in enumerate(arrays):
            a = np.asarray(a)
            if a.ndim != 2 or a.shape[0] != counts[i]:
                raise ValueError(
                    f"{name}: row {i} holds side features of shape {a.shape}, but "
                    f"it has {counts[i]} windows; side features must be "
                    "(n_windows, n_side), one line per window."
                )
        widths = {np.asarray(a).shape[1] for a in arrays}
        if len(widths) > 1:
            raise ValueError(
                f"{name}: rows hold different numbers of side features "
                f"{sorted(widths)}."
            )
        side = np.concatenate(arrays, axis=0).astype(np.float32, copy=False)
        if not np.isfinite(side).all():
            bad = int(rows[np.flatnonzero(~np.isfinite(side).all(axis=1))[0]])
            raise ValueError(
                f"{name}: the side features hold NaN or infinity (first in row {bad})."
            )
    if n_side is not None:
        got = 0 if side is None else side.shape[1]
        if got != n_side:
            raise ValueError(
                f"{name} carries {got} side features per window, but this model "
                f"was fitted with {n_side}; use the same feature steps as in fit."
            )
    return side


def add_side_features(X, features):
    """Return `X` with `features` appended to its side features.

    Parameters
    ----------
    X : DataFrame or list of arrays
        Rows of window stacks. A list becomes a DataFrame with a
        ``kinematics`` column, since only a DataFrame carries side features.
    features : list of ndarray
        One ``(n_windows, k)`` array per row.

    Returns
    -------
    X_new : DataFrame
        `X` with ``side_features`` holding the old side features (if any)
        followed by `features`, row by row.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.utils import add_side_features
    >>> X = add_side_features([np.zeros((2, 1, 3))], [np.ones((2, 1))])
    >>> X = add_side_features(X, [np.zeros((2, 2))])
    >>> X["side_features"][0].tolist()
    [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    """
    if not isinstance(X, pd.DataFrame):
        X = pd.DataFrame({KINEMATICS: pd.Series(list(get_sequences(X)), dtype=object)})
    features = [np.asarray(f, dtype=float) for f in features]
    if SIDE_FEATURES in X.columns:
        old = list(X[SIDE_FEATURES].to_numpy())
        features = [
            np.concatenate([np.asarray(o, dtype=float), f], axis=1)
            for o, f in zip(old, features, strict=True)
        ]
    X_new = X.copy(deep=False)
    X_new[SIDE_FEATURES] = pd.Series(features, index=X.index, dtype=object)
    return X_new


def side_feature_names(input_features, n_side_in, new_names):
    """Names of the side features after a step that appends `new_names`.

    Parameters
    ----------
    input_features : array-like of str or None
        Names of the incoming side features; ``None`` means ``side0, side1,
        ...``.
    n_side_in : int
        Side features the rows carried when the step was fitted.
    new_names : list of str
        Names of the features the step appends.

    Returns
    -------
    names : ndarray of str objects
        The incoming names, then `new_names`.

    Examples
    --------
    >>> from sksiam.utils import side_feature_names
    >>> side_feature_names(None, 2, ["score"]).tolist()
    ['side0', 'side1', 'score']
    """
    if input_features is None or (n_side_in == 0 and len(input_features)):
        # Without side features in fit, what a Pipeline hands on are the
        # channel names of the step before (SlidingWindows, a scaler).
        input_features = [f"side{i}" for i in range(n_side_in)]
    elif len(input_features) != n_side_in:
        raise ValueError(
            f"input_features has {len(input_features)} names; the rows carried "
            f"{n_side_in} side features in fit."
        )
    return np.asarray([*input_features, *new_names], dtype=object)
