"""The streaming form of the sksiam transformers (what ``step.stream()`` returns).

A fitted transformer whose output on a row can be computed chunk by chunk as
the row's frames arrive has a ``stream()`` method. It returns an object with

* ``push(chunk)``: the transform of `chunk` as part of the whole stream so
  far. Concatenating the outputs of successive pushes gives, bit for bit,
  ``transform([concatenated chunks])[0]`` (up to what needs the end of the
  row, e.g. :class:`SlidingWindows`' padding of a short row). A push that
  raises changes no state.
* ``reset()``: start a new stream.
* ``factor``: input frames per output frame (1 but for :class:`Downsample`).

Frame steps (before :class:`SlidingWindows`) push ``(n_frames, n_channels)``
arrays; window steps push window stacks ``(n_windows, n_channels, window)``.
The side-feature steps (sksiam.transformations._side) have a stream of their
own shape, ``push(stack, side, *, new_instance, context)``, since their
features depend on the gesture instance and routing context.
:class:`~sksiam.runtime.RuntimeMonitor` composes these streams.
"""

import numpy as np

__all__ = []

_SHAPES = {2: "(n_frames, {})", 3: "(n_windows, {}, window)"}


def check_chunk(step, chunk, ndims=(2,)):
    """`chunk` as a float array of `ndims` dimensions with the fitted channels."""
    name = type(step).__name__
    n = step.n_channels_in_
    shapes = " or ".join(_SHAPES[d].format(n) for d in ndims)
    try:
        a = np.asarray(chunk, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{name}.stream().push: the chunk must be a numeric array of shape "
            f"{shapes}; {exc}."
        ) from exc
    if a.ndim not in ndims or a.shape[1] != n:
        raise ValueError(
            f"{name}.stream().push: expected an array of shape {shapes}, with the "
            f"{n} channels {name} was fitted on; got shape {a.shape}."
        )
    return a


def check_finite_chunk(step, a, first=None):
    """Raise, as ``transform`` does, if the checked chunk `a` holds NaN or infinity.

    `first` is the stream position of ``a[0]`` (frames or windows), so that
    the message names the frame or window of the stream; without one, of the
    chunk.
    """
    if a.size == 0:
        return
    bad = ~np.isfinite(a).reshape(len(a), -1).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        unit = "frame" if a.ndim == 2 else "window"
        where = (
            f"the stream, {unit} {first + k}"
            if first is not None
            else (f"the chunk, {unit} {k}")
        )
        raise ValueError(
            f"{type(step).__name__}.stream().push: {where} contains NaN or "
            "infinity; clean or impute the kinematics first."
        )
