"""RuntimeMonitor: a fitted sksiam pipeline run on a stream of kinematics frames."""

import math
import time
import warnings
from dataclasses import asdict, dataclass, fields
from numbers import Real

import numpy as np
import pandas as pd
from sklearn.pipeline import Pipeline
from sklearn.utils.validation import check_is_fitted

from ..classification import BaseWindowClassifier
from ..classification._base import _unfrozen, window_proba_function
from ..compose import GestureRouter, UnknownKeyWarning
from ..compose._streams import (
    WindowChain,
    detector_stream,
    is_side_stream,
    pipeline_steps,
    routing_key,
)
from ..transformations import EulerFeatures, SlidingWindows, WindowContext
from ..utils import KINEMATICS, KINEMATICS_FEATURE_NAMES

__all__ = [
    "MonitorEvent",
    "NonFiniteFrameWarning",
    "RuntimeMonitor",
    "events_to_frame",
]

_NONFINITE = ("hold", "raise")


class NonFiniteFrameWarning(UserWarning):
    """A frame with NaN or infinity was replaced by the last finite frame.

    Examples
    --------
    >>> from sksiam.runtime import NonFiniteFrameWarning
    >>> issubclass(NonFiniteFrameWarning, UserWarning)
    True
    """


@dataclass(frozen=True)
class MonitorEvent:
    """What :class:`RuntimeMonitor` reports when a window completes.

    Frames are counted from 0 since the last :meth:`RuntimeMonitor.reset`.

    Attributes
    ----------
    window : int
        Index of the window in the stream (0, 1, 2, ...).
    start_frame : int
        First frame the window covers.
    end_frame : int
        Last frame the window covers: the one whose arrival completed it.
    time : float
        ``end_frame / frame_rate``: seconds from the first frame to the one
        that completed the window.
    gesture : object
        Gesture the window was routed by: the caller's, the one predicted by
        the router's gesture classifier, or None when the model does not
        route by gesture.
    gesture_source : {"caller", "predicted", "none"}
        Where `gesture` came from.
    probability : float
        Probability that the window is erroneous (of `pos_label`); NaN when
        no detector exists for the window's gesture (or other routing key)
        and the router has no fallback model.
    alarm : bool
        ``probability >= threshold`` (False when `probability` is NaN).
    latency : float
        Seconds from the moment the completing frame was handed to
        :meth:`RuntimeMonitor.update` to the moment this event was made:
        feature extraction of the frames since the previous window, gesture
        classification and error detection.
    held_frames : int
        Frames of the window that held the previous frame because they were
        not finite (``nonfinite="hold"``).

    Examples
    --------
    >>> from sksiam.runtime import MonitorEvent
    >>> e = MonitorEvent(0, 0, 58, 58 / 30, "G1", "caller", 0.9, True, 1e-3, 0)
    >>> e.alarm, round(e.time, 3)
    (True, 1.933)
    """

    window: int
    start_frame: int
    end_frame: int
    time: float
    gesture: object
    gesture_source: str
    probability: float
    alarm: bool
    latency: float
    held_frames: int


def events_to_frame(events):
    """Put monitor events in a DataFrame, one row per event.

    Parameters
    ----------
    events : iterable of MonitorEvent
        What :meth:`RuntimeMonitor.update` or :meth:`RuntimeMonitor.replay`
        returned.

    Returns
    -------
    frame : DataFrame
        One column per :class:`MonitorEvent` field.

    Examples
    --------
    >>> from sksiam.runtime import MonitorEvent, events_to_frame
    >>> e = MonitorEvent(0, 0, 58, 58 / 30, "G1", "caller", 0.9, True, 1e-3, 0)
    >>> events_to_frame([e])[["window", "gesture", "alarm"]]
       window gesture  alarm
    0       0      G1   True
    """
    columns = [f.name for f in fields(MonitorEvent)]
    return pd.DataFrame([asdict(e) for e in events], columns=columns)


# --------------------------------------------------------------- detectors


def _monitor_proba(estimator):
    return window_proba_function(estimator, owner="RuntimeMonitor")


def _monitor_stream(estimator):
    return detector_stream(estimator, owner="RuntimeMonitor")


def _item(value):
    """A numpy scalar as the Python object it holds."""
    return value.item() if isinstance(value, np.generic) else value


def _warn_nested_gesture_classifiers(steps):
    """Warn where a step before the final one predicts gestures itself.

    The monitor starts a new gesture instance where the caller's gesture, or
    the final router's predicted one, changes; a router inside an earlier step
    routes each window by its own prediction, while the instances of the side
    features never restart without caller gestures.
    """
    for name, step in steps:
        inner = [step, *step.get_params(deep=True).values()]
        for est in map(_unfrozen, inner):
            if isinstance(est, GestureRouter) and est.gesture_classifier is not None:
                warnings.warn(
                    f"RuntimeMonitor: step {name!r} holds a GestureRouter with a "
                    "gesture_classifier, but the final step predicts no gesture: "
                    "without the caller's gestures (update(..., gesture=)), the "
                    "monitor starts no new gesture instance where that router's "
                    "predicted gesture changes, so its side features differ from "
                    "the batch pipeline's. Put the router with the gesture "
                    "classifier last, or give the gestures.",
                    UserWarning,
                    stacklevel=3,
                )
                return


class _Detector:
    """Error probability of one window, routed as the final estimator says."""

    def __init__(self, final, pos_label):
        # A frozen router routes (and predicts gestures) as the router does.
        inner = _unfrozen(final)
        self.router = inner if isinstance(inner, GestureRouter) else None
        classes = list(final.classes_)
        if pos_label not in classes:
            raise ValueError(
                f"RuntimeMonitor: pos_label={pos_label!r} is not a class of the "
                f"pipeline's final estimator (classes {classes})."
            )
        self.pos_label = pos_label
        self.gesture_classifier = None
        self.warned = set()  # keys without a detector already warned about
        # The detectors' streams, each reset with the monitor (an ensemble's
        # members count the windows of the gesture instance, for instance).
        self.streams = []
        if self.router is None:
            self.columns = ()
            self.single = self._positive(final)
            return
        check_is_fitted(self.router, "estimators_")
        self.columns = self.router.key_columns
        # Key -> P(pos_label) function, or None (no detector); made here for
        # the keys seen in fit, so that no window waits for it.
        self._by_model = {}
        self.by_key = {key: self._function_for(key) for key in self.router.keys_}
        gc = getattr(self.router, "gesture_classifier_", None)
        if gc is not None:
            inner = _unfrozen(gc)
            if isinstance(inner, BaseWindowClassifier):
                fn = _monitor_proba(inner)
                # Python objects (str, int), as in the router's keys_.
                classes = inner.classes_.tolist()
                self.gesture_classifier = lambda stack, context: classes[
                    int(np.argmax(fn(stack, None)[0]))
                ]
            else:
                self.gesture_classifier = lambda stack, context: _item(
                    gc.predict(
                        pd.DataFrame({**context, KINEMATICS: [stack]}, index=[0])
                    )[0]
                )

    def _function_for(self, key):
        """The P(pos_label) function of the router's model for `key` (see
        :meth:`_positive`), or None where the router has no model for it."""
        try:
            est = self.router.estimator_for(key)
        except KeyError:
            return None
        if id(est) not in self._by_model:
            self._by_model[id(est)] = self._positive(est)
        return self._by_model[id(est)]

    def _positive(self, estimator):
        """``(stack, side, new_instance, context) -> P(pos_label)`` of one window."""
        classes = list(_unfrozen(estimator).classes_)
        if self.pos_label not in classes:
            # A detector trained on normal windows only (single-class key).
            return lambda stack, side, new_instance, context: 0.0
        j = classes.index(self.pos_label)
        stream = _monitor_stream(estimator)
        self.streams.append(stream)

        def positive(stack, side, new_instance, context):
            proba = stream.push(stack, side, new_instance=new_instance, context=context)
            return float(proba[0, j])

        return positive

    def reset(self):
        for stream in self.streams:
            stream.reset()

    @property
    def uses_gesture(self):
        return "gesture" in self.columns

    #: The WindowContext steps that encode the gesture as indicators (names),
    #: set by the monitor from the whole pipeline.
    gesture_indicators = ()

    def check_gesture_source(self):
        """Raise if windows need their gesture and none can be had.

        They do where the router routes by gesture, and where a
        WindowContext encodes the gesture as indicators: without it those
        indicators would all be zero and the instances never restart.
        """
        if self.gesture_classifier is not None:
            return
        if self.uses_gesture:
            raise ValueError(
                f"RuntimeMonitor: the pipeline routes windows by gesture "
                f"(GestureRouter(by={self.router.by!r})) but no gesture was given: "
                "pass gesture= to update(), or fit the router with a "
                "gesture_classifier to predict it."
            )
        if self.gesture_indicators:
            raise ValueError(
                f"RuntimeMonitor: the pipeline encodes each window's gesture as "
                f"indicators ({', '.join(self.gesture_indicators)}) but no gesture "
                "was given: pass gesture= to update(), or fit a GestureRouter with "
                "a gesture_classifier to predict it."
            )

    def check_context(self, context):
        """Raise if a routing column other than gesture has no value.

        The detectors' own streams (e.g. an ensemble member's
        WindowContext) check theirs too; `context` has ``gesture`` set,
        to None before the first window.
        """
        missing = [c for c in self.columns if c not in ("gesture", *context)]
        if missing:
            raise ValueError(
                f"RuntimeMonitor: the pipeline routes windows by {list(self.columns)} "
                f"but the monitor has no value for {missing}: give them as context, "
                f"e.g. RuntimeMonitor(..., context={{{missing[0]!r}: ...}}) or "
                "reset(context=...)."
            )
        if self.router is not None and self.router.unknown_key != "fallback":
            # A fixed routing value no key holds (a misspelt task) would leave
            # every window without a detector.
            for i, col in enumerate(self.columns):
                value = context.get(col)
                if col == "gesture" or value is None:
                    continue
                known = [k[i] if isinstance(k, tuple) else k for k in self.router.keys_]
                if value not in known:
                    raise ValueError(
                        f"RuntimeMonitor: the context gives {col}={value!r}, but "
                        f"the pipeline's GestureRouter has no model for it (its "
                        f"{col} values: {sorted(set(known), key=str)})."
                    )
        for stream in self.streams:
            stream.check_context(context)

    def gesture_of(self, stack, gesture, context):
        """Return (gesture, gesture_source) of one window."""
        if gesture is not None:
            return gesture, "caller"
        # Routed by it, or read by a side-feature step (e.g. a gesture
        # indicator): the router's gesture classifier says it.
        if self.gesture_classifier is not None:
            return self.gesture_classifier(stack, context), "predicted"
        return None, "none"

    def __call__(self, stack, side, values, source, new_instance):
        """Return the error probability of one window.

        `values` is the window's context with its gesture.
        """
        if self.router is None:
            return self.single(stack, side, new_instance, values)
        key = routing_key(self.columns, values)
        if key not in self.by_key:
            self.by_key[key] = self._function_for(key)
        fn = self.by_key[key]
        if fn is None:
            # A predicted gesture without a detector (e.g. "other") is a state
            # the gesture classifier was trained to report, not a surprise.
            if source != "predicted" and key not in self.warned:
                self.warned.add(key)
                warnings.warn(
                    f"RuntimeMonitor: no detector for key {key!r} (known keys: "
                    f"{self.router.keys_}); its windows get probability NaN and "
                    "no alarm.",
                    UnknownKeyWarning,
                    stacklevel=4,
                )
            return math.nan
        return fn(stack, side, new_instance, values)


# ----------------------------------------------------------------- monitor


def context_readers(pipeline):
    """``[(step name, columns, is_context)]`` of the steps that read columns.

    The indicators of each WindowContext (``is_context``) and the ``by`` of
    each GestureRouter in `pipeline`, nested ones (an ensemble member's) too:
    what a caller must give the monitor, the gesture with each update and
    the rest as its context.
    """
    readers = []
    for name, est in [("pipeline", pipeline), *pipeline.get_params(deep=True).items()]:
        if isinstance(est, WindowContext):
            readers.append((name, tuple(est.indicators), True))
        elif isinstance(est, GestureRouter) and est.by is not None:
            by = (est.by,) if isinstance(est.by, str) else tuple(est.by)
            readers.append((name, by, False))
    return readers


def _gesture_indicators(pipeline):
    """The WindowContext steps of `pipeline` (nested ones too) that encode gestures."""
    return tuple(
        name
        for name, columns, is_context in context_readers(pipeline)
        if is_context and "gesture" in columns
    )


def _threshold_of(estimator, pos_label=None):
    """The decision threshold of a fitted threshold classifier, else None.

    The monitor alarms on predicted probabilities, so a threshold tuned on
    another response (``decision_function``) does not apply and is refused;
    so is one set for another positive class than `pos_label` (None: not
    checked).
    """
    from sklearn.model_selection import (
        FixedThresholdClassifier,
        TunedThresholdClassifierCV,
    )

    if not isinstance(estimator, TunedThresholdClassifierCV | FixedThresholdClassifier):
        return None
    response = getattr(estimator, "response_method", "auto")
    if response not in ("auto", "predict_proba"):
        raise ValueError(
            f"RuntimeMonitor: the {type(estimator).__name__} chose its threshold on "
            f"response_method={response!r}; the monitor alarms on probabilities, so "
            "it needs a threshold tuned on predict_proba ('auto' or "
            "'predict_proba'), or a threshold given."
        )
    theirs = getattr(estimator, "pos_label", None)
    if pos_label is not None and theirs is not None and theirs != pos_label:
        raise ValueError(
            f"RuntimeMonitor: the {type(estimator).__name__} set its threshold for "
            f"pos_label={theirs!r}, but the monitor alarms on the probability of "
            f"pos_label={pos_label!r}; give RuntimeMonitor(pos_label={theirs!r}) "
            "or a threshold of its own."
        )
    if isinstance(estimator, TunedThresholdClassifierCV):
        check_is_fitted(estimator, "best_threshold_")
        return float(estimator.best_threshold_)
    t = estimator.threshold
    return 0.5 if isinstance(t, str) else float(t)


def unwrap_threshold(model, pos_label=None):
    """``(pipeline, threshold or None)`` of a model the monitor is given.

    A threshold classifier around the whole pipeline gives its fitted inner
    pipeline and its threshold; a pipeline ending with one gives itself and
    that threshold; any other model gives itself and None. A threshold set
    for another positive class than `pos_label` is refused (None: not
    checked, for a caller who gives a threshold of its own).
    """
    threshold = _threshold_of(model, pos_label)
    if threshold is not None:
        return getattr(model, "estimator_", model), threshold
    if isinstance(model, Pipeline) and model.steps:
        return model, _threshold_of(model.steps[-1][1], pos_label)
    return model, None


class RuntimeMonitor:
    """Run a fitted sksiam pipeline on a stream of kinematics frames.

    Frames arrive one at a time (or in small batches) through
    :meth:`update`. The monitor runs the pipeline's steps on the stream as
    if the whole stream so far were one row: EulerFeatures (its angles
    unwrapped over the stream, not per window), Downsample (frames 0,
    ``factor``, ``2 * factor``, ... of the stream) and SlidingWindows
    (windows starting at sample 0 and every ``stride`` samples after it),
    then the steps after SlidingWindows and the final estimator on each
    window as it completes. Each completed window gives a
    :class:`MonitorEvent` with its error probability and alarm flag. The
    window length, stride and downsampling factor are read from the
    pipeline's steps.

    The events equal the batch pipeline's window predictions on the same
    frames: window ``k`` of the stream is window ``k`` of
    ``pipeline[:-1].transform([frames])``, the row holding the whole
    stream, and its probability is that of the final estimator on it. Where
    the gesture changes (the caller's, or the final router's prediction),
    the side-feature steps start a new gesture instance: the events then
    equal the batch predictions of the runs of windows of one gesture, each
    a row. With predicted gestures each window is routed by its own
    prediction, where a batch row goes by the prediction for the whole row.

    Parameters
    ----------
    pipeline : sklearn.pipeline.Pipeline
        A fitted pipeline, or a fitted threshold classifier around one
        (whose inner pipeline is streamed and whose threshold is used):
        before a :class:`~sksiam.transformations.SlidingWindows` step, steps
        with a streaming form (a ``stream()`` method, as
        :class:`~sksiam.transformations.EulerFeatures`,
        :class:`~sksiam.transformations.Downsample` and
        :class:`~sksiam.transformations.ChannelStandardScaler` have); after
        it, any transformers of window stacks (in their streaming form when
        they have one, else called on each window); last, a window-protocol
        classifier or a :class:`~sksiam.compose.GestureRouter` of them (any
        of the four setups), possibly with a gesture classifier.
    threshold : float or None, default=None
        An event raises an alarm when its error probability is at least
        this. None takes the threshold of a fitted threshold classifier
        around the pipeline (the ``best_threshold_`` of a
        :class:`~sklearn.model_selection.TunedThresholdClassifierCV` such as
        :class:`~sksiam.compose.WindowThresholdClassifierCV`, the
        ``threshold`` of a
        :class:`~sklearn.model_selection.FixedThresholdClassifier`) or ending
        it (a :class:`~sksiam.compose.WindowThresholdClassifierCV`, which
        follows the window protocol), as ``sksiam monitor`` does, and 0.5
        where there is none. A threshold set for another positive class than
        `pos_label` is refused.
    pos_label : int or str, default=1
        The erroneous class of the final estimator.
    context : dict, default=None
        Values of the routing columns other than ``gesture`` that hold for
        the whole stream, e.g. ``{"task": "Suturing"}`` for the GSTS and
        G*TS setups. :meth:`reset` may change them.
    nonfinite : {"hold", "raise"}, default="hold"
        A frame with NaN or infinity in a column the pipeline reads:
        (NaN in a column it does not read passes silently);
        ``"hold"`` replaces the whole frame by the last finite frame (as if
        the tool held still), counts it in the event's ``held_frames`` and
        warns with :class:`NonFiniteFrameWarning`; the first frame after a
        reset has nothing to hold and raises. ``"raise"`` raises a
        ``ValueError``. A raising call consumes none of its frames, so the
        frame count (and the window alignment) stays where it was.
    frame_rate : float, default=30.0
        Frames per second of the stream (30 Hz for JIGSAWS), for the
        events' ``time`` and :attr:`window_period`.

    Attributes
    ----------
    n_frames_seen : int
        Frames consumed since the last reset.
    n_windows : int
        Windows (events) since the last reset.
    window : int
        Window length in samples (after downsampling), from SlidingWindows.
    stride : int
        Samples between window starts, from SlidingWindows.
    factor : int
        Frames per sample: the product of the Downsample factors.
    n_columns : int
        Values per input frame (76 for the JIGSAWS layout).
    threshold : float
        The alarm threshold in use (given, or the threshold classifier's).

    See Also
    --------
    sksiam.compose.GestureRouter : The four setups, and routing by a
        predicted gesture.
    sksiam.classification.GestureClassifier : Predicts the gesture of a
        window.

    Notes
    -----
    Frames are checked when they arrive (their length, that they are
    numbers, their finiteness and, for EulerFeatures, that each rotation
    block is a rotation, with EulerFeatures' own test through its stream's
    ``check``), so that a call that raises consumes none of its frames and
    leaves the monitor as it was; a call with no frame returns no event. The
    work happens when a window completes: the frames received since the
    previous window go through the steps' streaming forms (``stream()``) in
    one push each (the per-frame cost of
    :meth:`update` is a copy and those checks), then the new window through
    the steps after it and the final estimator, called directly on the
    window (no pandas, no scikit-learn input validation on this path). The
    event's latency includes all of it. Should a step or the final estimator
    still fail at that point, the error propagates and every later
    :meth:`update` raises a ``RuntimeError`` until :meth:`reset`.

    A stream shorter than one window gives no event (the batch pipeline pads
    such a row into one window, which needs its end to be known), and with
    ``SlidingWindows(tail="end")`` the batch pipeline's extra last window of
    a row is not emitted either, for the same reason.

    With a :class:`~sksiam.compose.GestureRouter`, the window goes to the
    detector of its key: ``context`` and the gesture, which is the
    ``gesture`` given to :meth:`update` when there is one, else the one the
    router's ``gesture_classifier_`` predicts for the window. A key without
    a detector (for example a predicted ``"other"``) goes to the router's
    fallback model when it has one; otherwise its event has probability NaN
    and no alarm (with an :class:`~sksiam.compose.UnknownKeyWarning`, once
    per key, unless the gesture was predicted: a gesture classifier trained
    on ``"other"`` motion reports it by design). A runtime monitor reports
    and keeps going where the batch router raises.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.pipeline import make_pipeline
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> from sksiam.runtime import RuntimeMonitor
    >>> from sksiam.transformations import (ChannelStandardScaler, Downsample,
    ...                                     EulerFeatures, SlidingWindows)
    >>> bunch = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0)
    >>> pipe = make_pipeline(EulerFeatures(), Downsample(2), SlidingWindows(30, 20),
    ...                      ChannelStandardScaler(), WindowClassifier())
    >>> pipe = pipe.fit(bunch.frame, bunch.frame["error"])
    >>> monitor = RuntimeMonitor(pipe)
    >>> monitor.window, monitor.stride, monitor.factor, monitor.threshold
    (30, 20, 2, 0.5)
    >>> trial = bunch.trials["Suturing_B001"]
    >>> events = [e for frame in trial[:200] for e in monitor.update(frame)]
    >>> [(e.window, e.start_frame, e.end_frame) for e in events]
    [(0, 0, 58), (1, 40, 98), (2, 80, 138), (3, 120, 178)]
    >>> 0 <= events[0].probability <= 1
    True
    """

    def __init__(
        self,
        pipeline,
        *,
        threshold=None,
        pos_label=1,
        context=None,
        nonfinite="hold",
        frame_rate=30.0,
    ):
        if threshold is not None and (
            not isinstance(threshold, Real) or not 0 <= threshold <= 1
        ):
            raise ValueError(
                f"RuntimeMonitor: threshold must be a probability in [0, 1] or "
                f"None; got {threshold!r}."
            )
        if nonfinite not in _NONFINITE:
            raise ValueError(
                f"RuntimeMonitor: nonfinite must be one of {list(_NONFINITE)}; got "
                f"{nonfinite!r}."
            )
        if not isinstance(frame_rate, Real) or not frame_rate > 0:
            raise ValueError(
                f"RuntimeMonitor: frame_rate must be a positive number; got "
                f"{frame_rate!r}."
            )
        # The threshold's class is checked only where the monitor uses it.
        pipeline, tuned = unwrap_threshold(
            pipeline, pos_label if threshold is None else None
        )
        if threshold is None:
            threshold = 0.5 if tuned is None else tuned
        self.pipeline = pipeline
        self.threshold = float(threshold)
        self.pos_label = pos_label
        self.nonfinite = nonfinite
        self.frame_rate = float(frame_rate)
        self._parse(pipeline)
        self.reset(context=context)

    # -- set-up ------------------------------------------------------------
    def _parse(self, pipeline):
        if not isinstance(pipeline, Pipeline):
            raise TypeError(
                "RuntimeMonitor needs a fitted sklearn Pipeline (EulerFeatures, "
                "Downsample, SlidingWindows, ..., a window-protocol classifier); "
                f"got {type(pipeline).__name__}."
            )
        steps = pipeline_steps(pipeline)
        positions = [
            i for i, (_, step) in enumerate(steps) if isinstance(step, SlidingWindows)
        ]
        if len(positions) != 1:
            raise ValueError(
                "RuntimeMonitor: the pipeline must have exactly one SlidingWindows "
                f"step (it sets the window and stride); it has {len(positions)}."
            )
        w = positions[0]
        if w == len(steps) - 1:
            raise ValueError(
                "RuntimeMonitor: the pipeline ends with SlidingWindows; it needs a "
                "final window-protocol classifier."
            )

        def refuse(name, step):
            raise ValueError(
                f"RuntimeMonitor: step {name!r} ({type(step).__name__}) comes "
                "before SlidingWindows but has no streaming form of frames (a "
                "stream() method, as EulerFeatures, Downsample and "
                "ChannelStandardScaler have)."
            )

        for name, step in steps[:w]:
            if not hasattr(step, "stream"):
                refuse(name, step)
        for _, step in steps:
            check_is_fitted(step)
        self._frame_stages = [step.stream() for _, step in steps[:w]]
        for (name, step), stream in zip(steps[:w], self._frame_stages, strict=True):
            if is_side_stream(stream):
                refuse(name, step)
        windows = steps[w][1]
        self.window, self.stride = int(windows.window), int(windows.stride)
        self.factor = math.prod(stage.factor for stage in self._frame_stages)
        self._windows = windows.stream()
        self._chain = WindowChain([step for _, step in steps[w + 1 : -1]])
        first = steps[0][1]
        self.n_columns = int(first.n_channels_in_)
        # Only the columns the first step reads matter (finiteness included).
        if isinstance(first, EulerFeatures):
            self._used = first._used_columns(first._check_manipulators())
        else:
            self._used = np.arange(self.n_columns)
        self._detector = _Detector(steps[-1][1], self.pos_label)
        self._detector.gesture_indicators = _gesture_indicators(pipeline)
        if self._detector.gesture_classifier is None:
            _warn_nested_gesture_classifiers(steps[w + 1 : -1])

    # -- public API ----------------------------------------------------------
    @property
    def window_frames(self):
        """Frames spanned by one window: ``(window - 1) * factor + 1``."""
        return (self.window - 1) * self.factor + 1

    @property
    def period_frames(self):
        """Frames between the completions of two windows: ``stride * factor``."""
        return self.stride * self.factor

    @property
    def window_period(self):
        """Seconds between two windows: ``stride * factor / frame_rate``."""
        return self.period_frames / self.frame_rate

    def reset(self, *, context=None):
        """Start a new stream (trial): frame and window counts back to 0.

        Parameters
        ----------
        context : dict, default=None
            New routing context (see the class parameters); None keeps the
            current one.

        Returns
        -------
        self : RuntimeMonitor
            The monitor, ready for the first frame.
        """
        if context is not None or not hasattr(self, "context"):
            if context is not None and not isinstance(context, dict):
                raise TypeError(
                    f"RuntimeMonitor: context must be a dict such as "
                    f"{{'task': 'Suturing'}}; got {type(context).__name__}."
                )
            given = dict(context or {})
            if "gesture" in given:
                raise ValueError(
                    "RuntimeMonitor: give the gesture to update(), not in context."
                )
            # Side-feature streams that read the context (the task or skill
            # indicators of WindowContext) are checked before the first
            # window; the gesture comes with every window. A refused context
            # leaves the monitor as it was.
            first = {**given, "gesture": None}
            self._detector.check_context(first)
            self._chain.check_context(first, values=True)
            self.context = given
        for stage in [*self._frame_stages, self._windows, self._chain, self._detector]:
            stage.reset()
        self.n_frames_seen = 0
        self.n_windows = 0
        self._pending = []  # frames not yet through the steps before windowing
        self._broken = None
        self._last_good = None
        self._held = []  # frame indices held since the current window's start
        self._last_gesture = None
        self._checked_gestures = set()
        return self

    def _check_gesture(self, gesture):
        """Warn, once a gesture, where the caller's gesture has no indicator.

        As ``WindowContext.transform`` warns in batch: a misspelt gesture
        (``"g3"``) would otherwise stream all-zero gesture indicators.
        Predicted gestures are the gesture classifier's classes, not checked.
        An :class:`~sksiam.compose.UnknownKeyWarning`, as for a routing key
        without a detector.
        """
        self._checked_gestures.add(gesture)
        known = self._chain.unseen("gesture", gesture)
        if known is not None:
            warnings.warn(
                f"RuntimeMonitor: gesture {gesture!r} was not seen in fit by "
                f"WindowContext (known: {known}); its gesture indicators are all "
                "zero.",
                UnknownKeyWarning,
                stacklevel=4,
            )

    def __enter__(self):
        return self.reset()

    def __exit__(self, *exc):
        self.reset()
        return False

    def _check_frames(self, frames):
        """`frames` as a float array (n_frames, n_columns); n_frames may be 0."""
        a = self._as_float(frames)
        if a.ndim == 1 and a.size == 0:
            return np.empty((0, self.n_columns))
        if a.ndim == 1:
            a = a[None]
        if a.ndim != 2 or a.shape[1] != self.n_columns:
            raise ValueError(
                f"RuntimeMonitor: expected a frame of {self.n_columns} values (or a "
                f"batch of shape (n_frames, {self.n_columns})), as the pipeline was "
                f"fitted on; got an array of shape {np.shape(frames)}."
            )
        return a

    def _column_name(self, j):
        if self.n_columns == len(KINEMATICS_FEATURE_NAMES):
            return f"{j} ({KINEMATICS_FEATURE_NAMES[j]})"
        return str(j)

    def _as_float(self, frames, first=None):
        """`frames` as floats, or a ValueError naming the first non-number.

        `first` is the stream position of ``frames[0]`` (by default, the
        frames consumed so far).
        """
        first = self.n_frames_seen if first is None else first
        try:
            return np.asarray(frames, dtype=float)
        except (TypeError, ValueError) as exc:
            error = exc
        try:
            values = np.asarray(frames, dtype=object)
        except ValueError:  # ragged
            values = None
        if values is not None and values.ndim == 1 and len(values):
            # Frames of unequal lengths (a list of lists): name the first odd one.
            lengths = [np.size(v) if np.ndim(v) else -1 for v in values]
            if min(lengths) >= 0 and len(set(lengths)) > 1:
                i = next(k for k, n in enumerate(lengths) if n != self.n_columns)
                raise ValueError(
                    f"RuntimeMonitor: frame {first + i} (counted from 0 since "
                    f"reset; frame {i} of this call) has {lengths[i]} values, not "
                    f"{self.n_columns}; no frame of this call was consumed."
                ) from error
        if values is not None and values.ndim in (1, 2):
            values = values.reshape(-1, values.shape[-1])
            for i, j in np.ndindex(values.shape):
                try:
                    float(values[i, j])
                except (TypeError, ValueError):
                    raise ValueError(
                        f"RuntimeMonitor: frame {first + i} (counted "
                        f"from 0 since reset; frame {i} of this call), column "
                        f"{self._column_name(j)} holds {values[i, j]!r}, not a "
                        "number; no frame of this call was consumed."
                    ) from error
        raise ValueError(
            "RuntimeMonitor: frames must be numbers, one frame of "
            f"{self.n_columns} values or an array (n_frames, {self.n_columns}); "
            f"{error}. No frame of this call was consumed."
        ) from error

    def _fill_nonfinite(self, a):
        """Hold (or raise on) the frames with NaN or infinity in a read column."""
        bad_values = ~np.isfinite(a[:, self._used])
        bad = bad_values.any(axis=1)
        if not bad.any():
            return a, None
        i = int(np.flatnonzero(bad)[0])
        cols = self._used[bad_values[i]]
        where = (
            f"frame {self.n_frames_seen + i} (counted from 0 since reset) has NaN "
            f"or infinity in column(s) {cols[:8].tolist()}, read by the pipeline"
        )
        if self.nonfinite == "raise":
            raise ValueError(
                f"RuntimeMonitor: {where}; no frame of this call was consumed. Clean "
                "the frame, or use nonfinite='hold' to repeat the last finite frame."
            )
        if bad[0] and self._last_good is None:
            raise ValueError(
                f"RuntimeMonitor: {where}, and no finite frame came before it since "
                "reset() to hold; no frame of this call was consumed."
            )
        good = np.where(bad, -1, np.arange(len(a)))
        src = np.maximum.accumulate(good)
        a = a.copy()
        fill = src >= 0
        a[fill] = a[src[fill]]
        a[~fill] = self._last_good
        held = self.n_frames_seen + np.flatnonzero(bad)
        warnings.warn(
            f"RuntimeMonitor: {where}; held the last finite frame instead "
            f"({int(bad.sum())} frame(s) held in this call). The window alignment "
            "is kept.",
            NonFiniteFrameWarning,
            stacklevel=3,
        )
        return a, held

    def update(self, frames, gesture=None):
        """Feed one frame (or a few) and return the events of completed windows.

        Parameters
        ----------
        frames : array-like of shape (n_columns,) or (n_frames, n_columns)
            One kinematics sample (76 values in the JIGSAWS order for the
            paper's pipeline), or consecutive samples.
        gesture : object or sequence, default=None
            The current gesture, when the caller knows it: one label, or one
            per frame of `frames`. A window completed by a frame is routed by
            that frame's gesture; None routes by the predicted gesture (or not
            by gesture, depending on the pipeline).

        Returns
        -------
        events : list of MonitorEvent
            One per window completed by these frames, in order; usually
            empty, since a window completes every ``stride * factor`` frames
            (and empty for zero frames).

        Raises
        ------
        ValueError
            If a frame does not have `n_columns` values, holds a value that
            is not a number, holds NaN or infinity in a column the pipeline
            reads under ``nonfinite="raise"`` (or in the first frame of a
            stream), or is rejected by a step (e.g. a rotation block that is
            not a rotation); such a call consumes none of its frames.
        """
        t0 = time.perf_counter()
        if self._broken is not None:
            raise RuntimeError(
                "RuntimeMonitor: an earlier update failed while processing frames "
                f"({self._broken}); call reset() before streaming again."
            )
        a = self._check_frames(frames)
        n = len(a)
        if n == 0:
            return []
        gestures = None
        if isinstance(gesture, np.ndarray) and gesture.ndim == 0:
            gesture = gesture.item()  # one label, as a Python object
        if gesture is not None and not isinstance(gesture, str) and np.ndim(gesture):
            gestures = list(gesture)
            if len(gestures) != n:
                raise ValueError(
                    f"RuntimeMonitor: gesture has {len(gestures)} entries for {n} "
                    "frames; give one gesture, or one per frame."
                )
            if any(g is None for g in gestures):
                # A frame without a gesture needs it predicted, as gesture=None.
                self._detector.check_gesture_source()
        elif gesture is None:
            self._detector.check_gesture_source()
        a, held = self._fill_nonfinite(a)
        first = self.n_frames_seen
        for stage in self._frame_stages:
            if hasattr(stage, "check"):
                # The step's own test, before the frames are consumed (they go
                # through the steps when a window completes).
                try:
                    stage.check(a, first)
                except ValueError as exc:
                    raise ValueError(
                        f"RuntimeMonitor: {exc} (frames counted from 0 since "
                        "reset); no frame of this call was consumed."
                    ) from exc

        # Committed from here on: the frames are consumed.
        self.n_frames_seen = first + n
        self._last_good = a[-1].copy()
        if held is not None:
            self._held.extend(held.tolist())
        events, begin = [], 0
        try:
            while True:
                done = (self.n_windows * self.stride + self.window - 1) * self.factor
                if done >= first + n:
                    break
                stop = done - first + 1
                self._pending.append(a[begin:stop])
                begin = stop
                g = gestures[stop - 1] if gestures is not None else gesture
                for window in self._flush():
                    events.append(self._emit(window, done, g, t0))
        except Exception as exc:
            # Not expected once the frames passed the checks above; the stream
            # can no longer be trusted to stay aligned.
            self._broken = f"{type(exc).__name__}: {exc}"
            raise
        if begin < n:
            self._pending.append(a[begin:])
        return events

    def _flush(self):
        """Run the pending frames through the steps; return the windows made."""
        frames = (
            self._pending[0]
            if len(self._pending) == 1
            else np.concatenate(self._pending)
        )
        self._pending = []
        for stage in self._frame_stages:
            frames = stage.push(frames)
        return self._windows.push(frames)

    def _emit(self, window, done, gesture, t0):
        k = self.n_windows
        stack, pending = self._chain.windows(window[None])
        gesture, source = self._detector.gesture_of(stack, gesture, self.context)
        if source == "caller" and gesture not in self._checked_gestures:
            self._check_gesture(gesture)
        # A new gesture instance begins where the window's gesture changes.
        new_instance = k == 0 or gesture != self._last_gesture
        self._last_gesture = gesture
        values = {**self.context, "gesture": gesture}
        side = self._chain.side(
            pending, None, new_instance=new_instance, context=values
        )
        p = self._detector(stack, side, values, source, new_instance)
        start = k * self.stride * self.factor
        held = sum(1 for f in self._held if start <= f <= done)
        next_start = (k + 1) * self.stride * self.factor
        self._held = [f for f in self._held if f >= next_start]
        self.n_windows = k + 1
        return MonitorEvent(
            window=k,
            start_frame=start,
            end_frame=done,
            time=done / self.frame_rate,
            gesture=gesture,
            gesture_source=source,
            probability=p,
            alarm=bool(p >= self.threshold),
            latency=time.perf_counter() - t0,
            held_frames=held,
        )

    def replay(self, frames, *, gestures=None, context=None, batch=1):
        """Stream a whole recording through the monitor, from a fresh reset.

        Parameters
        ----------
        frames : array-like of shape (n_frames, n_columns)
            The recording, e.g. ``bunch.trials["Suturing_B001"]``.
        gestures : object or sequence of length n_frames, default=None
            The gesture of every frame, or one label (a string such as
            ``"G1"``) for all of them, to route by known gestures; None lets
            the pipeline predict them (or not route by gesture).
        context : dict, default=None
            Routing context for this recording (see :meth:`reset`).
        batch : int, default=1
            Frames per :meth:`update` call (1: frame by frame, as from the
            robot; the events do not depend on it).

        Yields
        ------
        event : MonitorEvent
            The events, in order.
        """
        frames = self._as_float(frames, first=0)
        if frames.ndim != 2:
            raise ValueError(
                f"RuntimeMonitor.replay: frames must be 2-D (n_frames, "
                f"{self.n_columns}); got shape {frames.shape}."
            )
        one = gestures is None or isinstance(gestures, str) or np.ndim(gestures) == 0
        if not one and len(gestures) != len(frames):
            raise ValueError(
                f"RuntimeMonitor.replay: gestures has {len(gestures)} entries for "
                f"{len(frames)} frames."
            )
        if int(batch) < 1:
            raise ValueError(f"RuntimeMonitor.replay: batch must be >= 1; got {batch}.")
        self.reset(context=context)
        batch = int(batch)
        for start in range(0, len(frames), batch):
            g = gestures if one else gestures[start : start + batch]
            yield from self.update(frames[start : start + batch], gesture=g)
