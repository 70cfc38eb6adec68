"""detection_scores and window_instance_scores: scikit-learn's metrics, one way."""

import warnings

import numpy as np
import pytest
from sklearn.metrics import (
    average_precision_score,
    balanced_accuracy_score,
    f1_score,
    matthews_corrcoef,
    precision_score,
    recall_score,
    roc_auc_score,
)
from sklearn.utils._param_validation import InvalidParameterError

from sksiam.classification import aggregate_rows
from sksiam.metrics import detection_scores, window_instance_scores


def _sklearn_scores(y_true, y_pred, y_score):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = {
            "f1": f1_score(y_true, y_pred, zero_division=0.0),
            "precision": precision_score(y_true, y_pred, zero_division=0.0),
            "recall": recall_score(y_true, y_pred, zero_division=0.0),
            "balanced_accuracy": balanced_accuracy_score(y_true, y_pred),
            "mcc": matthews_corrcoef(y_true, y_pred),
            "f1_all_erroneous": f1_score(
                y_true, np.ones_like(y_true), zero_division=0.0
            ),
        }
    if 0 < y_true.sum() < len(y_true):
        out["roc_auc"] = roc_auc_score(y_true, y_score)
        out["average_precision"] = average_precision_score(y_true, y_score)
    return out


@pytest.mark.parametrize("seed", range(30))
def test_detection_scores_equal_scikit_learn(seed):
    rng = np.random.RandomState(seed)
    n = rng.randint(2, 60)
    y_true = (rng.uniform(size=n) < [0.5, 0.0, 1.0][seed % 3]).astype(int)
    y_score = np.round(rng.uniform(size=n), 1)  # ties
    y_pred = (y_score > 0.5).astype(int)
    got = detection_scores(y_true, y_pred, y_score)
    for key, value in _sklearn_scores(y_true, y_pred, y_score).items():
        assert got[key] == value, key  # the same numbers, bit for bit
    if not 0 < y_true.sum() < n:
        assert np.isnan(got["roc_auc"]) and np.isnan(got["average_precision"])
    assert got["tp"] + got["fp"] + got["fn"] + got["tn"] == n
    assert got["tp"] == int(np.sum((y_true == 1) & (y_pred == 1)))


def test_detection_scores_conventions():
    empty = detection_scores([], [], [])
    assert empty["tp"] == 0 and np.isnan(empty["f1"]) and np.isnan(empty["roc_auc"])
    assert "roc_auc" not in detection_scores([1, 0], [1, 1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # single class: no warning
        normal = detection_scores([0, 0, 0], [0, 1, 0], [0.1, 0.7, 0.2])
    assert normal["f1"] == 0.0 and normal["mcc"] == 0.0
    assert normal["balanced_accuracy"] == pytest.approx(2 / 3)
    assert np.isnan(normal["roc_auc"])
    assert detection_scores([0, 0], [0, 0], zero_division=1.0)["precision"] == 1.0
    strings = detection_scores(["err", "ok"], ["err", "err"], pos_label="err")
    assert (strings["tp"], strings["fp"], strings["recall"]) == (1, 1, 1.0)


def test_detection_scores_errors():
    with pytest.raises(ValueError, match="same length"):
        detection_scores([0, 1], [0])
    with pytest.raises(ValueError, match="positive-class column"):
        detection_scores([0, 1], [0, 1], [[0.2, 0.8], [0.3, 0.7]])
    with pytest.raises(ValueError, match="binary labels"):
        detection_scores([0, 1, 2], [0, 1, 2])
    with pytest.raises(InvalidParameterError, match="zero_division"):
        detection_scores([0, 1], [0, 1], zero_division="zero")


def test_window_instance_scores_equal_scikit_learn_with_instance_aggregation():
    rng = np.random.RandomState(0)
    counts = rng.randint(1, 6, size=12)
    rows = np.repeat(np.arange(12), counts)
    y_true = np.arange(12) % 2
    p1 = np.clip(0.3 * y_true[rows] + rng.uniform(size=len(rows)) * 0.7, 0, 1)
    proba = np.column_stack([1 - p1, p1])
    gesture = np.array(["G1", "G2", "G3"] * 4)
    masks = {g: gesture == g for g in ("G1", "G2")}
    masks["all"] = np.ones(12, dtype=bool)
    got = window_instance_scores(y_true, proba, rows, [0, 1], row_masks=masks)

    row_proba = aggregate_rows(proba, rows, 12, "mean")
    for name, mask in masks.items():
        wmask = mask[rows]
        window = _sklearn_scores(
            y_true[rows][wmask], (p1[wmask] > 0.5).astype(int), p1[wmask]
        )
        instance = _sklearn_scores(
            y_true[mask], row_proba[mask].argmax(axis=1), row_proba[mask, 1]
        )
        for key, value in window.items():
            assert got[name][f"window_{key}"] == value, (name, key)
        for key, value in instance.items():
            assert got[name][f"instance_{key}"] == value, (name, key)
    assert window_instance_scores(y_true, proba, rows, [0, 1]) == got["all"]


def test_window_instance_scores_aggregate_and_missing_class():
    proba = np.array([[0.9, 0.1], [0.2, 0.8], [0.7, 0.3]])
    rows = np.array([0, 0, 1])
    mean = window_instance_scores([1, 0], proba, rows, [0, 1])
    any_ = window_instance_scores([1, 0], proba, rows, [0, 1], aggregate="any")
    assert mean["instance_tp"] == 0 and any_["instance_tp"] == 1
    # A model that never saw the erroneous class scores it 0 everywhere.
    lone = window_instance_scores([1, 0], np.ones((3, 1)), rows, [0])
    assert lone["window_tp"] == 0 and lone["window_roc_auc"] == 0.5


def test_window_instance_scores_errors():
    proba = np.array([[0.9, 0.1], [0.2, 0.8]])
    with pytest.raises(ValueError, match="one column per class"):
        window_instance_scores([0, 1], proba, [0, 1], [0, 1, 2])
    with pytest.raises(ValueError, match="row 1 has no window"):
        window_instance_scores([0, 1], proba, [0, 0], [0, 1])
    with pytest.raises(ValueError, match="non-decreasing"):
        window_instance_scores([0, 1], proba, [1, 0], [0, 1])
    with pytest.raises(ValueError, match=r"row_masks\['G1'\] must be a boolean"):
        window_instance_scores([0, 1], proba, [0, 1], [0, 1], row_masks={"G1": [0, 1]})
    with pytest.raises(InvalidParameterError, match="aggregate"):
        window_instance_scores([0, 1], proba, [0, 1], [0, 1], aggregate="max")


def test_instance_any_reads_the_positive_column_whichever_way_it_sorts():
    # Column 0 is "erroneous" here: a row is erroneous as soon as one window is.
    proba = np.array([[0.9, 0.1], [0.2, 0.8], [0.1, 0.9], [0.1, 0.9]])
    classes = ["erroneous", "normal"]
    y = np.array(["normal", "normal"])
    scores = window_instance_scores(
        y, proba, [0, 0, 1, 1], classes, pos_label="erroneous", aggregate="any"
    )
    assert scores["instance_fp"] == 1 and scores["instance_tn"] == 1
    flipped = window_instance_scores(
        np.array([0, 0]), proba[:, ::-1], [0, 0, 1, 1], [0, 1], aggregate="any"
    )
    assert flipped["instance_fp"] == scores["instance_fp"]


def test_string_labels_need_their_pos_label():
    from sksiam.metrics import (
        window_average_precision_score,
        window_report,
        window_roc_auc_score,
    )

    y = np.array(["erroneous", "normal", "erroneous"])
    rows, scores = [0, 0, 1, 2, 2], [0.1, 0.8, 0.7, 0.4, 0.9]
    y_pred = np.array(["erroneous", "normal", "erroneous", "erroneous", "normal"])
    proba = np.column_stack([scores, 1 - np.array(scores)])
    calls = {
        "ROC AUC": lambda **k: window_roc_auc_score(y, scores, rows, **k),
        "Average precision": lambda **k: window_average_precision_score(
            y, scores, rows, **k
        ),
        "detection_scores": lambda **k: detection_scores(y, y, **k),
        "window_report": lambda **k: window_report(y, y_pred, rows, **k),
        "window_instance_scores": lambda **k: window_instance_scores(
            y, proba, rows, ["erroneous", "normal"], **k
        ),
    }
    for what, call in calls.items():
        # Every score would be 0 (nothing equals 1): refused, naming pos_label.
        with pytest.raises(ValueError, match=rf"{what}: pos_label=1 is not one"):
            call()
        call(pos_label="erroneous")
    # One label present (a fold without errors) stays a defined, documented case.
    assert detection_scores(np.array([0, 0]), np.array([0, 1]))["fp"] == 1
