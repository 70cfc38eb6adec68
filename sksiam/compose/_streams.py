"""Fitted window steps and detectors in streaming form, one window at a time.

:class:`~sksiam.runtime.RuntimeMonitor` runs a pipeline's steps after
:class:`~sksiam.transformations.SlidingWindows` and its final detector on each
window as it completes; the ensembles and
:class:`~sksiam.compose.CrossFitScores` run their inner detectors the same
way. The composition lives here, once:

* :class:`WindowChain`: window steps in their streaming forms (``step.stream()``,
  see sksiam/transformations/_streaming.py). The side-feature steps'
  features depend on the gesture instance, so they wait for it: the chain
  first pushes the window through the steps (:meth:`WindowChain.windows`),
  then makes the side features (:meth:`WindowChain.side`) once the caller
  knows whether a new instance began.
* :func:`detector_stream`: a fitted detector's window probabilities, with
  ``reset()`` and ``push(stack, side, *, new_instance, context)``. A detector
  with a ``stream()`` method of its own (the window ensembles) gives its
  own; a Pipeline of window steps and a detector is its chain then its
  detector; a GestureRouter streams each key's model; anything else is
  called through :func:`~sksiam.classification._base.window_proba_function`,
  which keeps no state.
"""

import inspect

import numpy as np
from sklearn.base import is_classifier
from sklearn.model_selection._search import BaseSearchCV
from sklearn.pipeline import Pipeline

from ..classification._base import _unfrozen, window_proba_function
from ..transformations import SlidingWindows
from ._router import GestureRouter

__all__ = []


class _TransformStage:
    """A transformer of window stacks without a streaming form, on one row."""

    def __init__(self, step):
        self.step = step

    def reset(self):
        pass

    def push(self, stack):
        return np.asarray(self.step.transform([stack])[0], dtype=float)


class _SideStage:
    """A side-feature step in its own streaming form (``step.stream()``)."""

    def __init__(self, stream):
        self.stream = stream

    def reset(self):
        self.stream.reset()

    def push(self, stack):
        # The stack passes unchanged; the features wait for the gesture.
        return stack


def is_side_stream(stream):
    """Whether `stream` has the side-feature shape, ``push(stack, side, *, ...)``.

    The side-feature steps (WindowContext, CrossFitScores, ...) add features
    that depend on the gesture instance and routing context, which the
    caller gives them.
    """
    return "new_instance" in inspect.signature(stream.push).parameters


def _window_stage(step):
    if not hasattr(step, "stream"):
        return _TransformStage(step)
    stream = step.stream()
    return _SideStage(stream) if is_side_stream(stream) else stream


class WindowChain:
    """Fitted window steps (after SlidingWindows), one window at a time."""

    def __init__(self, steps):
        self.stages = [_window_stage(step) for step in steps]

    def reset(self):
        for stage in self.stages:
            stage.reset()

    def check_context(self, context, *, values=False):
        """Let the side streams that read the context refuse a missing value.

        With `values`, also one they never saw in fit (for steps fitted on
        every training row, before any router).
        """
        for stage in self.stages:
            stream = getattr(stage, "stream", None)
            for name in ("check_context", "check_values")[: 1 + values]:
                check = getattr(stream, name, None)
                if check is not None:
                    check(context)

    def unseen(self, column, value):
        """The known values of the first side stream that never saw `value`.

        None when every side stream that encodes `column` saw it in fit.
        """
        for stage in self.stages:
            stream = getattr(stage, "stream", None)
            if getattr(stream, "unseen", None) and stream.unseen(column, value):
                return list(stream.step.categories_[column])
        return None

    def windows(self, stack):
        """Push `stack` through the steps: the stack out, and the side inputs.

        The side inputs (each side stage with the stack as it reached it)
        go to :meth:`side` when the window's gesture is known.
        """
        pending = []
        for stage in self.stages:
            if isinstance(stage, _SideStage):
                pending.append((stage, stack))
            stack = stage.push(stack)
        return stack, pending

    @staticmethod
    def side(pending, side, *, new_instance, context):
        """The side features of the window whose side inputs are `pending`."""
        for stage, stack in pending:
            side = stage.stream.push(
                stack, side, new_instance=new_instance, context=context
            )
        return side


def pipeline_steps(pipeline):
    """The (name, step) pairs of `pipeline` that do something (no None, passthrough)."""
    return [
        (name, step)
        for name, step in pipeline.steps
        if step is not None and not (isinstance(step, str) and step == "passthrough")
    ]


def routing_key(columns, values):
    """The routing key of a window whose context is `values` (a dict).

    None for no columns, the value itself for one, a tuple for several: the
    keys :meth:`GestureRouter.route_keys` gives and ``keys_`` holds.
    """
    if not columns:
        return None
    if len(columns) == 1:
        return values[columns[0]]
    return tuple(values[c] for c in columns)


class _ProbaStream:
    """A detector that keeps no state between windows."""

    def __init__(self, estimator, owner):
        self.proba = window_proba_function(estimator, owner=owner)

    def reset(self):
        pass

    def check_context(self, context):
        pass

    def push(self, stack, side, *, new_instance, context):
        return self.proba(stack, side, context)


class _RouterStream:
    """A GestureRouter: a stream per routing key, the key from the context.

    Each key's model streams in its own form, so a per-key pipeline's
    side-feature steps keep their state; the probabilities are aligned to
    the router's classes, as its batch prediction aligns them.
    """

    def __init__(self, router, owner):
        self.router = router
        self.owner = owner
        self.columns = router.key_columns
        self.classes = np.asarray(router.classes_)
        self.streams = {}
        # Without the gesture it routes by, the router predicts it: its
        # stateless batch path does (its gesture classifier included).
        self.predicting = _ProbaStream(router, owner)

    def reset(self):
        for stream, _ in self.streams.values():
            stream.reset()

    def check_context(self, context):
        missing = [c for c in self.columns if c not in ("gesture", *context)]
        if missing:
            raise ValueError(
                f"{self.owner}: a GestureRouter routes windows by "
                f"{list(self.columns)} but the context has no value for {missing}."
            )
        for stream, _ in self.streams.values():
            stream.check_context(context)

    def push(self, stack, side, *, new_instance, context):
        if any(context.get(c) is None for c in self.columns):
            return self.predicting.push(
                stack, side, new_instance=new_instance, context=context
            )
        key = routing_key(self.columns, context)
        stream = self.streams.get(key)
        if stream is None:
            try:
                est = self.router.estimator_for(key)
            except KeyError as exc:
                raise ValueError(f"{self.owner}: {exc.args[0]}") from None
            stream = self.streams[key] = (
                detector_stream(est, owner=self.owner),
                np.searchsorted(self.classes, _unfrozen(est).classes_),
            )
        member, columns = stream
        proba = np.asarray(
            member.push(stack, side, new_instance=new_instance, context=context),
            dtype=float,
        )
        out = np.zeros((len(proba), len(self.classes)))
        out[:, columns] = proba
        return out


class _PipelineStream:
    """A Pipeline of window steps ending in a detector."""

    def __init__(self, pipeline, owner):
        steps = pipeline_steps(pipeline)
        cuts = [name for name, step in steps if isinstance(step, SlidingWindows)]
        if cuts:
            raise ValueError(
                f"{owner}: the pipeline {[name for name, _ in steps]} cuts its own "
                f"windows (step {cuts[0]!r}), so it cannot run on one window at a "
                "time; a detector streams when its steps take windows, as those "
                "after SlidingWindows do."
            )
        self.chain = WindowChain([step for _, step in steps[:-1]])
        self.final = detector_stream(steps[-1][1], owner=owner)

    def reset(self):
        self.chain.reset()
        self.final.reset()

    def check_context(self, context):
        self.chain.check_context(context)
        self.final.check_context(context)

    def push(self, stack, side, *, new_instance, context):
        stack, pending = self.chain.windows(stack)
        side = self.chain.side(
            pending, side, new_instance=new_instance, context=context
        )
        return self.final.push(stack, side, new_instance=new_instance, context=context)


def detector_stream(estimator, *, owner):
    """The streaming form of a fitted window-protocol detector.

    Parameters
    ----------
    estimator : fitted estimator
        A window-protocol detector, a Pipeline of window steps ending in one,
        a GestureRouter of either, a fitted search of any of these, or an
        estimator with its own ``stream()`` (the window ensembles); a
        ``FrozenEstimator`` of any of these.
    owner : str
        The caller, named in errors.

    Returns
    -------
    stream : object
        With ``reset()``, ``check_context(context)`` and ``push(stack, side, *,
        new_instance, context)`` returning the window's class probabilities,
        shape (1, n_classes).
    """
    est = _unfrozen(estimator)
    if isinstance(est, BaseSearchCV) and hasattr(est, "best_estimator_"):
        est = est.best_estimator_
    if is_classifier(est) and hasattr(est, "stream"):
        return est.stream()
    if isinstance(est, GestureRouter):
        return _RouterStream(est, owner)
    if isinstance(est, Pipeline):
        return _PipelineStream(est, owner)
    return _ProbaStream(est, owner)
