"""Siamese training: each distinct window of a batch encoded once (issue 12)."""

import copy

import numpy as np
import pytest
import torch
from torch import nn

from sksiam.classification import SiameseVotingClassifier, _siamese
from sksiam.classification._siamese import _encodes_per_window, _pair_logits
from sksiam.networks import CNNEncoder, LSTMEncoder, SiameseNet


def _per_pair_logits(net, X, first, second, *, unique):
    """The training step's encoding before issue 12: both sides of every pair
    through the encoder in one pass, a window once per use (`unique` ignored)."""
    xa, xb = X[first], X[second]
    e = net.encode(torch.cat([xa, xb]))
    return net.compare(e[: len(xa)], e[len(xa) :])


def _data(n_rows=16, n_windows=3, seed=0):
    rng = np.random.RandomState(seed)
    y = np.arange(n_rows) % 2
    X = [rng.normal(size=(n_windows, 2, 16)) + label for label in y]
    return X, y


def _params(clf):
    return [p.detach().clone() for p in clf.module_.parameters()]


class _Custom(nn.Module):
    """A user's encoder: its forward is unknown (it might drop out)."""

    output_dim = 8

    def __init__(self):
        super().__init__()
        self.linear = nn.Linear(2 * 16, 8)

    def forward(self, x):
        return self.linear(x.flatten(1))


@pytest.mark.parametrize(
    "encoder, expected",
    [
        (LSTMEncoder(2, 16, hidden_sizes=(8, 4)), True),
        (nn.Sequential(nn.Conv1d(2, 4, 3), nn.ReLU(), nn.Flatten()), True),
        (nn.Sequential(nn.Flatten(), nn.Dropout(0.0), nn.Linear(32, 8)), True),
        (CNNEncoder(2, 16, conv_channels=(4,), kernel_size=3), False),  # BN, dropout
        (CNNEncoder(2, 16, conv_channels=(4,), kernel_size=3, dropout=0.0), False),
        (nn.Sequential(nn.Flatten(), nn.Dropout(0.1), nn.Linear(32, 8)), False),
        (nn.LSTM(2, 4, num_layers=2, dropout=0.5), False),
        (nn.Sequential(nn.Flatten(), nn.RReLU()), False),
        (_Custom(), False),
    ],
)
def test_encodes_per_window(encoder, expected):
    assert _encodes_per_window(encoder) is expected


def _one_step(net, X, first, second, target, pair_logits, unique):
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-2)
    loss = nn.BCEWithLogitsLoss()(
        pair_logits(net, X, first, second, unique=unique), target
    )
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return loss.item()


def test_unique_step_matches_per_pair_encoding():
    torch.manual_seed(0)
    net = SiameseNet(LSTMEncoder(2, 16, hidden_sizes=(8, 4)), (8,), 0.0)
    X = torch.randn(10, 2, 16)
    generator = torch.Generator().manual_seed(0)
    y = torch.tensor([0] * 6 + [1] * 4)
    first, second, target = _siamese._sample_pairs(y, 24, 0.5, generator)
    assert len(torch.unique(torch.cat([first, second]))) < 48  # repeated windows

    reference = copy.deepcopy(net)
    sizes = []
    hook = net.encoder.register_forward_pre_hook(lambda m, a: sizes.append(len(a[0])))
    loss = _one_step(net, X, first, second, target, _pair_logits, True)
    hook.remove()
    loss_ref = _one_step(reference, X, first, second, target, _per_pair_logits, True)

    assert sizes == [len(torch.unique(torch.cat([first, second])))]
    assert loss == pytest.approx(loss_ref, rel=1e-6)
    for p, q in zip(net.parameters(), reference.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=1e-6)


def test_lstm_fit_matches_per_pair_encoding(monkeypatch):
    X, y = _data()
    clf = SiameseVotingClassifier(
        "lstm",
        hidden_sizes=(8, 4),
        head_hidden=(8,),
        n_pairs=40,
        batch_size=16,
        max_epochs=2,
        lr=1e-2,
        random_state=0,
    )
    new = clf.fit(X, y)
    params, losses = _params(new), list(new.loss_curve_)
    monkeypatch.setattr(_siamese, "_pair_logits", _per_pair_logits)
    old = SiameseVotingClassifier(**clf.get_params()).fit(X, y)
    np.testing.assert_allclose(losses, old.loss_curve_, rtol=1e-5)
    for p, q in zip(params, _params(old), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=1e-5)


def test_cnn_fit_is_todays_computation(monkeypatch):
    # Batch norm and dropout see every use: the CNN keeps per-pair encoding,
    # to the bit.
    X, y = _data()
    params = dict(
        conv_channels=(4,),
        kernel_size=3,
        head_hidden=(8,),
        n_pairs=40,
        batch_size=16,
        max_epochs=2,
        random_state=0,
    )
    new = SiameseVotingClassifier(**params).fit(X, y)
    monkeypatch.setattr(_siamese, "_pair_logits", _per_pair_logits)
    old = SiameseVotingClassifier(**params).fit(X, y)
    assert new.loss_curve_ == old.loss_curve_
    for p, q in zip(_params(new), _params(old), strict=True):
        assert torch.equal(p, q)


@pytest.mark.parametrize(
    "params",
    [
        dict(encoder="lstm", hidden_sizes=(8, 4)),
        dict(encoder="cnn", conv_channels=(4,), kernel_size=3),
    ],
    ids=["lstm", "cnn"],
)
def test_fits_are_bit_repeatable(params):
    X, y = _data()
    clf = SiameseVotingClassifier(
        **params,
        head_hidden=(8,),
        n_pairs=40,
        batch_size=16,
        max_epochs=2,
        random_state=3,
    )
    a, b = clf.fit(X, y), SiameseVotingClassifier(**clf.get_params()).fit(X, y)
    assert a.loss_curve_ == b.loss_curve_
    for p, q in zip(_params(a), _params(b), strict=True):
        assert torch.equal(p, q)
    assert torch.equal(a.reference_embeddings_, b.reference_embeddings_)


@pytest.mark.parametrize("pair_balance", [0.0, 0.3, 0.5, 1.0])
def test_pooled_pairs_share_a_pool_per_batch(pair_balance):
    y = torch.tensor([0] * 30 + [1] * 20)
    generator = torch.Generator().manual_seed(0)
    first, second, target = _siamese._sample_pooled_pairs(
        y, 70, 16, 6, pair_balance, generator
    )
    assert len(first) == len(second) == len(target) == 70
    for start in range(0, 70, 16):
        a, b, t = (
            first[start : start + 16],
            second[start : start + 16],
            target[start : start + 16],
        )
        assert len(torch.unique(torch.cat([a, b]))) <= 6
        assert torch.equal(y[a], t.long()) and not y[b].any()
        assert not (a[t == 0] == b[t == 0]).any()  # no window with itself
        assert t.sum() == np.floor(pair_balance * len(t) + 0.5)


def test_pair_pool_encodes_at_most_the_pool(monkeypatch):
    X, y = _data(n_rows=20)
    clf = SiameseVotingClassifier(
        "lstm",
        hidden_sizes=(8, 4),
        head_hidden=(8,),
        n_pairs=48,
        batch_size=16,
        max_epochs=2,
        pair_pool=5,
        random_state=0,
    )
    sizes = []
    encode = SiameseNet.encode

    def counting(net, x):
        if net.training:
            sizes.append(len(x))
        return encode(net, x)

    monkeypatch.setattr(SiameseNet, "encode", counting)
    a = clf.fit(X, y)
    assert len(sizes) == 6 and max(sizes) <= 5
    b = SiameseVotingClassifier(**clf.get_params()).fit(X, y)
    assert a.loss_curve_ == b.loss_curve_
    for p, q in zip(_params(a), _params(b), strict=True):
        assert torch.equal(p, q)


def test_pair_pool_is_validated():
    X, y = _data()
    with pytest.raises(ValueError, match="pair_pool"):
        SiameseVotingClassifier(pair_pool=2).fit(X, y)
