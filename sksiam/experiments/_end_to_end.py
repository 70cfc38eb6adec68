"""End-to-end evaluation: gesture recognition and error detection on whole trials.

The paper scores its detectors offline, on windows cut from each gesture
instance with the instance's gesture known (an oracle). A runtime monitor sees
something else: one stream per trial, cut into stride-spaced windows that
straddle gesture boundaries and cover unlabelled motion, routed to the
detector of the gesture a classifier predicts. This module scores that system,
with leave-one-supertrial-out over whole trials.
"""

import sys
import time
import warnings
from numbers import Real

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.frozen import FrozenEstimator
from sklearn.metrics import f1_score
from sklearn.pipeline import Pipeline
from sklearn.utils import Bunch

from ..classification import CNNClassifier, GestureClassifier
from ..compose import SETUPS, GestureRouter
from ..model_selection import LeaveOneSupertrialOut
from ..transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)
from ..utils import KINEMATICS

__all__ = ["evaluate_end_to_end", "format_end_to_end", "stream_windows"]

#: Columns of ``data.frame`` copied to every window of a trial (when present).
_TRIAL_COLUMNS = ("trial", "task", "surgeon", "supertrial", "skill")


def _default_preprocessing():
    return Pipeline(
        [
            ("euler", EulerFeatures()),
            ("downsample", Downsample()),
            ("windows", SlidingWindows()),
        ]
    )


def _check_preprocessing(preprocessing):
    """Window length, stride and frames per sample of a preprocessing pipeline."""
    if preprocessing is None:
        preprocessing = _default_preprocessing()
    if not isinstance(preprocessing, Pipeline) or not isinstance(
        preprocessing.steps[-1][1], SlidingWindows
    ):
        raise ValueError(
            "preprocessing must be a Pipeline ending with SlidingWindows (e.g. "
            "EulerFeatures, Downsample, SlidingWindows); got "
            f"{preprocessing!r}."
        )
    for name, step in preprocessing.steps[:-1]:
        if not isinstance(step, (EulerFeatures, Downsample)):
            raise ValueError(
                f"preprocessing step {name!r} ({type(step).__name__}) is not a "
                "per-frame step without learnt state (EulerFeatures, Downsample): "
                "it would be fitted on every trial, test trials included. Put "
                "standardisation in the evaluated model, which is fitted per fold."
            )
    windows = preprocessing.steps[-1][1]
    factor = 1
    for _, step in preprocessing.steps[:-1]:
        if isinstance(step, Downsample):
            factor *= int(step.factor)
    return preprocessing, int(windows.window), int(windows.stride), factor


def _check_data(data):
    frame = getattr(data, "frame", None)
    trials = getattr(data, "trials", None)
    if not isinstance(frame, pd.DataFrame) or not isinstance(trials, dict):
        raise TypeError(
            "data must be the Bunch of sksiam.datasets.load_jigsaws or "
            "make_surgical_kinematics (with a frame of gesture instances and a "
            f"dict of whole trials); got {type(data).__name__}."
        )
    needed = ["trial", "gesture", "start", "end", "error"]
    lacking = [c for c in needed if c not in frame.columns]
    if lacking:
        raise ValueError(f"data.frame lacks the column(s) {lacking}.")
    unknown = sorted(set(frame["trial"]) - set(trials))
    if unknown:
        raise ValueError(
            f"data.frame has instances of trial(s) {unknown[:5]} that are not in "
            "data.trials."
        )
    return frame, trials


def _window_owners(owner, sample_frames):
    """Label rule: the instance covering most of each window's samples.

    Parameters
    ----------
    owner : ndarray of int of shape (n_frames,)
        Position of the labelled instance covering each frame, -1 for none.
    sample_frames : ndarray of int of shape (n_windows, window)
        Frame index of every sample of every window.

    Returns
    -------
    best : ndarray of int of shape (n_windows,)
        Winning instance position, -1 when uncovered samples outnumber every
        instance's ("other"); between instances covering equally many
        samples, the later one wins (the one the window ends in).
    coverage : ndarray of float of shape (n_windows,)
        Share of the window's samples that the winner covers.
    """
    n_windows, window = sample_frames.shape
    best = np.full(n_windows, -1)
    coverage = np.zeros(n_windows)
    for k, frames in enumerate(owner[sample_frames]):
        ids, counts = np.unique(frames, return_counts=True)
        uncovered = counts[ids == -1].sum()
        labelled, n = ids[ids >= 0], counts[ids >= 0]
        if len(labelled) and n.max() >= uncovered:
            # Positions are in start order, so the last maximum is the latest.
            j = len(n) - 1 - int(np.argmax(n[::-1]))
            best[k], coverage[k] = labelled[j], n[j] / window
        else:
            coverage[k] = uncovered / window
    return best, coverage


def stream_windows(
    data, *, preprocessing=None, gestures=None, other="other", frame_rate=30.0
):
    """Cut whole trials into the windows a runtime monitor sees, and label them.

    Every trial is one stream: the preprocessing runs on the whole trial
    (EulerFeatures unwrapping its angles over the trial) and its
    SlidingWindows cut windows starting at the trial's first sample and every
    ``stride`` samples after it, exactly as
    :class:`sksiam.runtime.RuntimeMonitor` emits them; a window the monitor
    cannot emit (a trial shorter than one window, the ``tail="end"`` window)
    is left out.

    Each window takes the gesture and error label of the labelled instance
    that covers most of its samples. When more of its samples lie outside
    every labelled instance than inside any one of them, the window is
    `other` (its ``error`` is missing and ``instance`` is -1). Between two
    instances covering equally many samples, the later one wins.

    Parameters
    ----------
    data : Bunch
        What :func:`~sksiam.datasets.load_jigsaws` or
        :func:`~sksiam.datasets.make_surgical_kinematics` return: ``frame``
        (one row per gesture instance, with ``start`` and ``end`` 1-based
        inclusive frames) and ``trials`` (trial -> whole kinematics).
    preprocessing : Pipeline, default=None
        EulerFeatures / Downsample steps and a final SlidingWindows, which
        set the window length, stride and downsampling factor. None is
        ``EulerFeatures(), Downsample(), SlidingWindows()`` with their
        defaults (the paper's setup).
    gestures : sequence of str, default=None
        Gestures whose instances count as labelled; the frames of the others
        are `other`. None keeps every gesture of ``data.frame``.
    other : str, default="other"
        The gesture given to windows outside the labelled instances.
    frame_rate : float, default=30.0
        Frames per second, for the ``time`` column.

    Returns
    -------
    windows : DataFrame
        One row per window, trial after trial: the trial columns of
        ``data.frame`` (``trial``, ``task``, ``surgeon``, ``supertrial``,
        ``skill`` where present), ``window`` (its index in the trial),
        ``start_frame`` and ``end_frame`` (0-based frames of the trial that
        its first and last samples come from), ``time`` (``end_frame /
        frame_rate``, when the monitor completes it), ``gesture``, ``error``
        (nullable int), ``instance`` (index label in ``data.frame`` of the
        instance it is labelled with, -1 for `other`), ``coverage`` (share of
        its samples in that instance, or outside every instance for `other`)
        and ``kinematics`` (a stack of one window,
        ``(1, n_channels, window)``). ``windows.attrs`` holds ``window``,
        ``stride``, ``factor`` and ``frame_rate``.

    See Also
    --------
    evaluate_end_to_end : Scores a gesture classifier and error detectors on
        these windows.

    Examples
    --------
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> from sksiam.experiments import stream_windows
    >>> bunch = make_surgical_kinematics(n_surgeons=1, n_trials=1,
    ...                                  tasks="Suturing", random_state=0)
    >>> windows = stream_windows(bunch)
    >>> windows[["window", "start_frame", "end_frame", "gesture"]].head(3)
       window  start_frame  end_frame gesture
    0       0            0         58      G1
    1       1           40         98      G1
    2       2           80        138      G2
    >>> windows["kinematics"].iloc[0].shape
    (1, 26, 30)
    """
    frame, trials = _check_data(data)
    preprocessing, window, stride, factor = _check_preprocessing(preprocessing)
    if not isinstance(frame_rate, Real) or not frame_rate > 0:
        raise ValueError(f"frame_rate must be a positive number; got {frame_rate!r}.")
    if gestures is not None:
        gestures = [gestures] if isinstance(gestures, str) else list(gestures)
        absent = sorted(set(gestures) - set(frame["gesture"]))
        if absent:
            raise ValueError(
                f"gestures {absent} have no instance in data.frame (gestures there: "
                f"{sorted(set(frame['gesture']))})."
            )
        frame = frame[frame["gesture"].isin(gestures)]
    if other in set(frame["gesture"]):
        raise ValueError(
            f"other={other!r} is also a labelled gesture in data.frame; choose "
            "another name for unlabelled motion."
        )
    full = data.frame
    names = sorted(trials)
    unlabelled = sorted(set(names) - set(full["trial"]))
    if unlabelled:
        warnings.warn(
            f"stream_windows: trial(s) {unlabelled[:5]} ({len(unlabelled)} in all) "
            "have kinematics but no labelled instance in data.frame, so no "
            "supertrial or task to group them by; left out.",
            UserWarning,
            stacklevel=2,
        )
        names = [t for t in names if t not in set(unlabelled)]
    preprocessing = clone(preprocessing).fit([trials[names[0]]])
    stacks = preprocessing.transform([trials[t] for t in names])
    by_trial = dict(tuple(frame.groupby("trial", sort=False)))
    meta_rows = full.drop_duplicates("trial").set_index("trial")
    columns = [c for c in _TRIAL_COLUMNS if c in full.columns]
    parts = []
    for trial, stack in zip(names, stacks, strict=True):
        n_frames = len(trials[trial])
        last = (n_frames - 1) // factor  # index of the trial's last sample
        if last < window - 1:
            continue  # the monitor never completes a window
        n_monitor = (last - window + 1) // stride + 1
        k = np.arange(n_monitor)
        sample_frames = (k[:, None] * stride + np.arange(window)) * factor
        rows = by_trial.get(trial, frame.iloc[:0]).sort_values("start")
        owner = np.full(n_frames, -1)
        for pos, (s, e) in enumerate(zip(rows["start"], rows["end"], strict=True)):
            owner[max(s - 1, 0) : min(e, n_frames)] = pos
        best, coverage = _window_owners(owner, sample_frames)
        labelled = best >= 0
        gesture = np.full(n_monitor, other, dtype=object)
        gesture[labelled] = rows["gesture"].to_numpy(dtype=object)[best[labelled]]
        error = pd.array(np.full(n_monitor, pd.NA), dtype="Int8")
        error[labelled] = rows["error"].to_numpy()[best[labelled]]
        instance = np.full(n_monitor, -1)
        instance[labelled] = rows.index.to_numpy()[best[labelled]]
        meta = meta_rows.loc[trial]
        part = pd.DataFrame(
            {
                **{c: trial if c == "trial" else meta[c] for c in columns},
                "window": k,
                "start_frame": sample_frames[:, 0],
                "end_frame": sample_frames[:, -1],
                "time": sample_frames[:, -1] / float(frame_rate),
                "gesture": gesture,
                "error": error,
                "instance": instance,
                "coverage": coverage,
                KINEMATICS: list(stack[:n_monitor, None]),
            }
        )
        parts.append(part)
    if not parts:
        raise ValueError(
            f"No trial is long enough for one window of {window} samples "
            f"({(window - 1) * factor + 1} frames)."
        )
    windows = pd.concat(parts, ignore_index=True)
    windows.attrs.update(
        window=window, stride=stride, factor=factor, frame_rate=float(frame_rate)
    )
    return windows


# ------------------------------------------------------------- evaluation


def _routed_proba(router, X, gestures, pos_label=1):
    """Error probability of one-window rows routed by the given gestures.

    The routing of :class:`sksiam.runtime.RuntimeMonitor`: a key without a
    detector goes to the router's fallback model when it has one, else gets
    NaN (no alarm), where the batch router would raise.
    """
    columns = router._columns()
    values = {c: X[c].to_numpy(dtype=object) for c in columns if c != "gesture"}
    values["gesture"] = np.asarray(gestures, dtype=object)
    if not columns:
        keys = np.full(len(X), None, dtype=object)
    elif len(columns) == 1:
        keys = values[columns[0]]
    else:
        keys = np.empty(len(X), dtype=object)
        keys[:] = list(zip(*(values[c] for c in columns), strict=True))
    out = np.full(len(X), np.nan)
    fallback = getattr(router, "fallback_estimator_", None)
    for key in dict.fromkeys(keys.tolist()):
        est = router.estimators_.get(key, fallback)
        if est is None:
            continue
        rows = np.flatnonzero([k == key for k in keys])
        classes = list(est.classes_)
        if pos_label not in classes:
            out[rows] = 0.0
            continue
        proba = est.predict_proba_windows(X.iloc[rows])
        out[rows] = proba[:, classes.index(pos_label)]
    return out


def _f1(y_true, alarm):
    if len(y_true) == 0:
        return np.nan
    return float(f1_score(y_true, alarm, zero_division=0.0))


def _overlapping_windows(windows, instances):
    """Per instance with windows in its trial: its position, its first frame
    (0-based), its trial's windows and the mask of those overlapping it."""
    groups = {t: g for t, g in windows.groupby("trial", sort=False)}
    for i, (trial, start, end) in enumerate(
        zip(instances["trial"], instances["start"], instances["end"], strict=True)
    ):
        g = groups.get(trial)
        if g is None:
            continue
        s0, e0 = start - 1, end - 1
        overlap = (g["start_frame"].to_numpy() <= e0) & (
            g["end_frame"].to_numpy() >= s0
        )
        yield i, s0, g, overlap


def _detection_delays(windows, instances, alarm, frame_rate):
    """First alarm of the windows overlapping each instance, per instance.

    Returns the delay (seconds from the instance's first frame to the
    completion of the first alarmed overlapping window, NaN when none), and
    the smallest possible delay (to the completion of the first overlapping
    window at all).
    """
    delay = np.full(len(instances), np.nan)
    earliest = np.full(len(instances), np.nan)
    for i, s0, g, overlap in _overlapping_windows(windows, instances):
        if not overlap.any():
            continue
        ends = g["end_frame"].to_numpy()[overlap]
        earliest[i] = (ends[0] - s0) / frame_rate
        fired = alarm[g.index.to_numpy()[overlap]]
        if fired.any():
            delay[i] = (ends[np.argmax(fired)] - s0) / frame_rate
    return delay, earliest


def evaluate_end_to_end(
    data,
    *,
    detector=None,
    gesture_classifier=None,
    setup="GST*",
    preprocessing=None,
    cv=None,
    threshold=0.5,
    gestures=None,
    other="other",
    frame_rate=30.0,
    return_models=False,
    verbose=0,
):
    """Score a runtime monitor end to end: gesture recognition, then detection.

    Whole trials are cut into the windows a
    :class:`~sksiam.runtime.RuntimeMonitor` sees (:func:`stream_windows`),
    each labelled by the instance covering most of it. In each fold of `cv`
    (by default leave one supertrial out, over whole trials), on the windows
    of the training trials:

    * a :class:`~sksiam.transformations.ChannelStandardScaler` is fitted on
      all of them;
    * `gesture_classifier` learns the gesture of every window, `other`
      included (only for setups that route by gesture);
    * a :class:`~sksiam.compose.GestureRouter` of `detector` clones, one per
      key of `setup`, learns the error label of the labelled windows.

    The test trials' windows are then routed twice: by their true gesture
    (the oracle of the paper's evaluation) and by the predicted one (the
    runtime system); a window predicted as a gesture without a detector (for
    instance `other`) raises no alarm. A window alarms when its error
    probability is at least `threshold`.

    Parameters
    ----------
    data : Bunch
        What :func:`~sksiam.datasets.load_jigsaws` or
        :func:`~sksiam.datasets.make_surgical_kinematics` return.
    detector : window-protocol classifier, default=None
        The error detector cloned per key; None is the paper's
        :class:`~sksiam.classification.CNNClassifier`.
    gesture_classifier : classifier, default=None
        Predicts the gesture of a window (rows of one window, labels the
        window gestures, `other` included); None is
        :class:`~sksiam.classification.GestureClassifier` with its defaults.
        It must follow the window protocol for the fitted models to run in a
        :class:`~sksiam.runtime.RuntimeMonitor`.
    setup : {"GSTS", "GST*", "G*TS", "G*T*"}, default="GST*"
        The context setup (:data:`sksiam.compose.SETUPS`). The setups that
        do not route by gesture train no gesture classifier, and their
        predicted-gesture results equal the oracle ones.
    preprocessing : Pipeline, default=None
        See :func:`stream_windows`.
    cv : cross-validation splitter, default=None
        Splits the windows table (a DataFrame with the trial columns); None
        is :class:`~sksiam.model_selection.LeaveOneSupertrialOut`, which keeps
        every trial's windows on one side.
    threshold : float, default=0.5
        Alarm threshold on the error probability.
    gestures : sequence of str, default=None
        Gestures that count as labelled (see :func:`stream_windows`).
    other : str, default="other"
        Gesture of the windows outside the labelled instances.
    frame_rate : float, default=30.0
        Frames per second, for times, delays and rates.
    return_models : bool, default=False
        Also return each fold's fitted runtime pipeline (preprocessing,
        scaler, router with the frozen gesture classifier), ready for a
        :class:`~sksiam.runtime.RuntimeMonitor`.
    verbose : int, default=0
        Print one line per fold on stderr when positive.

    Returns
    -------
    result : Bunch
        With:

        - ``summary``: dict of the headline figures: window counts, gesture
          accuracy (over labelled windows and over all windows), micro F1
          over the pooled test windows and mean F1 over folds, with oracle
          and with predicted gestures, the F1 of alarming on every labelled
          window (the baseline to beat), the misrouting rate (labelled windows
          routed to another gesture's detector or to none) and the F1 of
          misrouted and of correctly routed windows, detection delays of the
          erroneous instances (median, quartiles, share detected, share
          detected before the instance ends, and the smallest delay the
          windowing allows), false alarms per minute of normal motion, and
          the alarm rate in `other` regions;
        - ``per_gesture``: DataFrame indexed by true gesture (`other`
          included): windows, gesture accuracy, error-detection F1 with
          oracle and predicted gestures, misrouting rate;
        - ``per_fold``: DataFrame, one row per fold;
        - ``windows``: the windows table (without kinematics) with ``fold``,
          ``predicted_gesture``, ``proba_oracle``, ``proba_predicted``,
          ``alarm_oracle`` and ``alarm_predicted``;
        - ``instances``: the labelled instances of the evaluated trials with
          ``fold``, ``n_windows`` (windows overlapping them),
          ``delay_oracle``, ``delay_predicted`` (seconds, NaN when no
          overlapping window alarms) and ``earliest_delay``;
        - ``params``: setup, window, stride, factor, frame_rate, threshold,
          window_period;
        - ``models``: list of fitted pipelines, with ``return_models=True``.

    See Also
    --------
    stream_windows : The windows and their labels.
    format_end_to_end : The result as text.
    sksiam.runtime.RuntimeMonitor : Runs one fold's model on a stream.

    Notes
    -----
    Detectors and gesture classifier learn from the same kind of windows they
    are tested on: trial-level windows (EulerFeatures unwrapped over the
    trial, windows straddling instance boundaries), labelled by the
    majority rule; the paper's offline setting trains on instance-level
    windows instead.

    Timeliness: an erroneous instance counts as detected when a window
    overlapping it alarms; its delay runs from the instance's first frame to
    the last frame of the first such window (when the monitor raises the
    alarm), so it cannot be smaller than the ``earliest_delay`` the window
    length imposes. A false alarm is an alarmed window labelled normal; the
    minutes of normal motion are the normal windows times the window period.

    Examples
    --------
    >>> from sksiam.classification import GestureClassifier, WindowClassifier
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> from sksiam.experiments import evaluate_end_to_end
    >>> bunch = make_surgical_kinematics(n_surgeons=2, n_trials=2,
    ...                                  tasks="Suturing", random_state=0)
    >>> gc = GestureClassifier(network_params={"conv_channels": (8,)},
    ...                        head_hidden=(16,), max_epochs=3, random_state=0)
    >>> result = evaluate_end_to_end(bunch, detector=WindowClassifier(),
    ...                              gesture_classifier=gc)
    >>> sorted(result.per_fold["fold"])
    [1, 2]
    >>> 0 <= result.summary["gesture_accuracy"] <= 1
    True
    """
    if setup not in SETUPS:
        raise ValueError(f"setup must be one of {list(SETUPS)}; got {setup!r}.")
    if not isinstance(threshold, Real) or not 0 <= threshold <= 1:
        raise ValueError(f"threshold must be in [0, 1]; got {threshold!r}.")
    by = SETUPS[setup]
    routes_by_gesture = by is not None and "gesture" in (
        (by,) if isinstance(by, str) else tuple(by)
    )
    detector = CNNClassifier() if detector is None else detector
    if gesture_classifier is None:
        gesture_classifier = GestureClassifier()
    cv = LeaveOneSupertrialOut() if cv is None else cv
    windows = stream_windows(
        data,
        preprocessing=preprocessing,
        gestures=gestures,
        other=other,
        frame_rate=frame_rate,
    )
    attrs = dict(windows.attrs)
    preprocessing = _check_preprocessing(preprocessing)[0]
    first_trial = data.trials[windows["trial"].iloc[0]]
    period = attrs["stride"] * attrs["factor"] / float(frame_rate)
    labelled = (windows["gesture"] != other).to_numpy()
    error = windows["error"].fillna(0).to_numpy(dtype=int)
    true_gesture = windows["gesture"].to_numpy(dtype=object)

    n = len(windows)
    fold_of = np.zeros(n, dtype=int)
    predicted = np.full(n, None, dtype=object)
    proba_oracle = np.full(n, np.nan)
    proba_predicted = np.full(n, np.nan)
    models, fold_rows = [], []
    # Name what each fold holds out (the supertrial of LOSO, the surgeon of
    # LOUO) when the splitter reads a column.
    group_col = getattr(cv, "_column", None)
    splits = list(cv.split(windows.drop(columns=KINEMATICS), error))
    for i, (train, test) in enumerate(splits, start=1):
        t0 = time.perf_counter()
        fold = i
        fold_of[test] = fold
        scaler = ChannelStandardScaler().fit(windows.iloc[train])
        X_train = scaler.transform(windows.iloc[train])
        X_test = scaler.transform(windows.iloc[test])
        train_labelled = X_train[labelled[train]]
        frozen = None
        if routes_by_gesture:
            gc = clone(gesture_classifier).fit(X_train, true_gesture[train])
            frozen = FrozenEstimator(gc)
            predicted[test] = np.asarray(gc.predict(X_test), dtype=object)
        router = GestureRouter(clone(detector), by=by, gesture_classifier=frozen)
        with warnings.catch_warnings():
            # Single-class keys (e.g. a gesture never erroneous in a fold)
            # are expected here; they predict their class.
            warnings.filterwarnings("ignore", message=".*hold one class only")
            router.fit(train_labelled, error[train][labelled[train]])
        proba_oracle[test] = _routed_proba(router, X_test, true_gesture[test])
        if routes_by_gesture:
            proba_predicted[test] = _routed_proba(router, X_test, predicted[test])
        else:
            proba_predicted[test] = proba_oracle[test]
        if return_models:
            prep = clone(preprocessing).fit([first_trial])
            models.append(
                Pipeline([*prep.steps, ("scale", scaler), ("detect", router)])
            )
        held_out = ""
        if group_col is not None and group_col in windows.columns:
            held_out = ", ".join(
                str(v) for v in sorted(windows[group_col].iloc[test].unique())
            )
        fold_rows.append((fold, held_out, test))
        if verbose:
            print(
                f"end-to-end {setup}: fold {i}/{len(splits)} (held out: "
                f"{group_col} {held_out}) done in {time.perf_counter() - t0:.1f} s",
                file=sys.stderr,
            )

    alarm_oracle = np.nan_to_num(proba_oracle, nan=-1.0) >= threshold
    alarm_predicted = np.nan_to_num(proba_predicted, nan=-1.0) >= threshold
    table = windows.drop(columns=KINEMATICS).assign(
        fold=fold_of,
        predicted_gesture=predicted if routes_by_gesture else None,
        proba_oracle=proba_oracle,
        proba_predicted=proba_predicted,
        alarm_oracle=alarm_oracle,
        alarm_predicted=alarm_predicted,
    )

    # Instances of the evaluated trials, with their delays.
    frame = data.frame
    if gestures is not None:
        kept = [gestures] if isinstance(gestures, str) else list(gestures)
        frame = frame[frame["gesture"].isin(kept)]
    fold_by_trial = table.drop_duplicates("trial").set_index("trial")["fold"]
    columns = [
        c
        for c in (*_TRIAL_COLUMNS, "gesture", "start", "end", "error")
        if c in frame.columns
    ]
    instances = frame[columns].copy()
    # A trial too short for one window has no fold; its instances stay, with
    # no window, so that nothing drops out of the timeliness figures.
    instances["fold"] = instances["trial"].map(fold_by_trial).to_numpy(dtype=float)
    delay_o, earliest = _detection_delays(table, instances, alarm_oracle, frame_rate)
    delay_p, _ = _detection_delays(table, instances, alarm_predicted, frame_rate)
    overlap_counts = _overlap_counts(table, instances)
    instances = instances.assign(
        n_windows=overlap_counts,
        delay_oracle=delay_o,
        delay_predicted=delay_p,
        earliest_delay=earliest,
    )

    summary = _summarise(
        table, instances, labelled, error, routes_by_gesture, period, frame_rate
    )
    per_fold = pd.DataFrame(
        [
            {
                "fold": fold,
                "held_out": held_out,
                "windows": len(test),
                **_scores(
                    table.iloc[test],
                    labelled[test],
                    error[test],
                    routes_by_gesture,
                ),
            }
            for fold, held_out, test in fold_rows
        ]
    )
    summary["f1_oracle_fold_mean"] = float(per_fold["f1_oracle"].mean())
    summary["f1_oracle_fold_std"] = float(per_fold["f1_oracle"].std(ddof=0))
    summary["f1_predicted_fold_mean"] = float(per_fold["f1_predicted"].mean())
    summary["f1_predicted_fold_std"] = float(per_fold["f1_predicted"].std(ddof=0))
    per_gesture = _per_gesture(table, error, routes_by_gesture, other)
    result = Bunch(
        summary=summary,
        per_gesture=per_gesture,
        per_fold=per_fold,
        windows=table,
        instances=instances.reset_index(drop=True),
        params={
            "setup": setup,
            **attrs,
            "threshold": float(threshold),
            "window_period": period,
            "detector": type(detector).__name__,
            "gesture_classifier": type(gesture_classifier).__name__
            if routes_by_gesture
            else None,
        },
    )
    if return_models:
        result.models = models
    return result


def _overlap_counts(table, instances):
    counts = np.zeros(len(instances), dtype=int)
    for i, _, _, overlap in _overlapping_windows(table, instances):
        counts[i] = int(overlap.sum())
    return counts


def _scores(table, labelled, error, routes_by_gesture):
    """Gesture accuracy, F1 oracle / predicted and misrouting of some windows."""
    lab = table[labelled]
    y = error[labelled]
    out = {
        "f1_oracle": _f1(y, lab["alarm_oracle"].to_numpy()),
        "f1_predicted": _f1(y, lab["alarm_predicted"].to_numpy()),
    }
    if routes_by_gesture:
        right = (table["predicted_gesture"] == table["gesture"]).to_numpy()
        out["gesture_accuracy"] = (
            float(right[labelled].mean()) if labelled.any() else np.nan
        )
        out["gesture_accuracy_all"] = float(right.mean()) if len(right) else np.nan
        out["misrouting"] = 1.0 - out["gesture_accuracy"]
    else:
        out["gesture_accuracy"] = out["gesture_accuracy_all"] = np.nan
        out["misrouting"] = 0.0
    return out


def _summarise(
    table, instances, labelled, error, routes_by_gesture, period, frame_rate
):
    s = {
        "windows": int(len(table)),
        "labelled_windows": int(labelled.sum()),
        "other_windows": int((~labelled).sum()),
        "erroneous_windows": int(error[labelled].sum()),
        "normal_windows": int((error[labelled] == 0).sum()),
    }
    s.update(_scores(table, labelled, error, routes_by_gesture))
    # The baseline any detector must beat: every labelled window alarms.
    share = error[labelled].mean() if labelled.any() else np.nan
    s["f1_all_erroneous"] = float(2 * share / (1 + share))
    if routes_by_gesture:
        right = (table["predicted_gesture"] == table["gesture"]).to_numpy()
        wrong = labelled & ~right
        ok = labelled & right
        s["misrouted_windows"] = int(wrong.sum())
        s["misrouted_to_no_detector"] = int(
            (wrong & np.isnan(table["proba_predicted"].to_numpy())).sum()
        )
        alarms = table["alarm_predicted"].to_numpy()
        s["f1_misrouted"] = _f1(error[wrong], alarms[wrong])
        s["f1_correctly_routed"] = _f1(error[ok], alarms[ok])
    s["misrouting_cost_f1"] = s["f1_oracle"] - s["f1_predicted"]

    erroneous = instances[instances["error"] == 1]
    s["erroneous_instances"] = int(len(erroneous))
    s["instances_without_window"] = int((instances["n_windows"] == 0).sum())
    duration = (erroneous["end"] - erroneous["start"]).to_numpy() / frame_rate
    for mode in ("oracle", "predicted"):
        d = erroneous[f"delay_{mode}"].to_numpy()
        seen = ~np.isnan(d)
        s[f"detected_{mode}"] = float(seen.mean()) if len(d) else np.nan
        # The alarm came from a window ending inside the instance.
        s[f"detected_within_{mode}"] = (
            float((seen & (d <= duration)).mean()) if len(d) else np.nan
        )
        q = np.percentile(d[seen], [25, 50, 75]) if seen.any() else [np.nan] * 3
        s[f"delay_{mode}_q25"] = float(q[0])
        s[f"delay_{mode}_median"] = float(q[1])
        s[f"delay_{mode}_q75"] = float(q[2])
    earliest = erroneous["earliest_delay"].to_numpy()
    s["earliest_delay_median"] = (
        float(np.nanmedian(earliest)) if np.isfinite(earliest).any() else np.nan
    )

    normal = labelled & (error == 0)
    minutes = normal.sum() * period / 60.0
    for mode in ("oracle", "predicted"):
        alarms = table[f"alarm_{mode}"].to_numpy()
        s[f"false_alarms_per_minute_{mode}"] = (
            float(alarms[normal].sum() / minutes) if minutes else np.nan
        )
    other_minutes = (~labelled).sum() * period / 60.0
    alarms = table["alarm_predicted"].to_numpy()
    s["other_alarms_per_minute"] = (
        float(alarms[~labelled].sum() / other_minutes) if other_minutes else np.nan
    )
    s["other_alarm_share"] = (
        float(alarms[~labelled].mean()) if (~labelled).any() else np.nan
    )
    return s


def _per_gesture(table, error, routes_by_gesture, other):
    rows = []
    gestures = sorted(set(table["gesture"]) - {other}, key=_gesture_order) + [other]
    for g in gestures:
        mask = (table["gesture"] == g).to_numpy()
        if not mask.any():
            continue
        sub = table[mask]
        row = {"gesture": g, "windows": int(mask.sum())}
        if g != other:
            row["erroneous"] = int(error[mask].sum())
            row["f1_oracle"] = _f1(error[mask], sub["alarm_oracle"].to_numpy())
            row["f1_predicted"] = _f1(error[mask], sub["alarm_predicted"].to_numpy())
        else:
            row["erroneous"] = np.nan
            row["f1_oracle"] = row["f1_predicted"] = np.nan
        if routes_by_gesture:
            acc = float((sub["predicted_gesture"] == g).mean())
            row["gesture_accuracy"] = acc
            row["misrouting"] = 1.0 - acc
        row["alarm_share"] = float(sub["alarm_predicted"].mean())
        rows.append(row)
    return pd.DataFrame(rows).set_index("gesture")


def _gesture_order(g):
    digits = "".join(ch for ch in str(g) if ch.isdigit())
    return (str(g).rstrip("0123456789"), int(digits) if digits else -1, str(g))


def _fmt(value, spec=".3f"):
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "-"
    return format(value, spec)


def format_end_to_end(result):
    """The result of :func:`evaluate_end_to_end` as a plain-text report.

    Parameters
    ----------
    result : Bunch
        What :func:`evaluate_end_to_end` returned.

    Returns
    -------
    text : str
        Headline figures, per-gesture table and per-fold table.

    Examples
    --------
    >>> from sksiam.classification import GestureClassifier, WindowClassifier
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> from sksiam.experiments import evaluate_end_to_end, format_end_to_end
    >>> bunch = make_surgical_kinematics(n_surgeons=2, n_trials=2,
    ...                                  tasks="Suturing", random_state=0)
    >>> gc = GestureClassifier(network_params={"conv_channels": (8,)},
    ...                        head_hidden=(16,), max_epochs=3, random_state=0)
    >>> result = evaluate_end_to_end(bunch, detector=WindowClassifier(),
    ...                              gesture_classifier=gc)
    >>> print(format_end_to_end(result))  # doctest: +ELLIPSIS
    End-to-end evaluation, setup GST*: WindowClassifier detectors, ...
    """
    s, p = result.summary, result.params
    routed = p["gesture_classifier"] is not None
    lines = [
        f"End-to-end evaluation, setup {p['setup']}: {p['detector']} detectors, "
        + (f"{p['gesture_classifier']} gestures" if routed else "no gesture routing")
        + f"; windows of {p['window']} samples every {p['stride']} "
        f"(x{p['factor']} downsampling, one every {p['window_period']:.2f} s), "
        f"alarm at p >= {p['threshold']:g}.",
        f"Windows: {s['windows']} ({s['labelled_windows']} in labelled instances, "
        f"{s['erroneous_windows']} erroneous; {s['other_windows']} other), "
        f"{len(result.per_fold)} folds.",
        "",
    ]
    if routed:
        lines += [
            f"Gesture accuracy: {_fmt(s['gesture_accuracy'])} over labelled windows, "
            f"{_fmt(s['gesture_accuracy_all'])} over all windows.",
            f"Misrouting: {_fmt(s['misrouting'])} of labelled windows go to another "
            f"gesture's detector ({s['misrouted_to_no_detector']} of "
            f"{s['misrouted_windows']} to none).",
        ]
    lines += [
        f"Error-detection F1 (pooled windows): oracle gestures "
        f"{_fmt(s['f1_oracle'])}, predicted gestures {_fmt(s['f1_predicted'])} "
        f"(cost of misrouting {_fmt(s['misrouting_cost_f1'], '+.3f')}; alarming "
        f"on every window scores {_fmt(s['f1_all_erroneous'])}).",
        f"Error-detection F1 (mean over folds): oracle "
        f"{_fmt(s['f1_oracle_fold_mean'])} +- {_fmt(s['f1_oracle_fold_std'])}, "
        f"predicted {_fmt(s['f1_predicted_fold_mean'])} +- "
        f"{_fmt(s['f1_predicted_fold_std'])}.",
    ]
    if routed:
        lines.append(
            f"F1 of misrouted windows {_fmt(s['f1_misrouted'])}, of correctly "
            f"routed windows {_fmt(s['f1_correctly_routed'])}."
        )
    lines += [
        "",
        f"Timeliness over {s['erroneous_instances']} erroneous instances "
        "(delay from the instance's first frame to the first alarm):",
    ]
    for mode in ("oracle", "predicted"):
        lines.append(
            f"  {mode:9s} detected {_fmt(s[f'detected_{mode}'], '.1%')} "
            f"(within the instance {_fmt(s[f'detected_within_{mode}'], '.1%')}); "
            f"delay median {_fmt(s[f'delay_{mode}_median'], '.2f')} s, quartiles "
            f"{_fmt(s[f'delay_{mode}_q25'], '.2f')}-"
            f"{_fmt(s[f'delay_{mode}_q75'], '.2f')} s; false alarms "
            f"{_fmt(s[f'false_alarms_per_minute_{mode}'], '.2f')} per minute of "
            "normal motion."
        )
    lines += [
        f"  smallest possible delay (first window overlapping the instance): "
        f"median {_fmt(s['earliest_delay_median'], '.2f')} s.",
        f"Other motion: {_fmt(s['other_alarm_share'], '.1%')} of its windows alarm "
        f"({_fmt(s['other_alarms_per_minute'], '.2f')} per minute), not scored.",
        "",
        "Per gesture:",
        result.per_gesture.to_string(float_format=lambda v: f"{v:.3f}"),
        "",
        "Per fold:",
        result.per_fold.to_string(index=False, float_format=lambda v: f"{v:.3f}"),
    ]
    return "\n".join(lines)


# ------------------------------------------------------------ command line

_DETECTOR_NAMES = ("cnn", "lstm", "siamese-cnn", "siamese-lstm", "logreg")
_GESTURE_NETWORKS = ("cnn", "lstm")


def _split_list(text):
    return None if text is None else [t.strip() for t in text.split(",") if t.strip()]


def _make_detector(name, *, epochs, device, random_state, quick):
    """A detector by name; ``quick`` shrinks the networks for a fast run."""
    from sklearn.linear_model import LogisticRegression

    from ..classification import (
        LSTMClassifier,
        SiameseVotingClassifier,
        WindowClassifier,
    )

    if name not in _DETECTOR_NAMES:
        raise ValueError(
            f"--detector must be one of {list(_DETECTOR_NAMES)}; got {name!r}."
        )
    if name == "logreg":
        return WindowClassifier(LogisticRegression(max_iter=1000), features="summary")
    common = {"device": device, "random_state": random_state}
    if epochs is not None:
        common["max_epochs"] = epochs
    if name == "cnn":
        small = {"conv_channels": (16, 32), "head_hidden": (32,)} if quick else {}
        return CNNClassifier(**small, **common)
    if name == "lstm":
        small = {"hidden_sizes": (32,), "head_hidden": (32,)} if quick else {}
        return LSTMClassifier(**small, **common)
    encoder = name.split("-")[1]
    small = {}
    if quick:
        small = {
            "encoder_params": {"conv_channels": (16, 32)}
            if encoder == "cnn"
            else {"hidden_sizes": (32,)},
            "head_hidden": (32,),
            "n_pairs": 500,
        }
    return SiameseVotingClassifier(encoder, **small, **common)


def _make_gesture_classifier(network, *, epochs, device, random_state, quick):
    if network not in _GESTURE_NETWORKS:
        raise ValueError(
            f"--gesture-network must be one of {list(_GESTURE_NETWORKS)}; got "
            f"{network!r}."
        )
    params = {"device": device, "random_state": random_state}
    if epochs is not None:
        params["max_epochs"] = epochs
    if quick:
        params["network_params"] = (
            {"conv_channels": (16, 32)} if network == "cnn" else {"hidden_sizes": (32,)}
        )
        params["head_hidden"] = (32,)
    return GestureClassifier(network, **params)


def run_end_to_end_command(args):
    """``sksiam end-to-end``: evaluate, print the report, write the tables.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments of the subcommand.

    Returns
    -------
    code : int
        0 on success.
    """
    from pathlib import Path

    from ..datasets import (
        MissingKinematicsWarning,
        load_jigsaws,
        make_surgical_kinematics,
    )
    from ..model_selection import LeaveOneUserOut

    if args.setup not in SETUPS:
        raise ValueError(f"--setup must be one of {list(SETUPS)}; got {args.setup!r}.")
    cvs = {"loso": LeaveOneSupertrialOut, "louo": LeaveOneUserOut}
    if args.cv not in cvs:
        raise ValueError(f"--cv must be one of {list(cvs)}; got {args.cv!r}.")
    for name in ("epochs", "gesture_epochs"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1; got {value}.")
    options = dict(device=args.device, random_state=args.random_state, quick=args.quick)
    detector = _make_detector(args.detector, epochs=args.epochs, **options)
    gesture_classifier = _make_gesture_classifier(
        args.gesture_network, epochs=args.gesture_epochs, **options
    )
    tasks = _split_list(args.tasks)
    if args.synthetic:
        data = make_surgical_kinematics(tasks=tasks, random_state=args.random_state)
    else:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MissingKinematicsWarning)
            data = load_jigsaws(args.data_home, tasks=tasks)
        for w in caught:
            print(f"sksiam end-to-end: note: {w.message}", file=sys.stderr)
    result = evaluate_end_to_end(
        data,
        detector=detector,
        gesture_classifier=gesture_classifier,
        setup=args.setup,
        cv=cvs[args.cv](),
        threshold=args.threshold,
        gestures=_split_list(args.gestures),
        verbose=1,
    )
    print(format_end_to_end(result))
    if args.output is not None:
        out = Path(args.output)
        out.mkdir(parents=True, exist_ok=True)
        result.windows.to_csv(out / "end_to_end_windows.csv", index=False)
        result.instances.to_csv(out / "end_to_end_instances.csv", index=False)
        result.per_gesture.to_csv(out / "end_to_end_per_gesture.csv")
        result.per_fold.to_csv(out / "end_to_end_per_fold.csv", index=False)
        pd.Series(result.summary).to_csv(out / "end_to_end_summary.csv", header=False)
        print(f"Tables written to {out}.", file=sys.stderr)
    return 0
