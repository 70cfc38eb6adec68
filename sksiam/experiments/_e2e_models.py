"""The models of one end-to-end fold: fitting them, routing, replaying trials.

Two paths: detectors on one-window rows (a scaler, the gesture classifier
and a :class:`~sksiam.compose.GestureRouter`, fitted on stream windows), and
side-feature detectors in monitor mode (the runtime pipeline fitted on
gesture instances, test trials replayed in a
:class:`~sksiam.runtime.RuntimeMonitor`).
"""

import warnings

import numpy as np
from sklearn.base import clone
from sklearn.frozen import FrozenEstimator
from sklearn.pipeline import Pipeline

from ..compose import GestureRouter
from ..metrics import predict_proba_windows
from ..transformations import ChannelStandardScaler
from ._streams import _TRIAL_COLUMNS, _frame_owner


def _estimator_for(router, key):
    """The model that answers `key` in a fitted router, None when none does."""
    try:
        return router.estimator_for(key)
    except KeyError:
        return None


def _positive_proba(model, proba, pos_label=1):
    """The `pos_label` column of `model`'s probabilities (0 for a model
    that never saw it)."""
    classes = list(model.classes_)
    if pos_label not in classes:
        return np.zeros(len(proba))
    return proba[:, classes.index(pos_label)]


def _routed_proba(router, X, gestures, pos_label=1):
    """Error probability of one-window rows routed by the given gestures.

    The routing of :class:`sksiam.runtime.RuntimeMonitor`: a key without a
    detector goes to the router's fallback model when it has one, else gets
    NaN (no alarm), where the batch router would raise.
    """
    keys = router.route_keys(X, gestures=gestures)
    out = np.full(len(X), np.nan)
    for key in dict.fromkeys(keys.tolist()):
        est = _estimator_for(router, key)
        if est is None:
            continue
        rows = np.flatnonzero([k == key for k in keys])
        proba, _ = predict_proba_windows(est, X.iloc[rows])
        out[rows] = _positive_proba(est, proba, pos_label)
    return out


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
    """The side-feature steps a detector runs before its final estimator, or None.

    A Pipeline detector's steps before its last, when one has ``stream()``
    (the side-feature steps of :mod:`sksiam.transformations`,
    :class:`~sksiam.compose.CrossFitScores`); ``[]`` for a detector whose
    members carry such steps (the ``vote`` and ``stack`` ensembles, whose
    members count the windows of the gesture instance). Either reads the
    gesture instance's structure, so the detector is evaluated in monitor
    mode; None otherwise.
    """
    if isinstance(detector, Pipeline) and len(detector.steps) >= 2:
        steps = detector.steps[:-1]
        if any(hasattr(step, "stream") for _, step in steps):
            return steps
    if _nested_side_steps(detector):
        return []
    return None


def _nested_side_steps(detector):
    """The side-feature steps anywhere inside `detector` (members included)."""
    return [
        value
        for value in detector.get_params(deep=True).values()
        if hasattr(value, "stream") and hasattr(value, "transform")
    ]


def _final_step(detector):
    """The estimator the router of monitor mode wraps: a Pipeline's last step."""
    return detector.steps[-1][1] if isinstance(detector, Pipeline) else detector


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
        clone(_final_step(detector)), by=by, gesture_classifier=frozen
    )
    tail = Pipeline(
        [
            *((name, clone(step)) for name, step in _side_steps(detector)),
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


def _replay_trials(model, data, windows, frame, *, other, predicts_gesture, frame_rate):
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
        if predicts_gesture:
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
    if not predicts_gesture:
        predicted = oracle.copy()
    return oracle, predicted, gestures
