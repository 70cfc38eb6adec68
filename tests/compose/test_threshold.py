"""WindowThresholdClassifierCV: a threshold tuned on window scores of training rows."""

import numpy as np
import pandas as pd
import pytest
from _checks import Oracle, summary_pipe, weak_suturing_Xy
from sklearn.base import clone
from sklearn.model_selection import FixedThresholdClassifier, cross_val_score
from sklearn.utils._param_validation import InvalidParameterError

from sksiam import io
from sksiam.classification import WindowClassifier
from sksiam.compose import WindowThresholdClassifierCV
from sksiam.metrics import (
    make_window_scorer,
    predict_proba_windows,
    predict_windows,
    window_f1_scorer,
)
from sksiam.model_selection import LeaveOneSupertrialOut

# 0.02 .. 0.98 by 0.02: the grid holds 0.5, where the curve is then exact.
GRID = np.round(np.linspace(0.02, 0.98, 49), 2)

# Thresholds above every window probability predict no positive window.
pytestmark = pytest.mark.filterwarnings(
    "ignore::sklearn.exceptions.UndefinedMetricWarning"
)


@pytest.fixture(scope="module")
def data():
    return weak_suturing_Xy()


@pytest.fixture(scope="module")
def tuned(data):
    X, y = data
    model = WindowThresholdClassifierCV(
        summary_pipe(), thresholds=GRID, store_cv_results=True
    )
    return model.fit(X, y)


# Positive probability = each window's first value: 0.3 for errors, 0.1
# otherwise below, so no window ever reaches 0.5.
Shy = Oracle


def _shy_frame(labels=(0, 1)):
    y = np.tile(np.array(labels), 12)
    kin = [np.full((2, 1, 3), 0.3 if k == 1 else 0.1) for k in np.tile([0, 1], 12)]
    X = pd.DataFrame({"kinematics": kin, "supertrial": np.arange(24) // 8 + 1})
    return X, y


def test_threshold_moves_where_it_should():
    X, y = _shy_frame()
    model = WindowThresholdClassifierCV(Shy(), thresholds=GRID).fit(X, y)
    assert 0.1 < model.best_threshold_ <= 0.3
    assert model.best_score_ == 1.0
    assert window_f1_scorer(model, X, y) == 1.0
    assert window_f1_scorer(model.estimator_, X, y) == 0.0  # argmax: never 1
    assert model.cv is None  # the default splitter was not left behind


def test_string_labels_and_pos_label():
    X, y = _shy_frame(("err", "ok"))
    # classes_ = ["err", "ok"]: Shy's first column, 1 - value, is "err"'s
    # probability: 0.9 on "err" windows, 0.7 on "ok" ones.
    scorer = make_window_scorer("f1", pos_label="err")
    model = WindowThresholdClassifierCV(Shy(), scoring=scorer, thresholds=GRID)
    model.fit(X, y)
    assert 0.69 < model.best_threshold_ <= 0.9
    np.testing.assert_array_equal(model.predict(X), y)
    assert model.best_score_ == 1.0


def test_tuned_beats_half_on_the_inner_folds(tuned, data):
    X, y = data
    assert abs(tuned.best_threshold_ - 0.5) > 0.05
    # Mean window F1 at 0.5 over the same LOSO folds, computed independently.
    at_half = []
    for train, test in LeaveOneSupertrialOut().split(X, y):
        fixed = FixedThresholdClassifier(summary_pipe(), threshold=0.5)
        fixed.fit(X.iloc[train], y.iloc[train])
        at_half.append(window_f1_scorer(fixed, X.iloc[test], y.iloc[test]))
    scores = tuned.cv_results_["scores"]
    assert scores[np.flatnonzero(GRID == 0.5)[0]] == pytest.approx(np.mean(at_half))
    assert tuned.best_score_ == scores.max() > np.mean(at_half)


def test_window_and_row_labels_follow_the_threshold(tuned, data):
    X, y = data
    proba = tuned.predict_proba_windows(X)
    np.testing.assert_allclose(proba, predict_proba_windows(tuned.estimator_, X)[0])
    labels = tuned.predict_windows(X)
    np.testing.assert_array_equal(labels, (proba[:, 1] >= tuned.best_threshold_) * 1)
    np.testing.assert_array_equal(predict_windows(tuned, X)[0], labels)
    row_proba = tuned.predict_proba(X)
    np.testing.assert_array_equal(
        tuned.predict(X), (row_proba[:, 1] >= tuned.best_threshold_) * 1
    )
    # A lower threshold flags at least the windows that argmax flags.
    assert tuned.best_threshold_ < 0.5
    assert (labels >= predict_windows(tuned.estimator_, X)[0]).all()


def test_scoring_names_scorers_and_refusals(data):
    X, y = data
    by_name = WindowThresholdClassifierCV(summary_pipe(), scoring="f1", thresholds=20)
    by_scorer = clone(by_name).set_params(scoring=window_f1_scorer)
    assert by_name.fit(X, y).best_threshold_ == by_scorer.fit(X, y).best_threshold_
    g1 = make_window_scorer("f1", subset={"gesture": "G1"})
    assert np.isfinite(clone(by_name).set_params(scoring=g1).fit(X, y).best_score_)
    with pytest.raises(InvalidParameterError, match="scoring"):
        clone(by_name).set_params(scoring="roc_auc").fit(X, y)
    with pytest.raises(ValueError, match="does not change"):
        clone(by_name).set_params(scoring=make_window_scorer("roc_auc")).fit(X, y)


def test_cross_val_score_with_loso_outer_folds(data):
    X, y = data
    model = WindowThresholdClassifierCV(summary_pipe(), thresholds=20)
    scores = cross_val_score(
        model, X, y, cv=LeaveOneSupertrialOut(), scoring=window_f1_scorer
    )
    assert scores.shape == (3,) and np.isfinite(scores).all()


SEEN = []


class Recording(WindowClassifier):
    """A WindowClassifier that records the supertrials of every X it fits on
    or gives window probabilities for."""

    def fit(self, X, y):
        SEEN.append(("fit", frozenset(X["supertrial"])))
        return super().fit(X, y)

    def predict_proba_windows(self, X):
        SEEN.append(("predict_proba_windows", frozenset(X["supertrial"])))
        return super().predict_proba_windows(X)


class RecordingSplitter(LeaveOneSupertrialOut):
    def split(self, X, y=None, groups=None):
        for train, test in super().split(X, y, groups):
            SEEN.append(("split", frozenset(X["supertrial"].iloc[np.r_[train, test]])))
            yield train, test


@pytest.mark.parametrize("inner_cv", [None, RecordingSplitter()])
def test_no_leak_from_the_outer_test_supertrial(data, inner_cv):
    X, y = data
    model = WindowThresholdClassifierCV(
        summary_pipe(Recording(features="summary")), cv=inner_cv, thresholds=20
    )
    for train, test in LeaveOneSupertrialOut().split(X, y):
        (held_out,) = set(X["supertrial"].iloc[test])
        SEEN.clear()
        model.fit(X.iloc[train], y.iloc[train])
        kinds = {kind for kind, _ in SEEN}
        # Inner fits and the threshold's scoring happened, on 1 supertrial each.
        assert {"fit", "predict_proba_windows"} <= kinds
        assert any(kind == "predict_proba_windows" and len(s) == 1 for kind, s in SEEN)
        if inner_cv is not None:
            assert "split" in kinds
        assert all(held_out not in seen for _, seen in SEEN), (held_out, SEEN)
    SEEN.clear()


def test_prefit(data):
    X, y = data
    train = (X["supertrial"] != 3).to_numpy()
    fitted = summary_pipe().fit(X[train], y[train])
    model = WindowThresholdClassifierCV(fitted, cv="prefit", refit=False)
    model.fit(X[~train], y[~train])
    assert model.estimator_ is fitted
    assert 0 < model.best_threshold_ < 1


def test_a_number_of_thresholds_spans_the_window_probabilities(data):
    # Prefit: the validation rows are the rows given to fit, scored by `fitted`.
    X, y = data
    train = (X["supertrial"] != 3).to_numpy()
    fitted = summary_pipe().fit(X[train], y[train])
    model = WindowThresholdClassifierCV(
        fitted, cv="prefit", refit=False, thresholds=7, store_cv_results=True
    ).fit(X[~train], y[~train])
    p = predict_proba_windows(fitted, X[~train])[0][:, 1]
    np.testing.assert_allclose(
        model.cv_results_["thresholds"], np.linspace(p.min(), p.max(), 7)
    )


def test_save_load_round_trip(tuned, data, tmp_path):
    X, y = data
    path = tmp_path / "tuned.zip"
    io.save(tuned, path)
    loaded = io.load(path)
    assert loaded.best_threshold_ == tuned.best_threshold_
    assert loaded.best_score_ == tuned.best_score_
    np.testing.assert_array_equal(loaded.predict_windows(X), tuned.predict_windows(X))
    np.testing.assert_array_equal(loaded.predict(X), tuned.predict(X))


def test_a_fold_without_a_score_is_an_error_not_the_lowest_threshold():
    rng = np.random.RandomState(0)
    y = np.arange(40) % 2
    X = pd.DataFrame(
        {
            "kinematics": [rng.normal(size=(3, 2, 5)) + 0.7 * y[i] for i in range(40)],
            "supertrial": np.arange(40) // 10 + 1,
        }
    )
    X["gesture"] = np.where(X["supertrial"] == 1, "G3", "G1")  # G3 in one fold only
    scorer = make_window_scorer("f1", subset={"gesture": "G3"}, zero_division=0.0)
    tuned = WindowThresholdClassifierCV(
        WindowClassifier(), scoring=scorer, thresholds=20
    )
    with pytest.raises(ValueError, match=r"no score \(NaN\) on some inner fold"):
        tuned.fit(X, y)
    # Without the subset every fold is scored: a threshold is chosen.
    scorer = make_window_scorer("f1", zero_division=0.0)
    assert np.isfinite(tuned.set_params(scoring=scorer).fit(X, y).best_score_)


def test_the_curve_scorer_keeps_the_window_scorer_metadata_request():
    import sklearn

    from sksiam.metrics import make_window_scorer

    with sklearn.config_context(enable_metadata_routing=True):
        for request in (False, True):
            scorer = make_window_scorer("f1").set_score_request(sample_weight=request)
            tuned = WindowThresholdClassifierCV(summary_pipe(), scoring=scorer)
            curve = tuned._get_curve_scorer().get_metadata_routing()
            assert curve.score.requests["sample_weight"] is request
