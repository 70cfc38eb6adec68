"""Same data and random_state give the same predictions on the CPU, bit for bit.

Twice in a row, whatever torch's global RNG holds in between, and across a
save/load with joblib and with sksiam.io. (The identical ``results.csv`` of
``sksiam reproduce`` is tested with the experiments.)
"""

import joblib
import numpy as np
import pytest
import torch
from sklearn.base import clone
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.pipeline import make_pipeline

from sksiam.classification import (
    CNNClassifier,
    LSTMClassifier,
    SiameseVotingClassifier,
    WindowClassifier,
)
from sksiam.compose import GestureRouter
from sksiam.datasets import make_surgical_kinematics
from sksiam.io import load, save
from sksiam.metrics import predict_proba_windows
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)

# Tiny networks, with dropout on, so that seeding dropout is tested too.
DETECTORS = {
    "cnn": CNNClassifier(
        conv_channels=(4,), kernel_size=3, head_hidden=(8,), max_epochs=2
    ),
    "lstm": LSTMClassifier(
        hidden_sizes=(4,), head_hidden=(8,), head_dropout=0.5, max_epochs=2
    ),
    "siamese-cnn": SiameseVotingClassifier(
        conv_channels=(4,),
        kernel_size=3,
        head_hidden=(8,),
        head_dropout=0.3,
        n_pairs=64,
        max_epochs=2,
        max_references=40,
    ),
    "siamese-lstm": SiameseVotingClassifier(
        "lstm",
        hidden_sizes=(4,),
        head_hidden=(8,),
        n_pairs=64,
        max_epochs=2,
        max_references=40,
    ),
    "window-hgb": WindowClassifier(
        HistGradientBoostingClassifier(max_iter=5, max_features=0.5),
        features="summary",
    ),
    "router-cnn": GestureRouter(
        CNNClassifier(
            conv_channels=(4,), kernel_size=3, head_hidden=(8,), max_epochs=1
        ),
        by="task",
    ),
}


@pytest.fixture(scope="module")
def data():
    X, y = make_surgical_kinematics(
        n_surgeons=2, n_trials=1, return_X_y=True, random_state=0
    )
    return X, np.asarray(y)


def _pipeline(detector, random_state):
    detector = clone(detector)
    seeded = {
        k: random_state for k in detector.get_params() if k.endswith("random_state")
    }
    detector.set_params(**seeded)
    return make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(10, 5),
        ChannelStandardScaler(),
        detector,
    )


def _window_proba(model, X):
    proba, _ = predict_proba_windows(model, X)
    return proba


@pytest.mark.parametrize("name", sorted(DETECTORS))
def test_same_seed_same_predictions(name, data, tmp_path):
    X, y = data
    first = _pipeline(DETECTORS[name], 0).fit(X, y)
    expected = _window_proba(first, X)

    torch.manual_seed(12345)  # the global RNG must not matter
    np.random.seed(54321)  # noqa: NPY002 (the legacy global RNG, on purpose)
    second = _pipeline(DETECTORS[name], 0).fit(X, y)
    np.testing.assert_array_equal(_window_proba(second, X), expected)

    joblib.dump(first, tmp_path / "model.joblib")
    np.testing.assert_array_equal(
        _window_proba(joblib.load(tmp_path / "model.joblib"), X), expected
    )

    loaded = load(save(first, tmp_path / "model.skm"))
    np.testing.assert_array_equal(_window_proba(loaded, X), expected)

    # The loaded parameters are the saved ones: refitting them gives the same.
    refit = clone(loaded).fit(X, y)
    np.testing.assert_array_equal(_window_proba(refit, X), expected)


@pytest.mark.parametrize("name", ["cnn", "lstm", "siamese-cnn"])
def test_another_seed_gives_another_model(name, data):
    """The check above could not pass by accident: the seed does matter."""
    X, y = data
    a = _window_proba(_pipeline(DETECTORS[name], 0).fit(X, y), X)
    b = _window_proba(_pipeline(DETECTORS[name], 1).fit(X, y), X)
    assert not np.array_equal(a, b)


def test_fit_leaves_global_torch_rng_alone(data):
    X, y = data
    torch.manual_seed(7)
    expected = torch.rand(4)
    torch.manual_seed(7)
    _pipeline(DETECTORS["cnn"], 0).fit(X, y)
    _pipeline(DETECTORS["siamese-cnn"], 0).fit(X, y)
    assert torch.equal(torch.rand(4), expected)
