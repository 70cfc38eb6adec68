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
