"""Assertions several test modules make: import them, never write them again."""

import numpy as np

from sksiam.metrics import predict_proba_windows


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
