"""The transformers' streaming forms: chunks pushed one by one equal the batch."""

import warnings

import numpy as np
import pytest
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.pipeline import make_pipeline
from test_monitor import COLUMNS, spinning_trial

from sksiam.datasets import load_jigsaws
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)


def spinning(synthetic, n_frames=500):
    return spinning_trial(synthetic, n_frames=n_frames)


def chunks(a, seed, largest=40):
    """`a` cut into chunks of random sizes, empty ones included."""
    rng = np.random.RandomState(seed)
    cuts = np.sort(rng.randint(0, len(a) + 1, size=max(1, len(a) // (largest // 2))))
    return np.split(a, cuts)


def assert_rounding(actual, expected):
    # The angles of one frame may differ by one unit in the last place with
    # the number of frames they are computed with (numpy's vectorized loops).
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-12)


def pushed(stream, parts):
    return np.concatenate([stream.push(p) for p in parts])


@pytest.mark.parametrize(
    "params", [{}, {"degrees": True}, {"unwrap": False}, {"convention": "ZXY"}]
)
@pytest.mark.parametrize("seed", [0, 1])
def test_euler_stream_equals_batch(synthetic, params, seed):
    trial = spinning(synthetic)
    euler = EulerFeatures(**params).fit([trial])
    stream = euler.stream()
    assert_rounding(pushed(stream, chunks(trial, seed)), euler.transform([trial])[0])
    assert stream.n_frames_seen == len(trial)
    stream.reset()  # a new stream starts in the principal range again
    assert_rounding(
        pushed(stream, chunks(trial[100:], seed)), euler.transform([trial[100:]])[0]
    )


def test_euler_stream_on_a_real_trial(data_home):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bunch = load_jigsaws(data_home, tasks="Needle_Passing")
    trial = bunch.trials["Needle_Passing_B001"][:1500]
    euler = EulerFeatures().fit([trial])
    assert_rounding(
        pushed(euler.stream(), chunks(trial, 2, largest=120)),
        euler.transform([trial])[0],
    )


def test_euler_stream_names_frames_by_their_place_in_the_stream(synthetic):
    trial = spinning(synthetic, n_frames=60)
    stream = EulerFeatures().fit([trial]).stream()
    stream.push(trial[:20])
    bad = trial[20:40].copy()
    bad[7, COLUMNS.index("PSML_pos_x")] = np.nan
    with pytest.raises(ValueError, match=r"the stream, frame 27 contains NaN"):
        stream.push(bad)
    assert stream.n_frames_seen == 20
    locked = trial[20:40].copy()
    # A rotation of pi/2 about y: gimbal lock for the xyz convention.
    block = [COLUMNS.index(f"PSML_rot_R{i}{j}") for i in (1, 2, 3) for j in (1, 2, 3)]
    locked[5, block] = [0, 0, 1, 0, 1, 0, -1, 0, 0]
    with pytest.warns(
        UserWarning, match=r"gimbal lock .* first in the stream, frame 25"
    ):
        stream.push(locked)


def test_frame_and_window_streams_refuse_what_transform_refuses(synthetic):
    frames = np.arange(60.0).reshape(20, 3)
    bad = frames.copy()
    bad[12, 1] = np.nan
    for step in (Downsample(2), SlidingWindows(5, 3), ChannelStandardScaler()):
        step.fit([frames])
        with pytest.raises(ValueError, match="NaN or infinity"):
            step.transform([bad])
        stream = step.stream()
        stream.push(frames[:10])
        where = (
            "the chunk, frame 2"
            if "Scaler" in type(step).__name__
            else ("the stream, frame 12")
        )
        with pytest.raises(ValueError, match=f"{where} contains NaN or infinity"):
            stream.push(bad[10:])
        # The refused push changed nothing: the rest streams as transform.
        rest = stream.push(frames[10:])
        expected = step.transform([frames])[0]
        np.testing.assert_array_equal(rest, expected[len(expected) - len(rest) :])


def test_euler_stream_check_and_push_refuse_without_changing_state(synthetic):
    trial = spinning(synthetic, n_frames=60)
    stream = EulerFeatures().fit([trial]).stream()
    stream.push(trial[:20])
    bad = trial[20:30].copy()
    bad[3, COLUMNS.index("PSMR_rot_R11")] = 5.0
    with pytest.raises(ValueError, match=r"the stream, frame 23: the PSMR rotation"):
        stream.check(bad)
    with pytest.raises(ValueError, match=r"the stream, frame 103: the PSMR"):
        stream.check(bad, first=100)
    with pytest.raises(ValueError, match="PSMR rotation block"):
        stream.push(bad)
    assert stream.n_frames_seen == 20
    rest = pushed(stream, [trial[20:], trial[:0]])
    assert_rounding(rest, EulerFeatures().fit([trial]).transform([trial])[0][20:])
    with pytest.raises(ValueError, match=r"shape \(n_frames, 76\).*got shape \(5,\)"):
        stream.push(np.zeros(5))


def test_downsample_stream_equals_batch():
    rng = np.random.RandomState(0)
    seq = rng.normal(size=(301, 4))
    for factor in (1, 2, 3, 7):
        step = Downsample(factor).fit([seq])
        for seed in (0, 1):
            np.testing.assert_array_equal(
                pushed(step.stream(), chunks(seq, seed)), step.transform([seq])[0]
            )
        assert step.stream().factor == factor


@pytest.mark.parametrize("window, stride", [(30, 20), (5, 1), (8, 11), (1, 1)])
def test_sliding_windows_stream_equals_batch(window, stride):
    rng = np.random.RandomState(0)
    seq = rng.normal(size=(203, 3))
    step = SlidingWindows(window, stride).fit([seq])
    stream = step.stream()
    for seed in (0, 1):
        stream.reset()
        got = pushed(stream, chunks(seq, seed))
        np.testing.assert_array_equal(got, step.transform([seq])[0])
        assert stream.n_windows == len(got)


def test_sliding_windows_stream_makes_no_window_the_stream_end_decides():
    seq = np.arange(14.0).reshape(7, 2)
    stream = SlidingWindows(10, 2).fit([seq]).stream()
    assert stream.push(seq).shape == (0, 2, 10)  # batch pads one window
    stream = SlidingWindows(4, 2, tail="end").fit([seq]).stream()
    got = stream.push(seq)
    # batch adds a window ending at frame 6; a stream does not know its end
    np.testing.assert_array_equal(got, SlidingWindows(4, 2).fit_transform([seq])[0])


def test_scaler_stream_on_frames_and_windows_equals_batch():
    rng = np.random.RandomState(0)
    seq = rng.normal(size=(120, 3)) * [1, 10, 100] + 5
    scaler = ChannelStandardScaler().fit([seq])
    np.testing.assert_array_equal(
        pushed(scaler.stream(), chunks(seq, 0)), scaler.transform([seq])[0]
    )
    stack = SlidingWindows(10, 4).fit_transform([seq])[0]
    np.testing.assert_array_equal(
        pushed(scaler.stream(), chunks(stack, 1, largest=6)),
        scaler.transform([stack])[0],
    )
    with pytest.raises(ValueError, match="3 channels ChannelStandardScaler"):
        scaler.stream().push(np.zeros((2, 4)))


def test_streams_need_a_fitted_step():
    from sklearn.exceptions import NotFittedError

    for step in (
        EulerFeatures(),
        Downsample(),
        SlidingWindows(),
        ChannelStandardScaler(),
    ):
        with pytest.raises(NotFittedError):
            step.stream()


class Offset(TransformerMixin, BaseEstimator):
    """A frame step of this test's own: a running offset, streamable where defined."""

    def fit(self, X, y=None):
        self.n_channels_in_ = np.shape(X[0])[1]
        return self

    def transform(self, X):
        return [np.cumsum(x, axis=0) for x in X]

    def stream(self):
        return _CumsumStream()


class _CumsumStream:
    factor = 1

    def reset(self):
        self.total = 0.0

    def push(self, frames):
        out = self.total + np.cumsum(frames, axis=0)
        if len(out):
            self.total = out[-1]
        return out


def test_a_step_with_its_own_stream_runs_in_the_monitor():
    from sksiam.classification import WindowClassifier
    from sksiam.metrics import predict_proba_windows

    rng = np.random.RandomState(0)
    rows = [rng.normal(size=(60, 3)) for _ in range(8)]
    pipe = make_pipeline(
        Offset(), Downsample(2), SlidingWindows(6, 3), WindowClassifier()
    ).fit(rows, np.arange(8) % 2)
    trial = rng.normal(size=(90, 3))
    events = list(RuntimeMonitor(pipe).replay(trial, batch=7))
    proba, _ = predict_proba_windows(pipe, [trial])
    assert len(events) == len(proba) > 3
    # float32 network arithmetic, one window at a time versus all at once
    np.testing.assert_allclose([e.probability for e in events], proba[:, 1], atol=1e-6)
