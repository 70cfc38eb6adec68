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
