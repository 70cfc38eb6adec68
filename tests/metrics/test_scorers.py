"""Window scorers alone and inside scikit-learn's cross-validation tools."""

import numpy as np
import pytest
import sklearn
from _checks import Oracle
from _metrics_toys import ToyWindows, hand_frame, learnable_frame
from sklearn.model_selection import GridSearchCV, cross_val_score, cross_validate
from sklearn.pipeline import make_pipeline

from sksiam.classification import TrivialWindowClassifier, WindowClassifier
from sksiam.metrics import (
    make_window_multi_scorer,
    make_window_scorer,
    predict_windows,
    window_average_precision_scorer,
    window_balanced_accuracy_scorer,
    window_f1_score,
    window_f1_scorer,
    window_mcc_scorer,
    window_precision_scorer,
    window_recall_scorer,
    window_roc_auc_scorer,
    window_scoring,
)
from sksiam.model_selection import LeaveOneSupertrialOut

# The Oracle predicts the hand example's windows as 1 0 1 1 0 0 0 1 against
# window labels 1 1 1 0 0 1 0 0: TP 2 (w0, w2), FN 2 (w1, w5), FP 2 (w3, w7),
# TN 2 (w4, w6). F1 = 4 / 8, precision = recall = 1/2, balanced accuracy 1/2,
# MCC = (2*2 - 2*2) / ... = 0. ROC AUC 12/16 and AP (1 + 1 + 3/5 + 4/6) / 4 as
# in test_window_metrics. Per gesture: G1 = windows 0-4 (TP 2, FN 1, FP 1,
# F1 2/3), G2 = windows 5-7 (TP 0, FN 1, FP 1, F1 0).
AP = (1 + 1 + 3 / 5 + 4 / 6) / 4
EXPECTED = {
    "window_f1": 0.5,
    "window_precision": 0.5,
    "window_recall": 0.5,
    "window_roc_auc": 0.75,
    "window_average_precision": AP,
    "window_balanced_accuracy": 0.5,
    "window_mcc": 0.0,
}


@pytest.fixture
def fitted():
    X = hand_frame()
    return Oracle().fit(X, X["error"]), X, X["error"].to_numpy()


@pytest.mark.parametrize(
    "scorer, name",
    [
        (window_f1_scorer, "window_f1"),
        (window_precision_scorer, "window_precision"),
        (window_recall_scorer, "window_recall"),
        (window_roc_auc_scorer, "window_roc_auc"),
        (window_average_precision_scorer, "window_average_precision"),
        (window_balanced_accuracy_scorer, "window_balanced_accuracy"),
        (window_mcc_scorer, "window_mcc"),
    ],
)
def test_predefined_scorers_by_hand(fitted, scorer, name):
    clf, X, y = fitted
    assert scorer(clf, X, y) == pytest.approx(EXPECTED[name], abs=1e-12)


def test_window_scoring_dict_by_hand(fitted):
    clf, X, y = fitted
    scoring = window_scoring(gestures=["G1", "G2"])
    scores = {name: scorer(clf, X, y) for name, scorer in scoring.items()}
    for name, value in EXPECTED.items():
        assert scores[name] == pytest.approx(value, abs=1e-12)
    assert scores["window_f1_G1"] == pytest.approx(2 / 3)
    assert scores["window_f1_G2"] == 0.0
    assert len(scores) == 3 * len(EXPECTED)


def test_subset_scorer(fitted):
    clf, X, y = fitted
    assert make_window_scorer("f1", subset={"gesture": "G1"})(
        clf, X, y
    ) == pytest.approx(2 / 3)
    both = {"gesture": "G1", "supertrial": 1}
    assert make_window_scorer("f1", subset=both)(clf, X, y) == pytest.approx(2 / 3)
    # No row of G9 in X: undefined, NaN.
    assert np.isnan(make_window_scorer("f1", subset={"gesture": "G9"})(clf, X, y))


def test_subset_needs_the_column(fitted):
    clf, X, y = fitted
    scorer = make_window_scorer("f1", subset={"task": "Suturing"})
    with pytest.raises(ValueError, match=r"needs the columns \['task'\]"):
        scorer(clf, X, y)
    with pytest.raises(ValueError, match="needs X as a DataFrame"):
        scorer(clf, list(X["kinematics"]), y)


def test_pos_label_and_response():
    X = hand_frame()
    y = np.where(X["error"] == 1, "err", "ok")
    clf = Oracle().fit(X, y)
    # classes_ = ["err", "ok"]: the Oracle's first value is the probability of
    # "ok" now, so predictions flip: "err" windows predicted are 1 - (1 0 1 1 0 0 0 1).
    # With "err" positive: TP = w1, w5 (2); FP = w4, w6 (2); FN = w0, w2 (2).
    assert make_window_scorer("f1", pos_label="err")(clf, X, y) == pytest.approx(0.5)
    # The score of "err" is 1 - first value: the ranking is reversed.
    auc = make_window_scorer("roc_auc", pos_label="err")(clf, X, y)
    assert auc == pytest.approx(0.25)
    # ROC AUC on hard labels: the "err" predictions are 0 1 0 0 1 1 1 0 against
    # labels 1 1 1 0 0 1 0 0, TPR 2/4, FPR 2/4 -> AUC 1/2.
    hard = make_window_scorer("roc_auc", response="predict", pos_label="err")
    assert hard(clf, X, y) == pytest.approx(0.5)
    hard_ok = make_window_scorer(
        "average_precision", response="predict", pos_label="ok"
    )
    # "ok" predicted on w0 w2 w3 w7, truly "ok" on w3 w4 w6 w7. Threshold 1:
    # precision 2/4, recall 2/4; threshold 0: precision 4/8, recall 1.
    # AP = 1/2 * 1/2 + (1 - 1/2) * 1/2 = 1/2.
    assert hard_ok(clf, X, y) == pytest.approx(0.5)


@pytest.mark.parametrize(
    "metric, response",
    [("f1", "predict"), ("recall", "predict"), ("roc_auc", "predict")],
)
def test_string_labels_need_pos_label(metric, response):
    # {"error", "normal"}: the default pos_label=1 is no label of y. The scorer
    # says so by name rather than scoring a class nobody meant.
    X = learnable_frame()
    names = np.array(["normal", "error"])
    y = names[X["error"].to_numpy()]
    clf = WindowClassifier(pos_label="error").fit(X, y)
    expected = make_window_scorer(metric, response=response)(
        WindowClassifier().fit(X, X["error"]), X, X["error"]
    )
    scorer = make_window_scorer(metric, response=response, pos_label="error")
    assert scorer(clf, X, y) == pytest.approx(expected)
    with pytest.raises(
        ValueError, match=r"pos_label=1 is not among the labels \['error', 'normal'\]"
    ):
        make_window_scorer(metric, response=response)(clf, X, y)


def test_callable_metric_and_sign(fitted):
    clf, X, y = fitted

    def errors(y_true, y_pred):
        return float(np.sum(y_true != y_pred))

    assert make_window_scorer(errors)(clf, X, y) == 4.0
    assert make_window_scorer(errors, greater_is_better=False)(clf, X, y) == -4.0


def test_kwargs_reach_the_metric(fitted):
    clf, X, y = fitted
    scorer = make_window_scorer("balanced_accuracy", adjusted=True)
    assert scorer(clf, X, y) == pytest.approx(0.0)
    assert "adjusted=True" in repr(scorer)


def test_pos_label_not_learned():
    X = hand_frame()
    clf = TrivialWindowClassifier().fit(X, np.zeros(len(X), dtype=int))
    with pytest.raises(ValueError, match=r"pos_label=1 is not among the classes \[0\]"):
        window_roc_auc_scorer(clf, X, X["error"])


def test_bad_scorer_arguments(fitted):
    clf, X, y = fitted
    with pytest.raises(ValueError, match="Unknown window metric 'f2'"):
        make_window_scorer("f2")
    with pytest.raises(ValueError, match="response must be"):
        make_window_scorer("f1", response="decision")
    with pytest.raises(TypeError, match="subset must be a dict"):
        make_window_scorer("f1", subset="G1")
    with pytest.raises(ValueError, match="needs the true labels"):
        window_f1_scorer(clf, X, None)
    with pytest.raises(ValueError, match="one label per row of X"):
        window_f1_scorer(clf, X, y[:3])


def test_mcc_alias_and_repr():
    assert make_window_scorer("matthews_corrcoef").metric == "mcc"
    assert (
        repr(window_f1_scorer)
        == "make_window_scorer('f1', response='predict', pos_label=1)"
    )


class CountingOracle(Oracle):
    calls = {"predict_windows": 0, "predict_proba_windows": 0}

    def predict_windows(self, X):
        CountingOracle.calls["predict_windows"] += 1
        return super().predict_windows(X)

    def predict_proba_windows(self, X):
        CountingOracle.calls["predict_proba_windows"] += 1
        return super().predict_proba_windows(X)


def test_multi_scorer_predicts_once_and_matches():
    X = hand_frame()
    y = X["error"].to_numpy()
    clf = CountingOracle().fit(X, y)
    scoring = window_scoring(gestures=["G1", "G2"])
    separate = {name: s(clf, X, y) for name, s in scoring.items()}
    CountingOracle.calls.update(predict_windows=0, predict_proba_windows=0)
    combined = make_window_multi_scorer(scoring)(clf, X, y)
    # predict_windows itself calls predict_proba_windows once in the base class.
    assert CountingOracle.calls == {"predict_windows": 1, "predict_proba_windows": 2}
    assert combined == pytest.approx(separate, nan_ok=True)


def test_multi_scorer_error_score(fitted):
    clf, X, y = fitted
    scoring = {
        **window_scoring(["f1"]),
        "window_f1_suturing": make_window_scorer("f1", subset={"task": "Suturing"}),
    }
    with pytest.warns(UserWarning, match="'window_f1_suturing' failed and scores nan"):
        out = make_window_multi_scorer(scoring)(clf, X, y)
    assert np.isnan(out["window_f1_suturing"])
    assert out["window_f1"] == pytest.approx(0.5)
    strict = make_window_multi_scorer(scoring, error_score="raise")
    with pytest.raises(ValueError, match="needs the columns"):
        strict(clf, X, y)
    with pytest.raises(ValueError, match="error_score must be"):
        make_window_multi_scorer(scoring, error_score="nan")


def test_single_class_fold_scores_nan_roc_auc(fitted):
    # scikit-learn warns and answers NaN when y_true holds one class.
    clf, X, _ = fitted
    y = np.ones(len(X), dtype=int)
    with pytest.warns(UserWarning, match="Only one class"):
        assert np.isnan(window_roc_auc_scorer(clf, X, y))
    # All windows truly erroneous, 4 of 8 predicted so: F1 = 8 / (8 + 4) = 2/3.
    assert window_f1_scorer(clf, X, y) == pytest.approx(2 / 3)


def test_multi_scorer_refuses_other_scorers():
    with pytest.raises(TypeError, match="combines window scorers only"):
        make_window_multi_scorer({"f1": "f1"})


# -- inside cross-validation -----------------------------------------------------


def test_cross_val_score_with_a_pipeline_by_hand():
    raw = hand_frame(raw=True)
    pipe = make_pipeline(ToyWindows(2), Oracle())
    scores = cross_val_score(
        pipe,
        raw,
        raw["error"],
        cv=LeaveOneSupertrialOut(),
        scoring=window_f1_scorer,
        error_score="raise",
    )
    # Fold 1 tests rows 0, 1 (G1, F1 2/3); fold 2 rows 2, 3 (G2, F1 0).
    np.testing.assert_allclose(scores, [2 / 3, 0.0])


def test_cross_validate_matches_manual_scores_per_fold():
    raw = learnable_frame(raw=True)
    y = raw["error"].to_numpy()
    pipe = make_pipeline(ToyWindows(2), WindowClassifier(features="summary"))
    res = cross_validate(
        pipe,
        raw,
        y,
        cv=LeaveOneSupertrialOut(),
        scoring={"f1": "f1", "roc_auc": "roc_auc", **window_scoring(gestures=["G1"])},
        return_estimator=True,
        return_indices=True,
        error_score="raise",
    )
    assert {"test_f1", "test_roc_auc", "test_window_f1", "test_window_f1_G1"} <= set(
        res
    )
    for k, (est, test) in enumerate(
        zip(res["estimator"], res["indices"]["test"], strict=True)
    ):
        Xt = raw.iloc[test]
        y_pred, rows = predict_windows(est, Xt)
        assert res["test_window_f1"][k] == pytest.approx(
            window_f1_score(y[test], y_pred, rows)
        )
    # The detector learned something: better than chance on windows.
    assert res["test_window_roc_auc"].mean() > 0.7


def test_multi_scorer_in_cross_validate_and_grid_search():
    raw = learnable_frame(raw=True)
    y = raw["error"].to_numpy()
    pipe = make_pipeline(ToyWindows(2), WindowClassifier(features="summary"))
    scoring = window_scoring(["f1", "roc_auc"])
    cv = LeaveOneSupertrialOut()
    separate = cross_validate(pipe, raw, y, cv=cv, scoring=scoring)
    combined = cross_validate(
        pipe, raw, y, cv=cv, scoring=make_window_multi_scorer(scoring)
    )
    for key in ("test_window_f1", "test_window_roc_auc"):
        np.testing.assert_allclose(combined[key], separate[key])
    search = GridSearchCV(
        pipe,
        {"windowclassifier__features": ["flatten", "summary"]},
        cv=cv,
        scoring=make_window_multi_scorer(scoring),
        refit="window_f1",
    ).fit(raw, y)
    assert search.best_score_ == pytest.approx(
        np.max(search.cv_results_["mean_test_window_f1"])
    )


def test_grid_search_with_window_scorer_nested_in_cross_val_score():
    raw = learnable_frame(raw=True)
    y = raw["error"].to_numpy()
    pipe = make_pipeline(ToyWindows(2), WindowClassifier(features="summary"))
    search = GridSearchCV(
        pipe,
        {"windowclassifier__aggregate": ["mean", "any"]},
        cv=LeaveOneSupertrialOut(),
        scoring=window_f1_scorer,
    )
    scores = cross_val_score(
        search,
        raw,
        y,
        cv=LeaveOneSupertrialOut(),
        scoring=window_f1_scorer,
        error_score="raise",
    )
    assert scores.shape == (3,)
    assert np.all((scores >= 0) & (scores <= 1))


def test_scorer_with_metadata_routing_enabled():
    raw = hand_frame(raw=True)
    pipe = make_pipeline(ToyWindows(2), Oracle())
    with sklearn.config_context(enable_metadata_routing=True):
        scores = cross_val_score(
            pipe,
            raw,
            raw["error"],
            cv=LeaveOneSupertrialOut(),
            scoring=window_f1_scorer,
            params={"groups": [2, 2, 1, 1]},
            error_score="raise",
        )
    # The groups swap the fold order: rows 2, 3 (F1 0) are tested first.
    np.testing.assert_allclose(scores, [0.0, 2 / 3])


def test_callable_metrics_score_the_positive_class_they_are_given():
    from functools import partial

    from sklearn.metrics import f1_score, fbeta_score, roc_auc_score

    X = learnable_frame()
    y = X["error"].to_numpy()
    named = np.where(y == 1, "err", "ok")
    clf = WindowClassifier().fit(X, named)
    by_name = make_window_scorer("roc_auc", pos_label="err")(clf, X, named)
    by_call = make_window_scorer(roc_auc_score, response="proba", pos_label="err")
    assert by_call(clf, X, named) == pytest.approx(by_name) and by_name > 0.5
    ints = WindowClassifier().fit(X, y)
    zero = make_window_scorer(roc_auc_score, response="proba", pos_label=0)
    assert zero(ints, X, y) == pytest.approx(
        make_window_scorer("roc_auc", pos_label=0)(ints, X, y)
    )
    f1 = make_window_scorer(f1_score, pos_label="err")
    assert f1(clf, X, named) == pytest.approx(
        make_window_scorer("f1", pos_label="err")(clf, X, named)
    )
    f2 = make_window_scorer(partial(fbeta_score, beta=2), pos_label="err")
    assert "functools.partial" in repr(f2) and 0 <= f2(clf, X, named) <= 1
    with pytest.raises(ValueError, match="needs the true labels"):
        f2(clf, X, None)


def test_scorer_arguments_are_checked():
    from sklearn.utils._param_validation import InvalidParameterError

    X = learnable_frame()
    y = X["error"].to_numpy()
    clf = WindowClassifier().fit(X, y)
    for bad in ("False", None):
        with pytest.raises(InvalidParameterError, match="greater_is_better"):
            make_window_scorer("f1", greater_is_better=bad)
    for n in (len(y) - 1, len(y) + 4):
        with pytest.raises(ValueError, match="one weight per row"):
            window_f1_scorer(clf, X, y, sample_weight=np.ones(n))
    # One gesture as a string, not its characters.
    assert sorted(window_scoring(["f1"], gestures="G1")) == [
        "window_f1",
        "window_f1_G1",
    ]


def test_multi_scorer_passes_and_routes_sample_weights():
    X = learnable_frame()
    y = X["error"].to_numpy()
    clf = WindowClassifier().fit(X, y)
    w = np.linspace(0.5, 2.0, len(y))
    multi = make_window_multi_scorer(window_scoring(["f1", "roc_auc"]))
    got = multi(clf, X, y, sample_weight=w)
    assert got["window_f1"] == pytest.approx(
        window_f1_scorer(clf, X, y, sample_weight=w)
    )
    assert got["window_f1"] != pytest.approx(multi(clf, X, y)["window_f1"])
    with sklearn.config_context(enable_metadata_routing=True):
        scoring = window_scoring(["f1", "roc_auc"])
        scoring["window_f1"].set_score_request(sample_weight=True)
        scoring["window_roc_auc"].set_score_request(sample_weight=False)
        routed = make_window_multi_scorer(scoring)(clf, X, y, sample_weight=w)
        assert routed["window_f1"] == pytest.approx(got["window_f1"])
        assert routed["window_roc_auc"] == pytest.approx(
            multi(clf, X, y)["window_roc_auc"]
        )
