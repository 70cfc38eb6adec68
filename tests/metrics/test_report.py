"""window_report, mean_fold_report and format_window_report."""

import numpy as np
import pandas as pd
import pytest
from _metrics_toys import GESTURES, ROWS_OF_HAND, SCORES, Y_ROWS

from sksiam.metrics import format_window_report, mean_fold_report, window_report

# Hand example (see _metrics_toys): predictions 1 0 1 1 0 0 0 1 against window
# labels 1 1 1 0 0 1 0 0; G1 = rows 0, 1 = windows 0-4, G2 = rows 2, 3 = 5-7.
Y_PRED = (SCORES > 0.5).astype(int)
FRAME = pd.DataFrame({"gesture": GESTURES, "error": Y_ROWS})


def test_layout_and_values_by_hand():
    report = window_report(FRAME, Y_PRED, ROWS_OF_HAND, zero_division=0.0)
    assert report.index.tolist() == ["G1", "G2", "micro"]
    assert report.index.name == "gesture"
    assert report.columns.tolist() == [
        "instances",
        "erroneous",
        "windows",
        "erroneous_windows",
        "erroneous_windows_pct",
        "f1",
        "precision",
        "recall",
        "f1_all_erroneous",
    ]
    # Counts: G1 has 2 rows (1 erroneous), 5 windows (3 erroneous).
    assert report.loc["G1", ["instances", "erroneous", "windows"]].tolist() == [2, 1, 5]
    assert report.loc["G2", ["instances", "erroneous", "windows"]].tolist() == [2, 1, 3]
    assert report.loc["micro", ["instances", "erroneous", "windows"]].tolist() == [
        4,
        2,
        8,
    ]
    assert report.loc["G1", "erroneous_windows_pct"] == pytest.approx(60.0)
    assert report.loc["G2", "erroneous_windows_pct"] == pytest.approx(100 / 3)
    assert report.loc["micro", "erroneous_windows_pct"] == pytest.approx(50.0)
    # G1: TP 2, FN 1, FP 1. G2: TP 0, FN 1, FP 1. Pooled: TP 2, FN 2, FP 2.
    assert report.loc["G1", ["f1", "precision", "recall"]].tolist() == pytest.approx(
        [2 / 3, 2 / 3, 2 / 3]
    )
    assert report.loc["G2", ["f1", "precision", "recall"]].tolist() == [0, 0, 0]
    assert report.loc["micro", "f1"] == pytest.approx(0.5)
    # Flagging every window: F1 = 2p / (1 + p) for a share p of erroneous windows.
    for line, p in [("G1", 3 / 5), ("G2", 1 / 3), ("micro", 1 / 2)]:
        assert report.loc[line, "f1_all_erroneous"] == pytest.approx(2 * p / (1 + p))


def test_threshold_free_columns():
    report = window_report(
        FRAME, Y_PRED, ROWS_OF_HAND, y_score_windows=SCORES, zero_division=0.0
    )
    # Pooled: 12 of 16 pairs ranked right (see test_window_metrics).
    assert report.loc["micro", "roc_auc"] == pytest.approx(0.75)
    # G1: positives 0.9 0.4 0.8 vs negatives 0.7 0.2: 2 + 1 + 2 = 5 of 6.
    assert report.loc["G1", "roc_auc"] == pytest.approx(5 / 6)
    # One class only: undefined.
    one_class = window_report(
        FRAME.assign(error=[1, 1, 1, 1]), Y_PRED, ROWS_OF_HAND, y_score_windows=SCORES
    )
    assert np.isnan(one_class.loc["micro", "roc_auc"])
    assert np.isnan(one_class.loc["G1", "average_precision"])


def test_natural_order_and_labels_subset():
    gestures = ["G10", "G2", "G5", "G2"]
    report = window_report(Y_ROWS, Y_PRED, ROWS_OF_HAND, gestures, zero_division=0.0)
    assert report.index.tolist() == ["G2", "G5", "G10", "micro"]
    # Like Table I: leave G5 out, of the lines and of the pooled line.
    subset = window_report(
        Y_ROWS, Y_PRED, ROWS_OF_HAND, gestures, labels=["G2", "G10"], zero_division=0.0
    )
    assert subset.index.tolist() == ["G2", "G10", "micro"]
    assert subset.loc["micro", "instances"] == 3
    # Rows 0, 1, 3: windows 0-4 and 6-7; TP 2, FN 1, FP 2 -> F1 4 / 7.
    assert subset.loc["micro", "windows"] == 7
    assert subset.loc["micro", "f1"] == pytest.approx(4 / 7)


def test_labels_only_gives_the_pooled_line():
    report = window_report(Y_ROWS, Y_PRED, ROWS_OF_HAND, micro_label="all")
    assert report.index.tolist() == ["all"]
    assert report.loc["all", "f1"] == pytest.approx(0.5)


def test_other_grouping_columns():
    frame = FRAME.assign(task=["S", "S", "S", "N"], label=Y_ROWS).drop(columns="error")
    report = window_report(
        frame, Y_PRED, ROWS_OF_HAND, by="task", target="label", zero_division=0.0
    )
    assert report.index.name == "task"
    assert report.index.tolist() == ["N", "S", "micro"]
    assert report.loc["N", "windows"] == 2


def test_clear_errors():
    with pytest.raises(ValueError, match="label column 'error'"):
        window_report(FRAME.drop(columns="error"), Y_PRED, ROWS_OF_HAND)
    with pytest.raises(ValueError, match="column 'task'"):
        window_report(FRAME, Y_PRED, ROWS_OF_HAND, by="task")
    with pytest.raises(ValueError, match="one group per row"):
        window_report(Y_ROWS, Y_PRED, ROWS_OF_HAND, ["G1"])
    with pytest.raises(ValueError, match="missing value.*row 2"):
        window_report(Y_ROWS, Y_PRED, ROWS_OF_HAND, ["G1", "G1", None, "G2"])
    with pytest.raises(ValueError, match="has 8 windows but rows has 7"):
        window_report(FRAME, Y_PRED, ROWS_OF_HAND[:-1])


def test_mean_fold_report_by_hand():
    # Fold A is the hand example; fold B has G1 only, predicted perfectly.
    a = window_report(FRAME, Y_PRED, ROWS_OF_HAND, zero_division=0.0)
    frame_b = pd.DataFrame({"gesture": ["G1", "G1"], "error": [1, 0]})
    b = window_report(frame_b, [1, 1, 0], [0, 0, 1], zero_division=0.0)
    mean = mean_fold_report([a, b])
    assert mean.index.tolist() == ["G1", "G2", "micro"]
    assert mean.loc["G1", "instances"] == 4
    assert mean.loc["G1", "windows"] == 8
    # Erroneous windows of G1: 3 + 2 of 8.
    assert mean.loc["G1", "erroneous_windows_pct"] == pytest.approx(62.5)
    assert mean.loc["G1", "f1"] == pytest.approx((2 / 3 + 1) / 2)
    assert mean.loc["G1", "f1_std"] == pytest.approx(np.std([2 / 3, 1], ddof=1))
    assert mean.loc["G1", "folds"] == 2
    # G2 appears in fold A only.
    assert mean.loc["G2", "folds"] == 1
    assert mean.loc["G2", "f1"] == 0.0
    assert mean.loc["micro", "f1"] == pytest.approx((0.5 + 1) / 2)


def test_mean_fold_report_errors():
    with pytest.raises(ValueError, match="at least one report"):
        mean_fold_report([])
    with pytest.raises(ValueError, match=r"reports\[0\] is not a window_report"):
        mean_fold_report([pd.DataFrame({"f1": [1.0]})])


def test_text_rendering():
    report = window_report(
        FRAME, Y_PRED, ROWS_OF_HAND, y_score_windows=SCORES, zero_division=0.0
    )
    text = format_window_report(report, digits=3)
    lines = text.splitlines()
    assert "error %" in lines[0] and "f1 all-err" in lines[0] and "roc_auc" in lines[0]
    assert [line.split()[0] for line in lines[2:]] == ["G1", "G2", "micro"]
    micro = lines[-1].split()
    # instances erroneous windows error% f1 precision recall f1-all roc_auc avg-prec
    assert micro[1:5] == ["4", "2", "8", "50.0%"]
    assert micro[5] == "0.500"
    assert len(lines) == 5
    mean_text = format_window_report(mean_fold_report([report, report]))
    assert "f1 std" in mean_text.splitlines()[0]


def test_mean_fold_report_keeps_the_pooled_line_last():
    frame = pd.DataFrame(
        {"gesture": ["G1", "G1", "G2", "G2", "G3", "G3"], "error": [1, 0, 1, 0, 1, 0]}
    )
    p = np.array([1, 0, 0, 0, 1, 1])
    rows = np.arange(6)  # one window a row
    first = window_report(frame.iloc[:4], p[:4], rows[:4], zero_division=0.0)
    second = window_report(frame, p, rows, zero_division=0.0)
    mean = mean_fold_report([first, second])
    assert mean.index.tolist() == ["G1", "G2", "G3", "micro"]
    assert format_window_report(mean).splitlines()[-1].lstrip().startswith("micro")
