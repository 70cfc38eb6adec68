import joblib
import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV

from sksiam.classification import WindowClassifier
from sksiam.compose import SETUPS, GestureRouter, UnknownKeyWarning
from sksiam.utils import window_rows


def _frame(n=48, seed=0):
    """Rows of window stacks whose error signal differs by gesture and task."""
    rng = np.random.RandomState(seed)
    tasks = np.array(["Suturing", "Needle_Passing"])[np.arange(n) % 2]
    gestures = np.array(["G1", "G2", "G3"])[(np.arange(n) // 2) % 3]
    y = (np.arange(n) // 6) % 2
    kin = []
    for i in range(n):
        w = rng.normal(size=(1 + i % 3, 2, 5))
        sign = 1 if gestures[i] == "G1" else -1
        w[:, 0] += 2 * sign * y[i]
        w[:, 1] += {"G1": 0, "G2": 6, "G3": -6}[gestures[i]]
        kin.append(w)
    X = pd.DataFrame({"task": tasks, "gesture": gestures, "kinematics": kin})
    return X, y


@pytest.mark.parametrize(
    "setup, n_keys", [("GSTS", 6), ("GST*", 3), ("G*TS", 2), ("G*T*", 1)]
)
def test_four_setups_are_four_values_of_by(setup, n_keys):
    X, y = _frame()
    router = GestureRouter(WindowClassifier(), by=SETUPS[setup]).fit(X, y)
    assert len(router.estimators_) == n_keys == len(router.keys_)
    assert router.predict(X).shape == (len(X),)


def test_rows_go_to_their_key_model():
    X, y = _frame()
    router = GestureRouter(WindowClassifier(), by="gesture").fit(X, y)
    for key in router.keys_:
        rows = X["gesture"] == key
        # the key's model equals a model fitted on that key's rows only
        ref = WindowClassifier().fit(X[rows], y[rows])
        np.testing.assert_allclose(
            router.estimators_[key].predict_proba(X[rows]), ref.predict_proba(X[rows])
        )
        np.testing.assert_allclose(
            router.predict_proba(X)[rows.to_numpy()], ref.predict_proba(X[rows])
        )


def test_window_protocol_through_router_keeps_window_order():
    X, y = _frame()
    router = GestureRouter(WindowClassifier(), by=("task", "gesture")).fit(X, y)
    proba = router.predict_proba_windows(X)
    rows = window_rows(X)
    assert proba.shape == (len(rows), 2)
    for i in [0, 1, 7, len(X) - 1]:
        key = (X["task"].iloc[i], X["gesture"].iloc[i])
        expected = router.estimators_[key].predict_proba_windows(X.iloc[[i]])
        np.testing.assert_allclose(proba[rows == i], expected)
    assert set(router.predict_windows(X)) <= {0, 1}


def test_window_labels_follow_each_key_models_threshold():
    from sklearn.model_selection import FixedThresholdClassifier

    from sksiam.metrics import predict_windows, window_f1_scorer

    X, y = _frame()
    thresholds = {"G1": 0.05, "G2": 0.95, "G3": 0.5}
    router = GestureRouter(
        FixedThresholdClassifier(WindowClassifier(), threshold=0.5)
    ).fit(X, y)
    for key, t in thresholds.items():
        router.estimators_[key].set_params(threshold=t)
    labels, rows = router.predict_windows(X), window_rows(X)
    proba = router.predict_proba_windows(X)[:, 1]
    for key, t in thresholds.items():
        in_key = (X["gesture"] == key).to_numpy()[rows]
        # Each key's window labels are its model's, by its threshold ...
        assert np.array_equal(labels[in_key], (proba[in_key] >= t).astype(int))
        expected, _ = predict_windows(router.estimators_[key], X[X["gesture"] == key])
        assert np.array_equal(labels[in_key], expected)
    # ... which the thresholds change here (not the most probable class).
    assert not np.array_equal(labels, (proba > 0.5).astype(int))
    single = router.estimators_["G1"]
    assert window_f1_scorer(
        router, X[X["gesture"] == "G1"], y[X["gesture"] == "G1"]
    ) == (window_f1_scorer(single, X[X["gesture"] == "G1"], y[X["gesture"] == "G1"]))


def test_decision_function_and_log_proba_follow_the_inner_estimator():
    from sklearn.svm import LinearSVC

    rng = np.random.RandomState(0)
    X = pd.DataFrame(rng.normal(size=(60, 3)), columns=["a", "b", "c"])
    X["gesture"] = np.array(["G1", "G2"])[np.arange(60) % 2]
    y = (X["a"] > 0).astype(int).to_numpy()
    features = ["a", "b", "c"]

    class Svc(LinearSVC):
        def fit(self, X, y):
            return super().fit(X[features], y)

        def decision_function(self, X):
            return super().decision_function(X[features])

    router = GestureRouter(Svc()).fit(X, y)
    assert not hasattr(router, "predict_proba")
    scores = router.decision_function(X)
    for key in ("G1", "G2"):
        rows = (X["gesture"] == key).to_numpy()
        np.testing.assert_array_equal(
            scores[rows], router.estimators_[key].decision_function(X[rows])
        )
    Xa = X[features].to_numpy()
    lr = GestureRouter(LogisticRegression(), by=None).fit(Xa, y)
    np.testing.assert_allclose(lr.predict_log_proba(Xa), np.log(lr.predict_proba(Xa)))
    assert hasattr(GestureRouter(LogisticRegression()), "decision_function")
    assert not hasattr(GestureRouter(WindowClassifier()), "decision_function")
    # A key whose model misses one of the classes has no comparable scores.
    y3 = y.copy()
    y3[((X["gesture"] == "G2") & (X["b"] > 0)).to_numpy()] = 2
    router = GestureRouter(Svc()).fit(X, y3)
    with pytest.raises(ValueError, match="fitted on the classes \\[0, 1\\]"):
        router.decision_function(X)


def test_unknown_key_error_names_it_and_fallback_warns():
    X, y = _frame()
    train = X["gesture"] != "G3"
    router = GestureRouter(WindowClassifier(), by="gesture").fit(X[train], y[train])
    with pytest.raises(ValueError, match=r"\['G3'\].*not seen in fit"):
        router.predict(X)
    router = GestureRouter(WindowClassifier(), unknown_key="fallback")
    router.fit(X[train], y[train])
    with pytest.warns(UnknownKeyWarning, match="G3"):
        pred = router.predict(X)
    g3 = (X["gesture"] == "G3").to_numpy()
    np.testing.assert_array_equal(pred[g3], router.fallback_estimator_.predict(X[g3]))


def test_single_class_key_policy():
    X, y = _frame()
    y = y.copy()
    y[(X["gesture"] == "G2").to_numpy()] = 1
    with pytest.warns(UnknownKeyWarning, match="G2.*one class"):
        router = GestureRouter(WindowClassifier()).fit(X, y)
    g2 = (X["gesture"] == "G2").to_numpy()
    assert (router.predict(X[g2]) == 1).all()
    assert router.single_class_keys_ == ["G2"]
    with pytest.raises(ValueError, match="G2.*one class"):
        GestureRouter(WindowClassifier(), single_class="error").fit(X, y)


def test_single_class_key_of_a_windowing_pipeline_answers_for_its_windows(synthetic):
    from sklearn.pipeline import make_pipeline

    from sksiam.metrics import predict_proba_windows
    from sksiam.transformations import SlidingWindows

    X, y = synthetic.frame, synthetic.frame["error"].to_numpy().copy()
    g1 = (X["gesture"] == "G1").to_numpy()
    y[g1] = 0
    pipe = make_pipeline(SlidingWindows(30, 30), WindowClassifier(features="summary"))
    with pytest.warns(UnknownKeyWarning, match="G1.*one class"):
        router = GestureRouter(pipe).fit(X, y)
    assert router.single_class_keys_ == ["G1"]
    # The constant model sits after the pipeline's own windowing.
    constant = router.estimators_["G1"]
    assert isinstance(constant[0], SlidingWindows)
    proba, rows = predict_proba_windows(router, X)
    _, g1_rows = predict_proba_windows(pipe.fit(X[~g1], y[~g1]), X[g1])
    at_g1 = np.isin(rows, np.flatnonzero(g1))
    assert at_g1.sum() == len(g1_rows) > 0
    np.testing.assert_array_equal(proba[at_g1, 1], 0.0)
    assert len(router.predict_windows(X)) == len(rows)
    assert (router.predict(X[g1]) == 0).all()


def test_a_row_without_a_key_is_a_clear_error():
    X, y = _frame()
    holes = X.assign(gesture=X["gesture"].where(np.arange(len(X)) % 5 > 0))
    with pytest.raises(ValueError, match=r"row 0 has no 'gesture' \(10 row\(s\)"):
        GestureRouter(WindowClassifier()).fit(holes, y)
    router = GestureRouter(WindowClassifier(), by=("task", "gesture")).fit(X, y)
    with pytest.raises(ValueError, match=r"row 0 has no 'gesture'"):
        router.predict_proba(holes)


def test_missing_by_column_is_a_clear_error():
    X, y = _frame()
    with pytest.raises(ValueError, match="no column"):
        GestureRouter(WindowClassifier(), by="surgeon").fit(X, y)


def test_nested_params_and_grid_search():
    X, y = _frame()
    router = GestureRouter(WindowClassifier(LogisticRegression()), by="gesture")
    assert "estimator__estimator__C" in router.get_params(deep=True)
    router.set_params(estimator__estimator__C=0.5)
    assert clone(router).estimator.estimator.C == 0.5
    search = GridSearchCV(router, {"estimator__estimator__C": [0.01, 1.0]}, cv=2)
    search.fit(X, y)
    assert search.best_params_["estimator__estimator__C"] in (0.01, 1.0)


def test_gesture_classifier_routes_by_prediction():
    X, y = _frame()
    gesture_clf = WindowClassifier(LogisticRegression(max_iter=500))
    router = GestureRouter(WindowClassifier(), gesture_classifier=gesture_clf)
    router.fit(X, y)
    assert (router.gesture_classifier_.predict(X) == X["gesture"]).mean() > 0.9
    # wrong gesture labels at predict time do not matter: the classifier decides
    X_wrong = X.assign(gesture="G1")
    by_label = GestureRouter(WindowClassifier()).fit(X, y)
    np.testing.assert_allclose(
        router.predict_proba(X_wrong), by_label.predict_proba(X), atol=1e-12
    )


def test_joblib_round_trip(tmp_path):
    X, y = _frame()
    router = GestureRouter(WindowClassifier(), by="gesture").fit(X, y)
    joblib.dump(router, tmp_path / "router.joblib")
    loaded = joblib.load(tmp_path / "router.joblib")
    np.testing.assert_array_equal(loaded.predict_proba(X), router.predict_proba(X))


def test_routed_pipelines_follow_the_window_protocol():
    # Per-key pipelines (here a per-gesture scaler, then the detector) answer
    # per window through the router, in row order.
    from sklearn.pipeline import make_pipeline

    from sksiam.transformations import ChannelStandardScaler

    X, y = _frame()
    router = GestureRouter(make_pipeline(ChannelStandardScaler(), WindowClassifier()))
    router.fit(X, y)
    proba = router.predict_proba_windows(X)
    rows = window_rows(X)
    assert proba.shape == (len(rows), 2)
    for i in [0, 3, len(X) - 1]:
        pipe = router.estimators_[X["gesture"].iloc[i]]
        Xt = pipe[:-1].transform(X.iloc[[i]])
        np.testing.assert_allclose(
            proba[rows == i], pipe[-1].predict_proba_windows(Xt), rtol=1e-5
        )


# -- public routing API ---------------------------------------------------------


def test_key_columns_route_keys_and_estimator_for():
    X, y = _frame()
    router = GestureRouter(WindowClassifier(), by=SETUPS["GSTS"]).fit(X, y)
    assert router.key_columns == ("task", "gesture")
    assert GestureRouter(WindowClassifier(), by="task").key_columns == ("task",)
    assert GestureRouter(WindowClassifier(), by=None).key_columns == ()
    keys = router.route_keys(X)
    assert keys.dtype == object and len(keys) == len(X)
    assert keys[0] == (X["task"].iloc[0], X["gesture"].iloc[0])
    # given gestures replace the column, the other key columns stay
    given = router.route_keys(X.head(2), gestures=["G3", "G3"])
    assert given.tolist() == [(t, "G3") for t in X["task"].head(2)]
    with pytest.raises(ValueError, match="one gesture per row"):
        router.route_keys(X.head(2), gestures=["G3"])
    for key in router.keys_:
        assert router.estimator_for(key) is router.estimators_[key]
    with pytest.raises(KeyError, match="not seen in fit"):
        router.estimator_for(("Suturing", "G9"))
    single = GestureRouter(WindowClassifier(), by=None).fit(X, y)
    assert single.route_keys(X).tolist() == [None] * len(X)
    assert single.estimator_for(None) is single.estimators_[None]


def test_estimator_for_unknown_key_is_the_fallback():
    X, y = _frame()
    router = GestureRouter(WindowClassifier(), unknown_key="fallback").fit(X, y)
    assert router.estimator_for("G9") is router.fallback_estimator_
    assert router.estimator_for(["unhashable"]) is router.fallback_estimator_


def test_route_keys_use_the_predicted_gesture():
    X, y = _frame()
    router = GestureRouter(
        WindowClassifier(), by="gesture", gesture_classifier=WindowClassifier()
    ).fit(X, y)
    predicted = router.gesture_classifier_.predict(X)
    np.testing.assert_array_equal(router.route_keys(X), predicted.astype(object))
    # the caller's gestures win over the prediction
    assert router.route_keys(X.head(1), gestures=["G2"]).tolist() == ["G2"]


class _WeightedWindowClassifier(WindowClassifier):
    """Records the sample weights its fit received."""

    def fit(self, X, y, sample_weight=None):
        self.sample_weight_ = sample_weight
        return super().fit(X, y)


def test_fit_params_are_indexed_per_key():
    X, y = _frame()
    w = np.arange(len(X), dtype=float)
    router = GestureRouter(_WeightedWindowClassifier(), unknown_key="fallback")
    router.fit(X, y, sample_weight=w)
    for key, est in router.estimators_.items():
        np.testing.assert_array_equal(est.sample_weight_, w[X["gesture"] == key])
    np.testing.assert_array_equal(router.fallback_estimator_.sample_weight_, w)


def test_fit_params_follow_metadata_routing():
    import sklearn

    X, y = _frame()
    w = np.arange(len(X), dtype=float)
    with sklearn.config_context(enable_metadata_routing=True):
        inner = _WeightedWindowClassifier().set_fit_request(sample_weight=True)
        router = GestureRouter(inner).fit(X, y, sample_weight=w)
        np.testing.assert_array_equal(
            router.estimators_["G2"].sample_weight_, w[X["gesture"] == "G2"]
        )
        unrequested = GestureRouter(_WeightedWindowClassifier())
        with pytest.raises(ValueError, match="sample_weight"):
            unrequested.fit(X, y, sample_weight=w)


def test_methods_and_tags_follow_the_inner_estimator():
    from sklearn.utils import get_tags

    from sksiam.classification import TrivialWindowClassifier

    class NoProba(TrivialWindowClassifier):
        @property
        def predict_proba(self):
            raise AttributeError("no predict_proba")

    router = GestureRouter(NoProba())
    for method in ("predict_proba", "predict_proba_windows", "predict_windows"):
        assert not hasattr(router, method)
    assert hasattr(GestureRouter(WindowClassifier()), "predict_proba_windows")
    tags = get_tags(GestureRouter(WindowClassifier(), by=None))
    assert tags.input_tags.three_d_array and tags.input_tags.two_d_array
    # Routing by columns needs a DataFrame: not a 2-D array estimator.
    assert not get_tags(GestureRouter(WindowClassifier())).input_tags.two_d_array


def test_common_checks_skip_routing_by_columns_with_one_clear_warning():
    from sklearn.exceptions import SkipTestWarning
    from sklearn.utils.estimator_checks import check_estimator

    with pytest.warns(SkipTestWarning, match="GestureRouter which requires input"):
        results = check_estimator(GestureRouter(WindowClassifier()), on_fail=None)
    # only the cloneable check runs before the skip
    assert [r["status"] for r in results] == ["passed"]
    with pytest.raises(TypeError, match="needs a DataFrame with the column"):
        GestureRouter(WindowClassifier()).fit(np.zeros((4, 3)), [0, 1, 0, 1])


def test_router_by_none_records_the_column_names_its_model_saw():
    X = pd.DataFrame(np.random.RandomState(0).normal(size=(30, 3)), columns=list("abc"))
    y = np.arange(30) % 2
    router = GestureRouter(LogisticRegression(), by=None).fit(X, y)
    assert router.feature_names_in_.tolist() == ["a", "b", "c"]
    assert router.n_features_in_ == 3


def test_wrappers_of_a_router_by_a_column_need_a_dataframe_too():
    from sklearn.utils import get_tags

    from sksiam.compose import (
        WindowStackingClassifier,
        WindowThresholdClassifierCV,
        WindowVotingClassifier,
    )

    router = GestureRouter(WindowClassifier(), by="gesture")
    assert not get_tags(router).input_tags.two_d_array
    for wrapper in (
        GestureRouter(router, by=None),
        WindowThresholdClassifierCV(router),
        WindowVotingClassifier([("r", router), ("w", WindowClassifier())]),
        WindowStackingClassifier([("r", router), ("w", WindowClassifier())]),
    ):
        assert not get_tags(wrapper).input_tags.two_d_array, wrapper
    plain = WindowThresholdClassifierCV(WindowClassifier())
    assert get_tags(plain).input_tags.two_d_array


def test_window_scorers_through_a_router_of_windowing_pipelines(synthetic):
    """The routed pipelines cut their own windows: rows follow those windows."""
    from sklearn.metrics import f1_score
    from sklearn.pipeline import make_pipeline

    from sksiam.metrics import make_window_scorer, predict_proba_windows
    from sksiam.transformations import SlidingWindows

    X, y = synthetic.frame, synthetic.frame["error"].to_numpy()
    pipe = make_pipeline(SlidingWindows(30, 30), WindowClassifier(features="summary"))
    router = GestureRouter(pipe, by="task").fit(X, y)
    proba, rows = predict_proba_windows(router, X)
    expected = np.empty(len(proba), dtype=int)
    for task in X["task"].unique():
        idx = np.flatnonzero(X["task"].to_numpy() == task)
        _, key_rows = predict_proba_windows(router.estimators_[task], X.iloc[idx])
        expected[np.isin(rows, idx)] = idx[key_rows]
    np.testing.assert_array_equal(rows, expected)
    assert np.all(np.diff(rows) >= 0) and len(rows) == len(router.predict_windows(X))
    labels = router.predict_windows(X)
    assert make_window_scorer("f1")(router, X, y) == pytest.approx(
        f1_score(y[rows], labels)
    )
