"""set_output and sklearn's transform_output on every transformer and a Pipeline."""

import numpy as np
import pandas as pd
import pytest
import sklearn
from _settings import public_estimator_classes
from sklearn.base import clone
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import InvalidParameterError

from sksiam.classification import WindowClassifier
from sksiam.compose import CrossFitScores
from sksiam.datasets import make_surgical_kinematics
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    InstanceHistory,
    RocketFeatures,
    SlidingWindows,
    WindowContext,
    WindowStatistics,
)

# Each transformer with the steps before it (what it needs as input).
BEFORE = {
    "EulerFeatures": [],
    "Downsample": [EulerFeatures()],
    "SlidingWindows": [EulerFeatures(), Downsample(2)],
    "ChannelStandardScaler": [EulerFeatures(), Downsample(2), SlidingWindows(10, 5)],
    "InstanceHistory": [
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(10, 5),
        WindowStatistics(stats=("mean",)),
    ],
}
WINDOWS = [EulerFeatures(), Downsample(2), SlidingWindows(10, 5)]
TRANSFORMERS = [
    EulerFeatures(),
    Downsample(2),
    SlidingWindows(10, 5),
    ChannelStandardScaler(),
    WindowContext(indicators=("task", "gesture")),
    WindowStatistics(),
    InstanceHistory(),
    RocketFeatures(num_kernels=84, random_state=0),
    CrossFitScores(WindowClassifier(), cv=2),
]


@pytest.fixture(scope="module")
def data():
    X, y = make_surgical_kinematics(
        n_surgeons=2, n_trials=1, tasks="Suturing", random_state=0, return_X_y=True
    )
    return X, np.asarray(y)


def _assert_same_rows(a, b):
    assert isinstance(a, pd.DataFrame) and isinstance(b, pd.DataFrame)
    assert list(a.columns) == list(b.columns)
    pd.testing.assert_index_equal(a.index, b.index)
    for col in ("kinematics", "side_features"):
        if col in a.columns:
            for u, v in zip(a[col], b[col], strict=True):
                np.testing.assert_array_equal(u, v)


def test_every_public_transformer_is_covered():
    public = {
        name
        for name, cls in public_estimator_classes().items()
        if hasattr(cls, "transform")
    }
    assert public == {type(t).__name__ for t in TRANSFORMERS}


@pytest.mark.parametrize("step", TRANSFORMERS, ids=lambda t: type(t).__name__)
def test_pandas_output_is_the_rows(step, data):
    X, y = data
    before = BEFORE.get(type(step).__name__, WINDOWS)
    Xin = make_pipeline(*before).fit_transform(X) if before else X
    default = clone(step).fit_transform(Xin, y)
    est = clone(step)
    assert est.set_output(transform="pandas") is est
    assert clone(est)._sklearn_output_config == {"transform": "pandas"}
    _assert_same_rows(est.fit_transform(Xin, y), default)
    _assert_same_rows(est.transform(Xin), clone(step).fit(Xin, y).transform(Xin))
    with sklearn.config_context(transform_output="pandas"):
        _assert_same_rows(clone(step).fit_transform(Xin, y), default)
    with pytest.raises(InvalidParameterError, match="'transform' parameter"):
        clone(step).set_output(transform="polars")
    with sklearn.config_context(transform_output="polars"):
        with pytest.raises(ValueError, match="'polars' .*not supported"):
            clone(step).fit_transform(Xin, y)


def test_pipeline_set_output_pandas(data):
    X, y = data
    pipe = make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(10, 5),
        ChannelStandardScaler(),
        WindowContext(indicators=("task", "gesture")),
        WindowStatistics(stats=("mean", "path")),
        InstanceHistory(),
        WindowClassifier(),
    )
    expected = clone(pipe).fit(X, y).predict_proba(X)
    pandas = clone(pipe).set_output(transform="pandas").fit(X, y)
    np.testing.assert_array_equal(pandas.predict_proba(X), expected)
    _assert_same_rows(pandas[:-1].transform(X), pipe.fit(X, y)[:-1].transform(X))
    with sklearn.config_context(transform_output="pandas"):
        np.testing.assert_array_equal(clone(pipe).fit(X, y).predict_proba(X), expected)


def test_numeric_sequence_gives_a_frame_table():
    X = np.random.RandomState(0).normal(size=(12, 3))
    frame = pd.DataFrame(X, columns=["a", "b", "c"], index=range(100, 112))
    out = ChannelStandardScaler().set_output(transform="pandas").fit_transform(frame)
    assert list(out.columns) == ["a", "b", "c"]
    assert out.index.tolist() == list(range(100, 112))
    # Fewer frames than rows in: the input index no longer applies.
    down = Downsample(2).set_output(transform="pandas").fit_transform(frame)
    assert down.shape == (6, 3) and down.index.tolist() == list(range(6))
    assert isinstance(Downsample(2).fit_transform(frame), np.ndarray)
    with pytest.raises(ValueError, match="shape \\(4, 3, 3\\).*'kinematics'"):
        SlidingWindows(3, 3).set_output(transform="pandas").fit_transform(X)


def test_lists_of_rows_stay_lists():
    rows = [np.zeros((8, 2)), np.ones((6, 2))]
    out = Downsample(2).set_output(transform="pandas").fit_transform(rows)
    assert isinstance(out, list) and [a.shape for a in out] == [(4, 2), (3, 2)]
