"""Training-throughput changes keep every fit bit for bit (issue 12).

Each test fits a tiny network on synthetic kinematics twice, through the
current training path and through the one it replaced, with the same seed,
and asserts equal parameters and probabilities.
"""

import numpy as np
import pytest
import torch
from _settings import NETWORKS, short_windows
from sklearn.pipeline import make_pipeline
from torch.utils.data import DataLoader

from sksiam.classification import (
    CNNClassifier,
    LSTMClassifier,
    ResNetClassifier,
    _neural,
)
from sksiam.datasets import make_surgical_kinematics
from sksiam.transformations import ChannelStandardScaler
from sksiam.utils import add_side_features


@pytest.fixture(scope="module")
def rows():
    X, y = make_surgical_kinematics(
        n_surgeons=2, n_trials=2, return_X_y=True, random_state=0
    )
    return make_pipeline(*short_windows(), ChannelStandardScaler()).fit_transform(
        X
    ), np.asarray(y)


def _fit(cls, X, y, **params):
    params = {**NETWORKS[cls], "max_epochs": 2, "batch_size": 7, **params}
    return cls(random_state=0, **params).fit(X, y)


def _assert_same_fit(a, b, X):
    pa, pb = a.net_.module_.state_dict(), b.net_.module_.state_dict()
    assert pa.keys() == pb.keys()
    for key in pa:
        assert torch.equal(pa[key], pb[key]), key
    np.testing.assert_array_equal(
        a.predict_proba_windows(X), b.predict_proba_windows(X)
    )
    np.testing.assert_array_equal(
        a.net_.history[:, "train_loss"], b.net_.history[:, "train_loss"]
    )


@pytest.mark.parametrize("cls", [CNNClassifier, LSTMClassifier, ResNetClassifier])
@pytest.mark.parametrize("n_classes", [2, 3])
def test_batch_loader_fits_as_skorch_dataloader(rows, monkeypatch, cls, n_classes):
    # ResNet drops a last batch of one window (batch norm): 7 does that here.
    X, y = rows
    y = y if n_classes == 2 else np.arange(len(y)) % 3
    new = _fit(cls, X, y)
    with monkeypatch.context() as m:
        m.setattr(_neural, "_batch_loader", DataLoader)
        old = _fit(cls, X, y)
    assert old.net_.iterator_train is DataLoader
    assert new.net_.iterator_train is _neural._batch_loader
    _assert_same_fit(new, old, X)


def test_batch_loader_with_side_features_and_warm_start(rows, monkeypatch):
    X, y = rows
    rng = np.random.RandomState(0)
    X = add_side_features(X, [rng.normal(size=(len(w), 2)) for w in X["kinematics"]])
    new = _fit(LSTMClassifier, X, y, warm_start=True)
    new.fit(X, y)
    with monkeypatch.context() as m:
        m.setattr(_neural, "_batch_loader", DataLoader)
        old = _fit(LSTMClassifier, X, y, warm_start=True)
        # A net saved before the batch loader continues with it, unchanged.
    old.fit(X, y)
    assert old.net_.iterator_train is _neural._batch_loader
    _assert_same_fit(new, old, X)
