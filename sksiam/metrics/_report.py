"""Per-gesture tables of window-level detection scores."""

from numbers import Integral

import numpy as np
import pandas as pd
from sklearn.utils._param_validation import Interval, validate_params

from ..utils import natural_sort_key
from ._detection import detection_scores
from ._window import _POS_LABEL, _ZERO_DIVISION, _check_pos_label, _window_targets

__all__ = ["format_window_report", "mean_fold_report", "window_report"]

_COUNTS = ["instances", "erroneous", "windows", "erroneous_windows"]
_SCORES = ["f1", "precision", "recall", "f1_all_erroneous"]
_RANKING = ["roc_auc", "average_precision"]


def _scores(y_true, y_pred, y_score, pos_label, zero_division):
    """Window scores of one group of windows."""
    scores = detection_scores(
        y_true, y_pred, y_score, pos_label=pos_label, zero_division=zero_division
    )
    names = _SCORES if y_score is None else _SCORES + _RANKING
    return {k: scores[k] for k in names}


@validate_params(
    {
        "frame_or_y": ["array-like"],
        "y_pred_windows": ["array-like"],
        "rows": ["array-like"],
        "gestures": ["array-like", None],
        "y_score_windows": ["array-like", None],
        "labels": ["array-like", None],
        "target": [str],
        "by": [str],
        "pos_label": _POS_LABEL,
        "zero_division": _ZERO_DIVISION,
        "micro_label": [str],
    },
    prefer_skip_nested_validation=True,
)
def window_report(
    frame_or_y,
    y_pred_windows,
    rows,
    gestures=None,
    *,
    y_score_windows=None,
    labels=None,
    target="error",
    by="gesture",
    pos_label=1,
    zero_division="warn",
    micro_label="micro",
):
    """Per-gesture table of window-level error-detection scores.

    Like :func:`sklearn.metrics.classification_report`, but one line per
    gesture (or any other grouping of the rows) and scores over windows, each
    window carrying its row's label, with a pooled ``"micro"`` line: the
    paper's micro F1 over the listed gestures.

    Parameters
    ----------
    frame_or_y : DataFrame or array-like of shape (n_rows,)
        The rows (a DataFrame with the `target` column, and the `by` column
        unless `gestures` is given), or their true labels.
    y_pred_windows : array-like of shape (n_windows,)
        Predicted label of every window.
    rows : array-like of int of shape (n_windows,)
        Row position of every window (:func:`sksiam.utils.window_rows`).
    gestures : array-like of shape (n_rows,), default=None
        Group of every row; default the `by` column of `frame_or_y`. With
        labels given as an array and no `gestures`, the table has only the
        pooled line.
    y_score_windows : array-like of shape (n_windows,), default=None
        Probability of `pos_label` for every window; adds the threshold-free
        ``roc_auc`` and ``average_precision`` columns (NaN for a group with a
        single class).
    labels : list, default=None
        Gestures to report, in this order; the pooled line covers their rows
        only (the paper's Table I leaves out G5, G8 and G9). ``None`` reports
        every gesture present, in natural order (G2 before G10).
    target : str, default="error"
        Label column of a DataFrame `frame_or_y`.
    by : str, default="gesture"
        Group column of a DataFrame `frame_or_y`.
    pos_label : int or str, default=1
        The positive (erroneous) class.
    zero_division : {"warn", 0.0, 1.0, np.nan}, default="warn"
        Value of F1, precision or recall when undefined; see
        :func:`sklearn.metrics.f1_score`.
    micro_label : str, default="micro"
        Index of the pooled line.

    Returns
    -------
    report : DataFrame
        One line per gesture plus the pooled line, with columns
        ``instances`` and ``erroneous`` (rows and erroneous rows),
        ``windows`` and ``erroneous_windows``, ``erroneous_windows_pct``
        (percentage of windows truly erroneous), ``f1``, ``precision``,
        ``recall`` (over windows), ``f1_all_erroneous`` (F1 of the trivial
        detector that flags every window: the floor a detector must beat),
        and ``roc_auc``, ``average_precision`` when `y_score_windows` is
        given. Render it with :func:`format_window_report`.

    See Also
    --------
    mean_fold_report : Average the reports of several folds.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.metrics import window_report
    >>> frame = pd.DataFrame({"gesture": ["G1", "G1", "G2"], "error": [1, 0, 1]})
    >>> report = window_report(frame, [1, 0, 1, 1, 1], [0, 0, 1, 2, 2])
    >>> report[["instances", "windows", "f1", "precision", "recall"]]
             instances  windows    f1  precision  recall
    gesture
    G1               2        3  0.50       0.50    0.50
    G2               1        2  1.00       1.00    1.00
    micro            3        5  0.75       0.75    0.75
    """
    if isinstance(frame_or_y, pd.DataFrame):
        frame = frame_or_y
        if target not in frame.columns:
            raise ValueError(
                f"window_report needs the label column {target!r} in the frame; "
                f"got columns {list(frame.columns)[:10]}. Pass target= or the "
                "labels themselves."
            )
        y_true = frame[target].to_numpy()
        if gestures is None:
            if by not in frame.columns:
                raise ValueError(
                    f"window_report groups rows by the column {by!r}, which the "
                    f"frame lacks (columns {list(frame.columns)[:10]}); pass by= "
                    "or gestures=."
                )
            gestures = frame[by].to_numpy()
    else:
        y_true = np.asarray(frame_or_y)
    _check_pos_label(y_true, pos_label, "window_report")
    y_windows, y_pred, _ = _window_targets(
        y_true, y_pred_windows, rows, what="y_pred_windows"
    )
    rows = np.asarray(rows)
    y_score = None
    if y_score_windows is not None:
        _, y_score, _ = _window_targets(
            y_true, y_score_windows, rows, what="y_score_windows"
        )
    if gestures is not None:
        gestures = np.asarray(gestures)
        if gestures.shape != y_true.shape:
            raise ValueError(
                f"gestures must hold one group per row ({len(y_true)} rows); got "
                f"shape {gestures.shape}."
            )
        if pd.isna(gestures).any():
            raise ValueError(
                "gestures has a missing value (first in row "
                f"{int(np.flatnonzero(pd.isna(gestures))[0])}); every row needs "
                "its group."
            )
        if labels is None:
            labels = sorted(pd.unique(gestures).tolist(), key=natural_sort_key)
        labels = list(labels)
        in_labels = np.isin(gestures, labels)
    else:
        if labels is not None:
            raise ValueError("labels= needs the gestures (or a frame with them).")
        labels = []
        in_labels = np.ones(len(y_true), dtype=bool)

    def line(row_mask):
        window_mask = row_mask[rows]
        yt = y_windows[window_mask]
        counts = {
            "instances": int(row_mask.sum()),
            "erroneous": int((y_true[row_mask] == pos_label).sum()),
            "windows": int(window_mask.sum()),
            "erroneous_windows": int((yt == pos_label).sum()),
        }
        counts["erroneous_windows_pct"] = (
            100.0 * counts["erroneous_windows"] / counts["windows"]
            if counts["windows"]
            else np.nan
        )
        scores = _scores(
            yt,
            y_pred[window_mask],
            None if y_score is None else y_score[window_mask],
            pos_label,
            zero_division,
        )
        return {**counts, **scores}

    lines = {label: line(gestures == label) for label in labels}
    lines[micro_label] = line(in_labels)
    report = pd.DataFrame.from_dict(lines, orient="index")
    report.index.name = by if gestures is not None else None
    return report


@validate_params({"reports": [list, tuple]}, prefer_skip_nested_validation=True)
def mean_fold_report(reports):
    """Average per-fold window reports: the mean of per-fold scores.

    The paper reports, per gesture, the mean over the cross-validation folds
    of the fold's window F1, and so does this table. (Scoring the pooled
    out-of-fold predictions of every fold at once is another convention: pass
    them all to :func:`window_report`.)

    Parameters
    ----------
    reports : list of DataFrame
        One :func:`window_report` per fold.

    Returns
    -------
    report : DataFrame
        Same lines as the inputs (in order of first appearance): counts summed
        over folds, ``erroneous_windows_pct`` recomputed from them, scores
        averaged over the folds where they are defined, plus ``f1_std`` (sample
        standard deviation over folds) and ``folds`` (folds with rows of that
        line).

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.metrics import mean_fold_report, window_report
    >>> a = pd.DataFrame({"gesture": ["G1", "G2"], "error": [1, 0]})
    >>> r1 = window_report(a, [1, 1, 0], [0, 0, 1], zero_division=0.0)
    >>> r2 = window_report(a, [0, 1, 0], [0, 0, 1], zero_division=0.0)
    >>> mean_fold_report([r1, r2])[["windows", "f1", "f1_std", "folds"]]
             windows        f1    f1_std  folds
    gesture
    G1             4  0.833333  0.235702      2
    G2             2  0.000000  0.000000      2
    micro          6  0.833333  0.235702      2
    """
    if len(reports) == 0:
        raise ValueError("mean_fold_report needs at least one report.")
    for i, r in enumerate(reports):
        missing = [c for c in _COUNTS + ["f1"] if c not in r.columns]
        if missing:
            raise ValueError(
                f"reports[{i}] is not a window_report table: it lacks {missing}."
            )
    order = list(dict.fromkeys(label for r in reports for label in r.index))
    # The pooled line is every report's last; it stays last when a gesture
    # first appears in a later fold.
    last = {r.index[-1] for r in reports if len(r)}
    if len(last) == 1:
        pooled = last.pop()
        order = [label for label in order if label != pooled] + [pooled]
    stacked = pd.concat(reports, keys=range(len(reports)), names=["fold", "line"])
    present = stacked[stacked["instances"] > 0]
    grouped = present.groupby(level="line", sort=False)
    out = grouped[_COUNTS].sum().reindex(order, fill_value=0)
    out["erroneous_windows_pct"] = (
        100.0 * out["erroneous_windows"] / out["windows"].where(out["windows"] > 0)
    )
    score_cols = [c for c in _SCORES + _RANKING if c in stacked.columns]
    out[score_cols] = grouped[score_cols].mean().reindex(order)
    out["f1_std"] = grouped["f1"].std().reindex(order)
    out["folds"] = grouped.size().reindex(order, fill_value=0)
    out.index.name = reports[0].index.name
    return out


@validate_params(
    {"report": [pd.DataFrame], "digits": [Interval(Integral, 0, None, closed="left")]},
    prefer_skip_nested_validation=True,
)
def format_window_report(report, *, digits=2):
    """Render a window report as aligned text.

    Parameters
    ----------
    report : DataFrame
        A :func:`window_report` or :func:`mean_fold_report` table.
    digits : int, default=2
        Decimals of the scores.

    Returns
    -------
    text : str
        One line per gesture, the pooled line last, ready to print.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.metrics import format_window_report, window_report
    >>> frame = pd.DataFrame({"gesture": ["G1", "G1", "G2"], "error": [1, 0, 1]})
    >>> report = window_report(frame, [1, 0, 1, 1, 1], [0, 0, 1, 2, 2])
    >>> print(format_window_report(report))
            instances erroneous windows error %   f1 precision recall f1 all-err
    gesture
    G1              2         1       3   66.7% 0.50      0.50   0.50       0.80
    G2              1         1       2  100.0% 1.00      1.00   1.00       1.00
    micro           3         2       5   80.0% 0.75      0.75   0.75       0.89
    """
    names = {
        "erroneous_windows_pct": "error %",
        "f1_all_erroneous": "f1 all-err",
        "average_precision": "avg prec",
        "f1_std": "f1 std",
    }
    shown = [c for c in report.columns if c != "erroneous_windows"]
    formatters = {}
    for col in shown:
        if col in _COUNTS or col == "folds":
            formatters[col] = "{:d}".format
        elif col == "erroneous_windows_pct":
            formatters[col] = lambda v: "-" if pd.isna(v) else f"{v:.1f}%"
        else:
            formatters[col] = lambda v: "-" if pd.isna(v) else f"{v:.{digits}f}"
    table = report[shown].rename(columns=names)
    formatters = {names.get(c, c): f for c, f in formatters.items()}
    return table.to_string(formatters=formatters)
