"""Tests of the skorch-based CNNClassifier and LSTMClassifier."""

import io

import joblib
import numpy as np
import pandas as pd
import pytest
import torch
from _settings import NETWORKS as TINY
from _settings import TRAIN
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import Pipeline
from skorch.exceptions import DeviceWarning

from sksiam.classification import CNNClassifier, LSTMClassifier
from sksiam.networks import CNNNet, LSTMNet

N_CHANNELS, WINDOW = 3, 12


def tiny(cls, **params):
    return cls(**{**TINY[cls], **TRAIN, "random_state": 0, **params})


def make_windows(n_rows=40, n_classes=2, seed=0, n_channels=N_CHANNELS, window=WINDOW):
    """Rows of 1-3 noisy windows; channel 0 carries a class-specific sine."""
    rng = np.random.RandomState(seed)
    y = rng.permutation(np.arange(n_rows) % n_classes)
    t = np.linspace(0, 2 * np.pi, window)
    X = []
    for label in y:
        w = rng.normal(scale=0.5, size=(rng.randint(1, 4), n_channels, window))
        w[:, 0] += 1.5 * np.sin((label + 1) * t)
        X.append(w)
    return X, y


@pytest.fixture(params=[CNNClassifier, LSTMClassifier], ids=["cnn", "lstm"])
def cls(request):
    return request.param


@pytest.fixture(scope="module")
def data():
    return make_windows()


def test_fit_predict_shapes(cls, data):
    X, y = data
    df = pd.DataFrame({"kinematics": X, "gesture": "G1"})
    clf = tiny(cls, max_epochs=1).fit(df, y)
    n_windows = sum(len(w) for w in X)

    assert (clf.n_channels_, clf.window_length_) == (N_CHANNELS, WINDOW)
    assert isinstance(clf.net_.module_, CNNNet if cls is CNNClassifier else LSTMNet)
    proba = clf.predict_proba(df)
    assert proba.shape == (len(X), 2)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert clf.predict(df).shape == (len(X),)
    assert set(clf.predict(df)) <= set(clf.classes_)
    proba_w = clf.predict_proba_windows(X)
    assert proba_w.shape == (n_windows, 2)
    assert clf.predict_windows(X).shape == (n_windows,)
    # aggregate="mean": a row's probability is the mean over its windows.
    np.testing.assert_allclose(proba[0], proba_w[: len(X[0])].mean(axis=0))


@pytest.mark.parametrize("n_classes", [2, 3])
def test_learns_above_chance(cls, n_classes):
    X, y = make_windows(n_rows=60, n_classes=n_classes, seed=0)
    X_test, y_test = make_windows(n_rows=30, n_classes=n_classes, seed=1)
    names = np.array(["normal", "erroneous", "other"])[:n_classes]
    clf = tiny(cls, pos_label="erroneous").fit(X, names[y])
    assert list(clf.classes_) == sorted(names)
    assert clf.predict_proba(X_test).shape == (len(X_test), n_classes)
    assert clf.score(X_test, names[y_test]) >= 0.8


def test_random_state_repeatable(cls, data):
    X, y = data
    rng_before = torch.random.get_rng_state()
    threads = torch.get_num_threads()
    a = tiny(cls, random_state=0).fit(X, y).predict_proba_windows(X)
    b = tiny(cls, random_state=0).fit(X, y).predict_proba_windows(X)
    c = tiny(cls, random_state=1).fit(X, y).predict_proba_windows(X)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # fit seeds torch only inside a fork: the caller's RNG and threads are intact.
    assert torch.equal(torch.random.get_rng_state(), rng_before)
    assert torch.get_num_threads() == threads


def test_random_state_none_follows_numpy_seed(data):
    # scikit-learn's convention: random_state=None draws from numpy's global RNG.
    X, y = data
    saved = np.random.get_state()  # noqa: NPY002
    try:
        probas = []
        for _ in range(2):
            np.random.seed(3)  # noqa: NPY002
            clf = tiny(CNNClassifier, random_state=None, max_epochs=1).fit(X, y)
            probas.append(clf.predict_proba_windows(X))
    finally:
        np.random.set_state(saved)  # noqa: NPY002
    np.testing.assert_array_equal(probas[0], probas[1])


def test_prediction_in_eval_mode_and_batch_independent(data):
    X, y = data
    # Dropout in the head would make training-mode predictions random.
    clf = tiny(LSTMClassifier, head_dropout=0.5, max_epochs=1).fit(X, y)
    full = clf.predict_proba_windows(X)
    np.testing.assert_array_equal(full, clf.predict_proba_windows(X))
    one_by_one = np.concatenate(
        [clf.predict_proba_windows([w[i : i + 1]]) for w in X for i in range(len(w))]
    )
    np.testing.assert_allclose(full, one_by_one, rtol=1e-5, atol=1e-6)
    # A module put back in training mode still predicts in eval mode, and
    # keeps its mode.
    clf.net_.module_.train()
    np.testing.assert_array_equal(full, clf.predict_proba_windows(X))
    assert all(m.training for m in clf.net_.module_.modules())


def test_joblib_round_trip(cls, data, tmp_path):
    X, y = data
    clf = tiny(cls, max_epochs=2).fit(X, y)
    path = tmp_path / "model.joblib"
    joblib.dump(clf, path)
    loaded = joblib.load(path)
    np.testing.assert_array_equal(
        loaded.predict_proba_windows(X), clf.predict_proba_windows(X)
    )
    np.testing.assert_array_equal(loaded.predict(X), clf.predict(X))


def test_model_trained_on_cuda_loads_on_cpu(cls, data, monkeypatch):
    X, y = data
    clf = tiny(cls, max_epochs=2).fit(X, y)
    expected = clf.predict_proba_windows(X)
    clf.net_.device = "cuda"  # as if it had been trained there
    buffer = io.BytesIO()
    joblib.dump(clf, buffer)
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    buffer.seek(0)
    with pytest.warns(DeviceWarning, match="(?i)cuda"):
        loaded = joblib.load(buffer)
    assert torch.device(loaded.net_.device).type == "cpu"
    assert next(loaded.net_.module_.parameters()).device.type == "cpu"
    np.testing.assert_array_equal(loaded.predict_proba_windows(X), expected)


def test_to_device(data, monkeypatch):
    X, y = data
    clf = tiny(CNNClassifier, max_epochs=1).fit(X, y)
    expected = clf.predict_proba_windows(X)
    assert clf.to_device("cpu") is clf
    assert clf.net_.device == "cpu"
    np.testing.assert_array_equal(clf.predict_proba_windows(X), expected)

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ValueError, match="CUDA is not available"):
        clf.to_device("cuda")
    with pytest.raises(ValueError, match="CUDA is not available"):
        clone(clf).set_params(device="cuda").fit(X, y)
    with pytest.raises(ValueError, match="not a torch device"):
        clone(clf).set_params(device="gpu0").fit(X, y)
    # Other backends: named by the parameter too, where this build lacks them.
    monkeypatch.setattr(torch.backends.mps, "is_available", lambda: False)
    with pytest.raises(ValueError, match=r"device='mps' asks for the 'mps' backend"):
        clone(clf).set_params(device="mps").fit(X, y)
    with pytest.raises(ValueError, match="'mps' backend"):
        clf.to_device("mps")


def test_grid_search(data):
    X, y = data
    grid = {"lr": [1e-3, 1e-2], "batch_size": [8, 16], "max_epochs": [1, 2]}
    search = GridSearchCV(tiny(CNNClassifier), grid, cv=2, error_score="raise").fit(
        X, y
    )
    assert len(search.cv_results_["params"]) == 8
    assert np.isfinite(search.cv_results_["mean_test_score"]).all()
    assert search.best_estimator_.get_params()["lr"] == search.best_params_["lr"]
    assert search.predict(X).shape == (len(X),)


def test_params_clone_and_nested_set_params(cls):
    pipe = Pipeline([("clf", cls(random_state=0))])
    params = pipe.get_params(deep=True)
    assert params["clf__head_hidden"] == cls().head_hidden
    assert params["clf__optimizer"] is torch.optim.Adam
    pipe.set_params(clf__lr=0.05, clf__batch_size=10)
    cloned = clone(pipe)
    assert cloned.named_steps["clf"].lr == 0.05
    assert cloned.named_steps["clf"].batch_size == 10
    assert not hasattr(cloned.named_steps["clf"], "net_")


def test_wrong_window_shape_errors(cls, data):
    X, y = data
    clf = tiny(cls, max_epochs=1).fit(X, y)
    with pytest.raises(ValueError, match="4 channels.*fitted on windows with 3"):
        clf.predict([np.zeros((2, 4, WINDOW))])
    with pytest.raises(ValueError, match="length 10.*fitted on windows of length 12"):
        clf.predict_proba_windows([np.zeros((2, N_CHANNELS, 10))])
    with pytest.raises(ValueError, match="stack of shape"):
        # A row that still holds an unwindowed (n_frames, n_channels) sequence.
        clf.predict(pd.DataFrame({"kinematics": [np.zeros((50, N_CHANNELS))]}))


def test_pos_weight_from_training_windows(cls):
    # 10 normal rows of 3 windows, 10 erroneous rows of 1 window: the paper's
    # ratio counts windows (30 / 10), not rows (10 / 10).
    rng = np.random.RandomState(0)
    X = [rng.normal(size=(3, 2, WINDOW)) for _ in range(10)]
    X += [rng.normal(size=(1, 2, WINDOW)) for _ in range(10)]
    y = np.repeat([0, 1], 10)
    clf = tiny(cls, max_epochs=1).fit(X, y)
    assert clf.pos_weight_ == pytest.approx(3.0)
    assert clf.class_weight_ is None
    assert clf.net_.criterion_.pos_weight.item() == pytest.approx(3.0)

    clf = tiny(cls, max_epochs=1, pos_weight=2.5).fit(X, y)
    assert clf.net_.criterion_.pos_weight.item() == pytest.approx(2.5)
    clf = tiny(cls, max_epochs=1, pos_weight=None).fit(X, y)
    assert clf.pos_weight_ is None and clf.net_.criterion_.pos_weight is None

    # Multi-class: balanced weights n_windows / (n_classes * count) on windows.
    y3 = np.repeat([0, 1, 2, 2], 5)  # windows per class: 15, 15, 10
    clf = tiny(cls, max_epochs=1).fit(X, y3)
    expected = 40 / (3 * np.array([15, 15, 10]))
    np.testing.assert_allclose(clf.class_weight_, expected)
    np.testing.assert_allclose(clf.net_.criterion_.weight.numpy(), expected, rtol=1e-6)
    assert clf.pos_weight_ is None
    with pytest.raises(ValueError, match="binary problem.*3 classes"):
        tiny(cls, max_epochs=1, pos_weight=2.0).fit(X, y3)


def test_pos_weight_shifts_decisions():
    # On pure noise, a heavy positive weight makes the net answer "erroneous",
    # a light one "normal".
    rng = np.random.RandomState(0)
    X = rng.normal(size=(200, 2, 8))
    y = np.arange(200) % 2
    rates = [
        tiny(CNNClassifier, pos_weight=w, max_epochs=3).fit(X, y).predict(X).mean()
        for w in (0.05, 20.0)
    ]
    assert rates[0] < 0.2 and rates[1] > 0.8


def test_invalid_settings(cls, data):
    X, y = data
    with pytest.raises(ValueError, match="1 class"):
        tiny(cls).fit(X, np.zeros(len(X)))
    with pytest.raises(ValueError, match=r"head_hidden must be a tuple.*\(4, 0\)"):
        tiny(cls, head_hidden=(4, 0)).fit(X, y)
    with pytest.raises(ValueError, match="non-empty tuple"):
        first = "conv_channels" if cls is CNNClassifier else "hidden_sizes"
        tiny(cls, **{first: ()}).fit(X, y)


def test_cnn_window_too_short(data):
    X, y = data
    with pytest.raises(ValueError, match="too short"):
        CNNClassifier(kernel_size=7).fit(X, y)


def test_cnn_trains_when_last_batch_has_one_window():
    # 17 windows, batch_size 8, length-1 feature maps: a batch of one window
    # would make BatchNorm fail.
    rng = np.random.RandomState(0)
    X = rng.normal(size=(17, 1, 1))
    y = np.arange(17) % 2
    clf = CNNClassifier(
        conv_channels=(4,),
        kernel_size=1,
        pool=1,
        head_hidden=(4,),
        batch_size=8,
        max_epochs=1,
        random_state=0,
    ).fit(X, y)
    assert clf.predict(X).shape == (17,)


def test_an_interrupted_fit_is_not_taken_for_a_finished_one(monkeypatch):
    # skorch returns from fit on Ctrl-C; the classifier must raise it again,
    # or a resumable run would store the shortened fit as done.
    import skorch

    rng = np.random.RandomState(0)
    y = np.arange(40) % 2
    X = [rng.normal(size=(3, 4, 20)) + 0.5 * yi for yi in y]
    clf = CNNClassifier(
        conv_channels=(4,), kernel_size=3, head_hidden=(8,), max_epochs=3
    )
    calls = {"n": 0}
    train_step = skorch.NeuralNet.train_step

    def interrupted(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 5:  # in the second epoch
            raise KeyboardInterrupt
        return train_step(self, *args, **kwargs)

    monkeypatch.setattr(skorch.NeuralNet, "train_step", interrupted)
    with pytest.raises(KeyboardInterrupt, match="interrupted after 1 of 3 epochs"):
        clf.fit(X, y)
    monkeypatch.setattr(skorch.NeuralNet, "train_step", train_step)
    assert len(clf.fit(X, y).net_.history) == 3


def test_batches_of_one_window_too_short_for_batch_norm_are_named():
    from sklearn.exceptions import NotFittedError

    from sksiam.classification import ResNetClassifier

    rng = np.random.RandomState(0)
    y = np.arange(6) % 2
    X = [rng.normal(size=(1, 4, 1)) + yi for yi in y]
    clf = ResNetClassifier(max_epochs=1, batch_size=1, random_state=0)
    with pytest.raises(ValueError, match=r"batch_size=1 gives training batches of one"):
        clf.fit(X, y)
    with pytest.raises(NotFittedError):
        clf.predict(X)
    clf.set_params(batch_size=4).fit(X, y)
