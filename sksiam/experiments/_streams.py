"""The windows a runtime monitor sees in whole trials, labelled.

:func:`stream_windows` cuts every trial into the stride-spaced windows of
:class:`sksiam.runtime.RuntimeMonitor` and labels each with the gesture
instance covering most of it; :mod:`sksiam.experiments._e2e_eval` scores
detectors on them.
"""

import warnings
from numbers import Real

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.pipeline import Pipeline
from sklearn.utils._param_validation import Interval, validate_params

from ..transformations import Downsample, EulerFeatures, SlidingWindows
from ..utils import KINEMATICS

__all__ = ["stream_windows"]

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


@validate_params(
    {
        "data": "no_validation",
        "preprocessing": [Pipeline, None],
        "gestures": ["array-like", str, None],
        "other": [str],
        "frame_rate": [Interval(Real, 0, None, closed="neither")],
    },
    prefer_skip_nested_validation=True,
)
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
