import numpy as np
import pytest

from sksiam.classification import WindowClassifier, aggregate_rows


def test_list_of_sequences_is_not_read_as_windows():
    # Equal-length (n_frames, n_channels) sequences must not pass as one 3-D
    # array of windows with the axes swapped: the error names the row and the fix.
    X = [np.zeros((30, 3)) for _ in range(4)]
    with pytest.raises(ValueError, match=r"row 0 .*\(30, 3\).*SlidingWindows"):
        WindowClassifier().fit(X, [0, 1, 0, 1])


def test_window_array_shape_checked_at_predict():
    rng = np.random.RandomState(0)
    clf = WindowClassifier().fit(rng.normal(size=(10, 3, 5)), [0, 1] * 5)
    with pytest.raises(ValueError, match="4 channels.*fitted on windows with 3"):
        clf.predict(rng.normal(size=(2, 4, 5)))
    with pytest.raises(ValueError, match="length 6.*length 5"):
        clf.predict(rng.normal(size=(2, 3, 6)))
    bad = rng.normal(size=(2, 3, 5))
    bad[1, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN or infinity .*row 1"):
        clf.predict(bad)


def test_rows_and_windows_agree():
    rng = np.random.RandomState(1)
    X = [rng.normal(size=(1 + i % 3, 2, 4)) + i % 2 for i in range(12)]
    y = np.arange(12) % 2
    clf = WindowClassifier().fit(X, y)
    pw = clf.predict_proba_windows(X)
    rows = np.repeat(np.arange(12), [len(x) for x in X])
    # mean aggregation by hand
    by_hand = np.array([pw[rows == i].mean(axis=0) for i in range(12)])
    np.testing.assert_allclose(clf.predict_proba(X), by_hand)


@pytest.mark.parametrize(
    "how, expected",
    [
        ("mean", [[0.6, 0.4], [0.2, 0.8]]),
        ("majority", [[0.5, 0.5], [0.0, 1.0]]),
        ("any", [[0.3, 0.7], [0.2, 0.8]]),
    ],
)
def test_aggregate_rows_by_hand(how, expected):
    p = np.array([[0.9, 0.1], [0.3, 0.7], [0.2, 0.8]])
    np.testing.assert_allclose(aggregate_rows(p, np.array([0, 0, 1]), 2, how), expected)


def test_window_classifier_fitted_on_one_class_predicts_it():
    # scikit-learn's gradient boosting gives two probability columns even when
    # fitted on one class; the window classifier answers that class.
    from sklearn.ensemble import HistGradientBoostingClassifier

    rng = np.random.RandomState(0)
    X = [rng.normal(size=(3, 2, 5)) for _ in range(10)]
    for inner in (HistGradientBoostingClassifier(max_iter=5), None):
        clf = WindowClassifier(inner, features="summary")
        if inner is None:  # logistic regression refuses one class itself
            with pytest.raises(ValueError, match="at least 2 classes"):
                clf.fit(X, np.zeros(10, int))
            continue
        proba = clf.fit(X, np.zeros(10, int)).predict_proba_windows(X)
        np.testing.assert_array_equal(proba, np.ones((30, 1)))


def test_aggregate_rows_refuses_a_row_without_windows_and_nan_casts_no_vote():
    proba = np.array([[0.9, 0.1], [0.2, 0.8], [0.4, 0.6], [np.nan, np.nan]])
    with pytest.raises(ValueError, match="row 1 has none"):
        aggregate_rows(proba, np.array([0, 0, 2, 2]), 3)
    with pytest.raises(ValueError, match="row 2 has none"):
        aggregate_rows(proba, np.array([0, 0, 1, 1]), 3)
    with pytest.raises(ValueError, match="non-decreasing"):
        aggregate_rows(proba, np.array([1, 0, 0, 1]), 2)
    majority = aggregate_rows(proba, np.array([0, 0, 1, 1]), 2, "majority")
    np.testing.assert_array_equal(majority[0], [0.5, 0.5])
    assert np.isnan(majority[1]).all()  # as "mean" gives
    assert np.isnan(aggregate_rows(proba, np.array([0, 0, 1, 1]), 2)[1]).all()


def test_aggregate_any_with_three_classes_fails_in_fit():
    rng = np.random.RandomState(0)
    X = [rng.normal(size=(2, 3, 4)) for _ in range(9)]
    y3 = np.arange(9) % 3
    clf = WindowClassifier(aggregate="any")
    with pytest.raises(ValueError, match=r"aggregate='any' .*two classes; y has 3"):
        clf.fit(X, y3)
    assert not hasattr(clf, "classes_")
    # A model fitted on three classes and switched to "any" says the same.
    clf = WindowClassifier().fit(X, y3).set_params(aggregate="any")
    with pytest.raises(ValueError, match="two classes; y has 3"):
        clf.predict(X)
