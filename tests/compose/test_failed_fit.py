"""A fit that raises leaves every meta-estimator as it was."""

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.pipeline import make_pipeline
from sklearn.utils.validation import check_is_fitted

from sksiam.classification import WindowClassifier
from sksiam.compose import (
    CrossFitScores,
    GestureRouter,
    WindowStackingClassifier,
    WindowThresholdClassifierCV,
    WindowVotingClassifier,
)
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)


@pytest.fixture(scope="module")
def windows(synthetic):
    X = synthetic.frame
    pre = make_pipeline(
        EulerFeatures(), Downsample(2), SlidingWindows(30, 20), ChannelStandardScaler()
    )
    return pre.fit_transform(X), X["error"].to_numpy()


def _members():
    return [("a", WindowClassifier()), ("b", WindowClassifier(features="summary"))]


ESTIMATORS = {
    "router": GestureRouter(WindowClassifier()),
    "vote": WindowVotingClassifier(_members()),
    "stack": WindowStackingClassifier(_members()),
    "threshold": WindowThresholdClassifierCV(WindowClassifier(), thresholds=5),
    "cross-fit": CrossFitScores(WindowClassifier()),
}


def _answers(est, X):
    if isinstance(est, CrossFitScores):
        return np.concatenate(list(est.transform(X)["side_features"]))
    return est.predict_proba(X)


def _bad(X):
    """Labels as text (no pos_label 1) and one NaN window: refused by each."""
    bad = X.copy()
    stack = bad["kinematics"].iloc[3].copy()
    stack[0, 0, 0] = np.nan
    bad.at[bad.index[3], "kinematics"] = stack
    return bad


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
def test_a_refused_refit_keeps_the_fitted_estimator(name, windows):
    X, y = windows
    est = clone(ESTIMATORS[name]).fit(X, y)
    before, classes = _answers(est, X), getattr(est, "classes_", None)
    with pytest.raises(ValueError):
        est.fit(_bad(X), np.where(y == 1, "error", "normal"))
    np.testing.assert_array_equal(_answers(est, X), before)
    if classes is not None:
        np.testing.assert_array_equal(est.classes_, classes)


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
def test_a_first_fit_that_raises_leaves_it_unfitted(name, windows):
    X, y = windows
    est = clone(ESTIMATORS[name])
    with pytest.raises(ValueError):
        est.fit(_bad(X), np.where(y == 1, "error", "normal"))
    with pytest.raises(NotFittedError):
        check_is_fitted(est)
