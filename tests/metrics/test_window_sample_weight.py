"""sample_weight of the window metrics: one weight per row, given to its windows."""

import numpy as np
import pytest
from _metrics_toys import learnable_frame
from sklearn.metrics import (
    average_precision_score,
    balanced_accuracy_score,
    f1_score,
    matthews_corrcoef,
    precision_score,
    recall_score,
    roc_auc_score,
)

from sksiam.classification import WindowClassifier
from sksiam.metrics import (
    make_window_scorer,
    predict_proba_windows,
    predict_windows,
    window_average_precision_score,
    window_balanced_accuracy_score,
    window_f1_score,
    window_matthews_corrcoef,
    window_precision_score,
    window_recall_score,
    window_roc_auc_score,
    window_scoring,
)

# Six rows with 3, 2, 1, 2, 2, 1 windows; labels and predictions chosen so
# that every metric moves with the weights.
Y_ROWS = np.array([1, 0, 1, 0, 1, 0])
ROWS = np.repeat(np.arange(6), [3, 2, 1, 2, 2, 1])
Y_PRED = np.array([1, 0, 1, 1, 0, 0, 0, 1, 1, 1, 0])
Y_SCORE = np.array([0.9, 0.4, 0.8, 0.7, 0.2, 0.3, 0.1, 0.6, 0.65, 0.5, 0.35])
# A zero weight drops a row, as np.repeat does.
WEIGHTS = np.array([3, 1, 2, 0, 1, 2])

# (window metric, its scikit-learn metric, whether it reads scores, its scorer).
METRICS = [
    (window_f1_score, f1_score, False, "f1"),
    (window_precision_score, precision_score, False, "precision"),
    (window_recall_score, recall_score, False, "recall"),
    (
        window_balanced_accuracy_score,
        balanced_accuracy_score,
        False,
        "balanced_accuracy",
    ),
    (window_matthews_corrcoef, matthews_corrcoef, False, "mcc"),
    (window_roc_auc_score, roc_auc_score, True, "roc_auc"),
    (
        window_average_precision_score,
        average_precision_score,
        True,
        "average_precision",
    ),
]
IDS = [m[3] for m in METRICS]


def _repeat_rows(weights, y_rows, y_windows, rows):
    """Every row repeated `weights` times, each copy with all its windows."""
    y_rep, yw_rep, rows_rep = [], [], []
    for r, w in enumerate(weights):
        for _ in range(w):
            rows_rep += [len(y_rep)] * int(np.sum(rows == r))
            yw_rep += list(y_windows[rows == r])
            y_rep.append(y_rows[r])
    return np.array(y_rep), np.array(yw_rep), np.array(rows_rep)


@pytest.mark.parametrize("metric, sk_metric, scores, name", METRICS, ids=IDS)
def test_integer_weights_repeat_rows(metric, sk_metric, scores, name):
    y_windows = Y_SCORE if scores else Y_PRED
    weighted = metric(Y_ROWS, y_windows, ROWS, sample_weight=WEIGHTS)
    repeated = metric(*_repeat_rows(WEIGHTS, Y_ROWS, y_windows, ROWS))
    assert weighted == pytest.approx(repeated)
    assert weighted != pytest.approx(metric(Y_ROWS, y_windows, ROWS))
    # The same as scikit-learn's metric with every window given its row's weight.
    expected = sk_metric(Y_ROWS[ROWS], y_windows, sample_weight=WEIGHTS[ROWS])
    assert weighted == pytest.approx(expected)
    # Weights as a list, and all ones, are the unweighted metric.
    ones = metric(Y_ROWS.tolist(), y_windows, ROWS, sample_weight=[1.0] * 6)
    assert ones == pytest.approx(metric(Y_ROWS, y_windows, ROWS))


def test_weights_go_with_pos_label_and_string_labels():
    y = np.where(Y_ROWS == 1, "err", "ok")
    pred = np.where(Y_PRED == 1, "err", "ok")
    got = window_f1_score(y, pred, ROWS, pos_label="ok", sample_weight=WEIGHTS)
    expected = f1_score(y[ROWS], pred, pos_label="ok", sample_weight=WEIGHTS[ROWS])
    assert got == pytest.approx(expected)
    auc = window_roc_auc_score(
        y, 1 - Y_SCORE, ROWS, pos_label="ok", sample_weight=WEIGHTS
    )
    assert auc == pytest.approx(
        window_roc_auc_score(Y_ROWS, Y_SCORE, ROWS, sample_weight=WEIGHTS)
    )


@pytest.mark.parametrize("metric, sk_metric, scores, name", METRICS, ids=IDS)
@pytest.mark.parametrize(
    "weights, match",
    [
        (
            np.ones(5),
            r"sample_weight must hold one weight per row of y_true \(6 rows\); "
            r"got shape \(5,\)",
        ),
        (np.ones(11), r"sample_weight .*\(6 rows\); got shape \(11,\)"),
        (np.ones((6, 1)), r"sample_weight .*\(6 rows\); got shape \(6, 1\)"),
        (
            np.array([1.0, -1, 1, 1, 1, 1]),
            "Negative values in data passed to `sample_weight`",
        ),
        (np.array([1.0, np.nan, 1, 1, 1, 1]), "sample_weight contains NaN"),
        (np.array([1.0, np.inf, 1, 1, 1, 1]), "sample_weight contains infinity"),
        (np.zeros(6), "at least one non-zero"),
    ],
)
def test_bad_weights_are_refused(metric, sk_metric, scores, name, weights, match):
    y_windows = Y_SCORE if scores else Y_PRED
    with pytest.raises(ValueError, match=match):
        metric(Y_ROWS, y_windows, ROWS, sample_weight=weights)


def test_weights_must_be_array_like():
    from sklearn.utils._param_validation import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="'sample_weight' parameter"):
        window_f1_score(Y_ROWS, Y_PRED, ROWS, sample_weight="ones")


@pytest.fixture(scope="module")
def fitted():
    X = learnable_frame()
    y = X["error"].to_numpy()
    return WindowClassifier().fit(X, y), X, y


@pytest.mark.parametrize("metric, sk_metric, scores, name", METRICS, ids=IDS)
def test_weighted_scorers_equal_the_weighted_functions(
    fitted, metric, sk_metric, scores, name
):
    clf, X, y = fitted
    w = np.random.RandomState(0).uniform(0.1, 2.0, len(y))
    labels, rows = predict_windows(clf, X)
    y_windows = predict_proba_windows(clf, X)[0][:, 1] if scores else labels
    scorer = make_window_scorer(name)
    expected = metric(y, y_windows, rows, sample_weight=w)
    assert scorer(clf, X, y, sample_weight=w) == pytest.approx(expected)
    # A per-gesture scorer: the function on that gesture's rows and windows.
    g2 = (X["gesture"] == "G2").to_numpy()
    in_g2 = g2[rows]
    sub_rows = (np.cumsum(g2) - 1)[rows[in_g2]]
    expected = metric(y[g2], y_windows[in_g2], sub_rows, sample_weight=w[g2])
    got = window_scoring([name], gestures=["G2"])[f"window_{name}_G2"](
        clf, X, y, sample_weight=w
    )
    assert got == pytest.approx(expected)


def test_scorers_refuse_bad_weights_as_the_functions_do(fitted):
    clf, X, y = fitted
    scorer = make_window_scorer("f1")
    with pytest.raises(
        ValueError,
        match=r"make_window_scorer\('f1'.*\): sample_weight must hold one weight "
        r"per row of X \(36 rows\); got shape \(35,\)",
    ):
        scorer(clf, X, y, sample_weight=np.ones(len(y) - 1))
    bad = np.ones(len(y))
    bad[3] = -1
    with pytest.raises(
        ValueError, match="Negative values in data passed to `sample_weight`"
    ):
        scorer(clf, X, y, sample_weight=bad)
