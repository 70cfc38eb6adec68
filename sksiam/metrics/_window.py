"""Window-level metrics: every window carries the label of its row.

The paper (Li et al., ICRA 2022) scores error detectors per *window*: each
window of a gesture instance inherits the instance's label (erroneous or
normal) and the detector's prediction for that window is compared with it.
These functions take the labels per row, the predictions per window and the
row of every window (:func:`sksiam.utils.window_rows`), expand the labels (and
the row weights, ``sample_weight``) to the windows and call the matching
scikit-learn metric.
"""

from numbers import Real

import numpy as np
import pandas as pd
from sklearn.metrics import (
    average_precision_score,
    balanced_accuracy_score,
    f1_score,
    matthews_corrcoef,
    precision_score,
    recall_score,
    roc_auc_score,
)
from sklearn.utils._param_validation import Options, StrOptions, validate_params
from sklearn.utils.validation import _check_sample_weight

__all__ = [
    "expand_to_windows",
    "window_average_precision_score",
    "window_balanced_accuracy_score",
    "window_f1_score",
    "window_matthews_corrcoef",
    "window_precision_score",
    "window_recall_score",
    "window_roc_auc_score",
]


_POS_LABEL = [Real, str, "boolean"]
_ZERO_DIVISION = [Options(Real, {0.0, 1.0}), "nan", StrOptions({"warn"})]


def _constraints(scores, **more):
    """validate_params constraints of a window metric (`scores` per window)."""
    return validate_params(
        {
            "y_true": ["array-like"],
            scores: ["array-like"],
            "rows": ["array-like"],
            "sample_weight": ["array-like", None],
        }
        | more,
        prefer_skip_nested_validation=True,
    )


def _check_rows(rows, n_rows, *, name="rows"):
    rows = np.asarray(rows)
    if rows.ndim != 1:
        raise ValueError(
            f"{name} must be 1-D (the row of every window); got shape {rows.shape}."
        )
    if rows.dtype.kind not in "iu":
        raise ValueError(
            f"{name} must hold integer row positions (as sksiam.utils.window_rows "
            f"returns); got dtype {rows.dtype}."
        )
    if len(rows) and (rows.min() < 0 or rows.max() >= n_rows):
        raise ValueError(
            f"{name} holds row positions from {rows.min()} to {rows.max()}, but "
            f"there are {n_rows} rows; every position must be in [0, {n_rows})."
        )
    return rows


def _window_sample_weight(sample_weight, rows, n_rows, *, rows_of, owner=None):
    """Check one weight per row and give every window its row's weight.

    The one place where row weights become window weights: the window
    metrics and the window scorers call it. `rows` must be checked already;
    `rows_of` names what the rows are rows of (``"y_true"``, ``"X"``) and
    `owner` prefixes the message. Non-finite, negative and all-zero weights
    are refused by scikit-learn's own check.
    """
    if sample_weight is None:
        return None
    weight = np.asarray(sample_weight)
    if weight.ndim != 1 or len(weight) != n_rows:
        raise ValueError(
            f"{owner + ': ' if owner else ''}sample_weight must hold one weight "
            f"per row of {rows_of} ({n_rows} rows); got shape {weight.shape}."
        )
    # The length is checked above with a clearer message; `weight` stands in
    # for the n_rows samples whose count _check_sample_weight wants.
    weight = _check_sample_weight(weight, weight, ensure_non_negative=True)
    return weight[rows]


@validate_params(
    {"values": ["array-like"], "rows": ["array-like"]},
    prefer_skip_nested_validation=True,
)
def expand_to_windows(values, rows):
    """Give every window the value of its row.

    Parameters
    ----------
    values : array-like of shape (n_rows,)
        One value per row: a label, a gesture, a surgeon, ...
    rows : array-like of int of shape (n_windows,)
        Row position of every window, as :func:`sksiam.utils.window_rows`
        returns.

    Returns
    -------
    window_values : ndarray of shape (n_windows,)
        ``values[rows]``.

    Examples
    --------
    >>> from sksiam.metrics import expand_to_windows
    >>> expand_to_windows([0, 1], [0, 0, 0, 1, 1]).tolist()
    [0, 0, 0, 1, 1]
    """
    values = np.asarray(values)
    if values.ndim != 1:
        raise ValueError(
            f"values must be 1-D (one value per row); got shape {values.shape}."
        )
    return values[_check_rows(rows, len(values))]


def _window_targets(y_true, y_windows, rows, *, what, sample_weight=None):
    """Check the inputs; return the labels, `y_windows` and weights per window."""
    y_true = np.asarray(y_true)
    if y_true.ndim != 1:
        raise ValueError(
            f"y_true must be 1-D (one label per row); got shape {y_true.shape}."
        )
    y_windows = np.asarray(y_windows)
    if y_windows.ndim != 1:
        raise ValueError(
            f"{what} must be 1-D (one value per window); got shape "
            f"{y_windows.shape}."
            + (
                " Pass the positive-class column of the probabilities."
                if y_windows.ndim == 2
                else ""
            )
        )
    rows = _check_rows(rows, len(y_true))
    if len(rows) != len(y_windows):
        raise ValueError(
            f"{what} has {len(y_windows)} windows but rows has {len(rows)}; give "
            "the row of every window."
        )
    weight = _window_sample_weight(sample_weight, rows, len(y_true), rows_of="y_true")
    return y_true[rows], y_windows, weight


def _check_pos_label(y_true, pos_label, what):
    """Refuse a `pos_label` that is not one of two labels of `y_true`.

    As scikit-learn's F1 does: with the default ``pos_label=1`` and labels
    such as ``"erroneous"`` / ``"normal"`` every score would silently be 0.
    """
    labels = pd.unique(np.asarray(y_true, dtype=object))
    if len(labels) == 2 and not any(label == pos_label for label in labels):
        raise ValueError(
            f"{what}: pos_label={pos_label!r} is not one of the labels of y_true "
            f"{sorted(labels.tolist(), key=str)}; set pos_label to the erroneous "
            "one."
        )


def _binarize(y_true_windows, pos_label, metric):
    labels = np.unique(y_true_windows)
    if len(labels) > 2:
        raise ValueError(
            f"{metric} needs binary labels; y_true holds {len(labels)} classes "
            f"{labels.tolist()[:10]}."
        )
    _check_pos_label(labels, pos_label, metric)
    return (y_true_windows == pos_label).astype(int)


@_constraints("y_pred_windows", pos_label=_POS_LABEL, zero_division=_ZERO_DIVISION)
def window_f1_score(
    y_true,
    y_pred_windows,
    rows,
    *,
    pos_label=1,
    sample_weight=None,
    zero_division="warn",
):
    """F1 score of the positive class over windows.

    Each window is labelled with its row's label. Pooling the windows of
    several gestures gives the paper's "micro F1" over gestures: the true
    positives, false positives and false negatives of the positive class are
    summed over gestures. (This is not scikit-learn's ``average="micro"`` over
    *classes*, which equals accuracy for a binary problem.)

    Parameters
    ----------
    y_true : array-like of shape (n_rows,)
        True label of every row (gesture instance).
    y_pred_windows : array-like of shape (n_windows,)
        Predicted label of every window.
    rows : array-like of int of shape (n_windows,)
        Row position of every window (:func:`sksiam.utils.window_rows`).
    pos_label : int or str, default=1
        The positive class: 1, erroneous, in JIGSAWS.
    sample_weight : array-like of shape (n_rows,), default=None
        Weight of every row, given to each of its windows (the metric sees
        ``sample_weight[rows]``); finite, non-negative and not all zero.
        ``None`` weighs every window 1.
    zero_division : {"warn", 0.0, 1.0, np.nan}, default="warn"
        Value when F1 is undefined (no positive window, none predicted); see
        :func:`sklearn.metrics.f1_score`.

    Returns
    -------
    f1 : float
        F1 score over windows.

    See Also
    --------
    window_report : Per-gesture table of window F1, precision and recall.
    sklearn.metrics.f1_score : Instance-level F1 (one prediction per row).

    Examples
    --------
    Two rows, the first erroneous with three windows, the second normal with
    two; one window of each is predicted wrongly, so TP=2, FN=1, FP=1:

    >>> from sksiam.metrics import window_f1_score
    >>> window_f1_score([1, 0], [1, 1, 0, 1, 0], [0, 0, 0, 1, 1])
    0.666...

    Weight 2 on the normal row counts its wrongly flagged window twice
    (FP=2, so F1 = 4/7):

    >>> window_f1_score(
    ...     [1, 0], [1, 1, 0, 1, 0], [0, 0, 0, 1, 1], sample_weight=[1, 2]
    ... )
    0.571...
    """
    yt, yp, sw = _window_targets(
        y_true, y_pred_windows, rows, what="y_pred_windows", sample_weight=sample_weight
    )
    return float(
        f1_score(
            yt, yp, pos_label=pos_label, sample_weight=sw, zero_division=zero_division
        )
    )


@_constraints("y_pred_windows", pos_label=_POS_LABEL, zero_division=_ZERO_DIVISION)
def window_precision_score(
    y_true,
    y_pred_windows,
    rows,
    *,
    pos_label=1,
    sample_weight=None,
    zero_division="warn",
):
    """Precision of the positive class over windows.

    Parameters
    ----------
    y_true : array-like of shape (n_rows,)
        True label of every row.
    y_pred_windows : array-like of shape (n_windows,)
        Predicted label of every window.
    rows : array-like of int of shape (n_windows,)
        Row position of every window.
    pos_label : int or str, default=1
        The positive class.
    sample_weight : array-like of shape (n_rows,), default=None
        Weight of every row, given to each of its windows (the metric sees
        ``sample_weight[rows]``); finite, non-negative and not all zero.
        ``None`` weighs every window 1.
    zero_division : {"warn", 0.0, 1.0, np.nan}, default="warn"
        Value when no window is predicted positive.

    Returns
    -------
    precision : float

    Examples
    --------
    >>> from sksiam.metrics import window_precision_score
    >>> window_precision_score([1, 0], [1, 1, 0, 1, 0], [0, 0, 0, 1, 1])
    0.666...
    """
    yt, yp, sw = _window_targets(
        y_true, y_pred_windows, rows, what="y_pred_windows", sample_weight=sample_weight
    )
    return float(
        precision_score(
            yt, yp, pos_label=pos_label, sample_weight=sw, zero_division=zero_division
        )
    )


@_constraints("y_pred_windows", pos_label=_POS_LABEL, zero_division=_ZERO_DIVISION)
def window_recall_score(
    y_true,
    y_pred_windows,
    rows,
    *,
    pos_label=1,
    sample_weight=None,
    zero_division="warn",
):
    """Recall of the positive class over windows.

    Parameters
    ----------
    y_true : array-like of shape (n_rows,)
        True label of every row.
    y_pred_windows : array-like of shape (n_windows,)
        Predicted label of every window.
    rows : array-like of int of shape (n_windows,)
        Row position of every window.
    pos_label : int or str, default=1
        The positive class.
    sample_weight : array-like of shape (n_rows,), default=None
        Weight of every row, given to each of its windows (the metric sees
        ``sample_weight[rows]``); finite, non-negative and not all zero.
        ``None`` weighs every window 1.
    zero_division : {"warn", 0.0, 1.0, np.nan}, default="warn"
        Value when no window is truly positive.

    Returns
    -------
    recall : float

    Examples
    --------
    >>> from sksiam.metrics import window_recall_score
    >>> window_recall_score([1, 0], [1, 1, 0, 1, 0], [0, 0, 0, 1, 1])
    0.666...
    """
    yt, yp, sw = _window_targets(
        y_true, y_pred_windows, rows, what="y_pred_windows", sample_weight=sample_weight
    )
    return float(
        recall_score(
            yt, yp, pos_label=pos_label, sample_weight=sw, zero_division=zero_division
        )
    )


@_constraints("y_pred_windows", adjusted=["boolean"])
def window_balanced_accuracy_score(
    y_true, y_pred_windows, rows, *, sample_weight=None, adjusted=False
):
    """Balanced accuracy over windows (mean of the per-class recalls).

    Chance-corrected when ``adjusted=True`` (0 for chance, 1 for perfect).

    Parameters
    ----------
    y_true : array-like of shape (n_rows,)
        True label of every row.
    y_pred_windows : array-like of shape (n_windows,)
        Predicted label of every window.
    rows : array-like of int of shape (n_windows,)
        Row position of every window.
    sample_weight : array-like of shape (n_rows,), default=None
        Weight of every row, given to each of its windows (the metric sees
        ``sample_weight[rows]``); finite, non-negative and not all zero.
        ``None`` weighs every window 1.
    adjusted : bool, default=False
        See :func:`sklearn.metrics.balanced_accuracy_score`.

    Returns
    -------
    balanced_accuracy : float

    Examples
    --------
    >>> from sksiam.metrics import window_balanced_accuracy_score
    >>> window_balanced_accuracy_score([1, 0], [1, 1, 0, 1, 0], [0, 0, 0, 1, 1])
    0.583...
    """
    yt, yp, sw = _window_targets(
        y_true, y_pred_windows, rows, what="y_pred_windows", sample_weight=sample_weight
    )
    return float(balanced_accuracy_score(yt, yp, sample_weight=sw, adjusted=adjusted))


@_constraints("y_pred_windows")
def window_matthews_corrcoef(y_true, y_pred_windows, rows, *, sample_weight=None):
    """Matthews correlation coefficient over windows.

    Chance-corrected: 0 for a constant or random detector, 1 for a perfect
    one, whatever the share of erroneous windows.

    Parameters
    ----------
    y_true : array-like of shape (n_rows,)
        True label of every row.
    y_pred_windows : array-like of shape (n_windows,)
        Predicted label of every window.
    rows : array-like of int of shape (n_windows,)
        Row position of every window.
    sample_weight : array-like of shape (n_rows,), default=None
        Weight of every row, given to each of its windows (the metric sees
        ``sample_weight[rows]``); finite, non-negative and not all zero.
        ``None`` weighs every window 1.

    Returns
    -------
    mcc : float

    Examples
    --------
    >>> from sksiam.metrics import window_matthews_corrcoef
    >>> window_matthews_corrcoef([1, 0], [1, 1, 0, 1, 0], [0, 0, 0, 1, 1])
    0.166...
    """
    yt, yp, sw = _window_targets(
        y_true, y_pred_windows, rows, what="y_pred_windows", sample_weight=sample_weight
    )
    return float(matthews_corrcoef(yt, yp, sample_weight=sw))


@_constraints("y_score_windows", pos_label=_POS_LABEL)
def window_roc_auc_score(
    y_true, y_score_windows, rows, *, pos_label=1, sample_weight=None
):
    """Area under the ROC curve over windows (threshold-free).

    Parameters
    ----------
    y_true : array-like of shape (n_rows,)
        True binary label of every row.
    y_score_windows : array-like of shape (n_windows,)
        Score of the positive class for every window, e.g. the
        ``pos_label`` column of ``predict_proba_windows``.
    rows : array-like of int of shape (n_windows,)
        Row position of every window.
    pos_label : int or str, default=1
        The positive class.
    sample_weight : array-like of shape (n_rows,), default=None
        Weight of every row, given to each of its windows (the metric sees
        ``sample_weight[rows]``); finite, non-negative and not all zero.
        ``None`` weighs every window 1.

    Returns
    -------
    auc : float

    Examples
    --------
    >>> from sksiam.metrics import window_roc_auc_score
    >>> window_roc_auc_score([1, 0], [0.9, 0.6, 0.2, 0.4, 0.1], [0, 0, 0, 1, 1])
    0.833...
    """
    yt, ys, sw = _window_targets(
        y_true,
        y_score_windows,
        rows,
        what="y_score_windows",
        sample_weight=sample_weight,
    )
    return float(
        roc_auc_score(_binarize(yt, pos_label, "ROC AUC"), ys, sample_weight=sw)
    )


@_constraints("y_score_windows", pos_label=_POS_LABEL)
def window_average_precision_score(
    y_true, y_score_windows, rows, *, pos_label=1, sample_weight=None
):
    """Average precision (area under the precision-recall curve) over windows.

    Parameters
    ----------
    y_true : array-like of shape (n_rows,)
        True binary label of every row.
    y_score_windows : array-like of shape (n_windows,)
        Score of the positive class for every window.
    rows : array-like of int of shape (n_windows,)
        Row position of every window.
    pos_label : int or str, default=1
        The positive class.
    sample_weight : array-like of shape (n_rows,), default=None
        Weight of every row, given to each of its windows (the metric sees
        ``sample_weight[rows]``); finite, non-negative and not all zero.
        ``None`` weighs every window 1.

    Returns
    -------
    average_precision : float

    Examples
    --------
    >>> from sksiam.metrics import window_average_precision_score
    >>> window_average_precision_score(
    ...     [1, 0], [0.9, 0.6, 0.2, 0.4, 0.1], [0, 0, 0, 1, 1]
    ... )
    0.916...
    """
    yt, ys, sw = _window_targets(
        y_true,
        y_score_windows,
        rows,
        what="y_score_windows",
        sample_weight=sample_weight,
    )
    return float(
        average_precision_score(
            _binarize(yt, pos_label, "Average precision"), ys, sample_weight=sw
        )
    )
