"""Assertions and toys several test modules use: import them, never write them
again."""

import numpy as np
from sklearn.pipeline import make_pipeline

from sksiam.classification import BaseWindowClassifier, WindowClassifier
from sksiam.datasets import make_surgical_kinematics
from sksiam.metrics import predict_proba_windows
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)


class Oracle(BaseWindowClassifier):
    """Window-protocol detector whose positive probability is each window's first
    value: its predictions are known in advance."""

    def __init__(self, aggregate="mean"):
        self.aggregate = aggregate

    def _fit_windows(self, windows, y, rows):
        self.fitted_ = True

    def _predict_proba_windows(self, windows):
        p = windows[:, 0, 0].astype(float)
        return np.column_stack([1 - p, p])


def summary_pipe(detector=None):
    """The typical preprocessing before `detector` (default: a summary-feature
    WindowClassifier)."""
    return make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
        WindowClassifier(features="summary") if detector is None else detector,
    )


def weak_suturing_Xy():
    """Suturing rows with a weak signal, 1 in 4 erroneous: probabilities spread,
    so the F1-best threshold is well below 0.5."""
    return make_surgical_kinematics(
        n_surgeons=2,
        n_trials=3,
        tasks="Suturing",
        signal=0.05,
        error_rate=0.25,
        return_X_y=True,
        random_state=0,
    )


def assert_row_streams_as_batch(monitor, pipe, row, *, with_context=True):
    """Replaying the frames of `row` (a one-row frame) gives `pipe`'s windows.

    With `with_context`, the frames carry the row's gesture and task. Returns
    the events.
    """
    frames = row["kinematics"].iloc[0]
    context = {}
    if with_context:
        context = {
            "gestures": [row["gesture"].iloc[0]] * len(frames),
            "context": {"task": row["task"].iloc[0]},
        }
    events = list(monitor.replay(frames, **context))
    batch, _ = predict_proba_windows(pipe, row)
    assert len(events) == len(batch)
    np.testing.assert_allclose(
        [e.probability for e in events], batch[:, 1], rtol=1e-6, atol=1e-6
    )
    return events
