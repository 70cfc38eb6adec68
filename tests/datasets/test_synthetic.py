"""Tests of sksiam.datasets.make_surgical_kinematics."""

import warnings

import numpy as np
import pandas as pd
import pytest
from _jigsaws_tree import FRAME_COLUMNS, N_COLS, assert_frame_layout
from sklearn.metrics import roc_auc_score
from sklearn.utils._param_validation import InvalidParameterError

from sksiam.datasets import (
    ERROR_MODES,
    MissingKinematicsWarning,
    load_jigsaws,
    make_surgical_kinematics,
    summarize,
)
from sksiam.utils import (
    BLOCK_FIELDS,
    KINEMATICS_FEATURE_NAMES,
    MANIPULATORS,
    block_slice,
)

BUNCH_KEYS = {
    "frame",
    "data",
    "target",
    "target_names",
    "feature_names",
    "error_modes",
    "trials",
    "missing",
    "DESCR",
}


@pytest.fixture(scope="module")
def bunch():
    return make_surgical_kinematics(random_state=0)


def test_layout(bunch):
    assert set(bunch) == BUNCH_KEYS
    frame = bunch.frame
    assert_frame_layout(frame)
    assert bunch.feature_names == list(KINEMATICS_FEATURE_NAMES)
    assert list(bunch.missing.columns) == FRAME_COLUMNS[:-1] and bunch.missing.empty
    assert "error" not in bunch.data.columns
    assert bunch.target.equals(frame.error)
    assert frame.index.equals(pd.RangeIndex(len(frame)))
    keys = list(zip(frame.task, frame.trial, frame.start, strict=True))
    assert keys == sorted(keys)


def test_names_surgeons_supertrials(bunch):
    frame = bunch.frame
    assert set(frame.surgeon) == {"B", "C", "D", "E"}
    assert set(frame.supertrial) == {1, 2, 3, 4, 5}
    assert set(frame.task) == {"Suturing", "Needle_Passing"}
    assert set(frame.skill) <= {"N", "I", "E"}
    assert len(bunch.trials) == 2 * 4 * 5
    assert "Suturing_B001" in bunch.trials and "Needle_Passing_E005" in bunch.trials
    expected = frame.task + "_" + frame.surgeon + frame.supertrial.map("{:03d}".format)
    assert (frame.trial == expected).all()
    assert set(frame.gesture) == {f"G{i}" for i in range(1, 7)}


def test_instances_are_contiguous_slices_of_their_trial(bunch):
    for trial, rows in bunch.frame.groupby("trial"):
        full = bunch.trials[trial]
        assert full.shape[1] == N_COLS and full.dtype == np.float64
        starts, ends = rows.start.to_numpy(), rows.end.to_numpy()
        assert starts[0] > 1 and ends[-1] < len(full)  # unlabelled head and tail
        assert (starts[1:] == ends[:-1] + 1).all()
        for row in rows.itertuples():
            assert row.kinematics.shape == (row.end - row.start + 1, N_COLS)
            np.testing.assert_array_equal(row.kinematics, full[row.start - 1 : row.end])


def test_realistic_durations(bunch):
    lengths = bunch.frame.end - bunch.frame.start + 1
    assert lengths.min() >= 10 and lengths.max() < 1000
    assert (lengths < 60).any() and (lengths > 100).any()


def test_rotations_and_velocities_are_physical(bunch):
    full = np.concatenate(list(bunch.trials.values()))
    rot = [BLOCK_FIELDS.index(f"rot_R{i}{j}") for i in (1, 2, 3) for j in (1, 2, 3)]
    pos = [BLOCK_FIELDS.index(f"pos_{a}") for a in "xyz"]
    vel = [BLOCK_FIELDS.index(f"vel_{a}") for a in "xyz"]
    for manipulator in MANIPULATORS:
        block = full[:, block_slice(manipulator)]
        R = block[:, rot].reshape(-1, 3, 3)
        np.testing.assert_allclose(
            R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-9
        )
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    one = bunch.trials["Suturing_B001"][:, block_slice("PSMR")]
    np.testing.assert_allclose(one[:, vel], np.gradient(one[:, pos], axis=0) * 30.0)


def test_error_rate_and_both_classes_everywhere(bunch):
    assert 0.3 <= bunch.frame.error.mean() <= 0.5
    per_group = bunch.frame.groupby(["task", "gesture"]).error.agg(["min", "max"])
    assert (per_group["min"] == 0).all() and (per_group["max"] == 1).all()


def test_error_modes(bunch):
    frame = bunch.frame
    modes = frame[list(ERROR_MODES)]
    labelled = modes.notna()
    assert labelled.any().sum() >= 3 and not labelled.all().all()
    ones = (modes.fillna(0) == 1).any(axis=1)
    # Erroneous instances name a mode wherever modes are labelled; normal ones none.
    has_modes = labelled.any(axis=1)
    assert ones[has_modes & (frame.error == 1)].all()
    assert not ones[frame.error == 0].any()


def _tremor_feature(bunch):
    cols = [BLOCK_FIELDS.index(f"vel_{a}") for a in "xyz"]
    return [
        np.abs(np.diff(k[:, block_slice("PSMR")][:, cols], axis=0)).mean()
        for k in bunch.frame.kinematics
    ]


def test_error_signature_is_learnable_and_signal_zero_hides_it():
    visible = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=3)
    assert roc_auc_score(visible.target, _tremor_feature(visible)) > 0.9
    hidden = make_surgical_kinematics(
        n_surgeons=2, n_trials=2, signal=0.0, random_state=3
    )
    assert abs(roc_auc_score(hidden.target, _tremor_feature(hidden)) - 0.5) < 0.2


def test_deterministic_given_random_state():
    a = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=7)
    b = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=7)
    c = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=8)
    assert a.frame.drop(columns="kinematics").equals(b.frame.drop(columns="kinematics"))
    assert all(np.array_equal(a.trials[t], b.trials[t]) for t in a.trials)
    assert not np.array_equal(
        a.trials["Suturing_B001"][:10], c.trials["Suturing_B001"][:10]
    )


def test_options_and_return_X_y():
    X, y = make_surgical_kinematics(
        n_surgeons=1,
        n_trials=3,
        tasks="Needle_Passing",
        return_X_y=True,
        random_state=0,
    )
    assert set(X.task) == {"Needle_Passing"} and set(X.surgeon) == {"B"}
    assert set(X.supertrial) == {1, 2, 3}
    assert len(X) == len(y) and "error" not in X.columns
    table = summarize(
        make_surgical_kinematics(n_surgeons=1, n_trials=2, random_state=0)
    )
    assert (table["without_kinematics"] == 0).all()


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"n_surgeons": 0}, InvalidParameterError, "'n_surgeons' parameter"),
        ({"n_surgeons": 26}, InvalidParameterError, "'n_surgeons' parameter"),
        ({"n_surgeons": 2.5}, TypeError, "n_surgeons"),
        ({"n_trials": 0}, InvalidParameterError, "'n_trials' parameter"),
        ({"error_rate": 1.0}, InvalidParameterError, "'error_rate' parameter"),
        ({"signal": -1.0}, InvalidParameterError, "'signal' parameter"),
        ({"random_state": "seed"}, InvalidParameterError, "'random_state'"),
        ({"tasks": ["Knot_Tying"]}, ValueError, "Unknown task"),
    ],
)
def test_bad_parameters(kwargs, error, match):
    with pytest.raises(error, match=match):
        make_surgical_kinematics(**kwargs)


def test_same_dtypes_as_the_real_loader(bunch, data_home):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MissingKinematicsWarning)
        real = load_jigsaws(
            data_home, tasks="Needle_Passing", gestures="G1", cache=False
        )
    assert set(real) == set(bunch)
    assert real.frame.dtypes.equals(bunch.frame.dtypes)
    assert real.missing.dtypes.equals(bunch.missing.dtypes)
