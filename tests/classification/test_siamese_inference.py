"""SiameseVotingClassifier's ``inference`` option: the encoder and head backends."""

import copy

import joblib
import numpy as np
import pytest
import torch
from _settings import ENCODERS, short_windows
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import InvalidParameterError
from test_siamese import tiny

from sksiam import io
from sksiam.classification import SiameseVotingClassifier, _fast, _siamese
from sksiam.classification._base import window_proba_function
from sksiam.classification._siamese import _cached_votes
from sksiam.datasets import make_surgical_kinematics
from sksiam.transformations import ChannelStandardScaler
from sksiam.utils import check_windows

# What the docstring promises: with int8 weights, the vote fraction moves by
# 0.01 on average and, where every vote counts once, at most 0.05 (a few pairs
# near the threshold change their vote; a prototype's vote weighs more); 97 %
# of the windows keep their label. ONNX float32 gives the same votes.
TOLERANCE = {"int8": 0.05, "onnx": 1e-6, "onnx-int8": 0.05}
MEAN_TOLERANCE = {"int8": 0.01, "onnx": 1e-6, "onnx-int8": 0.01}
ONNX = {"onnx", "onnx-int8"}


@pytest.fixture(scope="module")
def windows():
    """Standardised windows of synthetic kinematics, labelled by row."""
    frame = make_surgical_kinematics(3, 3, tasks="Suturing", random_state=0).frame
    pre = make_pipeline(*short_windows(), ChannelStandardScaler())
    return pre.fit_transform(frame), frame["error"].to_numpy()


def siamese(encoder, **params):
    return tiny(encoder=encoder, **ENCODERS[encoder], **{"max_epochs": 3, **params})


@pytest.fixture(scope="module", params=["cnn", "lstm", "lstm-prototypes"])
def fitted(request, windows):
    if request.param == "lstm-prototypes":
        return siamese("lstm", references="kmeans", n_prototypes=16).fit(*windows)
    return siamese(request.param).fit(*windows)


def _within_tolerance(got, expected, clf, inference):
    change = np.abs(got - expected)[:, 1]
    # A flipped prototype moves the fraction by its weight share (up to 0.15).
    bound = TOLERANCE[inference] if clf.references == "all" else 0.2
    assert change.max() <= bound
    assert change.mean() <= MEAN_TOLERANCE[inference]
    assert np.mean((got[:, 1] > 0.5) == (expected[:, 1] > 0.5)) >= 0.97


def _copy(clf, inference):
    """The fitted `clf` predicting with `inference` (a copy: its own backends)."""
    return copy.deepcopy(clf).set_params(inference=inference)


def test_float32_is_the_default_and_the_torch_path(fitted, windows):
    assert SiameseVotingClassifier().inference == "float32"
    X, _ = windows
    got = fitted.predict_proba_windows(X)
    stack, _, _ = check_windows(X)
    weights = fitted._vote_weights()
    with torch.inference_mode():
        votes = _cached_votes(
            fitted.module_,
            torch.as_tensor(stack),
            fitted.reference_embeddings_,
            fitted.predict_batch_size,
            None if weights is None else torch.as_tensor(weights),
        )
    total = fitted.reference_weights_.sum()
    np.testing.assert_array_equal(got[:, 1], votes.numpy() / total)
    # No backend was built for the float32 default.
    assert fitted.module_.encoder not in _fast._CACHE
    assert fitted.module_.head not in _fast._CACHE


@pytest.mark.parametrize("inference", ["int8", "onnx", "onnx-int8"])
def test_options_stay_within_tolerance_of_float32(fitted, windows, inference):
    if inference in ONNX:
        pytest.importorskip("onnxruntime")
        pytest.importorskip("onnx")
    X, _ = windows
    expected = fitted.predict_proba_windows(X)
    other = _copy(fitted, inference)
    got = other.predict_proba_windows(X)
    np.testing.assert_allclose(got.sum(axis=1), 1.0)
    _within_tolerance(got, expected, fitted, inference)
    # One window per call, as a stream makes them: the same tolerance.
    stack, _, _ = check_windows(X)
    one = np.concatenate([other.predict_proba_windows(w[None]) for w in stack[:100]])
    _within_tolerance(one, expected[:100], fitted, inference)
    # The runtime monitor's per-window function predicts with the option too.
    stream = window_proba_function(other, owner="monitor")
    np.testing.assert_array_equal(stream(stack[:1]), one[:1])
    # The backends were built once, and the references encoded once, per model.
    encoder = other.module_.encoder
    backend = _fast.inference_backend(
        encoder, inference, shape=other.references_.shape[1:]
    )
    assert _siamese._BACKEND_REFERENCES[backend][0] is other.references_


def test_an_unknown_option_is_refused_naming_the_parameter(windows, fitted):
    with pytest.raises(InvalidParameterError, match="'inference' parameter"):
        siamese("cnn", inference="float16").fit(*windows)
    clf = _copy(fitted, "float16")
    with pytest.raises(ValueError, match="inference='float16' is not a known"):
        clf.predict_proba_windows(windows[0])


def test_refit_rebuilds_the_backend(windows):
    X, y = windows
    clf = siamese("lstm", inference="int8", warm_start=True, max_epochs=1).fit(X, y)
    shape = clf.references_.shape[1:]
    first = clf.predict_proba_windows(X)
    backend = _fast.inference_backend(clf.module_.encoder, "int8", shape=shape)
    clf.fit(X, y)  # warm: the same module, new weights
    assert _fast.inference_backend(clf.module_.encoder, "int8", shape=shape) is not (
        backend
    )
    float32 = _copy(clf, "float32").predict_proba_windows(X)
    got = clf.predict_proba_windows(X)
    _within_tolerance(got, float32, clf, "int8")
    assert not np.array_equal(got, first)


@pytest.mark.parametrize("inference", ["int8", "onnx-int8"])
def test_save_and_load_keep_the_option(fitted, windows, tmp_path, inference):
    if inference in ONNX:
        pytest.importorskip("onnxruntime")
        pytest.importorskip("onnx")
    X, _ = windows
    clf = _copy(fitted, inference)
    expected = clf.predict_proba_windows(X)  # builds (and caches) the backends
    io.save(clf, tmp_path / "model.sksiam")
    joblib.dump(clf, tmp_path / "model.joblib")
    for loaded in (
        io.load(tmp_path / "model.sksiam"),
        joblib.load(tmp_path / "model.joblib"),
    ):
        assert loaded.inference == inference
        # The backends are rebuilt from the same float32 weights.
        np.testing.assert_array_equal(loaded.predict_proba_windows(X), expected)


def test_a_model_saved_before_the_option_predicts_in_float32(fitted, windows):
    X, _ = windows
    old = _copy(fitted, "int8")
    del old.inference  # as pickled before the parameter existed
    np.testing.assert_array_equal(
        old.predict_proba_windows(X), fitted.predict_proba_windows(X)
    )


def test_pair_features_in_place_equal_the_absolute_difference():
    from sksiam.networks import SiameseNet

    rng = np.random.RandomState(0)
    e1, e2 = rng.normal(size=(5, 1, 8)), rng.normal(size=(1, 7, 8))
    kept = e1.copy()
    expected = np.abs(e1 - e2)
    t1, t2 = torch.tensor(e1), torch.tensor(e2)
    with torch.no_grad():
        np.testing.assert_array_equal(SiameseNet.pair_features(t1, t2), expected)
    np.testing.assert_array_equal(SiameseNet.pair_features(e1, e2), expected)
    np.testing.assert_array_equal(e1, kept)  # the inputs stay as they were
    # Where a gradient is needed the difference is not overwritten.
    t1.requires_grad_(True)
    SiameseNet.pair_features(t1, t2).sum().backward()
    np.testing.assert_array_equal(t1.grad, np.sign(e1 - e2).sum(axis=1, keepdims=True))


def test_majority_rows_count_ties_as_normal_wherever_it_sorts():
    rng = np.random.RandomState(0)
    y = np.arange(30) % 2
    X = [rng.normal(size=(1, 3, 16)) + 0.3 * yi for yi in y]  # one window a row
    labels = np.where(y == 1, "error", "normal")  # the erroneous class first
    # Not tiny()'s settings: these make ties (two references, one epoch).
    clf = SiameseVotingClassifier(
        conv_channels=(4,),
        kernel_size=3,
        head_hidden=(8,),
        n_pairs=100,
        max_epochs=1,
        random_state=0,
        pos_label="error",
        max_references=2,
        aggregate="majority",
    ).fit(X, labels)
    tie = np.flatnonzero(clf.predict_proba_windows(X)[:, 0] == 0.5)
    assert len(tie)  # two references: ties happen
    assert (clf.predict_windows(X)[tie] == "normal").all()
    assert (clf.predict(X)[tie] == "normal").all()
    np.testing.assert_array_equal(clf.predict_proba(X)[tie], [[0.0, 1.0]] * len(tie))


def test_building_an_int8_lstm_backend_leaves_torch_random_state_alone():
    from sksiam.classification import LSTMClassifier

    rng = np.random.RandomState(0)
    X = rng.normal(size=(40, 3, 20)).astype(np.float32)
    clf = LSTMClassifier(
        hidden_sizes=(6,), head_hidden=(8,), max_epochs=1, random_state=0
    ).fit(X, np.arange(40) % 2)
    clf.set_params(inference="int8")
    torch.manual_seed(0)
    clf.predict_proba_windows(X[:1])  # the first call builds the backend
    after = torch.rand(1)
    torch.manual_seed(0)
    assert torch.equal(after, torch.rand(1))


class _MeanEncoder(torch.nn.Module):
    """An encoder without weights: the mean of channel 0."""

    output_dim = 1

    def forward(self, x):
        return x[:, 0, :].mean(dim=1, keepdim=True)


def test_an_encoder_without_weights_runs_on_every_cpu_backend():
    from sksiam.classification import SiameseVotingClassifier

    X = np.random.RandomState(0).normal(size=(6, 2, 12))
    y = np.array([0, 0, 0, 0, 1, 1])
    clf = SiameseVotingClassifier(
        _MeanEncoder(), head_hidden=(2,), n_pairs=8, max_epochs=1, random_state=0
    ).fit(X, y)
    expected = clf.predict_proba_windows(X)
    quantized = clf.set_params(inference="int8").predict_proba_windows(X)
    np.testing.assert_allclose(quantized, expected, atol=0.2)
    assert quantized.shape == expected.shape
