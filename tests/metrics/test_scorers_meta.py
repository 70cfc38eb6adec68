"""Window scorers as scikit-learn scorers, and on scikit-learn's meta-estimators.

The meta-estimators (FrozenEstimator, CalibratedClassifierCV, the threshold
classifiers) must answer per window as they decide per row: on rows of one
window each, the window answers and the row answers are the same numbers.
"""

import numpy as np
import pytest
from _checks import summary_pipe, weak_suturing_Xy
from sklearn.calibration import CalibratedClassifierCV
from sklearn.frozen import FrozenEstimator
from sklearn.metrics import f1_score, roc_auc_score
from sklearn.metrics._scorer import _BaseScorer
from sklearn.model_selection import (
    FixedThresholdClassifier,
    TunedThresholdClassifierCV,
)
from sklearn.pipeline import make_pipeline

from sksiam.classification import WindowClassifier
from sksiam.metrics import (
    make_window_multi_scorer,
    make_window_scorer,
    predict_proba_windows,
    predict_windows,
    window_f1_scorer,
    window_roc_auc_scorer,
    window_scoring,
)
from sksiam.model_selection import LeaveOneSupertrialOut
from sksiam.transformations import (
    ChannelStandardScaler,
)
from sksiam.utils import window_rows


@pytest.fixture(scope="module")
def data():
    return weak_suturing_Xy()


@pytest.fixture(scope="module")
def pipe(data):
    X, y = data
    return summary_pipe().fit(X, y)


@pytest.fixture(scope="module")
def single_windows(data):
    """Windowed rows cut to their first window, and a model on them: there,
    a row's probability is its window's, so row and window answers agree."""
    X, y = data
    Xt = make_pipeline(*summary_pipe()[:3]).fit_transform(X, y)
    Xt = Xt.assign(kinematics=[k[:1] for k in Xt["kinematics"]])
    return Xt, y


def _small_pipe():
    return make_pipeline(ChannelStandardScaler(), WindowClassifier(features="summary"))


def _meta_estimators(pipe_factory, X, y):
    """Every meta-estimator the window scorers must see through, fitted."""
    base = pipe_factory().fit(X, y)
    return {
        "frozen": FrozenEstimator(base),
        "calibrated_loso": CalibratedClassifierCV(
            pipe_factory(), cv=LeaveOneSupertrialOut()
        ).fit(X, y),
        "calibrated_frozen": CalibratedClassifierCV(FrozenEstimator(base)).fit(X, y),
        "calibrated_isotonic_single": CalibratedClassifierCV(
            pipe_factory(),
            cv=LeaveOneSupertrialOut(),
            ensemble=False,
            method="isotonic",
        ).fit(X, y),
        "fixed": FixedThresholdClassifier(pipe_factory(), threshold=0.3).fit(X, y),
        "tuned": TunedThresholdClassifierCV(
            pipe_factory(),
            scoring=window_f1_scorer,
            cv=LeaveOneSupertrialOut(),
            thresholds=20,
        ).fit(X, y),
    }


def test_window_scorers_are_sklearn_scorers():
    assert isinstance(window_f1_scorer, _BaseScorer)
    assert window_f1_scorer._score_func is f1_score
    assert window_f1_scorer._kwargs == {"pos_label": 1}
    assert window_f1_scorer._sign == 1
    assert window_f1_scorer._response_method == "predict"
    assert window_f1_scorer._get_pos_label() == 1
    assert window_roc_auc_scorer._score_func is roc_auc_score
    assert window_roc_auc_scorer._response_method == "predict_proba"
    assert window_roc_auc_scorer._kwargs == {}  # roc_auc_score takes no pos_label
    ap = make_window_scorer("average_precision", pos_label="err")
    assert ap._kwargs == {"pos_label": "err"}
    mcc = make_window_scorer("mcc", greater_is_better=False)
    assert mcc._sign == -1 and "pos_label" not in mcc._kwargs
    f1 = make_window_scorer("f1", zero_division=0.0)
    assert f1._kwargs == {"zero_division": 0.0, "pos_label": 1}


def test_sample_weight_weighs_every_window_of_a_row(data):
    X, y = data
    train = (X["supertrial"] != 3).to_numpy()
    pipe = summary_pipe().fit(X[train], y[train])
    X, y = X[~train], y[~train].to_numpy()
    w = np.random.RandomState(0).uniform(0.1, 1.0, len(y))
    y_windows, rows = predict_windows(pipe, X)
    expected = f1_score(y[rows], y_windows, sample_weight=w[rows])
    assert window_f1_scorer(pipe, X, y, sample_weight=w) == pytest.approx(expected)
    assert expected != pytest.approx(window_f1_scorer(pipe, X, y))


def test_sklearn_tuned_threshold_with_window_scorer_tunes_on_rows(data):
    """scikit-learn rebuilds a curve scorer from _score_func and scores rows:
    window_f1_scorer and "f1" tune the same threshold."""
    X, y = data
    common = dict(cv=LeaveOneSupertrialOut(), thresholds=20, store_cv_results=True)
    tuned = TunedThresholdClassifierCV(
        summary_pipe(), scoring=window_f1_scorer, **common
    )
    tuned.fit(X, y)
    rows_f1 = TunedThresholdClassifierCV(summary_pipe(), scoring="f1", **common).fit(
        X, y
    )
    assert tuned.best_threshold_ == pytest.approx(rows_f1.best_threshold_)
    np.testing.assert_allclose(
        tuned.cv_results_["scores"], rows_f1.cv_results_["scores"]
    )
    # Rows decided as sklearn does, windows by the same threshold.
    proba = predict_proba_windows(tuned, X)[0][:, 1]
    labels = predict_windows(tuned, X)[0]
    np.testing.assert_array_equal(labels, (proba >= tuned.best_threshold_).astype(int))
    row_proba = tuned.predict_proba(X)[:, 1]
    np.testing.assert_array_equal(
        tuned.predict(X), (row_proba >= tuned.best_threshold_).astype(int)
    )
    for scorer in window_scoring().values():
        assert np.isfinite(scorer(tuned, X, y))


def test_meta_window_answers_match_rows_on_single_windows(single_windows):
    X, y = single_windows
    for name, model in _meta_estimators(_small_pipe, X, y).items():
        proba, rows = predict_proba_windows(model, X)
        np.testing.assert_array_equal(rows, np.arange(len(X)))
        np.testing.assert_allclose(proba, model.predict_proba(X), atol=1e-12)
        np.testing.assert_array_equal(predict_windows(model, X)[0], model.predict(X))
        assert proba[:, 1].min() < proba[:, 1].max(), name


def test_every_window_scorer_on_every_meta_estimator(pipe, data):
    X, y = data
    scoring = window_scoring(gestures=["G1"])
    together = make_window_multi_scorer(scoring, error_score="raise")
    plain = together(pipe, X, y)
    for model_name, model in _meta_estimators(summary_pipe, X, y).items():
        scores = together(model, X, y)
        assert set(scores) == set(scoring)
        assert all(np.isfinite(v) for v in scores.values()), (model_name, scores)
        # Each scorer alone, through scikit-learn's _BaseScorer.__call__.
        for name in ("window_f1", "window_roc_auc", "window_mcc_G1"):
            assert scoring[name](model, X, y) == scores[name], (model_name, name)
        if model_name == "frozen":
            assert scores == plain


def test_calibrated_windows_are_the_mean_of_calibrated_members(data):
    X, y = data
    cal = CalibratedClassifierCV(summary_pipe(), cv=LeaveOneSupertrialOut()).fit(X, y)
    assert len(cal.calibrated_classifiers_) == 3
    expected = np.mean(
        [
            member.calibrators[0].predict(
                predict_proba_windows(member.estimator, X)[0][:, 1]
            )
            for member in cal.calibrated_classifiers_
        ],
        axis=0,
    )
    proba, rows = predict_proba_windows(cal, X)
    np.testing.assert_allclose(proba[:, 1], expected)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    np.testing.assert_array_equal(
        rows, window_rows(summary_pipe()[:3].fit_transform(X))
    )
    np.testing.assert_array_equal(
        predict_windows(cal, X)[0], cal.classes_[proba.argmax(axis=1)]
    )


def test_fixed_threshold_windows(pipe, data):
    X, y = data
    fixed = FixedThresholdClassifier(pipe, threshold=0.2).fit(X, y)
    proba = predict_proba_windows(fixed, X)[0]
    np.testing.assert_allclose(proba, predict_proba_windows(fixed.estimator_, X)[0])
    np.testing.assert_array_equal(
        predict_windows(fixed, X)[0], (proba[:, 1] >= 0.2).astype(int)
    )
    # A frozen model inside: sklearn then keeps the model, not a clone.
    frozen = FixedThresholdClassifier(FrozenEstimator(pipe)).fit(X, y)
    np.testing.assert_array_equal(
        predict_windows(frozen, X)[0], predict_windows(pipe, X)[0]
    )


def test_decision_function_is_refused(pipe, data):
    X, y = data
    fixed = FixedThresholdClassifier(pipe, response_method="decision_function")
    with pytest.raises(TypeError, match="window probabilities only"):
        predict_windows(fixed.fit(X, y), X)
