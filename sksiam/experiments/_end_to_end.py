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
from ..metrics import predict_proba_windows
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


def _frame_owner(rows, n_frames):
    """Position (in `rows`, sorted by start) of the instance covering each frame.

    -1 for frames outside every instance; where instances overlap, the later
    one owns the frame.
    """
    owner = np.full(n_frames, -1)
    for pos, (s, e) in enumerate(zip(rows["start"], rows["end"], strict=True)):
        owner[max(s - 1, 0) : min(e, n_frames)] = pos
    return owner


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
        owner = _frame_owner(rows, n_frames)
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
        proba, _ = predict_proba_windows(est, X.iloc[rows])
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
    alarm_recall=0.8,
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

    *Monitor mode.* A detector that is a Pipeline of side-feature steps (steps
    with a ``stream()`` method: :class:`~sksiam.transformations.WindowContext`,
    :class:`~sksiam.transformations.InstanceHistory`,
    :class:`~sksiam.compose.CrossFitScores`, ...) and a final classifier reads
    the gesture instance's structure (windows since the instance began,
    running aggregates over it), which one-window rows do not have. It is
    scored as it runs: in each fold, ``preprocessing steps,
    ChannelStandardScaler, its side steps, GestureRouter(its final step)`` is
    fitted on the gesture instances (``data.frame`` rows, label ``error``) of
    the training trials, the gesture classifier on the training trials'
    windows (scaled by that pipeline's scaler), and every test trial is
    replayed in a :class:`~sksiam.runtime.RuntimeMonitor` of the fitted
    pipeline: once with the oracle gesture of every frame (the labelled
    instance covering it, `other` outside them, whose windows get no
    detector: NaN, no alarm), once with the gestures the router's classifier
    predicts. The monitor restarts the side features where the gesture
    changes. Its windows are the stream windows (checked), so every figure
    below is computed the same way in both modes.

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
    threshold : float or "recall", default=0.5
        Alarm threshold on the error probability. ``"recall"`` sets one
        threshold per fold from its training trials only: by leave one
        supertrial out over them, a model fitted on the inner training trials
        (as the fold's model is: instance rows in monitor mode, stream
        windows otherwise, routed by the true gesture) scores the erroneous
        instances of the inner validation trials, each by its largest window
        probability (monitor mode: the batch windows of its instance row;
        otherwise the stream windows labelled with it); the threshold is the
        largest value that at least `alarm_recall` of these instances, pooled
        over the inner folds, reach. Instances without a detector for their
        gesture (not seen in the inner training trials) are left out.
    alarm_recall : float in (0, 1], default=0.8
        Share of the erroneous inner-validation instances that must alarm,
        with ``threshold="recall"``; ignored otherwise.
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
        - ``per_fold``: DataFrame, one row per fold; with
          ``threshold="recall"`` also its ``threshold``, the erroneous
          inner-validation instances it was set on (``inner_erroneous``) and
          the share of them reaching it (``inner_recall``);
        - ``windows``: the windows table (without kinematics) with ``fold``,
          ``predicted_gesture``, ``proba_oracle``, ``proba_predicted``,
          ``alarm_oracle`` and ``alarm_predicted``;
        - ``instances``: the labelled instances of the evaluated trials with
          ``fold``, ``n_windows`` (windows overlapping them),
          ``delay_oracle``, ``delay_predicted`` (seconds, NaN when no
          overlapping window alarms) and ``earliest_delay``;
        - ``params``: setup, window, stride, factor, frame_rate, threshold
          (a number or ``"recall"``), alarm_recall, window_period, detector,
          mode (``"monitor"`` or ``"windows"``);
        - ``inner_folds`` and ``inner_instances`` (``threshold="recall"``
          only): one row per inner fold (its training and validation trials)
          and per scored erroneous inner-validation instance (``max_proba``,
          ``reaches_threshold``);
        - ``models``: list of fitted pipelines, with ``return_models=True``
          (in monitor mode, the pipeline the monitor replayed).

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
    windows instead. Monitor-mode detectors are the exception: they learn
    from instance rows, whose windows carry the instance structure their
    side features need; at test time the oracle replay routes a window by
    the gesture of its last frame (what a caller knows when it completes),
    which can differ from its majority label near a boundary.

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
    recall_mode = isinstance(threshold, str) and threshold == "recall"
    if not recall_mode and (
        isinstance(threshold, str)
        or not isinstance(threshold, Real)
        or not 0 <= threshold <= 1
    ):
        raise ValueError(f"threshold must be in [0, 1] or 'recall'; got {threshold!r}.")
    if isinstance(alarm_recall, bool) or not isinstance(alarm_recall, Real):
        raise ValueError(f"alarm_recall must be in (0, 1]; got {alarm_recall!r}.")
    if not 0 < alarm_recall <= 1:
        raise ValueError(f"alarm_recall must be in (0, 1]; got {alarm_recall!r}.")
    by = SETUPS[setup]
    routes_by_gesture = by is not None and "gesture" in (
        (by,) if isinstance(by, str) else tuple(by)
    )
    detector = CNNClassifier() if detector is None else detector
    side_steps = _side_steps(detector)
    monitor_mode = side_steps is not None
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
    frame = data.frame
    if gestures is not None:
        kept = [gestures] if isinstance(gestures, str) else list(gestures)
        frame = frame[frame["gesture"].isin(kept)]
    if monitor_mode and KINEMATICS not in frame.columns:
        raise ValueError(
            f"detector {_detector_name(detector)} has side-feature steps, which are "
            "trained on the gesture instances: data.frame needs their "
            f"{KINEMATICS!r} column."
        )
    window_trials = windows["trial"].to_numpy(dtype=object)

    n = len(windows)
    fold_of = np.zeros(n, dtype=int)
    predicted = np.full(n, None, dtype=object)
    proba_oracle = np.full(n, np.nan)
    proba_predicted = np.full(n, np.nan)
    fold_threshold = {}
    inner_folds, inner_instances = [], []
    models, fold_rows = [], []
    # Name what each fold holds out (the supertrial of LOSO, the surgeon of
    # LOUO) when the splitter reads a column.
    group_col = getattr(cv, "_column", None)
    splits = list(cv.split(windows.drop(columns=KINEMATICS), error))
    for i, (train, test) in enumerate(splits, start=1):
        t0 = time.perf_counter()
        fold = i
        fold_of[test] = fold
        gc_fit = gesture_classifier if routes_by_gesture else None
        if monitor_mode:
            train_trials = set(window_trials[train])
            model = _fit_monitor_model(
                preprocessing,
                detector,
                by,
                frame[frame["trial"].isin(train_trials)],
                gesture_classifier=gc_fit,
                gesture_windows=windows.iloc[train],
                gesture_labels=true_gesture[train],
            )
            replayed = _replay_trials(
                model,
                data,
                windows.iloc[test],
                frame,
                other=other,
                routes_by_gesture=routes_by_gesture,
                frame_rate=frame_rate,
            )
            proba_oracle[test], proba_predicted[test], gestures_seen = replayed
            if routes_by_gesture:
                predicted[test] = gestures_seen
        else:
            scaler, gc, router = _fit_window_router(
                windows, train, labelled, error, detector, by, gc_fit, true_gesture
            )
            X_test = scaler.transform(windows.iloc[test])
            if routes_by_gesture:
                predicted[test] = np.asarray(gc.predict(X_test), dtype=object)
            proba_oracle[test] = _routed_proba(router, X_test, true_gesture[test])
            if routes_by_gesture:
                proba_predicted[test] = _routed_proba(router, X_test, predicted[test])
            else:
                proba_predicted[test] = proba_oracle[test]
            if return_models:
                prep = clone(preprocessing).fit([first_trial])
                model = Pipeline([*prep.steps, ("scale", scaler), ("detect", router)])
        if return_models:
            models.append(model)
        if recall_mode:
            if monitor_mode:
                score = _instance_maxima_monitor(preprocessing, detector, by, frame)
            else:
                score = _instance_maxima_windows(
                    windows, labelled, error, detector, by, true_gesture
                )
            fold_threshold[fold], folds_i, maxima_i = _recall_threshold(
                windows.iloc[train], score, alarm_recall, fold
            )
            inner_folds.append(folds_i)
            inner_instances.append(maxima_i)
        held_out = ""
        if group_col is not None and group_col in windows.columns:
            held_out = ", ".join(
                str(v) for v in sorted(windows[group_col].iloc[test].unique())
            )
        fold_rows.append((fold, held_out, test))
        if verbose:
            chosen = f"; threshold {fold_threshold[fold]:.4f}" if recall_mode else ""
            print(
                f"end-to-end {setup}: fold {i}/{len(splits)} (held out: "
                f"{group_col} {held_out}) done in {time.perf_counter() - t0:.1f} s"
                + chosen,
                file=sys.stderr,
            )

    if recall_mode:
        # Each window alarms at its own fold's threshold (inf: in no fold).
        cut = np.array([fold_threshold.get(f, np.inf) for f in fold_of])
    else:
        cut = threshold
    alarm_oracle = np.nan_to_num(proba_oracle, nan=-1.0) >= cut
    alarm_predicted = np.nan_to_num(proba_predicted, nan=-1.0) >= cut
    table = windows.drop(columns=KINEMATICS).assign(
        fold=fold_of,
        predicted_gesture=predicted if routes_by_gesture else None,
        proba_oracle=proba_oracle,
        proba_predicted=proba_predicted,
        alarm_oracle=alarm_oracle,
        alarm_predicted=alarm_predicted,
    )

    # Instances of the evaluated trials, with their delays.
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
    if recall_mode:
        inner = pd.concat(inner_instances, ignore_index=True)
        inner["reaches_threshold"] = inner["max_proba"].to_numpy() >= inner["fold"].map(
            fold_threshold
        ).to_numpy(dtype=float)
        by_fold = inner.groupby("fold")["reaches_threshold"]
        per_fold["threshold"] = per_fold["fold"].map(fold_threshold)
        per_fold["inner_erroneous"] = (
            per_fold["fold"].map(by_fold.size()).fillna(0).astype(int)
        )
        per_fold["inner_recall"] = per_fold["fold"].map(by_fold.mean())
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
            "threshold": "recall" if recall_mode else float(threshold),
            "alarm_recall": float(alarm_recall) if recall_mode else None,
            "window_period": period,
            "detector": _detector_name(detector),
            "mode": "monitor" if monitor_mode else "windows",
            "gesture_classifier": type(gesture_classifier).__name__
            if routes_by_gesture
            else None,
        },
    )
    if recall_mode:
        result.inner_folds = pd.concat(inner_folds, ignore_index=True)
        result.inner_instances = inner
    if return_models:
        result.models = models
    return result


def _detector_name(detector):
    """``CNNClassifier``; a pipeline's steps joined, e.g. ``WindowContext+...``."""
    if isinstance(detector, Pipeline):
        return "+".join(
            type(s).__name__
            for _, s in detector.steps
            if s not in (None, "passthrough")
        )
    return type(detector).__name__


def _side_steps(detector):
    """The steps before a Pipeline detector's last, when one has ``stream()``.

    Such steps (the side-feature steps of :mod:`sksiam.transformations`,
    :class:`~sksiam.compose.CrossFitScores`) read the gesture instance's
    structure, so the detector is evaluated in monitor mode; None otherwise.
    """
    if not isinstance(detector, Pipeline) or len(detector.steps) < 2:
        return None
    steps = detector.steps[:-1]
    if not any(hasattr(step, "stream") for _, step in steps):
        return None
    return steps


def _fit_window_router(
    windows, train, labelled, error, detector, by, gesture_classifier, gestures
):
    """Scaler, gesture classifier and router fitted on some stream windows.

    The windows path: the scaler on all of them, the gesture classifier (when
    given) on all of them with their `gestures`, the router of `detector`
    clones on the labelled ones.
    """
    scaler = ChannelStandardScaler().fit(windows.iloc[train])
    X_train = scaler.transform(windows.iloc[train])
    train_labelled = X_train[labelled[train]]
    gc = frozen = None
    if gesture_classifier is not None:
        gc = clone(gesture_classifier).fit(X_train, gestures[train])
        frozen = FrozenEstimator(gc)
    router = GestureRouter(clone(detector), by=by, gesture_classifier=frozen)
    with warnings.catch_warnings():
        # Single-class keys (e.g. a gesture never erroneous in a fold) are
        # expected here; they predict their class.
        warnings.filterwarnings("ignore", message=".*hold one class only")
        router.fit(train_labelled, error[train][labelled[train]])
    return scaler, gc, router


def _fit_monitor_model(
    preprocessing,
    detector,
    by,
    rows,
    *,
    gesture_classifier=None,
    gesture_windows=None,
    gesture_labels=None,
):
    """The runtime pipeline of a side-feature detector, fitted on instance rows.

    ``preprocessing steps, ChannelStandardScaler, the detector's side steps,
    GestureRouter(its final step)``, fitted on the gesture instances `rows`
    (label ``error``). The gesture classifier, when given, learns from the
    stream windows `gesture_windows` (their `gesture_labels`, `other`
    included) scaled by the pipeline's scaler, and is frozen in the router.
    """
    head = Pipeline([*clone(preprocessing).steps, ("scale", ChannelStandardScaler())])
    X = head.fit_transform(rows)
    frozen = None
    if gesture_classifier is not None:
        gc = clone(gesture_classifier).fit(
            head[-1].transform(gesture_windows), gesture_labels
        )
        frozen = FrozenEstimator(gc)
    router = GestureRouter(
        clone(detector.steps[-1][1]), by=by, gesture_classifier=frozen
    )
    tail = Pipeline(
        [
            *((name, clone(step)) for name, step in detector.steps[:-1]),
            ("detect", router),
        ]
    )
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*hold one class only")
        tail.fit(X, rows["error"].to_numpy(dtype=int))
    # Fitted steps make a fitted pipeline; refitting would redo the head.
    return Pipeline([*head.steps, *tail.steps])


def _stream_context(windows):
    """The trial columns other than ``trial`` of a trial's windows, as a dict."""
    first = windows.iloc[0]
    return {c: _plain(first[c]) for c in _TRIAL_COLUMNS[1:] if c in windows.columns}


def _plain(value):
    return value.item() if isinstance(value, np.generic) else value


def _replay_trials(
    model, data, windows, frame, *, other, routes_by_gesture, frame_rate
):
    """Replay the trials of `windows` in a RuntimeMonitor of `model`.

    Returns the oracle and predicted probabilities and the predicted
    gestures, in the order of `windows` (trial after trial, as
    :func:`stream_windows` makes them). The oracle replay gives every frame
    the gesture of the labelled instance covering it, `other` outside them.
    """
    from ..compose import UnknownKeyWarning
    from ..runtime import RuntimeMonitor

    # Built with a context: a router by task checks it has one.
    monitor = RuntimeMonitor(
        model, context=_stream_context(windows), frame_rate=frame_rate
    )
    n = len(windows)
    oracle, predicted = np.full(n, np.nan), np.full(n, np.nan)
    gestures = np.full(n, None, dtype=object)
    by_trial = dict(tuple(frame.groupby("trial", sort=False)))
    trials = windows["trial"].to_numpy(dtype=object)
    for trial in dict.fromkeys(trials.tolist()):
        at = np.flatnonzero(trials == trial)
        frames = np.asarray(data.trials[trial], dtype=float)
        rows = by_trial.get(trial, frame.iloc[:0]).sort_values("start")
        owner = _frame_owner(rows, len(frames))
        names = np.append(rows["gesture"].to_numpy(dtype=object), other)
        frame_gestures = names[owner].tolist()  # owner -1 picks `other`
        context = _stream_context(windows.iloc[at])
        expected = windows["end_frame"].to_numpy()[at].tolist()
        runs = [("oracle", frame_gestures)]
        if routes_by_gesture:
            runs.append(("predicted", None))
        for mode, given in runs:
            with warnings.catch_warnings():
                # Oracle `other` frames have no detector: NaN, no alarm.
                warnings.simplefilter("ignore", UnknownKeyWarning)
                events = list(
                    monitor.replay(
                        frames, gestures=given, context=context, batch=len(frames)
                    )
                )
            ends = [e.end_frame for e in events]
            if ends != expected:
                raise RuntimeError(
                    f"evaluate_end_to_end: the monitor's windows of trial {trial!r} "
                    f"(ending at frames {ends[:3]}..., {len(ends)} in all) are not "
                    f"the stream windows ({expected[:3]}..., {len(expected)})."
                )
            proba = np.array([e.probability for e in events], dtype=float)
            if mode == "oracle":
                oracle[at] = proba
            else:
                predicted[at] = proba
                gestures[at] = [e.gesture for e in events]
    if not routes_by_gesture:
        predicted = oracle.copy()
    return oracle, predicted, gestures


def _positive_proba(model, proba, pos_label=1):
    classes = list(model.classes_)
    if pos_label not in classes:
        return np.zeros(len(proba))
    return proba[:, classes.index(pos_label)]


def _known(router, X):
    """Mask of the rows of `X` whose routing key has a detector."""
    return np.fromiter(
        (k in router.estimators_ for k in router._keys(X)), dtype=bool, count=len(X)
    )


def _instance_maxima_monitor(preprocessing, detector, by, frame):
    """Inner scorer of monitor mode: batch windows of the instance rows."""

    def score(train_trials, val_trials):
        model = _fit_monitor_model(
            preprocessing, detector, by, frame[frame["trial"].isin(train_trials)]
        )
        val = frame[frame["trial"].isin(val_trials) & (frame["error"] == 1)]
        known = _known(model[-1], val) if len(val) else np.zeros(0, dtype=bool)
        scored = val[known]
        maxima = np.full(len(scored), -np.inf)
        if len(scored):
            proba, rows = predict_proba_windows(model, scored)
            np.maximum.at(maxima, rows, _positive_proba(model, proba))
        out = scored[["trial", "gesture"]].assign(
            instance=scored.index.to_numpy(), max_proba=maxima
        )
        return out, int((~known).sum())

    return score


def _instance_maxima_windows(windows, labelled, error, detector, by, gestures):
    """Inner scorer of the windows path: stream windows of the instances."""
    trials = windows["trial"].to_numpy(dtype=object)

    def score(train_trials, val_trials):
        train = np.flatnonzero(np.isin(trials, list(train_trials)))
        scaler, _, router = _fit_window_router(
            windows, train, labelled, error, detector, by, None, None
        )
        val = np.flatnonzero(
            np.isin(trials, list(val_trials)) & labelled & (error == 1)
        )
        X_val = scaler.transform(windows.iloc[val])
        p = _routed_proba(router, X_val, gestures[val])
        table = windows.iloc[val][["trial", "gesture", "instance"]].assign(proba=p)
        maxima = table.groupby("instance", sort=True).agg(
            trial=("trial", "first"),
            gesture=("gesture", "first"),
            max_proba=("proba", "max"),
        )
        # An instance whose windows all lack a detector cannot be alarmed.
        unscored = int(maxima["max_proba"].isna().sum())
        maxima = maxima.dropna(subset=["max_proba"]).reset_index()
        return maxima[["trial", "gesture", "instance", "max_proba"]], unscored

    return score


def _recall_threshold(train_windows, score, alarm_recall, fold):
    """A fold's alarm threshold, by leave-one-supertrial-out over its trials.

    `score(train_trials, val_trials)` fits on the first and returns each
    erroneous instance of the second with its largest window probability.
    The threshold is the largest value that at least `alarm_recall` of the
    pooled erroneous instances reach.
    """
    trial_table = train_windows.drop_duplicates("trial")[["trial", "supertrial"]]
    supertrials = sorted(set(trial_table["supertrial"]))
    if len(supertrials) < 2:
        raise ValueError(
            "threshold='recall' sets each fold's threshold by leave-one-supertrial-"
            "out over the fold's training trials, which needs two supertrials or "
            f"more; fold {fold} trains on supertrial(s) {supertrials} only."
        )
    folds, parts = [], []
    trials = trial_table["trial"].to_numpy(dtype=object)
    inner = LeaveOneSupertrialOut().split(trial_table.reset_index(drop=True))
    for j, (tr, va) in enumerate(inner, start=1):
        train_trials, val_trials = sorted(trials[tr]), sorted(trials[va])
        maxima, unscored = score(train_trials, val_trials)
        parts.append(maxima.assign(fold=fold, inner_fold=j))
        folds.append(
            {
                "fold": fold,
                "inner_fold": j,
                "held_out": ", ".join(
                    str(v)
                    for v in sorted(set(trial_table["supertrial"].to_numpy()[va]))
                ),
                "train_trials": tuple(train_trials),
                "validation_trials": tuple(val_trials),
                "erroneous": int(len(maxima)),
                "unscored": unscored,
            }
        )
    pooled = pd.concat(parts, ignore_index=True)
    m = np.sort(pooled["max_proba"].to_numpy(dtype=float))[::-1]
    if len(m) == 0:
        raise ValueError(
            f"threshold='recall': fold {fold}'s inner validation trials hold no "
            "erroneous instance that a detector scores; no threshold to set."
        )
    # The k-th largest maximum: k = ceil(alarm_recall * n) instances reach it.
    k = min(max(int(np.ceil(alarm_recall * len(m) - 1e-9)), 1), len(m))
    columns = ["fold", "inner_fold", "trial", "gesture", "instance", "max_proba"]
    return float(m[k - 1]), pd.DataFrame(folds), pooled[columns]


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


def _threshold_text(result):
    p = result.params
    if p["threshold"] != "recall":
        return f"alarm at p >= {p['threshold']:g}"
    t = result.per_fold["threshold"]
    return (
        f"alarm at the threshold each fold's training trials set for recall "
        f"{p['alarm_recall']:g} of their erroneous instances (median "
        f"{_fmt(float(t.median()), '.3g')}, range {_fmt(float(t.min()), '.3g')}-"
        f"{_fmt(float(t.max()), '.3g')})"
    )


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
    mode = p.get("mode", "windows")
    lines = [
        f"End-to-end evaluation, setup {p['setup']}: {p['detector']} detectors"
        + (
            " (monitor mode: trained on instances, trials replayed)"
            if mode == "monitor"
            else ""
        )
        + ", "
        + (f"{p['gesture_classifier']} gestures" if routed else "no gesture routing")
        + f"; windows of {p['window']} samples every {p['stride']} "
        f"(x{p['factor']} downsampling, one every {p['window_period']:.2f} s), "
        + _threshold_text(result)
        + ".",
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


def _factory_names():
    """Detector names of :func:`make_detector` that `_DETECTOR_NAMES` lacks."""
    from ._constants import BASELINES, DETECTORS, NETWORKS

    return tuple(
        n for n in NETWORKS + BASELINES + DETECTORS if n not in _DETECTOR_NAMES
    )


def _make_detector(name, *, epochs, device, random_state, quick, profile=None):
    """A detector by name; ``quick`` shrinks the networks for a fast run.

    The names of :data:`_DETECTOR_NAMES` are built here; the other names of
    :func:`~sksiam.experiments.make_detector` come from it, with `profile`
    (None: ``"quick"`` when `quick`, else ``"paper"``).
    """
    from sklearn.linear_model import LogisticRegression

    from ..classification import (
        LSTMClassifier,
        SiameseVotingClassifier,
        WindowClassifier,
    )

    if name not in _DETECTOR_NAMES:
        if name not in _factory_names():
            raise ValueError(
                f"--detector must be one of {list(_DETECTOR_NAMES)} or of "
                f"make_detector's {list(_factory_names())}; got {name!r}."
            )
        from ._profiles import make_detector

        if profile is None:
            profile = "quick" if quick else "paper"
        est = make_detector(name, profile, random_state=random_state, device=device)
        if epochs is not None and "max_epochs" in est.get_params():
            est.set_params(max_epochs=epochs)
        return est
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


def _parse_threshold(value):
    """``--threshold``: a probability, or ``"recall"``."""
    if isinstance(value, str) and value.strip().lower() == "recall":
        return "recall"
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"--threshold must be a probability in [0, 1] or 'recall'; got {value!r}."
        ) from None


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
    threshold = _parse_threshold(args.threshold)
    options = dict(device=args.device, random_state=args.random_state, quick=args.quick)
    detector = _make_detector(
        args.detector,
        epochs=args.epochs,
        profile=getattr(args, "profile", None),
        **options,
    )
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
        threshold=threshold,
        alarm_recall=getattr(args, "alarm_recall", 0.8),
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
