"""predict_windows / predict_proba_windows on estimators, pipelines and searches."""

import numpy as np
import pytest
from _checks import Oracle
from _metrics_toys import ToyWindows, hand_frame, learnable_frame
from sklearn.exceptions import NotFittedError
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import FunctionTransformer

from sksiam.classification import WindowClassifier
from sksiam.metrics import predict_proba_windows, predict_windows
from sksiam.model_selection import LeaveOneSupertrialOut
from sksiam.utils import window_rows


def test_window_protocol_estimator():
    X = learnable_frame()
    clf = WindowClassifier().fit(X, X["error"])
    y_pred, rows = predict_windows(clf, X)
    np.testing.assert_array_equal(y_pred, clf.predict_windows(X))
    np.testing.assert_array_equal(rows, window_rows(X))
    proba, rows2 = predict_proba_windows(clf, X)
    np.testing.assert_allclose(proba, clf.predict_proba_windows(X))
    np.testing.assert_array_equal(rows2, rows)


def test_pipeline_rows_come_from_the_transformed_rows():
    raw = hand_frame(raw=True)
    pipe = make_pipeline(ToyWindows(2), Oracle()).fit(raw, raw["error"])
    y_pred, rows = predict_windows(pipe, raw)
    # The windows of the hand example, cut by the pipeline's first step.
    assert rows.tolist() == [0, 0, 0, 1, 1, 2, 3, 3]
    assert y_pred.tolist() == [1, 0, 1, 1, 0, 0, 0, 1]
    # The raw rows hold sequences: counting their frames would be wrong.
    assert len(window_rows(raw)) != len(rows)
    proba, _ = predict_proba_windows(pipe, raw)
    np.testing.assert_allclose(
        proba[:, 1], [0.9, 0.4, 0.8, 0.7, 0.2, 0.3, 0.1, 0.6], rtol=1e-6
    )


def test_passthrough_steps_and_nested_pipelines():
    raw = hand_frame(raw=True)
    inner = Pipeline([("cut", ToyWindows(2)), ("skip", "passthrough")])
    pipe = Pipeline([("pre", inner), ("noop", None), ("clf", Oracle())])
    pipe.fit(raw, raw["error"])
    y_pred, rows = predict_windows(pipe, raw)
    assert y_pred.tolist() == [1, 0, 1, 1, 0, 0, 0, 1]
    assert rows.tolist() == [0, 0, 0, 1, 1, 2, 3, 3]


def test_fitted_search_uses_its_best_estimator():
    raw = learnable_frame(raw=True)
    pipe = make_pipeline(ToyWindows(2), FunctionTransformer(), WindowClassifier())
    search = GridSearchCV(
        pipe,
        {"windowclassifier__features": ["flatten", "summary"]},
        cv=LeaveOneSupertrialOut(),
    ).fit(raw, raw["error"])
    y_pred, rows = predict_windows(search, raw)
    ref, ref_rows = predict_windows(search.best_estimator_, raw)
    np.testing.assert_array_equal(y_pred, ref)
    np.testing.assert_array_equal(rows, ref_rows)
    # Search inside a pipeline: also unwrapped.
    outer = make_pipeline(FunctionTransformer(), search)
    y_outer, _ = predict_windows(outer, raw)
    np.testing.assert_array_equal(y_outer, ref)


def test_search_without_refit_is_refused():
    X = learnable_frame()
    search = GridSearchCV(
        WindowClassifier(), {"features": ["flatten"]}, cv=2, refit=False
    ).fit(X, X["error"])
    with pytest.raises(TypeError, match="best_estimator_"):
        predict_windows(search, X)


def test_plain_classifier_is_refused():
    X = np.random.RandomState(0).normal(size=(10, 3))
    lr = LogisticRegression().fit(X, np.arange(10) % 2)
    with pytest.raises(TypeError, match="LogisticRegression.*window protocol"):
        predict_proba_windows(lr, X)


def test_unfitted_model():
    with pytest.raises(NotFittedError):
        predict_windows(make_pipeline(FunctionTransformer(), Oracle()), hand_frame())
