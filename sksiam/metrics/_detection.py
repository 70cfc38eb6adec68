"""The scores of one group of binary error detections, over windows and instances.

Every table of the package (the Table I runner, the per-gesture window
report, the leaderboard, the end-to-end evaluation) scores its groups of
windows or instances here, with scikit-learn's metrics and one set of
conventions for the cases where a score is undefined.
"""

import warnings
from numbers import Real

import numpy as np
from sklearn.exceptions import UndefinedMetricWarning
from sklearn.metrics import average_precision_score, roc_auc_score
from sklearn.utils._param_validation import Options, StrOptions, validate_params

from ._window import _binarize, _check_pos_label, _check_rows

__all__ = ["detection_scores", "window_instance_scores"]

_POS_LABEL = [Real, str, "boolean"]
_ZERO_DIVISION = [Options(Real, {0.0, 1.0}), "nan", StrOptions({"warn"})]
_AGGREGATES = StrOptions({"mean", "majority", "any"})

#: The keys of :func:`detection_scores`, in order (the ranking scores last).
DETECTION_SCORES = (
    "tp",
    "fp",
    "fn",
    "tn",
    "f1",
    "precision",
    "recall",
    "balanced_accuracy",
    "mcc",
    "f1_all_erroneous",
    "roc_auc",
    "average_precision",
)


@validate_params(
    {
        "y_true": ["array-like"],
        "y_pred": ["array-like"],
        "y_score": ["array-like", None],
        "pos_label": _POS_LABEL,
        "zero_division": _ZERO_DIVISION,
    },
    prefer_skip_nested_validation=True,
)
def detection_scores(y_true, y_pred, y_score=None, *, pos_label=1, zero_division=0.0):
    """Every score of one group of binary detections (windows or instances).

    The confusion counts of `pos_label` (the erroneous class) and
    scikit-learn's :func:`~sklearn.metrics.f1_score`, precision, recall,
    :func:`~sklearn.metrics.balanced_accuracy_score`,
    :func:`~sklearn.metrics.matthews_corrcoef` and, with `y_score`,
    :func:`~sklearn.metrics.roc_auc_score` and
    :func:`~sklearn.metrics.average_precision_score`, with one convention for
    the undefined cases: F1, precision and recall take `zero_division`;
    balanced accuracy is the mean recall of the classes present and MCC is 0
    when a class is missing (silently, as scikit-learn computes them); the
    ranking scores are NaN with a single class; an empty group scores NaN.

    Parameters
    ----------
    y_true : array-like of shape (n_samples,)
        True binary labels.
    y_pred : array-like of shape (n_samples,)
        Predicted labels.
    y_score : array-like of shape (n_samples,), default=None
        Score (probability) of `pos_label`; adds ``roc_auc`` and
        ``average_precision``.
    pos_label : int, str or bool, default=1
        The positive (erroneous) class.
    zero_division : {"warn", 0.0, 1.0, np.nan}, default=0.0
        F1, precision or recall when undefined; see
        :func:`sklearn.metrics.f1_score`.

    Returns
    -------
    scores : dict
        ``tp``, ``fp``, ``fn``, ``tn`` (int), ``f1``, ``precision``,
        ``recall``, ``balanced_accuracy``, ``mcc``, ``f1_all_erroneous`` (F1 of
        the detector that flags every sample: the floor to beat) and, with
        `y_score`, ``roc_auc`` and ``average_precision`` (float).

    See Also
    --------
    window_instance_scores : The scores over windows and over instances of
        window probabilities.

    Examples
    --------
    >>> from sksiam.metrics import detection_scores
    >>> scores = detection_scores([1, 1, 0, 0], [1, 0, 1, 0], [0.9, 0.4, 0.6, 0.1])
    >>> {k: scores[k] for k in ("tp", "fp", "f1", "mcc", "roc_auc")}
    {'tp': 1, 'fp': 1, 'f1': 0.5, 'mcc': 0.0, 'roc_auc': 0.75}
    >>> detection_scores([0, 0], [0, 0])["f1"], detection_scores([], [])["f1"]
    (0.0, nan)
    """
    y_true, y_pred = np.asarray(y_true), np.asarray(y_pred)
    if y_true.ndim != 1 or y_true.shape != y_pred.shape:
        raise ValueError(
            "y_true and y_pred must be 1-D and of the same length; got shapes "
            f"{y_true.shape} and {y_pred.shape}."
        )
    if y_score is not None:
        y_score = np.asarray(y_score)
        if y_score.shape != y_true.shape:
            raise ValueError(
                f"y_score must hold one score per sample ({len(y_true)}); got "
                f"shape {y_score.shape}."
                + (" Pass the positive-class column." if y_score.ndim == 2 else "")
            )
    positive = _binarize(y_true, pos_label, "detection_scores").astype(bool)
    flagged = y_pred == pos_label
    out = {
        "tp": int(np.sum(positive & flagged)),
        "fp": int(np.sum(~positive & flagged)),
        "fn": int(np.sum(positive & ~flagged)),
        "tn": int(np.sum(~positive & ~flagged)),
    }
    names = DETECTION_SCORES[4:] if y_score is not None else DETECTION_SCORES[4:-2]
    if len(y_true) == 0:
        return {**out, **dict.fromkeys(names, np.nan)}
    tp, fp, fn, tn = out["tp"], out["fp"], out["fn"], out["tn"]
    # From the counts, with scikit-learn's definitions and conventions (the
    # tests compare every value with its function): calling five metric
    # functions, each re-validating its input, cost 100x the arithmetic in
    # the runner's many small groups.
    out.update(
        precision=_ratio(tp, tp + fp, zero_division, "precision"),
        recall=_ratio(tp, tp + fn, zero_division, "recall"),
        f1=_ratio(2 * tp, 2 * tp + fp + fn, zero_division, "f1"),
        # Mean recall of the classes present in y_true.
        balanced_accuracy=float(
            np.mean([c / (c + m) for c, m in ((tp, fn), (tn, fp)) if c + m])
        ),
        mcc=_mcc(tp, fp, fn, tn),
        # F1 of flagging everything: tp = the positives, fp = the negatives.
        f1_all_erroneous=2 * positive.sum() / (len(positive) + positive.sum()),
    )
    if y_score is not None:
        both = 0 < out["tp"] + out["fn"] < len(positive)
        out["roc_auc"] = roc_auc_score(positive, y_score) if both else np.nan
        out["average_precision"] = (
            average_precision_score(positive, y_score) if both else np.nan
        )
    return {k: out[k] if k in ("tp", "fp", "fn", "tn") else float(out[k]) for k in out}


def _ratio(num, den, zero_division, name):
    """num / den, or `zero_division` when den is 0 (as scikit-learn's F1)."""
    if den:
        return num / den
    if isinstance(zero_division, str) and zero_division == "warn":
        warnings.warn(
            f"{name.capitalize()} is ill-defined and being set to 0.0 (no "
            "samples to divide by); use zero_division to control this.",
            UndefinedMetricWarning,
            stacklevel=3,
        )
        return 0.0
    return float(zero_division)


def _mcc(tp, fp, fn, tn):
    """Matthews correlation; 0 where a margin is empty (scikit-learn's value)."""
    den = float(tp + fp) * (tp + fn) * (tn + fp) * (tn + fn)
    return float((tp * tn - fp * fn) / np.sqrt(den)) if den else 0.0


def _window_instance_predictions(
    y_proba_windows, rows, n_rows, classes, pos_label, how
):
    """Labels and `pos_label` scores per window and per row (aggregated)."""
    # Imported here: the classifiers pull in torch, the metrics need not.
    from ..classification import aggregate_rows

    proba = np.asarray(y_proba_windows, dtype=float)
    classes = np.asarray(classes)
    if proba.ndim != 2 or proba.shape[1] != len(classes):
        raise ValueError(
            f"y_proba_windows must have one column per class ({len(classes)}); "
            f"got shape {proba.shape}."
        )
    rows = _check_rows(rows, n_rows)
    if len(rows) != len(proba):
        raise ValueError(
            f"y_proba_windows has {len(proba)} windows but rows has {len(rows)}; "
            "give the row of every window."
        )
    if len(rows) and np.any(np.diff(rows) < 0):
        raise ValueError(
            "rows must be non-decreasing (the windows of a row together), as "
            "sksiam.utils.window_rows returns them."
        )
    missing = np.setdiff1d(np.arange(n_rows), rows)
    if len(missing):
        raise ValueError(
            f"row {int(missing[0])} has no window; every row needs one to be "
            "scored as an instance."
        )
    col = np.flatnonzero(classes == pos_label)
    # "any" takes the largest probability of the positive class's column.
    pos_index = int(col[0]) if len(col) else len(classes) - 1
    row_proba = aggregate_rows(proba, rows, n_rows, how, pos_index=pos_index)
    # A model that never saw pos_label scores 0 for it.
    if len(col):
        score_w, score_i = proba[:, col[0]], row_proba[:, col[0]]
    else:
        score_w, score_i = np.zeros(len(proba)), np.zeros(n_rows)
    pred_w = classes[proba.argmax(axis=1)]
    pred_i = classes[row_proba.argmax(axis=1)]
    return pred_w, score_w, pred_i, score_i


@validate_params(
    {
        "y_true": ["array-like"],
        "y_proba_windows": ["array-like"],
        "rows": ["array-like"],
        "classes": ["array-like"],
        "row_masks": [dict, None],
        "pos_label": _POS_LABEL,
        "aggregate": [_AGGREGATES],
        "zero_division": _ZERO_DIVISION,
    },
    prefer_skip_nested_validation=True,
)
def window_instance_scores(
    y_true,
    y_proba_windows,
    rows,
    classes,
    *,
    row_masks=None,
    pos_label=1,
    aggregate="mean",
    zero_division=0.0,
):
    """Scores over windows and over instances of window probabilities.

    Each window is predicted the class of its largest probability and
    carries its row's label (the paper's window scores); each row
    (instance) gets the `aggregate` of its windows' probabilities, as the
    window classifiers' ``predict_proba`` does, and its largest class. Both
    are scored by :func:`detection_scores`, for every rows of `row_masks`.

    Parameters
    ----------
    y_true : array-like of shape (n_rows,)
        True label of every row.
    y_proba_windows : array-like of shape (n_windows, n_classes)
        Class probabilities of every window
        (:func:`~sksiam.metrics.predict_proba_windows`).
    rows : array-like of int of shape (n_windows,)
        Row of every window, non-decreasing; every row has a window.
    classes : array-like of shape (n_classes,)
        The classes of the probability columns (``classes_`` of the model). A
        model without `pos_label` scores it 0.
    row_masks : dict, default=None
        Name -> boolean mask of the rows to score (e.g. one per gesture);
        ``None`` scores all rows.
    pos_label : int, str or bool, default=1
        The positive (erroneous) class.
    aggregate : {"mean", "majority", "any"}, default="mean"
        How window probabilities become a row's
        (:func:`~sksiam.classification.aggregate_rows`).
    zero_division : {"warn", 0.0, 1.0, np.nan}, default=0.0
        See :func:`detection_scores`.

    Returns
    -------
    scores : dict
        Without `row_masks`, ``{"window_f1": ..., "instance_f1": ..., ...}``:
        every key of :func:`detection_scores`, prefixed with ``window_`` or
        ``instance_``. With `row_masks`, one such dict per mask name.

    Examples
    --------
    Two instances, of two and three windows; the second (erroneous) has one
    window flagged, so the window scores see one hit and two misses, while
    its mean probability, 0.6, flags the instance:

    >>> from sksiam.metrics import window_instance_scores
    >>> proba = [[0.8, 0.2], [0.6, 0.4], [0.1, 0.9], [0.6, 0.4], [0.5, 0.5]]
    >>> scores = window_instance_scores([0, 1], proba, [0, 0, 1, 1, 1], [0, 1])
    >>> scores["window_recall"], scores["instance_recall"]
    (0.333..., 1.0)
    >>> scores["window_roc_auc"], scores["instance_f1"]
    (0.916..., 1.0)
    """
    y_true = np.asarray(y_true)
    if y_true.ndim != 1:
        raise ValueError(
            f"y_true must be 1-D (one label per row); got shape {y_true.shape}."
        )
    _check_pos_label(y_true, pos_label, "window_instance_scores")
    n_rows = len(y_true)
    rows = np.asarray(rows)
    pred_w, score_w, pred_i, score_i = _window_instance_predictions(
        y_proba_windows, rows, n_rows, classes, pos_label, aggregate
    )
    y_windows = y_true[rows]

    def scores(mask):
        wmask = mask[rows]
        kw = {"pos_label": pos_label, "zero_division": zero_division}
        w = detection_scores(y_windows[wmask], pred_w[wmask], score_w[wmask], **kw)
        i = detection_scores(y_true[mask], pred_i[mask], score_i[mask], **kw)
        return {
            **{f"window_{k}": v for k, v in w.items()},
            **{f"instance_{k}": v for k, v in i.items()},
        }

    if row_masks is None:
        return scores(np.ones(n_rows, dtype=bool))
    out = {}
    for name, mask in row_masks.items():
        mask = np.asarray(mask)
        if mask.dtype != bool or mask.shape != (n_rows,):
            raise ValueError(
                f"row_masks[{name!r}] must be a boolean mask of the {n_rows} rows; "
                f"got dtype {mask.dtype} and shape {mask.shape}."
            )
        out[name] = scores(mask)
    return out
