"""warm_start (an audit tool): a refit continues from the previous weights."""

import numpy as np
import pandas as pd
import pytest
import torch
from sklearn.base import clone

from sksiam.classification import (
    CNNClassifier,
    LSTMClassifier,
    SiameseVotingClassifier,
    WindowClassifier,
)
from sksiam.compose import GestureRouter

TINY = {
    "cnn": CNNClassifier(
        conv_channels=(4,), kernel_size=3, head_hidden=(8,), lr=1e-2, max_epochs=3
    ),
    "lstm": LSTMClassifier(
        hidden_sizes=(4,), head_hidden=(8,), head_dropout=0.0, lr=1e-2, max_epochs=3
    ),
    "siamese": SiameseVotingClassifier(
        conv_channels=(4,),
        kernel_size=3,
        head_hidden=(8,),
        n_pairs=64,
        lr=1e-2,
        max_epochs=3,
    ),
}


def _data(seed=0, window=12):
    rng = np.random.RandomState(seed)
    y = np.arange(24) % 2
    X = [rng.normal(size=(3, 2, window)) + yi for yi in y]
    return X, y


def _module(clf):
    return clf.module_ if hasattr(clf, "module_") else clf.net_.module_


def _weights(clf):
    # Parameters only: batch-norm running statistics move with every forward pass.
    return {k: v.detach().clone() for k, v in _module(clf).named_parameters()}


def _max_change(a, b):
    return max(float((a[k] - b[k]).abs().max()) for k in a)


@pytest.mark.parametrize("name", sorted(TINY))
def test_warm_refit_continues_from_the_previous_weights(name):
    X, y = _data()
    clf = clone(TINY[name]).set_params(random_state=0, warm_start=True).fit(X, y)
    before, module = _weights(clf), _module(clf)
    # A learning rate this small barely moves the weights: a warm refit must
    # end where the first fit ended.
    clf.set_params(lr=1e-9).fit(*_data(seed=1))
    assert _module(clf) is module
    assert _max_change(before, _weights(clf)) < 1e-5


@pytest.mark.parametrize("name", sorted(TINY))
def test_cold_refit_starts_from_a_new_initialisation(name):
    X, y = _data()
    clf = clone(TINY[name]).set_params(random_state=0).fit(X, y)
    before = _weights(clf)
    clf.set_params(lr=1e-9).fit(*_data(seed=1))
    after = _weights(clf)
    assert _max_change(before, after) > 1e-3
    # ... the same as a brand-new model's fit with that learning rate.
    fresh = clone(clf).fit(*_data(seed=1))
    assert _max_change(after, _weights(fresh)) == 0.0


def test_warm_skorch_history_grows():
    X, y = _data()
    clf = clone(TINY["cnn"]).set_params(random_state=0, warm_start=True).fit(X, y)
    clf.fit(X, y)
    assert len(clf.net_.history) == 2 * clf.max_epochs


@pytest.mark.parametrize("name", sorted(TINY))
def test_warm_refit_on_other_window_shapes_is_an_error(name):
    clf = clone(TINY[name]).set_params(random_state=0, warm_start=True)
    clf.fit(*_data())
    with pytest.raises(ValueError, match="warm_start=True"):
        clf.fit(*_data(window=10))


_CHANGED_ARCHITECTURE = {
    "cnn": {"conv_channels": (6,), "head_hidden": (2,)},
    "lstm": {"hidden_sizes": (5,), "head_dropout": 0.5},
    "siamese": {"conv_channels": (6,)},
}


@pytest.mark.parametrize("name", sorted(TINY))
def test_warm_refit_with_another_architecture_is_an_error(name):
    X, y = _data()
    clf = clone(TINY[name]).set_params(random_state=0, warm_start=True).fit(X, y)
    clf.set_params(lr=1e-3).fit(X, y)  # training parameters may change
    clf.set_params(**_CHANGED_ARCHITECTURE[name])
    # The network would keep its layers while get_params describes others.
    with pytest.raises(ValueError, match="architecture parameters changed") as exc:
        clf.fit(X, y)
    for key in _CHANGED_ARCHITECTURE[name]:
        assert key in str(exc.value)


def test_warm_neural_refit_with_new_classes_is_an_error():
    X, y = _data()
    clf = clone(TINY["cnn"]).set_params(random_state=0, warm_start=True).fit(X, y)
    with pytest.raises(ValueError, match="classes"):
        clf.fit(X, y + 1)


def test_warm_start_defaults_to_false():
    for est in [*TINY.values(), GestureRouter(WindowClassifier())]:
        assert est.get_params()["warm_start"] is False


def _router_data(keys, seed=0):
    rng = np.random.RandomState(seed)
    n = 8 * len(keys)
    y = np.arange(n) % 2
    X = pd.DataFrame(
        {
            "gesture": np.repeat(keys, 8),
            "kinematics": [rng.normal(size=(2, 2, 12)) + yi for yi in y],
        }
    )
    return X, y


def test_router_warm_start_reuses_the_models_of_keys_already_seen():
    est = clone(TINY["cnn"]).set_params(random_state=0, warm_start=True)
    router = GestureRouter(est, by="gesture", warm_start=True)
    router.fit(*_router_data(["G1", "G2"]))
    first = dict(router.estimators_)
    weights = _weights(first["G1"])
    router.fit(*_router_data(["G1", "G3"], seed=1))
    assert router.estimators_["G1"] is first["G1"]
    assert "G2" not in router.estimators_
    assert router.estimators_["G3"] is not first["G2"]
    # G1's network kept training: its weights moved on from where they were.
    assert _max_change(weights, _weights(router.estimators_["G1"])) > 0


def test_router_cold_refit_fits_fresh_clones():
    est = clone(TINY["cnn"]).set_params(random_state=0, warm_start=True)
    router = GestureRouter(est, by="gesture")
    router.fit(*_router_data(["G1", "G2"]))
    first = dict(router.estimators_)
    router.fit(*_router_data(["G1", "G2"], seed=1))
    assert all(router.estimators_[k] is not first[k] for k in first)


def test_router_warm_start_refits_single_class_keys_fresh():
    X, y = _router_data(["G1", "G2"])
    y = np.where(X["gesture"] == "G2", 0, y)  # G2 holds one class only
    router = GestureRouter(WindowClassifier(), by="gesture", warm_start=True)
    with pytest.warns(UserWarning, match="one class"):
        router.fit(X, y)
    trivial = router.estimators_["G2"]
    router.fit(*_router_data(["G1", "G2"]))
    assert router.estimators_["G2"] is not trivial
    assert isinstance(router.estimators_["G2"], WindowClassifier)


def test_torch_rng_untouched_by_warm_fits():
    state = torch.random.get_rng_state()
    clf = clone(TINY["lstm"]).set_params(random_state=0, warm_start=True)
    clf.fit(*_data()).fit(*_data())
    assert torch.equal(state, torch.random.get_rng_state())


def test_warm_refit_follows_new_training_settings():
    # 24 rows x 3 windows = 72 windows, a multiple of 8; one more window leaves a
    # last batch of one, which the CNN drops (batch normalisation).
    X, y = _data()
    clf = clone(TINY["cnn"]).set_params(
        random_state=0, warm_start=True, batch_size=8, max_epochs=1
    )
    clf.fit(X, y)
    assert clf.net_.iterator_train__drop_last is False
    rng = np.random.RandomState(2)
    clf.set_params(max_epochs=2, lr=1e-3).fit(
        [*X, rng.normal(size=(1, 2, 12))], [*y, 1]
    )
    assert clf.net_.iterator_train__drop_last is True
    assert len(clf.net_.history) == 3
    assert clf.net_.optimizer_.param_groups[0]["lr"] == 1e-3


@pytest.mark.parametrize("name", sorted(TINY))
def test_a_refused_refit_leaves_the_fitted_model_as_it_was(name):
    X, y = _data()
    clf = clone(TINY[name]).set_params(random_state=0).fit(X, y)
    proba, labels = clf.predict_proba(X), clf.predict(X)
    one_class = np.zeros_like(y)
    with pytest.raises(ValueError, match="class"):
        clf.fit(X, one_class)
    with pytest.raises(ValueError, match="pos_label"):
        clf.fit(X, np.where(y == 1, "erroneous", "normal"))
    np.testing.assert_array_equal(clf.classes_, [0, 1])
    np.testing.assert_array_equal(clf.predict_proba(X), proba)
    np.testing.assert_array_equal(clf.predict(X), labels)
    # Under warm_start, other channels are refused; the model keeps its own.
    warm = clone(TINY[name]).set_params(random_state=0, warm_start=True).fit(X, y)
    proba = warm.predict_proba(X)
    with pytest.raises(ValueError, match="channels"):
        warm.fit([x[:, :1] for x in X], y)
    assert warm.n_channels_ == 2
    np.testing.assert_array_equal(warm.predict_proba(X), proba)


@pytest.mark.parametrize("est", [WindowClassifier(), *TINY.values()], ids=repr)
def test_a_first_fit_that_raises_leaves_the_estimator_unfitted(est):
    from sklearn.exceptions import NotFittedError
    from sklearn.utils.validation import check_is_fitted

    X, y = _data()
    est = clone(est)
    with pytest.raises(ValueError, match="class"):
        est.fit(X, np.zeros_like(y))
    with pytest.raises(NotFittedError):
        check_is_fitted(est)
    with pytest.raises(NotFittedError):
        est.predict(X)


def test_a_warm_refit_refuses_another_optimizer_and_keeps_one_it_can_load(tmp_path):
    from functools import partial

    from sksiam.io import load, save

    X, y = _data()
    clf = clone(TINY["cnn"]).set_params(random_state=0, warm_start=True).fit(X, y)
    proba = clf.predict_proba(X)
    clf.set_params(optimizer=torch.optim.SGD)
    with pytest.raises(ValueError, match="optimizer changed since it was built"):
        clf.fit(X, y)
    np.testing.assert_array_equal(clf.predict_proba(X), proba)
    # The same optimizer, given anew (a partial, or after saving), continues.
    adam = partial(torch.optim.Adam, weight_decay=1e-4)
    clf = clone(TINY["cnn"]).set_params(random_state=0, warm_start=True, optimizer=adam)
    clf.fit(X, y).set_params(optimizer=partial(torch.optim.Adam, weight_decay=1e-4))
    clf.fit(X, y)
    clf = clone(TINY["cnn"]).set_params(random_state=0, warm_start=True).fit(X, y)
    load(save(clf, tmp_path / "cnn.skm")).fit(X, y)
