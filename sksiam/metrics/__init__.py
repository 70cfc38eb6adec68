"""Window-level scoring of error detectors: metrics, scorers and reports.

The paper scores detectors per window, each window carrying the label of its
gesture instance; F1 is reported per gesture and pooled over gestures
("micro F1"), averaged over the cross-validation folds::

    cross_val_score(pipe, X, y, cv=LeaveOneSupertrialOut(),
                    scoring=window_f1_scorer).mean()

Per-gesture scores come from ``window_scoring(gestures=[...])`` in
``cross_validate``, or from :func:`window_report` per fold averaged by
:func:`mean_fold_report`. Instance-level scores (one prediction per row) are
scikit-learn's own scorers, e.g. ``scoring="f1"`` or ``"roc_auc"``.

Every table of the package scores a group of windows or instances with
:func:`detection_scores` (scikit-learn's metrics, one convention for the
undefined cases), and the window and instance scores of one model's window
probabilities with :func:`window_instance_scores`.
"""

from ..utils._predict import predict_proba_windows, predict_windows
from ._detection import detection_scores, window_instance_scores
from ._report import format_window_report, mean_fold_report, window_report
from ._scorers import (
    make_window_multi_scorer,
    make_window_scorer,
    window_average_precision_scorer,
    window_balanced_accuracy_scorer,
    window_f1_scorer,
    window_mcc_scorer,
    window_precision_scorer,
    window_recall_scorer,
    window_roc_auc_scorer,
    window_scoring,
)
from ._window import (
    expand_to_windows,
    window_average_precision_score,
    window_balanced_accuracy_score,
    window_f1_score,
    window_matthews_corrcoef,
    window_precision_score,
    window_recall_score,
    window_roc_auc_score,
)

__all__ = [
    "detection_scores",
    "expand_to_windows",
    "format_window_report",
    "make_window_multi_scorer",
    "make_window_scorer",
    "mean_fold_report",
    "predict_proba_windows",
    "predict_windows",
    "window_average_precision_score",
    "window_average_precision_scorer",
    "window_balanced_accuracy_score",
    "window_balanced_accuracy_scorer",
    "window_f1_score",
    "window_f1_scorer",
    "window_instance_scores",
    "window_matthews_corrcoef",
    "window_mcc_scorer",
    "window_precision_score",
    "window_precision_scorer",
    "window_recall_score",
    "window_recall_scorer",
    "window_report",
    "window_roc_auc_score",
    "window_roc_auc_scorer",
    "window_scoring",
]
