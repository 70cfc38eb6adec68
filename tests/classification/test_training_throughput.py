"""``train_precision`` of the torch window classifiers (issue 12).

The default (``"float32"``) runs no autocast, so its fits are those of before;
``"bfloat16"`` trains under ``torch.autocast`` and must stay repeatable, keep
float32 parameters and predictions, and restore torch's autocast state.
"""

import numpy as np
import pytest
import torch
from _settings import ENCODERS, NETWORKS, short_windows
from sklearn.pipeline import make_pipeline

from sksiam.classification import (
    CNNClassifier,
    LSTMClassifier,
    SiameseVotingClassifier,
)
from sksiam.datasets import make_surgical_kinematics
from sksiam.transformations import ChannelStandardScaler


@pytest.fixture(scope="module")
def rows():
    X, y = make_surgical_kinematics(
        n_surgeons=2, n_trials=2, return_X_y=True, random_state=0
    )
    steps = make_pipeline(*short_windows(), ChannelStandardScaler())
    return steps.fit_transform(X), np.asarray(y)


def tiny(name, **params):
    if name == "siamese-lstm":
        base = {"encoder": "lstm", **ENCODERS["lstm"], "n_pairs": 64}
        base["random_state"] = 0
        return SiameseVotingClassifier(**{**base, "max_epochs": 2, **params})
    cls = {"cnn": CNNClassifier, "lstm": LSTMClassifier}[name]
    base = {**NETWORKS[cls], "max_epochs": 2, "batch_size": 7, "random_state": 0}
    return cls(**{**base, **params})


def state(est):
    module = est.net_.module_ if hasattr(est, "net_") else est.module_
    return module.state_dict()


def losses(est):
    if hasattr(est, "net_"):
        return np.array(est.net_.history[:, "train_loss"])
    return np.array(est.loss_curve_)


def assert_same_fit(a, b, X):
    sa, sb = state(a), state(b)
    assert sa.keys() == sb.keys()
    for key in sa:
        assert torch.equal(sa[key], sb[key]), key
    np.testing.assert_array_equal(
        a.predict_proba_windows(X), b.predict_proba_windows(X)
    )


@pytest.mark.parametrize("name", ["cnn", "lstm", "siamese-lstm"])
def test_bfloat16_fit_is_repeatable_and_float32_outside_training(rows, name):
    X, y = rows
    default = tiny(name).fit(X, y)
    bf16 = tiny(name, train_precision="bfloat16").fit(X, y)
    assert not torch.is_autocast_enabled("cpu")
    assert all(v.dtype != torch.bfloat16 for v in state(bf16).values())
    # A different fit (bfloat16 rounding), repeatable to the bit.
    assert any(not torch.equal(v, state(default)[k]) for k, v in state(bf16).items())
    assert_same_fit(bf16, tiny(name, train_precision="bfloat16").fit(X, y), X)
    proba = bf16.predict_proba_windows(X)
    assert proba.dtype == np.float64
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    if name == "siamese-lstm":
        assert bf16.reference_embeddings_.dtype == torch.float32


@pytest.mark.parametrize("name", ["lstm", "siamese-lstm"])
def test_bfloat16_fit_learns_as_float32(rows, name):
    # Each forward pass must see the updated weights: with autocast's cache
    # the bfloat16 copies of the initial weights served every pass.
    X, y = rows
    default = tiny(name, lr=1e-2, max_epochs=6).fit(X, y)
    bf16 = tiny(name, lr=1e-2, max_epochs=6, train_precision="bfloat16").fit(X, y)
    np.testing.assert_allclose(losses(bf16), losses(default), atol=0.02)


def test_float32_is_the_default(rows):
    X, y = rows
    assert LSTMClassifier().train_precision == "float32"
    assert SiameseVotingClassifier().train_precision == "float32"
    assert_same_fit(
        tiny("lstm").fit(X, y), tiny("lstm", train_precision="float32").fit(X, y), X
    )


@pytest.mark.parametrize("name", ["cnn", "siamese-lstm"])
def test_train_precision_is_validated(rows, name):
    X, y = rows
    with pytest.raises(ValueError, match="train_precision"):
        tiny(name, train_precision="float16").fit(X, y)
