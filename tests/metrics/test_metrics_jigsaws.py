"""The splitters and the trivial baselines on the real JIGSAWS data."""

import warnings

import numpy as np
import pytest
from sklearn.model_selection import cross_validate
from sklearn.pipeline import make_pipeline

from sksiam.classification import TrivialWindowClassifier
from sksiam.metrics import (
    mean_fold_report,
    predict_windows,
    window_f1_scorer,
    window_mcc_scorer,
    window_report,
)
from sksiam.model_selection import LeaveOneSupertrialOut, LeaveOneUserOut
from sksiam.utils import window_rows

TABLE_I_GESTURES = ["G1", "G2", "G3", "G4", "G6"]


@pytest.fixture(scope="module")
def jigsaws(data_home):
    from sksiam.datasets import load_jigsaws
    from sksiam.transformations import Downsample, EulerFeatures, SlidingWindows

    with warnings.catch_warnings():
        # Suturing_G001 has no kinematics; the loader warns about it.
        warnings.simplefilter("ignore")
        frame = load_jigsaws(data_home, gestures=TABLE_I_GESTURES).frame
    # The paper's preprocessing, stateless: applied once to every row here
    # (the slow part), then the folds split the windowed rows.
    steps = [EulerFeatures(), Downsample(2), SlidingWindows(30, 20)]
    return frame, make_pipeline(*steps).fit_transform(frame)


def test_loso_and_louo_folds_on_jigsaws(jigsaws):
    frame, _ = jigsaws
    # JIGSAWS: trials 001-005 of surgeons B-I.
    assert LeaveOneSupertrialOut().get_n_splits(frame) == 5
    assert LeaveOneUserOut().get_n_splits(frame) == 8
    for cv, column in [
        (LeaveOneSupertrialOut(), "supertrial"),
        (LeaveOneUserOut(), "surgeon"),
    ]:
        for train, test in cv.split(frame):
            held_out = frame[column].iloc[test].unique()
            assert len(held_out) == 1
            assert held_out[0] not in set(frame[column].iloc[train])


def test_all_erroneous_baseline_on_jigsaws(jigsaws):
    _, frame = jigsaws
    y = frame["error"].to_numpy()
    pipe = make_pipeline(TrivialWindowClassifier("all_erroneous"))
    res = cross_validate(
        pipe,
        frame,
        y,
        cv=LeaveOneSupertrialOut(),
        scoring={"window_f1": window_f1_scorer, "window_mcc": window_mcc_scorer},
        return_estimator=True,
        return_indices=True,
        error_score="raise",
    )
    # Share of erroneous windows, each window carrying its instance's label.
    rows = window_rows(frame)
    p = np.mean(y[rows] == 1)
    # Erroneous gestures last longer: more erroneous windows than instances.
    assert p > y.mean()
    assert 0.5 < p < 0.65
    reports = []
    for est, test in zip(res["estimator"], res["indices"]["test"], strict=True):
        y_pred, r = predict_windows(est, frame.iloc[test])
        assert np.all(y_pred == 1)
        reports.append(window_report(frame.iloc[test], y_pred, r, zero_division=0.0))
    pooled = window_report(
        frame,
        np.ones(len(rows), dtype=int),
        rows,
        labels=TABLE_I_GESTURES,
    )
    # Flagging every window: pooled F1 = 2p / (1 + p) (about 0.73), recall 1.
    assert pooled.loc["micro", "f1"] == pytest.approx(2 * p / (1 + p))
    assert pooled.loc["micro", "recall"] == 1.0
    assert pooled.loc["micro", "windows"] == len(rows)
    # The mean of per-fold F1, two ways.
    mean = mean_fold_report(reports)
    assert mean.loc["micro", "f1"] == pytest.approx(res["test_window_f1"].mean())
    assert mean.index.tolist() == TABLE_I_GESTURES + ["micro"]
    np.testing.assert_allclose(res["test_window_mcc"], 0.0)
