"""scikit-learn's common estimator checks on every sksiam estimator (tiny settings)."""

from sklearn.utils.estimator_checks import parametrize_with_checks

from sksiam.classification import WindowClassifier
from sksiam.compose import GestureRouter

ESTIMATORS = [
    WindowClassifier(),
    WindowClassifier(features="summary", aggregate="majority"),
    # by=None is the G*T* setup: one model, so plain arrays (what the checks pass) work.
    GestureRouter(WindowClassifier(), by=None),
]

# Every expected failure, with the reason it is expected.
EXPECTED_FAILED_CHECKS = {}


def _expected_failed_checks(estimator):
    return EXPECTED_FAILED_CHECKS.get(type(estimator).__name__, {})


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=_expected_failed_checks)
def test_sklearn_compatible(estimator, check):
    check(estimator)
