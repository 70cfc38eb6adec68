"""Tests of the side-feature steps: causality, streaming equals batch, errors."""

import warnings

import numpy as np
import pandas as pd
import pytest
from _checks import assert_row_streams_as_batch
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.pipeline import make_pipeline

from sksiam.classification import SiameseVotingClassifier, WindowClassifier
from sksiam.compose import GestureRouter, UnknownKeyWarning
from sksiam.metrics import predict_proba_windows
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import (
    STATISTICS,
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    InstanceHistory,
    SlidingWindows,
    WindowContext,
    WindowStatistics,
    window_statistics,
)
from sksiam.utils import SIDE_FEATURES, check_side_features, check_windows


def side_steps():
    return [
        WindowStatistics(),
        InstanceHistory(aggregates=("mean", "max", "min")),
        WindowContext(indicators=("task", "gesture")),
    ]


def features(steps, X):
    Xt = make_pipeline(*steps).fit(X).transform(X)
    return list(Xt[SIDE_FEATURES])


@pytest.fixture(scope="module")
def windowed(synthetic):
    pre = make_pipeline(EulerFeatures(), Downsample(2), SlidingWindows(30, 20))
    return pre.fit_transform(synthetic.frame)


def test_rows_stay_rows_and_columns_pass(windowed):
    Xt = make_pipeline(*side_steps()).fit_transform(windowed)
    assert list(Xt.index) == list(windowed.index)
    for a, b in zip(Xt["kinematics"], windowed["kinematics"], strict=True):
        assert a is b  # the window stacks are untouched
    n_channels = windowed["kinematics"].iloc[0].shape[1]
    n_stats = len(STATISTICS) * n_channels
    n_tasks = windowed["task"].nunique()
    n_gestures = windowed["gesture"].nunique()
    width = n_stats * 4 + 1 + n_tasks + n_gestures
    for s, k in zip(Xt[SIDE_FEATURES], Xt["kinematics"], strict=True):
        assert s.shape == (len(k), width)


def test_statistics_by_hand():
    w = np.array([[[0.0, 2.0, 1.0, 3.0], [1.0, 1.0, 1.0, 1.0]]])
    f = window_statistics(w).reshape(len(STATISTICS), 2)
    got = dict(zip(STATISTICS, f[:, 0], strict=True))
    assert got["mean"] == 1.5 and got["min"] == 0.0 and got["max"] == 3.0
    assert got["change"] == 3.0 and got["path"] == 5.0 and got["turns"] == 2.0
    assert got["jerk"] == pytest.approx((3 + 3) / 2)
    assert got["slope"] == pytest.approx(np.polyfit(np.arange(4), w[0, 0], 1)[0])
    assert got["q50"] == 1.5
    assert np.all(f[[1, 4, 5, 6, 7, 8], 1] == 0.0)  # a constant channel


def test_history_is_the_running_aggregate(windowed):
    Xt = make_pipeline(WindowStatistics(stats=("mean",)), InstanceHistory()).fit(
        windowed
    )
    for s in Xt.transform(windowed)[SIDE_FEATURES][:5]:
        f, mean, high = np.split(s, 3, axis=1)
        for k in range(len(f)):
            np.testing.assert_allclose(mean[k], f[: k + 1].mean(axis=0))
            np.testing.assert_array_equal(high[k], f[: k + 1].max(axis=0))


def test_context_position_and_indicators(windowed):
    ctx = WindowContext(indicators=("gesture",)).fit(windowed)
    names = list(ctx.get_feature_names_out())
    assert names[0] == "position"
    assert names[1:] == [f"gesture={g}" for g in sorted(windowed["gesture"].unique())]
    Xt = ctx.transform(windowed)
    for (_, row), s in zip(windowed.iterrows(), Xt[SIDE_FEATURES], strict=True):
        np.testing.assert_array_equal(s[:, 0], np.arange(len(s)))
        assert s[0, 1 + names[1:].index(f"gesture={row['gesture']}")] == 1.0
        assert s[0, 1:].sum() == 1.0
    # An offset column shifts positions (windows of an instance streamed in parts).
    shifted = windowed.assign(window_offset=3)
    s = ctx.transform(shifted)[SIDE_FEATURES].iloc[0]
    np.testing.assert_array_equal(s[:, 0], 3 + np.arange(len(s)))
    # A gesture not seen in fit gets all-zero indicators, and a warning.
    unseen = windowed.assign(gesture="G99")
    with pytest.warns(UserWarning, match=r"gesture=\['G99'\] \(known: \['G"):
        assert ctx.transform(unseen)[SIDE_FEATURES].iloc[0][:, 1:].sum() == 0.0


def test_context_fixed_categories(windowed):
    seen = sorted(windowed["gesture"].unique())
    given = ["G99", *reversed(seen)]
    ctx = WindowContext(indicators=("gesture",), categories={"gesture": given})
    # Fitted on one gesture's rows, the features are still one per category.
    one = windowed[windowed["gesture"] == seen[0]]
    names = list(ctx.fit(one).get_feature_names_out())
    assert names == ["position"] + [f"gesture={g}" for g in given]
    s = ctx.transform(windowed)[SIDE_FEATURES]
    for g, feats in zip(windowed["gesture"], s, strict=True):
        assert feats[0, 1:].tolist() == [float(g == c) for c in given]
    with pytest.raises(ValueError, match=r"row \d+ has gesture='G\d+', which is not"):
        WindowContext(indicators=("gesture",), categories={"gesture": seen[:1]}).fit(
            windowed
        )
    with pytest.raises(
        ValueError, match=r"no list for the indicator column\(s\) \['task'\]"
    ):
        WindowContext(indicators=("task",), categories={"gesture": seen}).fit(windowed)


@pytest.mark.parametrize("dtype", ["str", "object", "category", "float", "Int64"])
def test_context_refuses_a_missing_indicator_value(windowed, dtype):
    gestures = windowed["gesture"].str.removeprefix("G")
    if dtype in ("float", "Int64"):
        gestures = gestures.astype(int)
    gaps = windowed.assign(gesture=gestures.astype(dtype))
    gaps.loc[gaps.index[3], "gesture"] = None
    ctx = WindowContext(indicators=("gesture",))
    with pytest.raises(ValueError, match="X row 3 has no 'gesture'"):
        ctx.fit(gaps)
    ctx.fit(windowed.assign(gesture=gestures.astype(dtype)))
    with pytest.raises(ValueError, match="X row 3 has no 'gesture'"):
        ctx.transform(gaps)


def test_context_stream_needs_its_indicators_in_the_context(windowed):
    stream = WindowContext(indicators=("task", "gesture")).fit(windowed).stream()
    window = windowed["kinematics"].iloc[0][:1]
    with pytest.raises(ValueError, match=r"no value for them \(it has \['gesture'\]\)"):
        stream.push(window, None, new_instance=True, context={"gesture": "G1"})
    context = {"gesture": "G1", "task": windowed["task"].iloc[0]}
    assert stream.push(window, None, new_instance=True, context=context)[0, 0] == 0.0
    # A fixed value it never saw (a misspelt task) is refused, not encoded as
    # zeros; a gesture outside the labelled ones may come with any window.
    with pytest.raises(ValueError, match="task='suturing', which is not among"):
        stream.check_values({**context, "task": "suturing"})
    stream.check_values({**context, "gesture": "G99"})
    stream.reset()
    other = stream.push(
        window, None, new_instance=True, context={**context, "gesture": "G99"}
    )
    assert other[0, 1:].sum() == 1.0  # the task's indicator only


@pytest.mark.parametrize("cut_window", [0, 2, 4])
def test_causal_frames_after_a_window_do_not_change_it(synthetic, cut_window):
    """Cutting or changing an instance after window k leaves windows 0..k alone."""
    longest = synthetic.frame["kinematics"].map(len).to_numpy().argmax()
    row = synthetic.frame.iloc[[longest]].copy()
    pre = [EulerFeatures(), Downsample(2), SlidingWindows(30, 20)]
    pipe = make_pipeline(*pre, *side_steps()).fit(synthetic.frame)
    full = pipe.transform(row)[SIDE_FEATURES].iloc[0]
    assert len(full) > cut_window + 1
    # The last raw frame of window k: downsampled samples 0..(20k + 29).
    last = (20 * cut_window + 29) * 2
    seq = row["kinematics"].iloc[0]
    changed = seq.copy()
    changed[last + 1 :, :3] += 5.0  # move the PSML... and MTML positions later on
    for variant in (seq[: last + 1], changed):
        other = row.copy()
        other["kinematics"] = pd.Series([variant], index=row.index, dtype=object)
        got = pipe.transform(other)[SIDE_FEATURES].iloc[0]
        np.testing.assert_array_equal(got[: cut_window + 1], full[: cut_window + 1])


def test_streaming_equals_batch(windowed):
    fitted = make_pipeline(*side_steps()).fit(windowed)
    steps = [step for _, step in fitted.steps]
    batch = fitted.transform(windowed)
    streams = [s.stream() for s in steps]
    for i in range(len(windowed)):
        row = windowed.iloc[i]
        stack = row["kinematics"]
        context = {"task": row["task"], "gesture": row["gesture"]}
        for k in range(len(stack)):
            side = None
            for s in streams:
                side = s.push(
                    stack[k : k + 1], side, new_instance=k == 0, context=context
                )
            np.testing.assert_allclose(side[0], batch[SIDE_FEATURES].iloc[i][k])


def test_monitor_with_side_steps_equals_batch(synthetic):
    """Streaming one instance through RuntimeMonitor gives the batch probabilities."""
    X, y = synthetic.frame, synthetic.frame["error"]
    hgb = HistGradientBoostingClassifier(max_iter=20, random_state=0)
    pipe = make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
        *side_steps(),
        GestureRouter(WindowClassifier(hgb, features=None), by="gesture"),
    ).fit(X, y)
    monitor = RuntimeMonitor(pipe, context={"task": X["task"].iloc[2]})
    for i in (2, 3):  # whole instances streamed on their own
        assert_row_streams_as_batch(monitor, pipe, X.iloc[[i]])
    # Two instances back to back: the first one's windows are its batch windows
    # (the restart at the change: test_a_gesture_change_starts_a_new_instance in
    # tests/runtime/test_monitor.py).
    a, b = X.iloc[2]["kinematics"], X.iloc[3]["kinematics"]
    n_a = (len(a) // 2 - 30) // 20 + 1  # windows wholly inside the first
    gestures = [X.iloc[2]["gesture"]] * len(a) + [X.iloc[3]["gesture"]] * len(b)
    events = list(
        monitor.replay(
            np.vstack([a, b]), gestures=gestures, context={"task": X["task"].iloc[2]}
        )
    )
    first, _ = predict_proba_windows(pipe, X.iloc[[2]])
    np.testing.assert_allclose(
        [e.probability for e in events[:n_a]], first[:n_a, 1], rtol=1e-6, atol=1e-6
    )


def test_errors(windowed):
    with pytest.raises(ValueError, match="carries none"):
        InstanceHistory().fit(windowed)
    with pytest.raises(
        ValueError, match=r"'stats' parameter .*\['median_ish'\] unknown"
    ):
        WindowStatistics(stats=("median_ish",)).fit(windowed)
    with pytest.raises(ValueError, match="needs the column 'hand'"):
        WindowContext(indicators=("hand",)).fit(windowed)
    with pytest.raises(ValueError, match="adds no feature"):
        WindowContext(position=False).fit(windowed)
    with pytest.raises(TypeError, match="rows of window stacks"):
        WindowStatistics().fit(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="after SlidingWindows"):
        WindowStatistics().fit([np.zeros((10, 3))])
    ctx = WindowContext().fit(windowed)
    more = WindowStatistics().fit_transform(windowed)
    with pytest.raises(ValueError, match="fitted with 0"):
        ctx.transform(more)


def test_detectors_refuse_or_read_side_features(windowed, synthetic):
    Xt = make_pipeline(
        WindowStatistics(stats=("mean",)), WindowContext()
    ).fit_transform(windowed)
    y = synthetic.frame["error"].to_numpy()
    clf = WindowClassifier(features=None).fit(Xt, y)
    assert (
        clf.n_side_features_ == check_side_features(Xt, check_windows(Xt)[1]).shape[1]
    )
    with pytest.raises(ValueError, match="carries 0 side features"):
        clf.predict(windowed)
    with pytest.raises(ValueError, match="carries none"):
        WindowClassifier(features=None).fit(windowed, y)
    with pytest.raises(ValueError, match="does not read side features"):
        SiameseVotingClassifier(max_epochs=1).fit(Xt, y)


def test_pipeline_feature_names_run_through_the_side_steps(windowed):
    # A Pipeline hands the side steps the channel names of the step before.
    from sksiam.transformations import ChannelStandardScaler

    pipe = make_pipeline(
        ChannelStandardScaler(),
        WindowStatistics(stats=("mean",)),
        InstanceHistory(aggregates=("max",)),
        WindowContext(),
    ).fit(windowed)
    names = pipe.get_feature_names_out().tolist()
    n = windowed["kinematics"].iloc[0].shape[1]
    stats = [f"mean_c{i}" for i in range(n)]
    assert names == [*stats, *(f"max_so_far_{s}" for s in stats), "position"]
    assert len(names) == pipe.transform(windowed)[SIDE_FEATURES].iloc[0].shape[1]


def test_slope_of_two_samples_is_their_difference():
    w = np.array([[[0.0, 1.0]], [[2.0, 2.0]]]).reshape(2, 1, 2)
    np.testing.assert_array_equal(window_statistics(w, ("slope",)), [[1.0], [0.0]])
    assert window_statistics(np.ones((1, 1, 1)), ("slope",)).tolist() == [[0.0]]


def test_monitor_warns_once_for_a_caller_gesture_without_indicator(synthetic):
    """A misspelt caller gesture would stream all-zero indicators silently."""
    X, y = synthetic.frame, synthetic.frame["error"]
    pipe = make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        WindowContext(indicators=("gesture",)),
        WindowClassifier(features=None),
    ).fit(X, y)
    frames = X["kinematics"].iloc[2]
    known = X["gesture"].iloc[2]
    monitor = RuntimeMonitor(pipe)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert list(monitor.replay(frames, gestures=[known] * len(frames)))
    wrong = known.lower()
    with pytest.warns(UnknownKeyWarning, match=rf"'{wrong}' was not seen") as got:
        events = list(monitor.replay(frames, gestures=[wrong] * len(frames)))
    assert len(events) > 1
    assert sum("was not seen" in str(w.message) for w in got) == 1


def test_choice_parameters_are_checked_like_the_constraints(windowed):
    from sklearn.utils._param_validation import InvalidParameterError

    rows = windowed.assign(task="Suturing")
    for step, match in [
        (WindowStatistics(stats=("mean", "mean")), r"'stats' .*\['mean'\] named twice"),
        (WindowStatistics(stats=()), "'stats' .*empty"),
        (InstanceHistory(aggregates=("median",)), "'aggregates' .*unknown"),
        (WindowContext(indicators=("task", "task")), "'indicators' .*twice"),
        (
            WindowContext(indicators=("task",), categories={"task": "Suturing"}),
            r"map 'task' to a list of its values",
        ),
        (
            WindowContext(indicators=("task",), categories={"task": ["a", "a"]}),
            "twice",
        ),
        (
            WindowContext(categories={"task": ["Suturing"]}),
            r"names \['task'\], which are not indicator columns",
        ),
    ]:
        X = WindowStatistics(stats=("mean",)).fit_transform(rows)
        with pytest.raises(InvalidParameterError, match=match):
            step.fit(X if isinstance(step, InstanceHistory) else rows)


@pytest.mark.parametrize("offset", [np.nan, "x", -5, "3", 2.5, True])
def test_window_offset_must_be_a_count(windowed, offset):
    rows = windowed.assign(window_offset=0)
    ctx = WindowContext().fit(rows)
    values = [0] * len(rows)
    values[1] = offset
    rows["window_offset"] = pd.Series(values, index=rows.index, dtype=object)
    with pytest.raises(ValueError, match=r"X row 1 has window_offset="):
        ctx.transform(rows)
