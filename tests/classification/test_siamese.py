"""Tests of SiameseVotingClassifier on small synthetic windows."""

import pickle
from functools import partial

import joblib
import numpy as np
import pandas as pd
import pytest
import torch
from _settings import ENCODERS
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV
from sklearn.utils._param_validation import InvalidParameterError
from torch import nn

from sksiam.classification import SiameseVotingClassifier, _siamese
from sksiam.classification._siamese import (
    _cached_votes,
    _naive_votes,
    _sample_pairs,
)
from sksiam.networks import CNNEncoder

N_CHANNELS, WINDOW = 3, 16
TINY_CNN, TINY_LSTM = ENCODERS["cnn"], ENCODERS["lstm"]


def make_rows(n_rows, seed, error_rate=0.5):
    """Rows of 1-4 windows; erroneous rows carry a faster, offset oscillation.

    Normal windows: a slow sine on every channel plus noise. Erroneous windows
    add a fast sine on channel 0 and an offset on channel 1, so the label is
    learnable from any single window.
    """
    rng = np.random.RandomState(seed)
    t = np.arange(WINDOW)
    y = (rng.uniform(size=n_rows) < error_rate).astype(int)
    y[:2] = [0, 1]  # both classes always present
    rows = []
    for label in y:
        n_win = rng.randint(1, 5)
        phase = rng.uniform(0, 2 * np.pi, size=(n_win, N_CHANNELS, 1))
        w = np.sin(2 * np.pi * t / WINDOW + phase)
        w = w + 0.3 * rng.normal(size=w.shape)
        if label:
            w[:, 0] += np.sin(2 * np.pi * 4 * t / WINDOW)
            w[:, 1] += 1.0
        rows.append(w.astype(np.float32))
    return rows, y


def tiny(**params):
    defaults = dict(
        encoder="cnn",
        **TINY_CNN,
        head_hidden=(8,),
        n_pairs=256,
        lr=0.01,
        batch_size=32,
        max_epochs=6,
        random_state=0,
    )
    return SiameseVotingClassifier(**{**defaults, **params})


@pytest.fixture(scope="module")
def data():
    X_train, y_train = make_rows(40, seed=0)
    X_test, y_test = make_rows(30, seed=1)
    return X_train, y_train, X_test, y_test


@pytest.fixture(scope="module")
def fitted(data):
    X_train, y_train, _, _ = data
    return tiny().fit(X_train, y_train)


def _windows(rows):
    return torch.tensor(np.concatenate(rows))


# --------------------------------------------------------------------- learning


@pytest.mark.parametrize(
    "params, min_accuracy",
    [
        ({}, 0.9),
        ({"encoder": "lstm", **TINY_LSTM, "max_epochs": 8}, 0.8),
    ],
    ids=["cnn", "lstm"],
)
def test_learns_above_chance(data, params, min_accuracy):
    X_train, y_train, X_test, y_test = data
    clf = tiny(**params).fit(X_train, y_train)
    assert clf.loss_curve_[-1] < clf.loss_curve_[0]
    assert (clf.predict(X_test) == y_test).mean() >= min_accuracy
    proba = clf.predict_proba(X_test)
    assert proba.shape == (len(X_test), 2)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)


def test_fitted_attributes(data, fitted):
    X_train, y_train, _, _ = data
    windows = np.concatenate(X_train)
    window_y = np.repeat(y_train, [len(r) for r in X_train])
    assert fitted.n_channels_ == N_CHANNELS and fitted.window_length_ == WINDOW
    np.testing.assert_array_equal(fitted.classes_, [0, 1])
    # All normal training windows, nothing else, in training order.
    np.testing.assert_array_equal(
        fitted.reference_indices_, np.flatnonzero(window_y == 0)
    )
    np.testing.assert_array_equal(fitted.references_, windows[window_y == 0])
    with torch.no_grad():
        expected = fitted.module_.encode(torch.tensor(fitted.references_))
    torch.testing.assert_close(fitted.reference_embeddings_, expected)
    assert not fitted.module_.training
    assert len(fitted.loss_curve_) == fitted.max_epochs
    assert fitted.n_pairs_ == 256


def test_float_n_pairs_is_a_multiple_of_the_windows(data):
    X_train, y_train, _, _ = data
    n_windows = sum(len(r) for r in X_train)
    clf = tiny(n_pairs=1.5, max_epochs=1).fit(X_train, y_train)
    assert clf.n_pairs_ == int(np.ceil(1.5 * n_windows))


def test_probabilities_are_vote_fractions(data, fitted):
    _, _, X_test, _ = data
    windows = _windows(X_test)
    votes = _naive_votes(fitted.module_, windows, torch.tensor(fitted.references_))
    proba = fitted.predict_proba_windows(X_test)
    n_refs = len(fitted.references_)
    np.testing.assert_array_equal(proba[:, 1], votes.numpy() / n_refs)
    np.testing.assert_array_equal(proba[:, 0], 1 - votes.numpy() / n_refs)
    # A tie goes to the normal class (classes_[0]).
    tie = np.array([[0.5, 0.5]])
    assert fitted.classes_[tie.argmax(axis=1)][0] == fitted.classes_[0]


# --------------------------------------------------------- cached == naive votes


@pytest.mark.parametrize(
    "params",
    [{}, {"encoder": "lstm", **TINY_LSTM, "max_epochs": 2}],
    ids=["cnn", "lstm"],
)
def test_cached_votes_equal_naive_votes(data, params):
    X_train, y_train, X_test, _ = data
    clf = tiny(**params).fit(X_train, y_train)
    windows = _windows(X_test)
    refs = torch.tensor(clf.references_)
    naive = _naive_votes(clf.module_, windows, refs)
    # Votes must not be all-or-nothing, or equality would prove little.
    assert 0 < naive.sum() < len(windows) * len(refs)
    n_refs = len(refs)
    for batch_size in (1, n_refs, 3 * n_refs + 1, 10**6):
        cached = _cached_votes(
            clf.module_, windows, clf.reference_embeddings_, batch_size
        )
        assert cached.dtype == naive.dtype
        assert torch.equal(cached, naive), batch_size
    # The estimator's own path is the cached one.
    assert np.array_equal(clf._vote_counts(windows.numpy()), naive.numpy())


# ------------------------------------------------------------------ pair sampler


def test_sample_pairs_counts_balance_and_labels():
    y = torch.tensor([0, 1, 0, 0, 1, 0, 1, 0, 0, 0])
    gen = torch.Generator().manual_seed(0)
    first, second, target = _sample_pairs(y, 1001, 0.3, gen)
    assert first.shape == second.shape == target.shape == (1001,)
    assert int(target.sum()) == 300  # floor(0.3 * 1001 + 0.5)
    nn_pairs, en_pairs = target == 0, target == 1
    # normal-normal: two distinct normal windows
    assert (y[first[nn_pairs]] == 0).all() and (y[second[nn_pairs]] == 0).all()
    assert (first[nn_pairs] != second[nn_pairs]).all()
    # erroneous-normal: erroneous first, normal second
    assert (y[first[en_pairs]] == 1).all() and (y[second[en_pairs]] == 0).all()
    # Only the given windows, and every one of them gets drawn.
    used = torch.cat([first, second]).unique()
    assert used.tolist() == list(range(len(y)))
    # Shuffled: the two kinds are interleaved, not in two blocks.
    assert target[:300].sum() < 300


@pytest.mark.parametrize("balance, n_en", [(0.0, 0), (1.0, 50), (0.5, 25)])
def test_sample_pairs_extremes(balance, n_en):
    y = torch.tensor([0, 0, 1])
    gen = torch.Generator().manual_seed(0)
    _, _, target = _sample_pairs(y, 50, balance, gen)
    assert int(target.sum()) == n_en


@settings(max_examples=60, deadline=None)
@given(
    labels=st.lists(st.integers(0, 1), min_size=3, max_size=40).filter(
        lambda v: v.count(0) >= 2 and v.count(1) >= 1
    ),
    n_pairs=st.integers(1, 300),
    balance=st.floats(0, 1),
    seed=st.integers(0, 2**31 - 1),
)
def test_sample_pairs_invariants(labels, n_pairs, balance, seed):
    y = torch.tensor(labels)
    gen = torch.Generator().manual_seed(seed)
    first, second, target = _sample_pairs(y, n_pairs, balance, gen)
    assert len(first) == len(second) == len(target) == n_pairs
    assert int(target.sum()) == int(np.floor(balance * n_pairs + 0.5))
    assert ((0 <= first) & (first < len(y)) & (0 <= second) & (second < len(y))).all()
    # The target says whether the pair mixes the classes; second is always normal.
    assert torch.equal(target, (y[first] != y[second]).float())
    assert (y[second] == 0).all() and (first != second).all()


def test_sample_pairs_needs_two_normal_windows():
    y = torch.tensor([0, 1, 1])
    gen = torch.Generator().manual_seed(0)
    with pytest.raises(ValueError, match="1 normal window"):
        _sample_pairs(y, 10, 0.5, gen)
    # Only erroneous-normal pairs: one normal window is enough.
    _, second, target = _sample_pairs(y, 10, 1.0, gen)
    assert (second == 0).all() and (target == 1).all()


def test_fit_draws_fresh_pairs_from_training_windows_each_epoch(data, monkeypatch):
    X_train, y_train, _, _ = data
    window_y = np.repeat(y_train, [len(r) for r in X_train])
    calls = []

    def spy(y, n_pairs, pair_balance, generator):
        out = _sample_pairs(y, n_pairs, pair_balance, generator)
        calls.append((y.clone(), n_pairs, pair_balance, out))
        return out

    monkeypatch.setattr(_siamese, "_sample_pairs", spy)
    tiny(max_epochs=3, n_pairs=100, pair_balance=0.25).fit(X_train, y_train)
    assert len(calls) == 3
    for y, n_pairs, balance, (_, _, target) in calls:
        np.testing.assert_array_equal(y.numpy(), window_y)
        assert (n_pairs, balance, int(target.sum())) == (100, 0.25, 25)
    assert not torch.equal(calls[0][3][0], calls[1][3][0])


# --------------------------------------------------------------- max_references


def test_max_references_caps_and_is_seeded(data):
    X_train, y_train, X_test, _ = data
    window_y = np.repeat(y_train, [len(r) for r in X_train])
    windows = np.concatenate(X_train)
    a = tiny(max_references=7, max_epochs=1).fit(X_train, y_train)
    b = tiny(max_references=7, max_epochs=1).fit(X_train, y_train)
    c = tiny(max_references=7, max_epochs=1, random_state=1).fit(X_train, y_train)
    assert a.references_.shape == (7, N_CHANNELS, WINDOW)
    assert a.reference_embeddings_.shape[0] == 7
    idx = a.reference_indices_
    assert len(np.unique(idx)) == 7 and (window_y[idx] == 0).all()
    np.testing.assert_array_equal(a.references_, windows[idx])
    np.testing.assert_array_equal(idx, b.reference_indices_)
    assert not np.array_equal(idx, c.reference_indices_)
    # Votes are fractions of the 7 references.
    proba = a.predict_proba_windows(X_test)
    np.testing.assert_allclose(proba[:, 1] * 7, np.round(proba[:, 1] * 7), atol=1e-9)
    # A cap above the number of normal windows keeps them all.
    big = tiny(max_references=10_000, max_epochs=1).fit(X_train, y_train)
    assert len(big.references_) == (window_y == 0).sum()


# ------------------------------------------------------------------ determinism


def test_same_random_state_same_fit(data):
    X_train, y_train, X_test, _ = data
    state = torch.random.get_rng_state()
    a = tiny(max_epochs=2).fit(X_train, y_train)
    # Seeding happens in a fork: the caller's global torch RNG is untouched.
    assert torch.equal(torch.random.get_rng_state(), state)
    b = tiny(max_epochs=2).fit(X_train, y_train)
    c = tiny(max_epochs=2, random_state=1).fit(X_train, y_train)
    assert a.loss_curve_ == b.loss_curve_
    for (name, pa), pb in zip(
        a.module_.state_dict().items(), b.module_.state_dict().values(), strict=True
    ):
        assert torch.equal(pa, pb), name
    np.testing.assert_array_equal(a.predict_proba(X_test), b.predict_proba(X_test))
    assert a.loss_curve_ != c.loss_curve_


def test_dropout_in_head_is_seeded(data):
    X_train, y_train, _, _ = data
    a = tiny(head_dropout=0.5, max_epochs=2).fit(X_train, y_train)
    b = tiny(head_dropout=0.5, max_epochs=2).fit(X_train, y_train)
    assert a.loss_curve_ == b.loss_curve_


# ------------------------------------------------------------------ persistence


def test_joblib_round_trip(data, fitted, tmp_path):
    _, _, X_test, _ = data
    path = tmp_path / "siamese.joblib"
    joblib.dump(fitted, path)
    loaded = joblib.load(path)
    np.testing.assert_array_equal(
        loaded.predict_proba_windows(X_test), fitted.predict_proba_windows(X_test)
    )
    np.testing.assert_array_equal(loaded.predict(X_test), fitted.predict(X_test))
    torch.testing.assert_close(
        loaded.reference_embeddings_, fitted.reference_embeddings_, rtol=0, atol=0
    )
    assert loaded.reference_embeddings_.device.type == "cpu"
    # Pickling left the live estimator alone.
    assert isinstance(fitted.module_, nn.Module)


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_cuda_model_predicts_on_cpu_only_machine(data, fitted):
    _, _, X_test, _ = data
    expected = fitted.predict_proba(X_test)
    model = pickle.loads(pickle.dumps(fitted))
    model.set_params(device="cuda")  # as if it had been trained on a GPU
    model = pickle.loads(pickle.dumps(model))
    with pytest.warns(UserWarning, match="CUDA is not available"):
        proba = model.predict_proba(X_test)
    np.testing.assert_array_equal(proba, expected)


def test_getstate_stores_torch_objects_as_bytes(fitted):
    state = fitted.__getstate__()
    assert isinstance(state["module_"], bytes)
    assert isinstance(state["reference_embeddings_"], bytes)
    assert isinstance(fitted.__dict__["module_"], nn.Module)


# ------------------------------------------------------------ sklearn machinery


def test_clone_and_params():
    enc = CNNEncoder(N_CHANNELS, WINDOW, **TINY_CNN)
    clf = tiny(encoder=enc)
    params = clf.get_params(deep=True)
    assert params["encoder"] is enc and params["n_pairs"] == 256
    cloned = clone(clf)
    assert cloned.encoder is not enc and isinstance(cloned.encoder, CNNEncoder)
    assert cloned.set_params(lr=0.5, max_epochs=2).get_params()["lr"] == 0.5
    assert clf.lr == 0.01


def test_module_instance_encoder_is_copied_not_trained(data):
    X_train, y_train, X_test, _ = data
    enc = CNNEncoder(N_CHANNELS, WINDOW, **TINY_CNN)
    before = {k: v.clone() for k, v in enc.state_dict().items()}
    clf = tiny(encoder=enc, max_epochs=2).fit(X_train, y_train)
    for k, v in enc.state_dict().items():
        assert torch.equal(v, before[k]), k
    assert clf.module_.encoder is not enc
    assert clf.predict(X_test).shape == (len(X_test),)


def test_callable_encoder(data):
    X_train, y_train, _, _ = data
    seen = []

    def factory(n_channels, window, width):
        seen.append((n_channels, window, width))
        return CNNEncoder(n_channels, window, conv_channels=(width,), kernel_size=3)

    clf = tiny(encoder=partial(factory, width=5), max_epochs=1)
    clf.fit(X_train, y_train)
    assert seen == [(N_CHANNELS, WINDOW, 5)]
    assert clf.reference_embeddings_.shape[1] == 5 * ((WINDOW - 2) // 2)


def test_grid_search(data):
    X_train, y_train, _, _ = data
    grid = GridSearchCV(
        tiny(n_pairs=64),
        {"lr": [1e-3, 1e-2], "batch_size": [16, 64], "max_epochs": [1, 2]},
        cv=2,
    ).fit(X_train, y_train)
    assert len(grid.cv_results_["params"]) == 8
    assert set(grid.best_params_) == {"lr", "batch_size", "max_epochs"}
    assert grid.best_estimator_.max_epochs == grid.best_params_["max_epochs"]


def test_dataframe_input_and_per_window_predictions(data, fitted):
    _, _, X_test, _ = data
    df = pd.DataFrame({"kinematics": X_test, "gesture": "G1"})
    np.testing.assert_array_equal(fitted.predict(df), fitted.predict(X_test))
    assert fitted.predict_windows(df).shape == (sum(len(r) for r in X_test),)


def test_verbose_prints_epoch_losses(data, capsys):
    X_train, y_train, _, _ = data
    tiny(max_epochs=2, verbose=1).fit(X_train, y_train)
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 and lines[1].startswith("epoch 2/2")


# ----------------------------------------------------------------------- errors


def test_rejects_more_than_two_classes(data):
    X_train, y_train, _, _ = data
    y3 = y_train.copy()
    y3[:3] = 2
    with pytest.raises(ValueError, match="Only binary classification.*got 3 classes"):
        tiny().fit(X_train, y3)
    with pytest.raises(ValueError, match="got 1 class"):
        tiny().fit(X_train, np.zeros_like(y_train))


def test_rejects_input_outside_window_protocol(data, fitted):
    X_train, y_train, _, _ = data
    # Rows holding (n_frames, n_channels) sequences: SlidingWindows is missing.
    sequences = pd.DataFrame({"kinematics": [r[0].T for r in X_train]})
    with pytest.raises(ValueError, match="row 0 .*SlidingWindows"):
        tiny().fit(sequences, y_train)
    with pytest.raises(ValueError, match="row 0 .*SlidingWindows"):
        fitted.predict(sequences)
    with pytest.raises(ValueError, match="4 channels.*fitted on windows with 3"):
        fitted.predict([np.zeros((2, 4, WINDOW))])
    with pytest.raises(ValueError, match="length 9.*length 16"):
        fitted.predict_proba_windows([np.zeros((2, N_CHANNELS, 9))])
    with pytest.raises(ValueError, match="3 rows but y has 2"):
        tiny().fit(X_train[:3], y_train[:2])


@pytest.mark.parametrize(
    "params, error, match",
    [
        ({"pair_balance": 1.5}, InvalidParameterError, "pair_balance"),
        ({"n_pairs": 0}, InvalidParameterError, "n_pairs"),
        ({"encoder": "gru"}, InvalidParameterError, "encoder"),
        ({"head_hidden": (8, 0)}, ValueError, "head_hidden"),
        ({"conv_channels": (4, 0)}, ValueError, "conv_channels"),
        ({"kernel_size": 0}, InvalidParameterError, "kernel_size"),
        ({"device": "quantum"}, ValueError, "not a torch device"),
    ],
)
def test_parameter_errors(data, params, error, match):
    X_train, y_train, _, _ = data
    with pytest.raises(error, match=match):
        tiny(**params).fit(X_train, y_train)


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_fit_on_missing_cuda_fails_clearly(data):
    X_train, y_train, _, _ = data
    with pytest.raises(ValueError, match="CUDA is not available"):
        tiny(device="cuda").fit(X_train, y_train)


class _NoDim(nn.Module):
    def forward(self, x):
        return x.flatten(1)


class _WrongDim(_NoDim):
    output_dim = 7


@pytest.mark.parametrize(
    "encoder, error, match",
    [
        (_NoDim(), ValueError, "output_dim"),
        (_WrongDim(), ValueError, r"shape \(1, 48\).*\(1, 7\)"),
        (lambda n_channels, window: "not a module", TypeError, "nn.Module"),
    ],
)
def test_bad_encoders(data, encoder, error, match):
    X_train, y_train, _, _ = data
    with pytest.raises(error, match=match):
        tiny(encoder=encoder).fit(X_train, y_train)


def test_encoder_params_with_module_instance(data):
    X_train, y_train, _, _ = data
    enc = CNNEncoder(N_CHANNELS, WINDOW, **TINY_CNN)
    with (
        pytest.warns(FutureWarning, match="encoder_params is deprecated"),
        pytest.raises(ValueError, match="encoder_params only applies"),
    ):
        tiny(encoder=enc, encoder_params={"pool": 1}).fit(X_train, y_train)
