"""TrivialWindowClassifier: the baselines every detector is compared with."""

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.model_selection import cross_val_score

from sksiam.classification import TrivialWindowClassifier
from sksiam.metrics import (
    predict_proba_windows,
    window_f1_scorer,
    window_mcc_scorer,
    window_roc_auc_scorer,
)
from sksiam.model_selection import LeaveOneSupertrialOut

# Three rows: one erroneous with 3 windows, two normal with 1 window each. By
# rows the majority is normal (2 of 3); by windows it is erroneous (3 of 5).
X = [np.zeros((3, 2, 4)), np.ones((1, 2, 4)), np.full((1, 2, 4), 2.0)]
Y = np.array([1, 0, 0])


def test_majority_and_prior_count_windows_not_rows():
    clf = TrivialWindowClassifier("majority").fit(X, Y)
    np.testing.assert_allclose(clf.class_prior_, [2 / 5, 3 / 5])
    assert clf.predict_windows(X).tolist() == [1] * 5
    np.testing.assert_allclose(clf.predict_proba_windows(X[:1]), [[0, 1]] * 3)
    prior = TrivialWindowClassifier("prior").fit(X, Y)
    assert prior.predict(X).tolist() == [1, 1, 1]
    np.testing.assert_allclose(prior.predict_proba(X), [[0.4, 0.6]] * 3)


def test_majority_tie_goes_to_the_smallest_label():
    clf = TrivialWindowClassifier("majority").fit(X[1:], [1, 0])
    assert clf.predict_windows(X).tolist() == [0] * 5


def test_all_erroneous_flags_every_window():
    clf = TrivialWindowClassifier("all_erroneous").fit(X[1:], [0, 1])
    assert clf.predict_windows(X).tolist() == [1] * 5
    # Window F1 of flagging all: 3 erroneous windows of 5 -> precision 3/5,
    # recall 1, F1 = 2 * 3/5 / (1 + 3/5) = 3/4.
    assert window_f1_scorer(clf, X, Y) == pytest.approx(0.75)
    # A constant detector carries no information.
    assert window_mcc_scorer(clf, X, Y) == 0.0


def test_prior_scores_chance_roc_auc():
    clf = TrivialWindowClassifier("prior").fit(X, Y)
    assert window_roc_auc_scorer(clf, X, Y) == pytest.approx(0.5)


def test_string_labels_and_pos_label():
    y = np.array(["err", "ok", "ok"])
    clf = TrivialWindowClassifier("all_erroneous", pos_label="err").fit(X, y)
    assert clf.predict(X).tolist() == ["err"] * 3
    proba, _ = predict_proba_windows(clf, X)
    np.testing.assert_allclose(proba, [[1, 0]] * 5)


def test_all_erroneous_needs_pos_label_in_training():
    with pytest.raises(ValueError, match=r"pos_label=1 is not among the classes \[0\]"):
        TrivialWindowClassifier("all_erroneous").fit(X[1:], [0, 0])


def test_bad_strategy():
    with pytest.raises(ValueError, match="strategy"):
        TrivialWindowClassifier("stratified").fit(X, Y)


def test_baselines_in_loso_cross_validation():
    # Supertrial 1: an erroneous row of 3 windows and two normal rows of 1
    # (3 of 5 windows erroneous, but 1 of 3 rows). Supertrial 2: an erroneous
    # row of 1 window and a normal row of 2 (1 of 3 windows erroneous).
    frame = pd.DataFrame(
        {
            "supertrial": [1, 1, 1, 2, 2],
            "kinematics": [np.zeros((n, 1, 2)) for n in (3, 1, 1, 1, 2)],
        }
    )
    y = np.array([1, 0, 0, 1, 0])
    cv = LeaveOneSupertrialOut()
    flag_all = cross_val_score(
        TrivialWindowClassifier("all_erroneous"),
        frame,
        y,
        cv=cv,
        scoring=window_f1_scorer,
        error_score="raise",
    )
    # Fold 1 tests supertrial 1: p = 3/5 -> F1 = 2p / (1 + p) = 3/4.
    # Fold 2 tests supertrial 2: p = 1/3 -> F1 = 1/2.
    np.testing.assert_allclose(flag_all, [3 / 4, 1 / 2])
    majority = cross_val_score(
        TrivialWindowClassifier("majority"),
        frame,
        y,
        cv=cv,
        scoring=window_f1_scorer,
        error_score="raise",
    )
    # Fold 1 trains on supertrial 2 (normal windows in majority): flags nothing,
    # F1 0. Fold 2 trains on supertrial 1, whose *windows* are mostly erroneous
    # (its rows are not): flags all, F1 1/2.
    np.testing.assert_allclose(majority, [0.0, 1 / 2])


def test_clone_and_params():
    clf = TrivialWindowClassifier("majority", pos_label=2, aggregate="any")
    params = clone(clf).get_params()
    assert params == {"strategy": "majority", "pos_label": 2, "aggregate": "any"}
