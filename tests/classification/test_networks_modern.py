"""Tests of the ResNet / InceptionTime detectors and of side features in networks."""

import io

import joblib
import numpy as np
import pandas as pd
import pytest
import torch
from _settings import NETWORKS as TINY
from _settings import TRAIN
from sklearn.base import clone

import sksiam.io
from sksiam.classification import (
    CNNClassifier,
    InceptionTimeClassifier,
    LSTMClassifier,
    ResNetClassifier,
)
from sksiam.networks import (
    CNNNet,
    InceptionEncoder,
    InceptionNet,
    LSTMNet,
    ResNetEncoder,
    ResNetNet,
)
from sksiam.utils import SIDE_FEATURES, add_side_features

N_CHANNELS, WINDOW = 3, 12


MODERN = [ResNetClassifier, InceptionTimeClassifier]
ALL = [*MODERN, CNNClassifier, LSTMClassifier]


def tiny(cls, **params):
    return cls(**{**TINY[cls], **TRAIN, "random_state": 0, **params})


def make_windows(n_rows=40, n_classes=2, seed=0, signal=1.5):
    """Rows of 1-3 noisy windows; channel 0 carries a class-specific sine."""
    rng = np.random.RandomState(seed)
    y = rng.permutation(np.arange(n_rows) % n_classes)
    t = np.linspace(0, 2 * np.pi, WINDOW)
    X = []
    for label in y:
        w = rng.normal(scale=0.5, size=(rng.randint(1, 4), N_CHANNELS, WINDOW))
        w[:, 0] += signal * np.sin((label + 1) * t)
        X.append(w)
    return X, y


def with_side(X, y, seed=0, informative=True):
    """Two unscaled side features: the label (x100, +50) or noise, and a constant."""
    rng = np.random.RandomState(seed)
    side = []
    for w, label in zip(X, y, strict=True):
        first = 100.0 * label + 50 if informative else rng.normal(50, 100)
        f = np.column_stack(
            [first + rng.normal(scale=5.0, size=len(w)), np.full(len(w), 3.0)]
        )
        side.append(f)
    return add_side_features(X, side)


@pytest.fixture(scope="module")
def data():
    return make_windows()


@pytest.fixture(scope="module")
def side_data():
    # Windows of pure noise: only the side features tell the classes apart.
    X, y = make_windows(n_rows=48, signal=0.0)
    X_test, y_test = make_windows(n_rows=24, seed=1, signal=0.0)
    return with_side(X, y), y, with_side(X_test, y_test, seed=1), y_test


# ----------------------------------------------------------------- modules


@pytest.mark.parametrize("n_outputs", [1, 3])
@pytest.mark.parametrize("window", [7, 30])
def test_module_shapes(n_outputs, window):
    x = torch.randn(5, 26, window)
    shape = (5,) if n_outputs == 1 else (5, n_outputs)
    for net in [
        ResNetNet(26, window, n_outputs=n_outputs),
        InceptionNet(26, window, n_outputs=n_outputs),
        ResNetNet(26, window, n_outputs=n_outputs, n_side=2, head_hidden=(4,)),
    ]:
        side = torch.randn(5, 2) if net.n_side else None
        assert net.eval()(x, side).shape == shape
    # "same" padding keeps every length, even kernels included.
    assert ResNetEncoder(26, window, (4,), (8, 5, 2))(x).shape == (5, 4)
    assert InceptionEncoder(26, window, 2, 4, (2, 5))(x).shape == (5, 6)
    # A single input channel skips the bottleneck, as in the original.
    assert InceptionEncoder(1, window, 2, 3)(x[:, :1]).shape == (5, 8)
    assert InceptionEncoder(26, window, 2, 3, bottleneck=0)(x).shape == (5, 8)


@pytest.mark.parametrize("module", [CNNNet, LSTMNet, ResNetNet, InceptionNet])
def test_module_side_features_enter_the_head(module):
    kwargs = {
        CNNNet: {"kernel_size": 3},
        LSTMNet: {"hidden_sizes": (4,)},
    }.get(module, {})
    net = module(N_CHANNELS, WINDOW, n_side=2, **kwargs).eval()
    x = torch.randn(4, N_CHANNELS, WINDOW)
    side = torch.randn(4, 2)
    with torch.no_grad():
        assert not torch.equal(net(x, side), net(x, side + 1.0))
    with pytest.raises(ValueError, match="built for 2 side features.*got 0"):
        net(x)
    with pytest.raises(ValueError, match="built for 0 side features.*got 2"):
        module(N_CHANNELS, WINDOW, **kwargs)(x, side)
    with pytest.raises(ValueError, match="n_side"):
        module(N_CHANNELS, WINDOW, n_side=-1, **kwargs)


# ------------------------------------------------------------- estimators


@pytest.mark.parametrize("cls", MODERN)
def test_fit_predict_shapes(cls, data):
    X, y = data
    clf = tiny(cls, max_epochs=1).fit(X, y)
    n_windows = sum(len(w) for w in X)
    module = ResNetNet if cls is ResNetClassifier else InceptionNet
    assert isinstance(clf.net_.module_, module)
    assert (clf.n_channels_, clf.window_length_, clf.n_side_features_) == (3, 12, 0)
    assert clf.side_mean_ is None and clf.side_scale_ is None
    proba = clf.predict_proba(X)
    assert proba.shape == (len(X), 2)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert clf.predict_proba_windows(X).shape == (n_windows, 2)
    assert clf.predict(X).shape == (len(X),)


@pytest.mark.parametrize("cls", MODERN)
@pytest.mark.parametrize("n_classes", [2, 3])
def test_learns_above_chance(cls, n_classes):
    X, y = make_windows(n_rows=60, n_classes=n_classes)
    X_test, y_test = make_windows(n_rows=30, n_classes=n_classes, seed=1)
    clf = tiny(cls, max_epochs=10).fit(X, y)
    assert clf.predict_proba(X_test).shape == (30, n_classes)
    assert np.mean(clf.predict(X_test) == y_test) > 1.5 / n_classes


@pytest.mark.parametrize("cls", MODERN)
def test_random_state_repeatable(cls, data):
    X, y = data
    a, b = tiny(cls).fit(X, y), tiny(cls).fit(X, y)
    np.testing.assert_array_equal(
        a.predict_proba_windows(X), b.predict_proba_windows(X)
    )
    for (ka, va), (kb, vb) in zip(
        a.net_.module_.state_dict().items(),
        b.net_.module_.state_dict().items(),
        strict=True,
    ):
        assert ka == kb and torch.equal(va, vb)
    c = tiny(cls, random_state=1).fit(X, y)
    assert not np.array_equal(a.predict_proba_windows(X), c.predict_proba_windows(X))


@pytest.mark.parametrize("cls", MODERN)
def test_invalid_settings(cls, data):
    X, y = data
    sizes = "conv_channels" if cls is ResNetClassifier else "kernel_sizes"
    with pytest.raises(ValueError, match=sizes):
        tiny(cls, **{sizes: ()}).fit(X, y)
    with pytest.raises(ValueError, match="head_hidden"):
        tiny(cls, head_hidden=(0,)).fit(X, y)


# ---------------------------------------------------------- side features


@pytest.mark.parametrize("cls", ALL)
def test_side_features_are_learned(cls, side_data):
    X, y, X_test, y_test = side_data
    # A hidden head layer: a linear one on noise windows overfits the noise.
    clf = tiny(cls, max_epochs=10, head_hidden=(8,)).fit(X, y)
    assert clf.n_side_features_ == 2
    assert clf.net_.module_.n_side == 2
    assert np.mean(clf.predict(X_test) == y_test) >= 0.9
    # Predictions follow the side features: swap them between the classes.
    flipped = with_side(list(X_test["kinematics"]), 1 - y_test, seed=1)
    assert np.mean(clf.predict(flipped) == y_test) <= 0.1


def test_side_features_are_standardised(side_data):
    X, y, _, _ = side_data
    clf = tiny(ResNetClassifier, max_epochs=1).fit(X, y)
    side = np.concatenate(list(X[SIDE_FEATURES]))
    np.testing.assert_allclose(clf.side_mean_, side.mean(axis=0), rtol=1e-5)
    # The constant feature is centred, not divided by zero.
    np.testing.assert_allclose(clf.side_scale_, [side[:, 0].std(), 1.0], rtol=1e-5)
    assert clf.side_mean_.dtype == clf.side_scale_.dtype == np.float32


@pytest.mark.parametrize("cls", [ResNetClassifier, CNNClassifier])
def test_wrong_side_features_at_predict(cls, data, side_data):
    X, y, X_test, _ = side_data
    clf = tiny(cls, max_epochs=1).fit(X, y)
    with pytest.raises(ValueError, match="side"):
        clf.predict(X_test.drop(columns=SIDE_FEATURES))
    three = add_side_features(
        X_test, [np.zeros((len(w), 1)) for w in X_test.kinematics]
    )
    with pytest.raises(ValueError, match="side"):
        clf.predict_proba(three)
    # The fast path (runtime monitor) names the mismatch too.
    windows = np.concatenate(list(X_test["kinematics"])).astype(np.float32)
    with pytest.raises(ValueError, match="fitted with 2 side features.*got 0"):
        clf._predict_proba_windows(windows)
    plain = tiny(cls, max_epochs=1).fit(*data)
    with pytest.raises(ValueError, match="side"):
        plain.predict(X_test)


def test_side_features_batched_like_windows(side_data):
    X, y, X_test, _ = side_data
    clf = tiny(InceptionTimeClassifier, max_epochs=1).fit(X, y)
    windows = np.concatenate(list(X_test["kinematics"])).astype(np.float32)
    side = np.concatenate(list(X_test[SIDE_FEATURES])).astype(np.float32)
    expected = clf.predict_proba_windows(X_test)
    np.testing.assert_allclose(clf._predict_proba_windows(windows, side), expected)
    one_by_one = [
        clf._predict_proba_windows(windows[i : i + 1], side[i : i + 1])
        for i in range(len(windows))
    ]
    np.testing.assert_allclose(np.concatenate(one_by_one), expected, atol=1e-6)


@pytest.mark.parametrize("cls", [ResNetClassifier, LSTMClassifier])
def test_save_load_with_side_features(cls, side_data, tmp_path):
    X, y, X_test, _ = side_data
    clf = tiny(cls, max_epochs=2).fit(X, y)
    expected = clf.predict_proba_windows(X_test)

    path = tmp_path / "model.sksiam"
    sksiam.io.save(clf, path)
    loaded = sksiam.io.load(path)
    assert loaded.n_side_features_ == 2
    np.testing.assert_array_equal(loaded.side_mean_, clf.side_mean_)
    np.testing.assert_array_equal(loaded.predict_proba_windows(X_test), expected)

    buffer = io.BytesIO()
    joblib.dump(clf, buffer)
    buffer.seek(0)
    np.testing.assert_array_equal(
        joblib.load(buffer).predict_proba_windows(X_test), expected
    )


@pytest.mark.parametrize("cls", MODERN)
def test_save_load_without_side_features(cls, data, tmp_path):
    X, y = data
    clf = tiny(cls, max_epochs=1).fit(X, y)
    sksiam.io.save(clf, tmp_path / "m.sksiam")
    np.testing.assert_array_equal(
        sksiam.io.load(tmp_path / "m.sksiam").predict_proba(X), clf.predict_proba(X)
    )


# ------------------------------------------------------------- warm start


@pytest.mark.parametrize("cls", MODERN)
def test_warm_start_continues_training(cls, data):
    X, y = data
    clf = tiny(cls, max_epochs=1, warm_start=True).fit(X, y)
    module = clf.net_.module_
    first = {k: v.clone() for k, v in module.state_dict().items()}
    clf.fit(X, y)
    assert clf.net_.module_ is module
    assert len(clf.net_.history_) == 2
    assert any(not torch.equal(first[k], v) for k, v in module.state_dict().items())
    cold = clone(clf).set_params(warm_start=False)
    assert len(cold.fit(X, y).net_.history_) == 1


def test_warm_start_with_side_features(side_data):
    X, y, _, _ = side_data
    clf = tiny(ResNetClassifier, max_epochs=1, warm_start=True).fit(X, y)
    mean = clf.side_mean_.copy()
    # A later fit continues with the first fit's scaling (the weights expect it).
    shifted = X.copy()
    shifted[SIDE_FEATURES] = [s + 10.0 for s in X[SIDE_FEATURES]]
    clf.fit(shifted, y)
    assert len(clf.net_.history_) == 2
    np.testing.assert_array_equal(clf.side_mean_, mean)
    with pytest.raises(ValueError, match="2 side features.*0 side features"):
        clf.fit(X.drop(columns=SIDE_FEATURES), y)


def test_gesture_pipeline_dataframe_columns_pass_through(side_data):
    # Extra DataFrame columns (gesture, trial, ...) do not disturb the side path.
    X, y, _, _ = side_data
    df = pd.DataFrame(X).assign(gesture="G1")
    clf = tiny(InceptionTimeClassifier, max_epochs=1).fit(df, y)
    assert clf.predict(df).shape == (len(df),)
