"""Tests of RuntimeMonitor: streaming equals batch, bad frames, reset, routing."""

import math
import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.pipeline import make_pipeline

from sksiam.classification import (
    BaseWindowClassifier,
    CNNClassifier,
    GestureClassifier,
    WindowClassifier,
)
from sksiam.compose import GestureRouter, UnknownKeyWarning
from sksiam.datasets import load_jigsaws
from sksiam.metrics import predict_proba_windows
from sksiam.runtime import (
    MonitorEvent,
    NonFiniteFrameWarning,
    RuntimeMonitor,
    events_to_frame,
)
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
    WindowContext,
)
from sksiam.utils import KINEMATICS_FEATURE_NAMES

COLUMNS = list(KINEMATICS_FEATURE_NAMES)


class WindowRecorder(BaseWindowClassifier):
    """Deterministic detector that records every window it is asked about."""

    def __init__(self, aggregate="mean"):
        self.aggregate = aggregate

    def _fit_windows(self, windows, y, rows):
        self.seen_ = []

    def _predict_proba_windows(self, windows):
        self.seen_.append(np.array(windows))
        p = 1.0 / (1.0 + np.exp(-windows.mean(axis=(1, 2), dtype=float)))
        return np.column_stack([1.0 - p, p])


def spinning_trial(synthetic, n_frames=700, turns=3.0):
    """A synthetic trial whose PSML rotation spins about z, crossing +-pi."""
    trial = np.array(next(iter(synthetic.trials.values()))[:n_frames])
    theta = np.linspace(0, 2 * np.pi * turns, n_frames)
    c, s = np.cos(theta), np.sin(theta)
    zero, one = np.zeros(n_frames), np.ones(n_frames)
    R = np.stack([c, -s, zero, s, c, zero, zero, zero, one], axis=1)
    cols = [COLUMNS.index(f"PSML_rot_R{i}{j}") for i in (1, 2, 3) for j in (1, 2, 3)]
    trial[:, cols] = R
    return trial


def recorder_pipeline(synthetic, *pre, window=30, stride=20, post=True):
    steps = [*pre, SlidingWindows(window, stride)]
    if post:
        steps.append(ChannelStandardScaler())
    pipe = make_pipeline(*steps, WindowRecorder())
    return pipe.fit(synthetic.frame, synthetic.frame["error"])


def stream(monitor, frames, **kwargs):
    return [e for f in frames for e in monitor.update(f, **kwargs)]


def batch_windows(pipe, frames):
    """What the final step receives for one row holding `frames`."""
    stack = pipe[:-1].transform([frames])[0]
    return np.asarray(stack, dtype=np.float32)


def streamed_windows(pipe):
    return np.concatenate(pipe[-1].seen_)


# ------------------------------------------------------- streaming == batch


@pytest.mark.parametrize(
    "pre, window, stride",
    [
        ((EulerFeatures(), Downsample(2)), 30, 20),
        ((EulerFeatures(degrees=True), Downsample(3)), 10, 4),
        ((EulerFeatures(unwrap=False),), 12, 12),
        ((Downsample(2), EulerFeatures()), 8, 11),  # stride > window
        ((EulerFeatures(), ChannelStandardScaler(), Downsample(2)), 16, 5),
    ],
    ids=["paper", "degrees-x3", "no-unwrap", "gaps", "scaler-first"],
)
def test_streamed_windows_equal_batch_windows_bit_for_bit(
    synthetic, pre, window, stride
):
    pipe = recorder_pipeline(synthetic, *pre, window=window, stride=stride)
    trial = spinning_trial(synthetic)
    monitor = RuntimeMonitor(pipe)
    events = stream(monitor, trial)
    streamed = streamed_windows(pipe)
    pipe[-1].seen_ = []
    expected = batch_windows(pipe, trial)
    assert len(events) == len(expected) > 3
    np.testing.assert_array_equal(streamed, expected)
    proba, _ = predict_proba_windows(pipe, [trial])
    np.testing.assert_allclose([e.probability for e in events], proba[:, 1], atol=1e-12)


def test_unwrapping_over_the_stream_is_what_makes_windows_equal(synthetic):
    # The same frames unwrapped per window differ by multiples of 2 pi: the
    # equality above is not a property of any windowing.
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2), post=False)
    trial = spinning_trial(synthetic)
    expected = batch_windows(pipe, trial)
    span = (pipe[-2].window - 1) * 2 + 1
    per_window = [
        batch_windows(pipe, trial[k * 40 : k * 40 + span])[0]
        for k in range(len(expected))
    ]
    assert not np.allclose(np.stack(per_window), expected)
    np.testing.assert_allclose(
        np.mod(np.stack(per_window) - expected + np.pi, 2 * np.pi) - np.pi,
        0,
        atol=1e-4,
    )


def test_event_alignment_and_fields(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    monitor = RuntimeMonitor(pipe, threshold=0.5, frame_rate=30.0)
    assert (monitor.window, monitor.stride, monitor.factor) == (30, 20, 2)
    assert monitor.window_frames == 59 and monitor.period_frames == 40
    assert monitor.window_period == pytest.approx(40 / 30)
    trial = spinning_trial(synthetic, n_frames=200)
    events = []
    for i, frame in enumerate(trial):
        new = monitor.update(frame)
        # A window completes exactly at frames 58, 98, 138, 178.
        assert len(new) == (1 if i >= 58 and (i - 58) % 40 == 0 else 0)
        events += new
    assert [e.window for e in events] == [0, 1, 2, 3]
    assert [(e.start_frame, e.end_frame) for e in events] == [
        (0, 58),
        (40, 98),
        (80, 138),
        (120, 178),
    ]
    for e in events:
        assert isinstance(e, MonitorEvent)
        assert e.time == pytest.approx(e.end_frame / 30.0)
        assert e.alarm == (e.probability >= 0.5)
        assert e.latency > 0 and e.held_frames == 0
        assert e.gesture is None and e.gesture_source == "none"
    assert monitor.n_frames_seen == 200 and monitor.n_windows == 4
    table = events_to_frame(events)
    assert list(table.columns) == list(MonitorEvent.__dataclass_fields__)
    assert table["end_frame"].tolist() == [58, 98, 138, 178]


def test_batches_of_frames_give_the_same_events(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    trial = spinning_trial(synthetic, n_frames=400)
    monitor = RuntimeMonitor(pipe)
    one = [(e.window, e.end_frame, e.probability) for e in stream(monitor, trial)]
    for batch in (3, 40, 41, 400):
        got = [
            (e.window, e.end_frame, e.probability)
            for e in monitor.replay(trial, batch=batch)
        ]
        assert got == one, batch
    # update with a whole chunk at once, after a reset
    monitor.reset()
    chunked = monitor.update(trial[:250]) + monitor.update(trial[250:])
    assert [(e.window, e.end_frame, e.probability) for e in chunked] == one


def test_reset_restarts_the_alignment(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    a = spinning_trial(synthetic, n_frames=333, turns=2.0)
    b = spinning_trial(synthetic, n_frames=300, turns=-1.5)[::-1].copy()
    fresh = [(e.start_frame, e.probability) for e in RuntimeMonitor(pipe).replay(b)]
    monitor = RuntimeMonitor(pipe)
    stream(monitor, a)  # stopped in the middle of a window
    assert monitor.n_frames_seen == 333
    monitor.reset()
    assert monitor.n_frames_seen == 0 and monitor.n_windows == 0
    events = stream(monitor, b)
    assert [(e.start_frame, e.probability) for e in events] == fresh
    assert events[0].start_frame == 0 and events[0].end_frame == 58
    with monitor as m:  # the context manager resets on entry and exit
        assert m.n_frames_seen == 0
        stream(m, a[:100])
    assert monitor.n_frames_seen == 0


def test_a_pipeline_without_euler_streams_any_channels():
    rng = np.random.RandomState(0)
    rows = [rng.normal(size=(50, 5)) for _ in range(6)]
    pipe = make_pipeline(Downsample(2), SlidingWindows(6, 3), WindowRecorder())
    pipe.fit(rows, np.arange(6) % 2)
    trial = rng.normal(size=(101, 5))
    monitor = RuntimeMonitor(pipe)
    assert monitor.n_columns == 5
    events = stream(monitor, trial)
    np.testing.assert_array_equal(
        streamed_windows(pipe), batch_windows(pipe, trial)[: len(events)]
    )
    assert len(events) == len(batch_windows(pipe, trial))


def test_short_stream_gives_no_event(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    monitor = RuntimeMonitor(pipe)
    assert stream(monitor, spinning_trial(synthetic, n_frames=58)) == []


# -------------------------------------------------------------- bad frames


def test_wrong_length_raises_and_consumes_nothing(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    monitor = RuntimeMonitor(pipe)
    trial = spinning_trial(synthetic, n_frames=100)
    stream(monitor, trial[:10])
    with pytest.raises(ValueError, match=r"expected a frame of 76 values.*\(75,\)"):
        monitor.update(trial[10, :75])
    with pytest.raises(ValueError, match=r"\(3, 2, 76\)"):
        monitor.update(np.zeros((3, 2, 76)))
    assert monitor.n_frames_seen == 10
    events = stream(monitor, trial[10:])
    assert [e.end_frame for e in events] == [58, 98]


def test_nan_frames_are_held_with_a_warning(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    trial = spinning_trial(synthetic, n_frames=300)
    bad = trial.copy()
    bad[50, COLUMNS.index("PSMR_pos_x")] = np.nan
    bad[51:53, COLUMNS.index("PSML_rot_R11")] = np.inf
    held = bad.copy()
    held[50:53] = trial[49]  # the whole frame repeats the last finite one
    monitor = RuntimeMonitor(pipe)
    with pytest.warns(NonFiniteFrameWarning, match=r"frame 50 .*held the last finite"):
        events = stream(monitor, bad)
    streamed = streamed_windows(pipe)
    pipe[-1].seen_ = []
    np.testing.assert_array_equal(streamed, batch_windows(pipe, held))
    assert monitor.n_frames_seen == 300  # alignment kept: every frame counted
    # frames 50-52 are in windows 0 (frames 0-58) and 1 (40-98)
    assert [e.held_frames for e in events] == [3, 3, 0, 0, 0, 0, 0]
    # A batch with the same frames gives the same windows.
    with pytest.warns(NonFiniteFrameWarning):
        again = list(monitor.replay(bad, batch=50))
    assert [e.probability for e in again] == [e.probability for e in events]


def test_a_held_frame_that_completes_a_window_counts_in_it(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    bad = spinning_trial(synthetic, n_frames=200)
    # Frame 58 is the last of window 0 (frames 0-58) and inside window 1 (40-98).
    bad[58, COLUMNS.index("PSMR_pos_x")] = np.nan
    with pytest.warns(NonFiniteFrameWarning, match="frame 58 "):
        events = stream(RuntimeMonitor(pipe), bad)
    assert [e.held_frames for e in events] == [1, 1, 0, 0]


def test_nan_in_columns_the_pipeline_does_not_read_is_ignored(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    trial = spinning_trial(synthetic, n_frames=100)
    trial[5, COLUMNS.index("MTML_pos_x")] = np.nan  # masters are not used
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        events = stream(RuntimeMonitor(pipe), trial)
    assert [e.held_frames for e in events] == [0, 0]


def test_nan_in_the_first_frame_raises(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    monitor = RuntimeMonitor(pipe)
    frame = spinning_trial(synthetic, n_frames=1)[0]
    frame[COLUMNS.index("PSML_pos_y")] = np.nan
    with pytest.raises(ValueError, match=r"frame 0 .*no finite frame came before"):
        monitor.update(frame)
    assert monitor.n_frames_seen == 0


def test_nonfinite_raise_policy_consumes_nothing(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    monitor = RuntimeMonitor(pipe, nonfinite="raise")
    trial = spinning_trial(synthetic, n_frames=100)
    stream(monitor, trial[:20])
    chunk = trial[20:30].copy()
    chunk[4, COLUMNS.index("PSMR_gripper")] = -np.inf
    col = COLUMNS.index("PSMR_gripper")
    with pytest.raises(ValueError, match=rf"frame 24 .*column\(s\) \[{col}\]"):
        monitor.update(chunk)
    assert monitor.n_frames_seen == 20
    events = stream(monitor, trial[20:])
    streamed = streamed_windows(pipe)
    pipe[-1].seen_ = []
    np.testing.assert_array_equal(streamed, batch_windows(pipe, trial))
    assert len(events) == 2


def test_a_block_that_is_not_a_rotation_raises_and_consumes_nothing(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    monitor = RuntimeMonitor(pipe)
    trial = spinning_trial(synthetic, n_frames=100)
    stream(monitor, trial[:30])
    frame = trial[30].copy()
    frame[COLUMNS.index("PSMR_rot_R11")] *= 2.0
    with pytest.raises(ValueError, match=r"frame 30\b.*PSMR rotation block"):
        monitor.update(frame)
    assert monitor.n_frames_seen == 30
    assert [e.end_frame for e in stream(monitor, trial[30:])] == [58, 98]


# ---------------------------------------------------------------- routing


def router_pipeline(synthetic, by="gesture", gesture_classifier=None, **router):
    return make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
        GestureRouter(
            WindowClassifier(), by=by, gesture_classifier=gesture_classifier, **router
        ),
    ).fit(synthetic.frame, synthetic.frame["error"])


def one_window_rows(pipe, frames, **columns):
    stack = pipe[:-1].transform([frames])[0]
    return pd.DataFrame({"kinematics": list(stack[:, None]), **columns})


def test_caller_gestures_route_windows(synthetic):
    pipe = router_pipeline(synthetic)
    trial = spinning_trial(synthetic, n_frames=300)
    gestures = np.where(np.arange(300) < 150, "G2", "G3")
    monitor = RuntimeMonitor(pipe)
    events = list(monitor.replay(trial, gestures=gestures))
    used = [e.gesture for e in events]
    assert used == [gestures[e.end_frame] for e in events]
    assert {e.gesture_source for e in events} == {"caller"}
    rows = one_window_rows(pipe, trial, gesture=used)
    expected = pipe[-1].predict_proba_windows(rows)[:, 1]
    np.testing.assert_allclose([e.probability for e in events], expected, atol=1e-6)
    # one gesture for a chunk of frames
    monitor.reset()
    assert {e.gesture for e in monitor.update(trial[:100], gesture="G6")} == {"G6"}


class PositionDetector(BaseWindowClassifier):
    """Detector whose positive probability is its window's first side feature
    over 100: a WindowContext's position, read back from the events."""

    _supports_side = True

    def __init__(self, aggregate="mean"):
        self.aggregate = aggregate

    def _fit_windows(self, windows, y, rows, side=None):
        self.fitted_ = True

    def _predict_proba_windows(self, windows, side=None):
        p = np.asarray(side, dtype=float)[:, 0] / 100
        return np.column_stack([1 - p, p])


def test_a_gesture_change_starts_a_new_instance():
    rng = np.random.RandomState(0)
    rows = [rng.normal(size=(40, 3)) for _ in range(4)]
    pipe = make_pipeline(SlidingWindows(10, 5), WindowContext(), PositionDetector())
    pipe.fit(rows, np.arange(4) % 2)
    # Window k (frames 5k .. 5k + 9) takes the gesture of frame 5k + 9: windows
    # 0-4 are G1, 5-8 G2, 9-10 G1 again.
    gestures = ["G1"] * 30 + ["G2"] * 20 + ["G1"] * 10
    frames = rng.normal(size=(60, 3))
    events = list(RuntimeMonitor(pipe).replay(frames, gestures=gestures))
    assert [e.gesture for e in events] == ["G1"] * 5 + ["G2"] * 4 + ["G1"] * 2
    positions = [round(100 * e.probability) for e in events]
    assert positions == [0, 1, 2, 3, 4, 0, 1, 2, 3, 0, 1]


def test_gesture_is_required_where_a_context_step_encodes_it(synthetic):
    head = [EulerFeatures(), Downsample(2), SlidingWindows(30, 20)]
    X, y = synthetic.frame, synthetic.frame["error"]
    encoded = make_pipeline(
        *head, WindowContext(indicators=("gesture",)), WindowClassifier(features=None)
    ).fit(X, y)
    monitor = RuntimeMonitor(encoded)
    frames = spinning_trial(synthetic, n_frames=59)
    with pytest.raises(ValueError, match=r"encodes each window's gesture .*gesture="):
        monitor.update(frames)
    assert monitor.n_frames_seen == 0
    assert len(monitor.update(frames, gesture="G2")) == 1
    # Nested in a router (by task) too; the position alone needs no gesture.
    routed = make_pipeline(
        *head,
        GestureRouter(
            make_pipeline(
                WindowContext(indicators=("gesture",)), WindowClassifier(features=None)
            ),
            by="task",
        ),
    ).fit(X, y)
    with pytest.raises(ValueError, match="encodes each window's gesture"):
        RuntimeMonitor(routed, context={"task": "Suturing"}).update(frames)
    plain = make_pipeline(*head, WindowContext(), WindowClassifier(features=None))
    assert len(RuntimeMonitor(plain.fit(X, y)).update(frames)) == 1


def test_gesture_is_required_when_routing_by_gesture(synthetic):
    monitor = RuntimeMonitor(router_pipeline(synthetic))
    frame = spinning_trial(synthetic, n_frames=1)[0]
    with pytest.raises(ValueError, match="routes windows by gesture.*gesture="):
        monitor.update(frame)
    assert monitor.n_frames_seen == 0
    # Nor may one frame of a per-frame list go without it.
    frames = spinning_trial(synthetic, n_frames=59)
    with pytest.raises(ValueError, match="routes windows by gesture.*gesture="):
        monitor.update(frames, gesture=["G1"] * 58 + [None])
    assert monitor.n_frames_seen == 0
    # A 0-d array is one label, as a string is.
    events = monitor.update(frames, gesture=np.array("G2"))
    assert [e.gesture for e in events] == ["G2"]


def test_task_context_for_gsts(synthetic):
    pipe = router_pipeline(synthetic, by=("task", "gesture"))
    with pytest.raises(ValueError, match=r"no value for \['task'\].*context"):
        RuntimeMonitor(pipe)
    monitor = RuntimeMonitor(pipe, context={"task": "Suturing"})
    trial = spinning_trial(synthetic, n_frames=200)
    events = stream(monitor, trial, gesture="G3")
    rows = one_window_rows(pipe, trial, task="Suturing", gesture="G3")
    expected = pipe[-1].predict_proba_windows(rows)[:, 1]
    np.testing.assert_allclose([e.probability for e in events], expected, atol=1e-6)
    monitor.reset(context={"task": "Needle_Passing"})
    assert monitor.context == {"task": "Needle_Passing"}
    # A task no key holds would leave every window without a detector.
    with pytest.raises(ValueError, match=r"task='suturing'.*no model for it"):
        RuntimeMonitor(pipe, context={"task": "suturing"})
    with pytest.raises(ValueError, match=r"task='suturing'"):
        monitor.reset(context={"task": "suturing"})
    # The refused reset changed nothing: the stream goes on as it was.
    assert monitor.context == {"task": "Needle_Passing"}
    with pytest.raises(ValueError, match="not in context"):
        monitor.reset(context={"task": "Suturing", "gesture": "G1"})
    assert monitor.context == {"task": "Needle_Passing"}


def test_context_values_are_checked_where_every_row_was_seen():
    import sksiam
    from sksiam.datasets import make_surgical_kinematics

    X = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0).frame
    # The side steps before the router saw both tasks: a misspelt one is refused.
    rec = sksiam.make_detector("context", "G*T*", profile="demo").fit(X, X["error"])
    with pytest.raises(ValueError, match="task='suturing', which is not among"):
        RuntimeMonitor(rec, context={"task": "suturing"})
    # Each key's members under GSTS saw one task: each task is still accepted.
    vote = sksiam.make_detector("vote", "GSTS", profile="demo").fit(X, X["error"])
    for task in ("Suturing", "Needle_Passing"):
        RuntimeMonitor(vote, context={"task": task})
    with pytest.raises(ValueError, match="no model for it"):
        RuntimeMonitor(vote, context={"task": "suturing"})


def test_unknown_gesture_gets_nan_or_the_fallback(synthetic):
    trial = spinning_trial(synthetic, n_frames=100)
    monitor = RuntimeMonitor(router_pipeline(synthetic))
    with pytest.warns(UnknownKeyWarning, match="no detector for key 'other'"):
        events = stream(monitor, trial, gesture="other")
    assert all(math.isnan(e.probability) and not e.alarm for e in events)
    pipe = router_pipeline(synthetic, unknown_key="fallback")
    events = stream(RuntimeMonitor(pipe), trial, gesture="other")
    rows = one_window_rows(pipe, trial)
    expected = pipe[-1].fallback_estimator_.predict_proba_windows(rows)[:, 1]
    np.testing.assert_allclose([e.probability for e in events], expected, atol=1e-6)


def test_predicted_gestures_route_windows(synthetic):
    gc = GestureClassifier(
        conv_channels=(4,),
        head_hidden=(8,),
        max_epochs=1,
        random_state=0,
    )
    pipe = router_pipeline(synthetic, gesture_classifier=gc)
    trial = spinning_trial(synthetic, n_frames=300)
    events = stream(RuntimeMonitor(pipe), trial)
    rows = one_window_rows(pipe, trial)
    predicted = pipe[-1].gesture_classifier_.predict(rows)
    assert [e.gesture for e in events] == predicted.tolist()
    assert all(type(e.gesture) is str for e in events)
    assert {e.gesture_source for e in events} == {"predicted"}
    expected = pipe[-1].predict_proba_windows(rows)[:, 1]
    np.testing.assert_allclose([e.probability for e in events], expected, atol=1e-6)
    # A caller's gesture overrides the prediction.
    caller = stream(RuntimeMonitor(pipe), trial, gesture="G4")
    assert {(e.gesture, e.gesture_source) for e in caller} == {("G4", "caller")}
    # A frozen router predicts and routes as the router does.
    from sklearn.frozen import FrozenEstimator

    frozen = make_pipeline(*pipe[:-1], FrozenEstimator(pipe[-1]))
    again = stream(RuntimeMonitor(frozen), trial)
    assert [(e.gesture, e.gesture_source) for e in again] == [
        (e.gesture, e.gesture_source) for e in events
    ]
    np.testing.assert_array_equal(
        [e.probability for e in again], [e.probability for e in events]
    )


def test_a_gesture_classifier_before_the_final_step_is_warned_about(synthetic):
    from sksiam.compose import CrossFitScores
    from sksiam.transformations import InstanceHistory

    f = synthetic.frame
    inner = GestureRouter(
        WindowClassifier(features="summary"),
        gesture_classifier=WindowClassifier(features="summary"),
    )
    pipe = make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        CrossFitScores(inner),
        InstanceHistory(last=1),
        WindowClassifier(features=None),
    ).fit(f, f["error"])
    with pytest.warns(UserWarning, match="step 'crossfitscores' holds a GestureRouter"):
        RuntimeMonitor(pipe)


# ------------------------------------------------------------ bad set-ups


def test_bad_pipelines_and_parameters(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    with pytest.raises(TypeError, match="needs a fitted sklearn Pipeline"):
        RuntimeMonitor(pipe[-1])
    no_windows = make_pipeline(ChannelStandardScaler(), WindowRecorder())
    with pytest.raises(ValueError, match="exactly one SlidingWindows"):
        RuntimeMonitor(no_windows)
    from sklearn.preprocessing import FunctionTransformer

    odd = make_pipeline(FunctionTransformer(), SlidingWindows(), WindowRecorder())
    with pytest.raises(ValueError, match=r"'functiontransformer' .*before SlidingW"):
        RuntimeMonitor(odd)
    from sklearn.exceptions import NotFittedError

    unfitted = clone(pipe)
    unfitted.steps[:-1] = pipe.steps[:-1]
    with pytest.raises(NotFittedError):
        RuntimeMonitor(unfitted)
    for kwargs, match in [
        ({"threshold": 1.5}, "threshold"),
        ({"nonfinite": "drop"}, "nonfinite"),
        ({"frame_rate": 0}, "frame_rate"),
        ({"pos_label": "erroneous"}, "pos_label"),
        ({"context": ["task"]}, "context must be a dict"),
        ({"context": {"gesture": "G1"}}, "not in context"),
    ]:
        with pytest.raises((ValueError, TypeError), match=match):
            RuntimeMonitor(pipe, **kwargs)


# ---------------------------------------------------------------- real data


@pytest.fixture(scope="module")
def needle_passing(data_home):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_jigsaws(data_home, tasks="Needle_Passing")


def tiny_cnn():
    return CNNClassifier(
        conv_channels=(4,), head_hidden=(8,), max_epochs=1, random_state=0
    )


def test_real_trial_frame_by_frame_equals_batch(needle_passing):
    frame = needle_passing.frame
    train = frame[(frame.supertrial != 1) & frame.gesture.isin(["G2", "G3"])]
    pipe = make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
        tiny_cnn(),
    ).fit(train, train["error"])
    trial = needle_passing.trials["Needle_Passing_B001"][:900]
    events = stream(RuntimeMonitor(pipe), trial)
    proba, _ = predict_proba_windows(pipe, [trial])
    assert len(events) == len(proba) == 22
    np.testing.assert_allclose([e.probability for e in events], proba[:, 1], atol=1e-6)


def test_real_trial_predicted_gestures_equal_batch(needle_passing):
    frame = needle_passing.frame
    train = frame[(frame.supertrial != 1) & frame.gesture.isin(["G2", "G3", "G4"])]
    gc = GestureClassifier(conv_channels=(4,), head_hidden=(8,), max_epochs=1)
    pipe = make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
        GestureRouter(tiny_cnn(), by="gesture", gesture_classifier=gc),
    ).fit(train, train["error"])
    trial = needle_passing.trials["Needle_Passing_C001"][:700]
    events = stream(RuntimeMonitor(pipe), trial)
    rows = one_window_rows(pipe, trial)
    assert [e.gesture for e in events] == pipe[-1].gesture_classifier_.predict(
        rows
    ).tolist()
    expected = pipe[-1].predict_proba_windows(rows)[:, 1]
    np.testing.assert_allclose([e.probability for e in events], expected, atol=1e-6)


def test_a_failure_inside_a_window_asks_for_a_reset(synthetic):
    from sklearn.base import BaseEstimator, TransformerMixin

    class FailsOnce(TransformerMixin, BaseEstimator):
        """Passes window stacks through, but raises on its second call."""

        def fit(self, X, y=None):
            self.calls_ = 0
            return self

        def transform(self, X):
            self.calls_ += 1
            if self.calls_ == 2:
                raise ArithmeticError("boom")
            return X

    pipe = make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        FailsOnce(),
        WindowRecorder(),
    ).fit(synthetic.frame, synthetic.frame["error"])
    pipe[-2].calls_ = 0
    monitor = RuntimeMonitor(pipe)
    trial = spinning_trial(synthetic, n_frames=200)
    assert len(stream(monitor, trial[:60])) == 1
    with pytest.raises(ArithmeticError, match="boom"):
        stream(monitor, trial[60:])
    with pytest.raises(RuntimeError, match=r"ArithmeticError: boom.*call reset\(\)"):
        monitor.update(trial[150])
    monitor.reset()
    assert [e.end_frame for e in stream(monitor, trial)] == [58, 98, 138, 178]


# --------------------------------------------------------------- edge cases


def test_zero_frames_give_no_event_and_change_nothing(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    monitor = RuntimeMonitor(pipe)
    trial = spinning_trial(synthetic, n_frames=100)
    stream(monitor, trial[:30])
    assert monitor.update(np.empty((0, 76))) == []
    assert monitor.update([]) == []
    assert monitor.n_frames_seen == 30
    assert list(monitor.replay(np.empty((0, 76)))) == []


def test_replay_accepts_one_gesture_label(synthetic):
    pipe = router_pipeline(synthetic)
    trial = spinning_trial(synthetic, n_frames=200)
    one = list(RuntimeMonitor(pipe).replay(trial, gestures="G1", batch=7))
    per_frame = list(RuntimeMonitor(pipe).replay(trial, gestures=["G1"] * 200))
    assert [e.gesture for e in one] == ["G1"] * 4
    assert [e.probability for e in one] == [e.probability for e in per_frame]


def test_only_columns_the_pipeline_reads_count_as_nonfinite(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    trial = spinning_trial(synthetic, n_frames=100)
    master, gripper = COLUMNS.index("MTML_pos_x"), COLUMNS.index("PSMR_gripper")
    trial[40, [master, gripper]] = np.nan
    monitor = RuntimeMonitor(pipe, nonfinite="raise")
    stream(monitor, trial[:40])
    # The message names the read column only: the master's NaN does not matter.
    with pytest.raises(ValueError, match=rf"column\(s\) \[{gripper}\], read by"):
        monitor.update(trial[40])
    trial[40, gripper] = 0.5
    assert len(stream(monitor, trial[40:])) == 2


def test_non_numeric_values_are_named_by_frame_and_column(synthetic):
    pipe = recorder_pipeline(synthetic, EulerFeatures(), Downsample(2))
    monitor = RuntimeMonitor(pipe)
    trial = spinning_trial(synthetic, n_frames=40)
    stream(monitor, trial[:10])
    chunk = trial[10:13].astype(object)
    chunk[2, 5] = "n/a"
    pattern = r"frame 12 .*frame 2 of this call\), column 5 \(MTML_rot_R13\) holds"
    with pytest.raises(ValueError, match=pattern):
        monitor.update(chunk)
    with pytest.raises(ValueError, match="frame 2 .*column 5 .* holds 'n/a'"):
        list(monitor.replay(chunk))  # a replay counts from its first frame
    with pytest.raises(ValueError, match="frames must be numbers"):
        monitor.update("frame")
    ragged = [list(row) for row in trial[10:13]]
    ragged[1] = ragged[1][:75]
    with pytest.raises(ValueError, match=r"frame 11 .*frame 1 of this call\) has 75"):
        monitor.update(ragged)
    assert monitor.n_frames_seen == 10
