"""Window-level metric functions against hand-computed values."""

import numpy as np
import pytest

from sksiam.metrics import (
    expand_to_windows,
    window_average_precision_score,
    window_balanced_accuracy_score,
    window_f1_score,
    window_matthews_corrcoef,
    window_precision_score,
    window_recall_score,
    window_roc_auc_score,
)

# Four rows (gesture instances): row 0 erroneous with 3 windows, row 1 normal
# with 2, row 2 erroneous with 1, row 3 normal with 2.
Y_ROWS = np.array([1, 0, 1, 0])
ROWS = np.array([0, 0, 0, 1, 1, 2, 3, 3])
# window labels:        1  1  1  0  0  1  0  0
Y_PRED = np.array([1, 0, 1, 1, 0, 0, 0, 0])
# TP = w0, w2 = 2; FN = w1, w5 = 2; FP = w3 = 1; TN = w4, w6, w7 = 3.
Y_SCORE = np.array([0.9, 0.4, 0.8, 0.7, 0.2, 0.3, 0.1, 0.6])


def test_expand_to_windows():
    assert expand_to_windows(Y_ROWS, ROWS).tolist() == [1, 1, 1, 0, 0, 1, 0, 0]
    gestures = expand_to_windows(["G1", "G1", "G2", "G2"], ROWS)
    assert gestures.tolist() == ["G1"] * 5 + ["G2"] * 3


def test_f1_precision_recall_by_hand():
    # F1 = 2 TP / (2 TP + FP + FN) = 4 / 7; precision 2 / 3; recall 2 / 4.
    assert window_f1_score(Y_ROWS, Y_PRED, ROWS) == pytest.approx(4 / 7)
    assert window_precision_score(Y_ROWS, Y_PRED, ROWS) == pytest.approx(2 / 3)
    assert window_recall_score(Y_ROWS, Y_PRED, ROWS) == pytest.approx(0.5)


def test_micro_f1_pools_the_counts_of_gestures():
    # Rows 0, 1 are G1 (windows 0-4), rows 2, 3 are G2 (windows 5-7).
    # G1: TP 2, FN 1, FP 1 -> F1 4/6; G2: TP 0, FN 1, FP 0 -> F1 0.
    g1, g2 = ROWS < 2, ROWS >= 2
    f1_g1 = window_f1_score(Y_ROWS[:2], Y_PRED[g1], ROWS[g1])
    f1_g2 = window_f1_score(Y_ROWS[2:], Y_PRED[g2], ROWS[g2] - 2)
    assert f1_g1 == pytest.approx(2 / 3)
    assert f1_g2 == 0.0
    # Pooled: TP 2, FN 2, FP 1 -> 4/7, not the mean of the two (1/3).
    assert window_f1_score(Y_ROWS, Y_PRED, ROWS) == pytest.approx(4 / 7)


def test_chance_corrected_metrics_by_hand():
    # Balanced accuracy: (recall of 1 = 2/4 + recall of 0 = 3/4) / 2.
    assert window_balanced_accuracy_score(Y_ROWS, Y_PRED, ROWS) == pytest.approx(0.625)
    # Adjusted: (0.625 - 0.5) / (1 - 0.5).
    assert window_balanced_accuracy_score(
        Y_ROWS, Y_PRED, ROWS, adjusted=True
    ) == pytest.approx(0.25)
    # MCC = (TP TN - FP FN) / sqrt((TP+FP)(TP+FN)(TN+FP)(TN+FN)) = 4 / sqrt(240).
    assert window_matthews_corrcoef(Y_ROWS, Y_PRED, ROWS) == pytest.approx(
        4 / np.sqrt(240)
    )


def test_threshold_free_metrics_by_hand():
    # Positive scores 0.9 0.4 0.8 0.3 vs negative 0.7 0.2 0.1 0.6: the pairs
    # ranked right are 4 + 2 + 4 + 2 = 12 of 16.
    assert window_roc_auc_score(Y_ROWS, Y_SCORE, ROWS) == pytest.approx(0.75)
    # Ranked: P P N N P P N N -> precisions at the positives 1, 1, 3/5, 4/6.
    ap = (1 + 1 + 3 / 5 + 4 / 6) / 4
    assert window_average_precision_score(Y_ROWS, Y_SCORE, ROWS) == pytest.approx(ap)


def test_pos_label_with_string_labels():
    y = np.where(Y_ROWS == 1, "err", "ok")
    pred = np.where(Y_PRED == 1, "err", "ok")
    assert window_f1_score(y, pred, ROWS, pos_label="err") == pytest.approx(4 / 7)
    # With "ok" positive: TP 3 (w4, w6, w7), FP 2 (w1, w5), FN 1 (w3) -> 6/9.
    assert window_f1_score(y, pred, ROWS, pos_label="ok") == pytest.approx(2 / 3)
    # Scores of "ok" are 1 - scores of "err": the ranking is the same.
    auc = window_roc_auc_score(y, 1 - Y_SCORE, ROWS, pos_label="ok")
    assert auc == pytest.approx(0.75)


def test_rows_may_be_any_integer_dtype_and_list():
    assert window_f1_score(
        Y_ROWS.tolist(), Y_PRED.tolist(), ROWS.astype(np.int32).tolist()
    ) == pytest.approx(4 / 7)


@pytest.mark.parametrize(
    "rows, match",
    [
        (np.array([0, 0, 0, 1, 1, 2, 3, 4]), r"positions from 0 to 4.*4 rows"),
        (np.array([0, 0, 0, 1, 1, 2, 3, -1]), r"positions from -1 to 3"),
        (ROWS.astype(float), "integer row positions"),
        (ROWS[:-1], "has 8 windows but rows has 7"),
        (ROWS.reshape(2, 4), "must be 1-D"),
    ],
)
def test_bad_rows(rows, match):
    with pytest.raises(ValueError, match=match):
        window_f1_score(Y_ROWS, Y_PRED, rows)


def test_two_column_scores_are_refused_with_a_hint():
    proba = np.column_stack([1 - Y_SCORE, Y_SCORE])
    with pytest.raises(ValueError, match="positive-class column"):
        window_roc_auc_score(Y_ROWS, proba, ROWS)


def test_roc_auc_needs_binary_labels():
    with pytest.raises(ValueError, match="binary labels.*3 classes"):
        window_roc_auc_score([0, 1, 2, 1], Y_SCORE, ROWS)


def test_y_true_per_row_must_be_1d():
    with pytest.raises(ValueError, match="one label per row"):
        window_f1_score(Y_ROWS.reshape(2, 2), Y_PRED, ROWS)
