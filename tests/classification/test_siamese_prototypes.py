"""Tests of SiameseVotingClassifier's bounded reference sets (prototypes)."""

from contextlib import nullcontext

import joblib
import numpy as np
import pytest
import torch
from sklearn.base import clone
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils._param_validation import InvalidParameterError
from test_siamese import make_rows, tiny

from sksiam import io
from sksiam.classification import _siamese
from sksiam.classification._siamese import _encode, _select_prototypes
from sksiam.utils import check_windows

METHODS = ["kmeans", "kmedoids", "farthest"]


@pytest.fixture(scope="module")
def data():
    """Training rows A and other rows B."""
    return (*make_rows(40, seed=0), *make_rows(20, seed=1))


@pytest.fixture(scope="module")
def full(data):
    """Voting against every normal window of A."""
    return tiny().fit(*data[:2])


@pytest.fixture(scope="module", params=METHODS)
def proto(request, data):
    X_a, y_a, _, _ = data
    return tiny(references=request.param, n_prototypes=8).fit(X_a, y_a)


def _normal_windows(X, y):
    windows, rows, _ = check_windows(X)
    return windows, np.flatnonzero(np.asarray(y)[rows] == 0)


def test_prototypes_are_training_normal_windows(proto, data):
    X_a, y_a, _, _ = data
    windows, normal = _normal_windows(X_a, y_a)
    idx = proto.reference_indices_
    assert 1 <= len(idx) <= 8 and np.all(np.diff(idx) > 0)
    assert np.isin(idx, normal).all()
    np.testing.assert_array_equal(proto.references_, windows[idx])
    # The stored embeddings are those of the training windows themselves.
    torch.testing.assert_close(
        proto.reference_embeddings_,
        _encode(proto.module_, torch.tensor(windows[idx]), 64),
    )
    w = proto.reference_weights_
    assert w.dtype == np.int64 and (w > 0).all() and w.sum() == len(normal)


@pytest.mark.parametrize("method", METHODS)
def test_selection_sees_only_the_training_normals(method, data, monkeypatch):
    """fit selects from the embeddings of A's normal windows, and nothing else."""
    X_a, y_a, X_b, _ = data
    calls = []

    def spy(embeddings, *args):
        calls.append((embeddings.copy(), args))
        return _select_prototypes(embeddings, *args)

    monkeypatch.setattr(_siamese, "_select_prototypes", spy)
    clf = tiny(references=method, n_prototypes=8).fit(X_a, y_a)
    windows, normal = _normal_windows(X_a, y_a)
    ((embeddings, args),) = calls
    torch.testing.assert_close(
        torch.tensor(embeddings),
        _encode(clf.module_, torch.tensor(windows[normal]), 64),
    )
    keep, weights = _select_prototypes(embeddings, *args)
    np.testing.assert_array_equal(clf.reference_indices_, normal[keep])
    np.testing.assert_array_equal(clf.reference_weights_, weights)
    # Predicting on other rows selects nothing and changes nothing.
    before = clf.references_.copy(), clf.reference_weights_.copy()
    clf.predict_proba(X_b)
    assert len(calls) == 1
    np.testing.assert_array_equal(clf.references_, before[0])
    np.testing.assert_array_equal(clf.reference_weights_, before[1])


@pytest.mark.parametrize("method", METHODS)
def test_enough_prototypes_give_the_full_vote(method, full, data):
    X_a, y_a, X_b, _ = data
    n_normal = len(full.references_)
    clf = tiny(references=method, n_prototypes=n_normal).fit(X_a, y_a)
    np.testing.assert_array_equal(clf.reference_indices_, full.reference_indices_)
    np.testing.assert_array_equal(clf.reference_weights_, np.ones(n_normal))
    np.testing.assert_array_equal(
        clf.predict_proba_windows(X_b), full.predict_proba_windows(X_b)
    )


def test_selection_does_not_change_training(proto, full):
    for a, b in zip(
        proto.module_.state_dict().values(),
        full.module_.state_dict().values(),
        strict=True,
    ):
        assert torch.equal(a, b)
    np.testing.assert_array_equal(
        full.reference_weights_, np.ones(len(full.references_))
    )


def test_weighted_vote(proto, data):
    """The probability is the weight of the erroneous votes over the total."""
    _, _, X_b, _ = data
    windows, _, _ = check_windows(X_b)
    refs = torch.tensor(proto.references_)
    with torch.no_grad():
        different = np.stack(
            [
                (
                    torch.sigmoid(
                        proto.module_(torch.tensor(x).expand(len(refs), -1, -1), refs)
                    )
                    > 0.5
                ).numpy()
                for x in windows
            ]
        )
    w = proto.reference_weights_
    expected = different @ w / w.sum()
    np.testing.assert_allclose(proto.predict_proba_windows(X_b)[:, 1], expected)


def test_prototype_vote_approximates_full_vote(full, data):
    X_a, y_a, X_b, _ = data
    p_full = full.predict_proba_windows(X_b)[:, 1]
    gap = {}
    for k in (4, 16):
        clf = tiny(references="kmeans", n_prototypes=k).fit(X_a, y_a)
        gap[k] = np.abs(clf.predict_proba_windows(X_b)[:, 1] - p_full).mean()
    assert gap[16] <= gap[4] and gap[16] < 0.1


def test_reproducible_and_clonable(proto, data):
    X_a, y_a, X_b, _ = data
    again = clone(proto).fit(X_a, y_a)
    np.testing.assert_array_equal(again.reference_indices_, proto.reference_indices_)
    np.testing.assert_array_equal(
        again.predict_proba_windows(X_b), proto.predict_proba_windows(X_b)
    )


def test_prototypes_within_max_references(data):
    X_a, y_a, _, _ = data
    capped = tiny(max_references=30).fit(X_a, y_a)
    clf = tiny(max_references=30, references="farthest", n_prototypes=6)
    clf.fit(X_a, y_a)
    assert np.isin(clf.reference_indices_, capped.reference_indices_).all()
    assert len(clf.references_) == 6 and clf.reference_weights_.sum() == 30


def test_save_load(proto, data, tmp_path):
    _, _, X_b, _ = data
    expected = proto.predict_proba_windows(X_b)
    io.save(proto, tmp_path / "model.sksiam")
    joblib.dump(proto, tmp_path / "model.joblib")
    for loaded in (
        io.load(tmp_path / "model.sksiam"),
        joblib.load(tmp_path / "model.joblib"),
    ):
        np.testing.assert_array_equal(
            loaded.reference_weights_, proto.reference_weights_
        )
        np.testing.assert_array_equal(loaded.predict_proba_windows(X_b), expected)


def test_model_without_weights_votes_unweighted(full, data, tmp_path):
    """A model saved before prototypes (no reference_weights_) predicts as before."""
    _, _, X_b, _ = data
    joblib.dump(full, tmp_path / "model.joblib")
    old = joblib.load(tmp_path / "model.joblib")
    del old.reference_weights_
    np.testing.assert_array_equal(
        old.predict_proba_windows(X_b), full.predict_proba_windows(X_b)
    )


@pytest.mark.parametrize(
    "params", [{"references": "centres"}, {"n_prototypes": 0}, {"n_prototypes": 2.5}]
)
def test_bad_parameters(params, data):
    X_a, y_a, _, _ = data
    with pytest.raises(InvalidParameterError, match=next(iter(params))):
        tiny(**params).fit(X_a, y_a)


@pytest.mark.parametrize("method", METHODS)
def test_select_prototypes_with_repeated_rows(method):
    """Coinciding rows give fewer prototypes, never empty or zero-weight ones."""
    rng = np.random.RandomState(0)
    E = np.repeat(rng.normal(size=(3, 5)), [5, 3, 2], axis=0)
    # KMeans warns that it found fewer distinct clusters than asked for.
    with pytest.warns(ConvergenceWarning) if method != "farthest" else nullcontext():
        index, weights = _select_prototypes(E, method, 6, 0)
    assert len(index) == 3 and sorted(weights) == [2, 3, 5]
    assert len(np.unique(E[index], axis=0)) == 3


def test_farthest_point_reaches_the_extremes():
    E = np.r_[np.zeros((20, 2)), [[10.0, 0.0], [-10.0, 0.0]]]
    index, weights = _select_prototypes(E, "farthest", 3, None)
    np.testing.assert_array_equal(index, [0, 20, 21])
    np.testing.assert_array_equal(weights, [20, 1, 1])


def test_votes_in_eval_mode_whatever_the_module_mode(proto, data):
    """A module switched to training mode (dropout, batch norm) still votes in eval."""
    _, _, X_b, _ = data
    expected = proto.predict_proba_windows(X_b)
    proto.module_.train()
    try:
        np.testing.assert_array_equal(proto.predict_proba_windows(X_b), expected)
        assert proto.module_.training  # its mode is left as it was
    finally:
        proto.module_.eval()
