"""Tests of ChannelStandardScaler."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import GroupKFold
from sklearn.preprocessing import StandardScaler

from sksiam.transformations import ChannelStandardScaler, SlidingWindows


def _rows(lengths, c=3, seed=0, loc=0.0):
    rng = np.random.default_rng(seed)
    return [loc + rng.normal(size=(n, c)) * [1.0, 10.0, 0.1][:c] for n in lengths]


def test_2d_array_is_standard_scaler():
    X = np.random.default_rng(0).normal(3.0, 2.0, size=(40, 4))
    ours = ChannelStandardScaler().fit(X)
    ref = StandardScaler().fit(X)
    np.testing.assert_allclose(ours.mean_, ref.mean_)
    np.testing.assert_allclose(ours.scale_, ref.scale_)
    np.testing.assert_allclose(ours.transform(X), ref.transform(X))
    assert ours.n_channels_ == ours.n_features_in_ == 4


def test_statistics_over_all_frames_of_all_rows():
    X = _rows([5, 1, 9])
    scaler = ChannelStandardScaler().fit(X)
    frames = np.concatenate(X)
    np.testing.assert_allclose(scaler.mean_, frames.mean(axis=0))
    np.testing.assert_allclose(scaler.var_, frames.var(axis=0))
    np.testing.assert_allclose(scaler.scale_, frames.std(axis=0))
    assert scaler.n_samples_seen_ == 15
    assert scaler.n_channels_ == scaler.n_channels_in_ == 3
    assert not hasattr(scaler, "n_features_in_")
    out = np.concatenate(scaler.transform(X))
    np.testing.assert_allclose(out.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(out.std(axis=0), 1.0)


def test_window_stacks_use_every_window_value():
    stacks = [w for w in SlidingWindows(4, 2).fit_transform(_rows([9, 6]))]
    scaler = ChannelStandardScaler().fit(stacks)
    values = np.concatenate([s.transpose(0, 2, 1).reshape(-1, 3) for s in stacks])
    np.testing.assert_allclose(scaler.mean_, values.mean(axis=0))
    np.testing.assert_allclose(scaler.scale_, values.std(axis=0))
    out = scaler.transform(stacks)
    assert [o.shape for o in out] == [s.shape for s in stacks]
    np.testing.assert_allclose(
        out[0], (stacks[0] - scaler.mean_[:, None]) / scaler.scale_[:, None]
    )


def test_constant_channel_gets_scale_one():
    X = _rows([6, 4])
    for x in X:
        x[:, 1] = 7.25
    scaler = ChannelStandardScaler().fit(X)
    assert scaler.scale_[1] == 1.0
    assert scaler.mean_[1] == 7.25
    out = scaler.transform(X)
    assert np.all(np.isfinite(np.concatenate(out)))
    np.testing.assert_array_equal(np.concatenate(out)[:, 1], 0.0)


def test_no_leakage_from_test_rows():
    train = _rows([20, 15, 30], seed=1)
    test = _rows([25, 10], seed=2, loc=50.0)  # very different statistics
    frames = np.concatenate(train)
    scaler = ChannelStandardScaler().fit(train)
    # The statistics are those of the training frames only ...
    np.testing.assert_allclose(scaler.mean_, frames.mean(axis=0))
    np.testing.assert_allclose(scaler.scale_, frames.std(axis=0))
    # ... transforming test rows applies them and changes nothing ...
    mean, scale = scaler.mean_.copy(), scaler.scale_.copy()
    out = scaler.transform(test)
    np.testing.assert_array_equal(scaler.mean_, mean)
    np.testing.assert_array_equal(scaler.scale_, scale)
    np.testing.assert_allclose(out[0], (test[0] - mean) / scale)
    # ... so test rows are not standardized with their own statistics.
    assert np.concatenate(out).mean() > 10


def test_no_leakage_in_cross_validation_folds():
    # Fitted inside each fold on the training rows only.
    df = pd.DataFrame(
        {
            "kinematics": _rows([8] * 6, seed=3),
            "trial": ["a", "a", "b", "b", "c", "c"],
        }
    )
    df.loc[4:, "kinematics"] = pd.Series(
        [k + 100.0 for k in df["kinematics"][4:]], index=[4, 5]
    )
    for train, _ in GroupKFold(3).split(df, groups=df["trial"]):
        scaler = ChannelStandardScaler().fit(df.iloc[train])
        frames = np.concatenate(list(df["kinematics"].iloc[train]))
        np.testing.assert_allclose(scaler.mean_, frames.mean(axis=0))
        # Trial "c" (offset by 100) moves the statistics only when it is trained on.
        offset_in_train = 4 in train
        assert (np.abs(scaler.mean_) > 25).all() == offset_in_train
        assert (np.abs(scaler.mean_) < 5).all() == (not offset_in_train)


@settings(max_examples=40, deadline=None)
@given(
    lengths=st.lists(st.integers(1, 40), min_size=1, max_size=4),
    window=st.integers(1, 10),
    stride=st.integers(1, 10),
)
def test_property_scaling_commutes_with_windowing(lengths, window, stride):
    X = _rows(lengths, seed=len(lengths))
    scaler = ChannelStandardScaler().fit(X)
    sw = SlidingWindows(window, stride).fit(X)
    a = sw.transform(scaler.transform(X))
    b = scaler.transform(sw.transform(X))
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(x, y, atol=1e-12)
    back = scaler.inverse_transform(b)
    for x, y in zip(back, sw.transform(X), strict=True):
        np.testing.assert_allclose(x, y, atol=1e-10)


def test_dataframe_passthrough_and_errors():
    df = pd.DataFrame({"kinematics": _rows([4, 5]), "task": ["S", "NP"]})
    out = ChannelStandardScaler().fit_transform(df)
    assert out["task"].tolist() == ["S", "NP"]
    scaler = ChannelStandardScaler().fit(df)
    with pytest.raises(ValueError, match=r"X row 0 has 2 channels .* fitted on 3"):
        scaler.transform([np.zeros((3, 2))])
    bad = _rows([4])[0]
    bad[2, 0] = np.nan
    with pytest.raises(ValueError, match=r"X row 1 contains NaN .*frame 2"):
        ChannelStandardScaler().fit([_rows([3])[0], bad])
    with pytest.raises(NotFittedError):
        ChannelStandardScaler().transform(df)


def test_feature_names_pass_through():
    cols = ["u", "v"]
    scaler = ChannelStandardScaler().fit(pd.DataFrame(np.eye(3, 2), columns=cols))
    assert scaler.get_feature_names_out().tolist() == cols
