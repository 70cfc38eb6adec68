"""error_mode_scores: window ROC AUC per error mode, on hand-made predictions."""

import numpy as np
import pandas as pd
import pytest

from sksiam.experiments import error_mode_scores

S, NP = "Suturing", "Needle_Passing"


def _frame():
    # Mode "a": labelled for Suturing G1 and Needle Passing G1 only; row 3
    # says "a" but its label is 0 (on neither side). "b": never labelled.
    # "c": labelled, but no instance has it.
    na = pd.NA
    return pd.DataFrame(
        {
            "trial": ["s1", "s1", "s2", "n1", "n1", "n2"],
            "task": [S, S, S, NP, NP, NP],
            "gesture": ["G1", "G1", "G2", "G1", "G1", "G1"],
            "error_a": pd.array([1, 0, na, 1, na, 1], dtype="Int8"),
            "error_b": pd.array([na] * 6, dtype="Int8"),
            "error_c": pd.array([0, 0, na, na, na, na], dtype="Int8"),
        }
    )


def _predictions():
    rows = [0, 0, 1, 1, 2, 3, 4, 4, 5]
    proba = [0.8, 0.4, 0.5, 0.3, 0.95, 0.99, 0.7, 0.1, 0.6]
    frame = _frame()
    return pd.DataFrame(
        {
            "cv": "loso",
            "setup": "G*T*",
            "detector": "d",
            "fold": [1, 1, 2, 2, 1, 1, 2, 2, 1],
            "row": rows,
            "trial": frame["trial"].to_numpy()[rows],
            "task": frame["task"].to_numpy()[rows],
            "gesture": frame["gesture"].to_numpy()[rows],
            "label": [1, 1, 0, 0, 0, 0, 0, 0, 1],
            "proba": proba,
            "threshold": np.nan,
        }
    )


MODES = ["error_a", "error_b", "error_c"]


def _line(scores, task, mode):
    line = scores[(scores["task"] == task) & (scores["mode"] == mode)]
    assert len(line) == 1
    return line.iloc[0]


def test_hand_computed_auc():
    scores = error_mode_scores(_predictions(), _frame(), modes=MODES)
    assert list(scores["task"].unique()) == [S, NP, "both"]
    assert len(scores) == 3 * len(MODES)
    # Suturing: positives 0.8, 0.4 against 0.5, 0.3 -> 3 of 4 pairs; the G2
    # window (0.95) is out, its gesture has no "a" labels.
    line = _line(scores, S, "error_a")
    assert line["roc_auc"] == pytest.approx(0.75)
    assert line["instance_roc_auc"] == pytest.approx(1.0)  # 0.6 against 0.4
    counts = [
        "n_instances_positive",
        "n_windows_positive",
        "n_instances_negative",
        "n_windows_negative",
    ]
    assert line[counts].tolist() == [1, 2, 1, 2]
    # Needle Passing: 0.6 against 0.7, 0.1; row 3 (mode 1, label 0) is out.
    line = _line(scores, NP, "error_a")
    assert line["roc_auc"] == pytest.approx(0.5)
    assert line[counts].tolist() == [1, 1, 1, 2]
    # Both tasks pooled: 9 of the 12 pairs.
    line = _line(scores, "both", "error_a")
    assert line["roc_auc"] == pytest.approx(9 / 12)
    assert line[counts].tolist() == [2, 3, 2, 4]


def test_empty_side_is_nan():
    scores = error_mode_scores(_predictions(), _frame(), modes=MODES)
    never = scores[scores["mode"] == "error_b"]
    assert never["roc_auc"].isna().all() and never["instance_roc_auc"].isna().all()
    assert (never.filter(like="n_") == 0).all().all()
    # Labelled, normal instances but no positive: NaN with the negatives counted.
    line = _line(scores, S, "error_c")
    assert np.isnan(line["roc_auc"])
    assert (line["n_instances_positive"], line["n_instances_negative"]) == (0, 1)


def test_independent_of_line_order_and_index():
    pred = _predictions()
    shuffled = pred.sample(frac=1.0, random_state=0).set_index(np.arange(100, 109))
    a = error_mode_scores(pred, _frame(), modes=MODES)
    b = error_mode_scores(shuffled, _frame(), modes=MODES)
    pd.testing.assert_frame_equal(a, b)


def test_frame_must_be_the_benchmark_rows():
    pred, frame = _predictions(), _frame()
    with pytest.raises(ValueError, match="frame has 3 rows"):
        error_mode_scores(pred, frame.iloc[:3], modes=MODES)
    with pytest.raises(ValueError, match="has trial 's1' but frame row 0"):
        error_mode_scores(pred, frame.assign(trial="x"), modes=MODES)
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['error_z'\]"):
        error_mode_scores(pred, frame, modes=["error_z"])
    with pytest.raises(TypeError, match="frame must be the DataFrame"):
        error_mode_scores(pred, frame.to_numpy(), modes=MODES)
