"""Tests of Downsample, SlidingWindows, window_starts and count_windows."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils._param_validation import InvalidParameterError

from sksiam.transformations import (
    Downsample,
    SlidingWindows,
    count_windows,
    window_starts,
)


def _seq(n, c=3, seed=0):
    return np.random.default_rng(seed).normal(size=(n, c))


# --------------------------------------------------------------- window_starts


@pytest.mark.parametrize(
    "n, tail, expected",
    [
        (1, "drop", [0]),
        (29, "drop", [0]),
        (30, "drop", [0]),
        (49, "drop", [0]),
        (50, "drop", [0, 20]),
        (75, "drop", [0, 20, 40]),
        (75, "end", [0, 20, 40, 45]),
        (70, "end", [0, 20, 40]),  # the last window already ends at frame 69
        (12, "end", [0]),
    ],
)
def test_window_starts_paper_defaults(n, tail, expected):
    assert window_starts(n, 30, 20, tail=tail).tolist() == expected
    assert count_windows(n, 30, 20, tail=tail) == len(expected)


@pytest.mark.parametrize(
    "args, match",
    [
        ((0, 30, 20), "'n_frames' parameter of window_starts must be an int"),
        ((10, 0, 20), "'window' parameter"),
        ((10, 30, 2.5), "'stride' parameter"),
        ((10, 30, "2"), "'stride' parameter"),
    ],
)
def test_window_starts_rejects_bad_arguments(args, match):
    with pytest.raises(ValueError, match=match):
        window_starts(*args)
    with pytest.raises(ValueError, match="'tail' parameter"):
        window_starts(10, 3, 2, tail="pad")
    with pytest.raises(ValueError, match="'window' parameter of count_windows"):
        count_windows(10, -1)


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(1, 300),
    window=st.integers(1, 40),
    stride=st.integers(1, 40),
    tail=st.sampled_from(["drop", "end"]),
)
def test_property_window_alignment(n, window, stride, tail):
    starts = window_starts(n, window, stride, tail=tail)
    assert starts[0] == 0
    assert np.all(np.diff(starts) > 0)
    assert count_windows(n, window, stride, tail=tail) == len(starts)
    if n <= window:
        assert starts.tolist() == [0]
        return
    assert starts[-1] + window <= n
    regular = starts if tail == "drop" else starts[: (n - window) // stride + 1]
    np.testing.assert_array_equal(regular, stride * np.arange(len(regular)))
    if tail == "drop":
        # No further full window would fit.
        assert starts[-1] + stride + window > n
        assert len(starts) == (n - window) // stride + 1
    else:
        assert starts[-1] + window == n


# ------------------------------------------------------------------ Downsample


def test_downsample_phase_starts_at_frame_zero():
    X = [np.arange(7.0)[:, None], np.arange(2.0)[:, None]]
    out = Downsample(3).fit_transform(X)
    assert out[0].ravel().tolist() == [0.0, 3.0, 6.0]
    assert out[1].ravel().tolist() == [0.0]


def test_downsample_factor_one_is_a_copy():
    X = [_seq(5)]
    out = Downsample(1).fit_transform(X)[0]
    np.testing.assert_array_equal(out, X[0])
    assert not np.shares_memory(out, X[0])


@settings(max_examples=60, deadline=None)
@given(
    lengths=st.lists(st.integers(1, 60), min_size=1, max_size=5),
    channels=st.integers(1, 4),
    factor=st.integers(1, 7),
)
def test_property_downsample(lengths, channels, factor):
    X = [_seq(n, channels, seed=i) for i, n in enumerate(lengths)]
    out = Downsample(factor).fit_transform(X)
    assert len(out) == len(X)
    for seq, got in zip(X, out, strict=True):
        assert got.shape == (-(-len(seq) // factor), channels)  # ceil
        np.testing.assert_array_equal(got, seq[::factor])


def test_downsample_rejects_window_stacks():
    with pytest.raises(ValueError, match=r"row 0 holds an array of shape \(2, 3, 4\)"):
        Downsample().fit([np.zeros((2, 3, 4))])


# -------------------------------------------------------------- SlidingWindows


@settings(max_examples=80, deadline=None)
@given(
    lengths=st.lists(st.integers(1, 90), min_size=1, max_size=4),
    channels=st.integers(1, 4),
    window=st.integers(1, 25),
    stride=st.integers(1, 30),
    tail=st.sampled_from(["drop", "end"]),
    padding=st.sampled_from(["edge", "zero"]),
)
def test_property_windows_are_exact_slices(
    lengths, channels, window, stride, tail, padding
):
    X = [_seq(n, channels, seed=i) for i, n in enumerate(lengths)]
    sw = SlidingWindows(window, stride, tail=tail, padding=padding)
    out = sw.fit_transform(X)
    assert len(out) == len(X)
    for seq, stack in zip(X, out, strict=True):
        n = len(seq)
        starts = window_starts(n, window, stride, tail=tail)
        assert stack.shape == (
            count_windows(n, window, stride, tail=tail),
            channels,
            window,
        )
        assert sw.count_windows(n) == len(stack)
        np.testing.assert_array_equal(sw.window_starts(n), starts)
        if n >= window:
            for k, s in enumerate(starts):
                np.testing.assert_array_equal(stack[k], seq[s : s + window].T)
        else:
            (w,) = stack
            np.testing.assert_array_equal(w[:, :n], seq.T)
            fill = seq[-1][:, None] if padding == "edge" else 0.0
            np.testing.assert_array_equal(
                w[:, n:], np.broadcast_to(fill, w[:, n:].shape)
            )


def test_sliding_windows_padding_error_names_the_row():
    sw = SlidingWindows(5, 2, padding="error").fit([_seq(8)])
    with pytest.raises(
        ValueError, match=r"X row 1 has 3 frame\(s\), fewer than one window of 5"
    ):
        sw.transform([_seq(8), _seq(3)])


def test_sliding_windows_tail_end_covers_the_last_frame():
    seq = np.arange(12.0)[:, None]
    drop = SlidingWindows(5, 4).fit_transform([seq])[0]
    end = SlidingWindows(5, 4, tail="end").fit_transform([seq])[0]
    assert drop[:, 0, 0].tolist() == [0.0, 4.0]
    assert end[:, 0, 0].tolist() == [0.0, 4.0, 7.0]
    assert end[-1, 0, -1] == 11.0


def test_streaming_reproduces_the_windows_frame_by_frame():
    # A runtime monitor that cuts a window whenever one completes (frames
    # arriving one by one) sees exactly the windows of the whole instance.
    seq = _seq(97, 2)
    sw = SlidingWindows(30, 20).fit([seq])
    offline = sw.transform([seq])[0]
    online, buffer = [], []
    for t, frame in enumerate(seq):
        buffer.append(frame)
        start = t - sw.window + 1
        if start >= 0 and start % sw.stride == 0:
            online.append(np.array(buffer[start : t + 1]).T)
    np.testing.assert_array_equal(np.array(online), offline)


def test_numeric_array_gives_one_window_per_row():
    seq = _seq(50, 4)
    out = SlidingWindows(30, 20).fit_transform(seq)
    assert isinstance(out, np.ndarray) and out.shape == (2, 4, 30)
    np.testing.assert_array_equal(out[1], seq[20:50].T)


def test_sliding_windows_on_dataframe_keeps_rows_and_columns():
    df = pd.DataFrame(
        {"kinematics": [_seq(40), _seq(10)], "gesture": ["G3", "G1"]}, index=["a", "b"]
    )
    out = SlidingWindows(10, 10).fit_transform(df)
    assert out.index.tolist() == ["a", "b"]
    assert out["gesture"].tolist() == ["G3", "G1"]
    assert [s.shape for s in out["kinematics"]] == [(4, 3, 10), (1, 3, 10)]


# ------------------------------------------------------------- shared checks


@pytest.mark.parametrize("est", [Downsample(2), SlidingWindows(4, 2)])
def test_channel_count_mismatch_names_row_and_counts(est):
    est = clone(est).fit([_seq(6, 3)])
    with pytest.raises(ValueError, match=r"X row 1 has 2 channels .* fitted on 3"):
        est.transform([_seq(6, 3), _seq(6, 2)])
    with pytest.raises(ValueError, match=r"X row 1 has 2 channels .* row 0 has 3"):
        clone(est).fit([_seq(6, 3), _seq(6, 2)])


@pytest.mark.parametrize("est", [Downsample(2), SlidingWindows(4, 2)])
def test_nan_names_row_and_frame(est):
    bad = _seq(6)
    bad[4, 1] = np.nan
    df = pd.DataFrame({"kinematics": [_seq(6), bad]}, index=["g1", "g2"])
    with pytest.raises(
        ValueError, match=r"X row 1 \(index 'g2'\) contains NaN .*frame 4"
    ):
        clone(est).fit(df)


@pytest.mark.parametrize("est", [Downsample(2), SlidingWindows(4, 2)])
def test_empty_and_unfitted(est):
    with pytest.raises(ValueError, match="holds no rows"):
        clone(est).fit([])
    with pytest.raises(ValueError, match="holds no frame"):
        clone(est).fit([np.zeros((0, 3))])
    with pytest.raises(NotFittedError):
        clone(est).transform([_seq(5)])


@pytest.mark.parametrize(
    "est",
    [
        Downsample(0),
        SlidingWindows(0),
        SlidingWindows(3, 0),
        SlidingWindows(padding="x"),
    ],
)
def test_invalid_parameters(est):
    with pytest.raises(InvalidParameterError):
        est.fit([_seq(5)])


@pytest.mark.parametrize("est", [Downsample(2), SlidingWindows(4, 2)])
def test_feature_names_pass_through(est):
    cols = ["a", "b", "c"]
    fitted = clone(est).fit(pd.DataFrame(_seq(6), columns=cols))
    assert fitted.get_feature_names_out().tolist() == cols
    fitted = clone(est).fit([_seq(6)])
    assert fitted.get_feature_names_out().tolist() == ["x0", "x1", "x2"]
    assert fitted.get_feature_names_out(cols).tolist() == cols
