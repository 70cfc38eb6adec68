"""Tests of GestureClassifier: multi-class windows, class weights, routing."""

import warnings

import numpy as np
import pandas as pd
import pytest
from _settings import ENCODERS as TINY
from sklearn.base import clone
from sklearn.frozen import FrozenEstimator
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import InvalidParameterError
from sklearn.utils.class_weight import compute_class_weight

from sksiam.classification import GestureClassifier, WindowClassifier
from sksiam.compose import GestureRouter
from sksiam.datasets import load_jigsaws
from sksiam.networks import CNNNet, LSTMNet
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)


def tiny(network="cnn", **params):
    base = dict(head_hidden=(8,), lr=1e-2, max_epochs=15, batch_size=16)
    return GestureClassifier(
        network, **{**TINY[network], **base, "random_state": 0, **params}
    )


def gesture_windows(n_rows=45, gestures=("G1", "G2", "G3"), seed=0):
    """Rows of 1-3 windows; channel 0 carries a gesture-specific sine."""
    rng = np.random.RandomState(seed)
    y = np.array(gestures)[rng.permutation(np.arange(n_rows) % len(gestures))]
    t = np.linspace(0, 2 * np.pi, 12)
    X = []
    for g in y:
        w = rng.normal(scale=0.3, size=(rng.randint(1, 4), 2, 12))
        w[:, 0] += 2 * np.sin((list(gestures).index(g) + 1) * t)
        X.append(w)
    return X, y


@pytest.mark.parametrize("network", ["cnn", "lstm"])
def test_fit_predict_multiclass(network):
    X, y = gesture_windows()
    clf = tiny(network).fit(X, y)
    assert isinstance(clf.net_.module_, {"cnn": CNNNet, "lstm": LSTMNet}[network])
    assert clf.classes_.tolist() == ["G1", "G2", "G3"]
    assert (clf.predict(X) == y).mean() > 0.9
    proba = clf.predict_proba_windows(X[:5])
    assert proba.shape == (sum(len(x) for x in X[:5]), 3)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, atol=1e-6)
    assert clf.predict_windows(X[:2]).shape == (len(X[0]) + len(X[1]),)


def test_balanced_class_weights_follow_the_training_windows():
    X, y = gesture_windows(n_rows=40, gestures=("G1", "G2", "G3", "G2"))
    clf = tiny(max_epochs=1).fit(X, y)
    windows_y = np.repeat(y, [len(x) for x in X])
    expected = compute_class_weight(
        "balanced", classes=np.unique(windows_y), y=windows_y
    )
    np.testing.assert_allclose(clf.class_weight_, expected)
    assert clf.class_weight_[1] < clf.class_weight_[0]  # G2 is twice as common
    assert tiny(max_epochs=1, class_weight=None).fit(X, y).class_weight_ is None
    custom = tiny(max_epochs=1, class_weight={"G3": 5.0}).fit(X, y)
    np.testing.assert_allclose(custom.class_weight_, [1.0, 1.0, 5.0])


def test_two_gestures_train_a_binary_net():
    X, y = gesture_windows(gestures=("G2", "G6"))
    clf = tiny().fit(X, y)
    assert clf.classes_.tolist() == ["G2", "G6"] and clf.pos_weight_ is not None
    assert (clf.predict(X) == y).mean() > 0.9
    weighted = tiny(max_epochs=1, class_weight={"G2": 2.0, "G6": 1.0}).fit(X, y)
    assert weighted.pos_weight_ == pytest.approx(0.5)


def test_bad_parameters_are_named():
    X, y = gesture_windows(n_rows=9)
    with pytest.raises(ValueError, match="conv_channels must be"):
        tiny(conv_channels=()).fit(X, y)
    with pytest.raises(InvalidParameterError, match="kernel_size"):
        tiny(kernel_size=0).fit(X, y)
    with pytest.raises(InvalidParameterError, match="network"):
        GestureClassifier("tcn").fit(X, y)
    with pytest.raises(ValueError, match=r"class_weight names \['G9'\]"):
        tiny(class_weight={"G9": 2.0}).fit(X, y)
    with pytest.raises(ValueError, match="positive finite"):
        tiny(class_weight={"G1": 0.0}).fit(X, y)
    with pytest.raises(ValueError, match="at least 2 classes"):
        tiny().fit(X, ["G1"] * len(X))


def test_clone_and_params():
    clf = tiny("lstm", max_epochs=3)
    params = clone(clf).get_params()
    assert params["network"] == "lstm" and params["max_epochs"] == 3
    assert "pos_weight" not in params and "warm_start" not in params
    X, y = gesture_windows(n_rows=12)
    a = tiny(max_epochs=2).fit(X, y).predict_proba_windows(X)
    b = clone(tiny(max_epochs=2)).fit(X, y).predict_proba_windows(X)
    np.testing.assert_array_equal(a, b)  # random_state makes fits repeatable


def test_router_routes_by_the_predicted_gesture():
    X, gestures = gesture_windows(n_rows=60, gestures=("G1", "G2"))
    rng = np.random.RandomState(1)
    y = rng.randint(0, 2, size=len(X))
    X = [
        x + 3 * label * (g == "G2") for x, label, g in zip(X, y, gestures, strict=True)
    ]
    df = pd.DataFrame({"kinematics": X, "gesture": gestures})
    gc = tiny().fit(df, gestures)
    router = GestureRouter(
        WindowClassifier(), by="gesture", gesture_classifier=FrozenEstimator(gc)
    ).fit(df, y)
    # Wrong gestures in the column: routing must ignore them.
    wrong = df.assign(gesture=np.where(gestures == "G1", "G2", "G1"))
    predicted = gc.predict(wrong)
    expected = np.empty(len(df), dtype=float)
    for g in ("G1", "G2"):
        rows = predicted == g
        expected[rows] = router.estimators_[g].predict_proba(wrong[rows])[:, 1]
    np.testing.assert_allclose(router.predict_proba(wrong)[:, 1], expected)
    assert (predicted == gestures).mean() > 0.9


# ---------------------------------------------------------------- real data


@pytest.fixture(scope="module")
def needle_passing(data_home):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_jigsaws(data_home, tasks="Needle_Passing")


def test_real_slice_beats_the_majority_gesture(needle_passing):
    frame = needle_passing.frame
    frame = frame[frame.gesture.isin(["G2", "G3", "G4", "G6"])]
    train = frame[frame.surgeon.isin(["B", "C", "D"])]
    test = frame[frame.surgeon == "E"]
    pipe = make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
        GestureClassifier(
            conv_channels=(8,),
            head_hidden=(16,),
            lr=3e-3,
            max_epochs=2,
            random_state=0,
        ),
    ).fit(train, train["gesture"])
    assert pipe[-1].classes_.tolist() == ["G2", "G3", "G4", "G6"]
    predicted = pipe.predict(test)
    majority = test["gesture"].value_counts(normalize=True).max()
    accuracy = (predicted == test["gesture"].to_numpy()).mean()
    # An unseen surgeon: far above always answering the most frequent gesture.
    assert accuracy > majority + 0.15, (accuracy, majority)
