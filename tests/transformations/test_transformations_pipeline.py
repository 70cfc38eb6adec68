"""The paper's preprocessing pipeline, on synthetic rows and on real JIGSAWS."""

import gzip
import re

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation
from sklearn.base import clone
from sklearn.pipeline import make_pipeline

from sksiam.classification import WindowClassifier
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
    count_windows,
)
from sksiam.utils import MANIPULATORS, block_slice


def _smooth_kinematics(n, rng):
    """n frames with slowly turning rotations and random other columns."""
    X = rng.normal(size=(n, 76))
    t = np.arange(n)[:, None]
    for m in MANIPULATORS:
        sl = block_slice(m)
        angles = rng.uniform(-1, 1, size=3) + 0.02 * t * rng.normal(size=3)
        R = Rotation.from_euler("xyz", angles).as_matrix()
        X[:, sl.start + 3 : sl.start + 12] = R.reshape(n, 9)
    return X


def _paper_pipeline(**kw):
    return make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
        WindowClassifier(**kw),
    )


def test_pipeline_on_synthetic_rows():
    rng = np.random.default_rng(0)
    lengths = [30, 61, 100, 150, 45, 130, 80, 59]
    df = pd.DataFrame(
        {
            "kinematics": [_smooth_kinematics(n, rng) for n in lengths],
            "gesture": ["G1", "G2"] * 4,
            "trial": list("aabbccdd"),
        }
    )
    y = np.array([0, 1] * 4)
    pipe = _paper_pipeline().fit(df, y)
    assert pipe.predict(df).shape == (len(df),)
    assert pipe.predict_proba(df).shape == (len(df), 2)

    prep = pipe[:-1]
    Xw = prep.transform(df)
    assert Xw["gesture"].tolist() == df["gesture"].tolist()
    expected = [count_windows(-(-n // 2), 30, 20) for n in lengths]
    assert [s.shape for s in Xw["kinematics"]] == [(k, 26, 30) for k in expected]
    assert pipe[-1].predict_windows(Xw).shape == (sum(expected),)
    names = prep.get_feature_names_out()
    assert len(names) == 26 and names[3] == "PSML_euler_x"
    assert pipe[-1].n_channels_ == 26 and pipe[-1].window_length_ == 30

    # Parameters travel through clone and nested set_params.
    other = clone(pipe).set_params(slidingwindows__window=10, downsample__factor=3)
    other.fit(df, y)
    assert other[-1].window_length_ == 10
    assert pipe.get_params(deep=True)["eulerfeatures__convention"] == "xyz"


def _gesture_rows(data_home, trial="Suturing_B001", limit=12):
    """Real gesture instances of one trial, read from the label files."""
    task = trial.rsplit("_", 1)[0]
    path = data_home / task / "kinematics" / "AllGestures" / f"{trial}.txt.gz"
    with gzip.open(path, "rt") as f:
        kin = np.loadtxt(f)
    label_dir = data_home / "error_labels" / "Consensus_error_labels_suturing"
    clip = re.compile(rf"{trial}_(\d+)_(\d+)\.avi")
    rows = []
    for g in ("G1", "G2", "G3", "G4", "G6"):
        for line in (label_dir / f"error_S_{g}.csv").read_text().splitlines():
            match = clip.search(line)
            if match:
                start, end = int(match[1]), int(match[2])  # 1-based, inclusive
                rows.append(
                    {"gesture": g, "start": start, "kinematics": kin[start - 1 : end]}
                )
    rows.sort(key=lambda r: r["start"])
    return kin, pd.DataFrame(rows[:limit])


def test_real_rotations_pass_the_check(data_home):
    kin, _ = _gesture_rows(data_home)
    # Every frame of the trial, all four manipulators, default tolerance.
    out = EulerFeatures(manipulators=MANIPULATORS).fit_transform(kin)
    assert out.shape == (len(kin), 52)
    assert np.isfinite(out).all()


def test_real_gestures_give_paper_windows(data_home):
    _, df = _gesture_rows(data_home)
    assert len(df) >= 5
    prep = clone(_paper_pipeline())[:-1]
    Xw = prep.fit_transform(df)
    for seq, stack in zip(df["kinematics"], Xw["kinematics"], strict=True):
        assert stack.shape == (count_windows(-(-len(seq) // 2), 30, 20), 26, 30)
    stats = np.concatenate(
        [s.transpose(0, 2, 1).reshape(-1, 26) for s in Xw["kinematics"]]
    )
    np.testing.assert_allclose(stats.mean(axis=0), 0.0, atol=1e-9)


def test_feature_names_pass_a_channel_step_after_side_features(synthetic):
    from sklearn.pipeline import make_pipeline

    from sksiam.transformations import (
        ChannelStandardScaler,
        Downsample,
        EulerFeatures,
        InstanceHistory,
        SlidingWindows,
        WindowStatistics,
    )
    from sksiam.utils import SIDE_FEATURES

    X = synthetic.frame
    head = [EulerFeatures(), Downsample(2), SlidingWindows(30, 20)]
    stats = make_pipeline(*head, WindowStatistics(stats=("mean", "std"))).fit(X)
    for tail in ([], [InstanceHistory(aggregates=("max",))]):
        pipe = make_pipeline(
            *head,
            WindowStatistics(stats=("mean", "std")),
            ChannelStandardScaler(),
            *tail,
        ).fit(X)
        names = pipe.get_feature_names_out()
        # One name per side feature the pipeline outputs: the scaler passes
        # the statistics' names on as it passes their values.
        assert len(names) == pipe.transform(X)[SIDE_FEATURES].iloc[0].shape[1]
        assert names[:52].tolist() == stats.get_feature_names_out().tolist()
    # A channel step before any side feature keeps checking channel names.
    scaler = make_pipeline(*head, ChannelStandardScaler()).fit(X)[-1]
    with pytest.raises(ValueError, match="26 input channels"):
        scaler.get_feature_names_out([f"c{i}" for i in range(52)])
