"""RocketFeatures: sktime's random-kernel features of every window as side features."""

import sys

import joblib
import numpy as np
import pandas as pd
import pytest
from _checks import assert_row_streams_as_batch
from _settings import short_windows
from sklearn.base import clone
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import InvalidParameterError

pytest.importorskip("sktime")
pytest.importorskip("numba")

from sksiam import io as skio  # noqa: E402
from sksiam.classification import WindowClassifier  # noqa: E402
from sksiam.transformations import (  # noqa: E402
    ChannelStandardScaler,
    RocketFeatures,
    WindowStatistics,
)
from sksiam.utils import SIDE_FEATURES  # noqa: E402


def _stacks(seed=0, n_rows=4, n_channels=3, window=12):
    rng = np.random.RandomState(seed)
    return [
        rng.normal(size=(2 + i % 3, n_channels, window)).cumsum(axis=2)
        for i in range(n_rows)
    ]


def _rocket(**params):
    return RocketFeatures(**{"num_kernels": 84, "random_state": 0, **params})


def _side(Xt):
    return np.concatenate(list(Xt[SIDE_FEATURES]), axis=0)


def test_shapes_names_and_unchanged_windows():
    X = _stacks()
    est = _rocket().fit(X)
    Xt = est.transform(X)
    assert isinstance(Xt, pd.DataFrame) and len(Xt) == len(X)
    for stack, out, side in zip(X, Xt["kinematics"], Xt[SIDE_FEATURES], strict=True):
        np.testing.assert_array_equal(out, stack)
        assert side.shape == (len(stack), 84)
    assert est.n_rocket_features_ == 84
    assert (est.n_channels_in_, est.window_length_, est.n_side_in_) == (3, 12, 0)
    names = est.get_feature_names_out()
    assert names.tolist() == [f"rocket{i}" for i in range(84)]
    # num_kernels is rounded down to a multiple of 84.
    assert _rocket(num_kernels=200).fit(X).n_rocket_features_ == 168


def test_multirocket_and_global_rng_untouched():
    X = _stacks()
    before = np.random.get_state(legacy=False)  # noqa: NPY002
    est = _rocket(kind="multirocket").fit(X)
    # sktime's MultiRocket seeds numpy's global generator; fit restores it.
    after = np.random.get_state(legacy=False)  # noqa: NPY002
    np.testing.assert_array_equal(after["state"]["key"], before["state"]["key"])
    assert after["state"]["pos"] == before["state"]["pos"]
    assert est.n_rocket_features_ == 8 * 84
    assert _side(est.transform(X)).shape == (sum(map(len, X)), 8 * 84)


def test_rows_index_and_columns_preserved():
    stacks = _stacks()
    X = pd.DataFrame(
        {"trial": list("abcd"), "kinematics": stacks, "gesture": ["G1"] * 4},
        index=[10, 3, 7, 1],
    )
    Xt = _rocket().fit_transform(X)
    pd.testing.assert_index_equal(Xt.index, X.index)
    assert Xt.columns.tolist() == ["trial", "kinematics", "gesture", SIDE_FEATURES]
    pd.testing.assert_frame_equal(Xt[["trial", "gesture"]], X[["trial", "gesture"]])


def test_appends_to_existing_side_features():
    X = _stacks()
    stats = WindowStatistics(stats=("mean",))
    before = stats.fit_transform(X)
    est = _rocket().fit(before)
    after = est.transform(before)
    assert est.n_side_in_ == 3
    side = _side(after)
    assert side.shape[1] == 3 + 84
    np.testing.assert_array_equal(side[:, :3], _side(before))
    np.testing.assert_array_equal(side[:, 3:], _side(_rocket().fit_transform(X)))
    pipe = make_pipeline(WindowStatistics(stats=("mean",)), _rocket()).fit(X)
    names = pipe.get_feature_names_out().tolist()
    assert names[:4] == ["mean_c0", "mean_c1", "mean_c2", "rocket0"]
    # The rows must carry the same side features as in fit.
    with pytest.raises(ValueError, match="fitted with 3"):
        est.transform(X)


def test_reproducible_with_random_state():
    X = _stacks()
    a = _side(_rocket(random_state=1).fit_transform(X))
    b = _side(_rocket(random_state=1).fit_transform(X))
    c = _side(_rocket(random_state=2).fit_transform(X))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    rs = _side(_rocket(random_state=np.random.RandomState(1)).fit_transform(X))
    rs2 = _side(_rocket(random_state=np.random.RandomState(1)).fit_transform(X))
    np.testing.assert_array_equal(rs, rs2)


def test_fitted_on_train_only():
    train, test = _stacks(seed=0), _stacks(seed=1)
    est = _rocket().fit(train)
    # A window's features depend on the fit data and the window, not on the
    # other rows transformed with it; transform does not refit.
    alone = _side(est.transform(test))
    with_train = _side(est.transform(train + test))
    np.testing.assert_array_equal(with_train[sum(map(len, train)) :], alone)
    np.testing.assert_array_equal(_side(est.transform(test)), alone)
    # The biases are learnt from the fit data: another fit set, other features.
    other = _side(_rocket().fit(test).transform(test))
    assert not np.array_equal(other, alone)


@pytest.fixture(scope="module")
def side_only(synthetic_Xy):
    """A window classifier on the Rocket side features only, fitted: X, y, pipe."""
    X, y = synthetic_Xy
    pipe = make_pipeline(
        *short_windows(),
        ChannelStandardScaler(),
        _rocket(),
        WindowClassifier(features=None),
    )
    return X, y, pipe.fit(X, y)


def test_window_classifier_on_side_features_only(side_only):
    X, y, pipe = side_only
    pred = pipe.predict(X)
    assert pred.shape == (len(X),) and set(pred) <= {0, 1}
    assert pipe.predict_proba(X).shape == (len(X), 2)
    assert pipe[-1].n_side_features_ == 84
    assert pipe.score(X, y) > 0.7


def test_clone_and_params():
    est = RocketFeatures(kind="multirocket", num_kernels=168, n_jobs=2, random_state=3)
    params = est.get_params()
    assert params == {
        "kind": "multirocket",
        "num_kernels": 168,
        "n_jobs": 2,
        "random_state": 3,
    }
    cloned = clone(_rocket().fit(_stacks()))
    assert not hasattr(cloned, "rocket_")
    assert cloned.set_params(num_kernels=168).num_kernels == 168


@pytest.mark.parametrize(
    "params, match",
    [
        ({"num_kernels": 10}, "num_kernels"),
        ({"kind": "rocket"}, "kind"),
        ({"n_jobs": 1.5}, "n_jobs"),
    ],
)
def test_invalid_parameters(params, match):
    with pytest.raises(InvalidParameterError, match=match):
        _rocket(**params).fit(_stacks())


@pytest.mark.parametrize("kind, minimum", [("minirocket", 9), ("multirocket", 10)])
def test_too_short_windows(kind, minimum):
    X = _stacks(window=minimum - 1)
    with pytest.raises(ValueError, match=f"at least {minimum}.*length {minimum - 1}"):
        _rocket(kind=kind).fit(X)


def test_transform_checks_window_shape():
    est = _rocket().fit(_stacks())
    with pytest.raises(ValueError, match="length 12; got windows of length 13"):
        est.transform(_stacks(window=13))
    with pytest.raises(ValueError, match="channels"):
        est.transform(_stacks(n_channels=2))
    with pytest.raises(TypeError, match="numeric array"):
        est.transform(np.zeros((2, 3, 12)))


def test_stream_gives_batch_features():
    X = _stacks()
    est = _rocket().fit(X)
    batch = est.transform(X)[SIDE_FEATURES][0]
    stream = est.stream()
    stream.reset()
    side = np.ones((1, 2))
    for k, window in enumerate(X[0]):
        out = stream.push(window[None], side, new_instance=k == 0, context={})
        np.testing.assert_array_equal(out[:, :2], side)
        np.testing.assert_allclose(out[0, 2:], batch[k])


def test_missing_sktime_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "sktime", None)
    monkeypatch.setitem(sys.modules, "sktime.transformations", None)
    with pytest.raises(ImportError, match=r'pip install "sksiam\[rocket\]"'):
        _rocket().fit(_stacks())


def test_io_refuses_fitted_joblib_round_trips(tmp_path):
    X = _stacks()
    y = np.arange(len(X)) % 2
    pipe = make_pipeline(_rocket(), WindowClassifier(features=None))
    # Unfitted, it is plain parameters: sksiam.io stores it.
    skio.save(pipe, tmp_path / "unfitted.skm")
    assert skio.load(tmp_path / "unfitted.skm").get_params()["rocketfeatures__kind"]
    pipe.fit(X, y)
    with pytest.raises(TypeError, match=r"rocket_.*sktime.*use joblib"):
        skio.save(pipe, tmp_path / "fitted.skm")
    joblib.dump(pipe, tmp_path / "fitted.joblib")
    loaded = joblib.load(tmp_path / "fitted.joblib")
    np.testing.assert_array_equal(loaded.predict_proba(X), pipe.predict_proba(X))


def test_runtime_monitor_equals_batch(side_only):
    from sksiam.runtime import RuntimeMonitor

    X, _, pipe = side_only
    monitor = RuntimeMonitor(pipe)
    events = assert_row_streams_as_batch(monitor, pipe, X.iloc[[2]], with_context=False)
    assert len(events) > 0
