"""Tests of the JIGSAWS splitters LeaveOneSupertrialOut and LeaveOneUserOut."""

import numpy as np
import pandas as pd
import pytest
import sklearn
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.model_selection import (
    GridSearchCV,
    LeaveOneGroupOut,
    cross_val_score,
    cross_validate,
)

from sksiam.model_selection import LeaveOneSupertrialOut, LeaveOneUserOut

SURGEONS = list("BCDE")
SUPERTRIALS = [1, 2, 3]


def make_frame(seed=0):
    """Rows like load_jigsaws': 4 surgeons x 3 supertrials x 2 gestures, shuffled."""
    rng = np.random.RandomState(seed)
    records = [
        {"surgeon": s, "supertrial": t, "gesture": g}
        for s in SURGEONS
        for t in SUPERTRIALS
        for g in ("G1", "G2")
    ]
    frame = pd.DataFrame(records).sample(frac=1.0, random_state=seed)
    # A non-default index: splitters must answer positions, not labels.
    frame.index = rng.permutation(1000)[: len(frame)] + 5000
    frame["uid"] = np.arange(len(frame))
    frame["error"] = np.arange(len(frame)) % 2
    frame["kinematics"] = [np.zeros((2, 3, 4)) for _ in range(len(frame))]
    return frame


@pytest.mark.parametrize(
    "cv, column, values",
    [
        (LeaveOneSupertrialOut(), "supertrial", SUPERTRIALS),
        (LeaveOneUserOut(), "surgeon", SURGEONS),
    ],
)
def test_each_fold_holds_out_exactly_one_group(cv, column, values):
    X = make_frame()
    groups = X[column].to_numpy()
    assert cv.get_n_splits(X) == len(values)
    folds = list(cv.split(X))
    assert len(folds) == len(values)
    seen = []
    for (train, test), value in zip(folds, values, strict=True):
        # Folds come in sorted order of the held-out group.
        assert set(groups[test]) == {value}
        assert value not in set(groups[train])
        assert len(train) + len(test) == len(X)
        assert set(train).isdisjoint(test)
        seen.extend(test)
    assert sorted(seen) == list(range(len(X)))


@pytest.mark.parametrize("cv", [LeaveOneSupertrialOut(), LeaveOneUserOut()])
def test_same_folds_as_leave_one_group_out(cv):
    X = make_frame(1)
    groups = X[cv._column].to_numpy()
    ours = [(a.tolist(), b.tolist()) for a, b in cv.split(X)]
    ref = [
        (a.tolist(), b.tolist()) for a, b in LeaveOneGroupOut().split(X, None, groups)
    ]
    assert ours == ref


def test_explicit_groups_override_the_column():
    X = make_frame()
    cv = LeaveOneSupertrialOut()
    groups = X["surgeon"].to_numpy()
    assert cv.get_n_splits(X, groups=groups) == len(SURGEONS)
    assert cv.get_n_splits(groups=groups) == len(SURGEONS)
    for _, test in cv.split(X, groups=groups):
        assert X["surgeon"].iloc[test].nunique() == 1
        assert X["supertrial"].iloc[test].nunique() == len(SUPERTRIALS)


def test_works_on_plain_arrays_with_groups():
    X = np.zeros((6, 2))
    folds = list(LeaveOneUserOut().split(X, groups=list("BBCCDD")))
    assert [t.tolist() for _, t in folds] == [[0, 1], [2, 3], [4, 5]]


@pytest.mark.parametrize(
    "X",
    [np.zeros((4, 2)), pd.DataFrame({"trial": ["a", "b", "c", "d"]}), None],
    ids=["array", "frame-without-column", "none"],
)
@pytest.mark.parametrize(
    "cv, column",
    [(LeaveOneSupertrialOut(), "supertrial"), (LeaveOneUserOut(), "surgeon")],
)
def test_clear_error_without_groups_or_column(X, cv, column):
    with pytest.raises(
        ValueError, match=rf"needs the {column}.*'{column}' column.*groups="
    ):
        cv.get_n_splits(X)
    if X is not None:
        with pytest.raises(ValueError, match=f"needs the {column}"):
            next(cv.split(X))


def test_missing_group_names_the_row():
    X = make_frame()
    X["supertrial"] = X["supertrial"].astype(float)
    X.iloc[3, X.columns.get_loc("supertrial")] = np.nan
    with pytest.raises(ValueError, match="missing value.*row 3"):
        next(LeaveOneSupertrialOut().split(X))


def test_groups_of_wrong_length():
    X = make_frame()
    with pytest.raises(ValueError, match=f"X has {len(X)} rows but groups has 3"):
        next(LeaveOneSupertrialOut().split(X, groups=[1, 2, 3]))


def test_single_group_is_refused():
    X = make_frame()
    X["supertrial"] = 1
    with pytest.raises(ValueError, match="fewer than 2 unique groups"):
        next(LeaveOneSupertrialOut().split(X))


def test_repr_and_clone_like_sklearn_splitters():
    assert repr(LeaveOneSupertrialOut()) == "LeaveOneSupertrialOut()"
    assert repr(LeaveOneUserOut()) == "LeaveOneUserOut()"


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(1, 5), min_size=2, max_size=40))
def test_folds_partition_rows_for_any_groups(supertrials):
    X = pd.DataFrame({"supertrial": supertrials})
    if len(set(supertrials)) < 2:
        return
    tests = [test for _, test in LeaveOneSupertrialOut().split(X)]
    assert len(tests) == len(set(supertrials))
    assert sorted(np.concatenate(tests).tolist()) == list(range(len(supertrials)))
    for test in tests:
        assert X["supertrial"].iloc[test].nunique() == 1


# -- inside scikit-learn's cross-validation tools --------------------------------

EVENTS = []


class Recorder(ClassifierMixin, BaseEstimator):
    """Records the rows (uid, supertrial) it is fitted on and predicts."""

    def __init__(self, p=0):
        self.p = p

    def fit(self, X, y):
        EVENTS.append(("fit", frozenset(X["uid"]), frozenset(X["supertrial"])))
        self.classes_ = np.unique(y)
        return self

    def predict(self, X):
        EVENTS.append(("predict", frozenset(X["uid"]), frozenset(X["supertrial"])))
        return np.full(len(X), self.classes_[0])


def test_nested_grid_search_reads_the_training_fold_column():
    X = make_frame()
    y = X["error"].to_numpy()
    EVENTS.clear()
    search = GridSearchCV(
        Recorder(), {"p": [0, 1]}, cv=LeaveOneSupertrialOut(), error_score="raise"
    )
    scores = cross_val_score(
        search, X, y, cv=LeaveOneSupertrialOut(), error_score="raise"
    )
    assert len(scores) == len(SUPERTRIALS)
    uid_of = X.groupby("supertrial")["uid"].apply(set).to_dict()

    # Per outer fold: 2 candidates x 2 inner folds (fit + predict each), one refit
    # on the outer training fold, one predict on the outer test fold.
    per_outer = 2 * 2 * 2 + 2
    assert len(EVENTS) == per_outer * len(SUPERTRIALS)
    for k, held_out in enumerate(SUPERTRIALS):
        events = EVENTS[k * per_outer : (k + 1) * per_outer]
        inner, (refit, outer_test) = events[:-2], events[-2:]
        outer_train = set(SUPERTRIALS) - {held_out}
        assert refit[0] == "fit" and refit[2] == outer_train
        assert outer_test[0] == "predict" and outer_test[2] == {held_out}
        assert outer_test[1] == uid_of[held_out]
        inner_test_supertrials = []
        for kind, uids, supertrials in inner:
            # The outer test rows never reach the inner search.
            assert held_out not in supertrials
            assert uids.isdisjoint(uid_of[held_out])
            if kind == "fit":
                assert len(supertrials) == len(outer_train) - 1
            else:
                assert len(supertrials) == 1
                inner_test_supertrials.append(next(iter(supertrials)))
        # Each inner fold held out one of the outer training supertrials.
        assert sorted(set(inner_test_supertrials)) == sorted(outer_train)


def _test_sets(X, y, **kwargs):
    res = cross_validate(
        Recorder(), X, y, cv=LeaveOneSupertrialOut(), return_indices=True, **kwargs
    )
    return [sorted(t.tolist()) for t in res["indices"]["test"]]


def test_groups_argument_of_cross_validate_overrides_the_column():
    X = make_frame()
    y = X["error"].to_numpy()
    by_column = _test_sets(X, y)
    assert len(by_column) == len(SUPERTRIALS)
    surgeons = X["surgeon"].to_numpy()
    by_groups = _test_sets(X, y, groups=surgeons)
    expected = [sorted(np.flatnonzero(surgeons == s).tolist()) for s in SURGEONS]
    assert by_groups == expected


def test_params_groups_with_metadata_routing_overrides_the_column():
    # scikit-learn >= 1.4: with metadata routing on, groups travel in params=.
    X = make_frame()
    y = X["error"].to_numpy()
    surgeons = X["surgeon"].to_numpy()
    with sklearn.config_context(enable_metadata_routing=True):
        by_column = _test_sets(X, y)
        by_params = _test_sets(X, y, params={"groups": surgeons})
        scores = cross_val_score(
            Recorder(), X, y, cv=LeaveOneUserOut(), params={"groups": surgeons}
        )
        with pytest.raises(ValueError, match="metadata routing"):
            cross_val_score(Recorder(), X, y, cv=LeaveOneUserOut(), groups=surgeons)
    assert len(by_column) == len(SUPERTRIALS)
    expected = [sorted(np.flatnonzero(surgeons == s).tolist()) for s in SURGEONS]
    assert by_params == expected
    assert len(scores) == len(SURGEONS)


def test_a_duplicated_group_column_is_a_clear_error():
    import pandas as pd

    from sksiam.datasets import make_surgical_kinematics

    X, _ = make_surgical_kinematics(
        n_surgeons=2, n_trials=3, tasks="Suturing", random_state=0, return_X_y=True
    )
    twice = pd.concat([X[["supertrial"]], X[["supertrial"]]], axis=1)
    for method in ("split", "get_n_splits"):
        with pytest.raises(ValueError, match="2 columns named 'supertrial'; keep one"):
            result = getattr(LeaveOneSupertrialOut(), method)(twice)
            list(result) if method == "split" else result
