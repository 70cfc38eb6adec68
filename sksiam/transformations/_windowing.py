"""Downsampling and sliding windows over each row's sequence."""

from numbers import Integral

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from sklearn.utils._param_validation import Interval, StrOptions, validate_params
from sklearn.utils.validation import check_is_fitted

from ._base import _RowTransformer
from ._streaming import check_chunk, check_finite_chunk

__all__ = ["Downsample", "SlidingWindows", "count_windows", "window_starts"]

_TAILS = ("drop", "end")
_WINDOW_PARAMS = {
    "n_frames": [Interval(Integral, 1, None, closed="left")],
    "window": [Interval(Integral, 1, None, closed="left")],
    "stride": [Interval(Integral, 1, None, closed="left")],
    "tail": [StrOptions(set(_TAILS))],
}


@validate_params(_WINDOW_PARAMS, prefer_skip_nested_validation=True)
def window_starts(n_frames, window=30, stride=20, *, tail="drop"):
    """Start frames of the sliding windows over a sequence of `n_frames` frames.

    Windows start at frame 0 and every `stride` frames after it; a window
    covers frames ``start .. start + window - 1``. Only full windows are
    made, so a tail of fewer than `window` frames after the last window
    start is dropped, unless ``tail="end"``. A sequence of at most `window`
    frames has one window starting at frame 0 (padded at its end when the
    sequence is shorter, see :class:`SlidingWindows`).

    This is the alignment :class:`SlidingWindows` uses. With ``tail="drop"``
    it is causal: window ``k`` is complete once frame
    ``k * stride + window - 1`` has arrived, so a runtime monitor that emits
    a window every `stride` frames, from frame ``window - 1`` on, reproduces
    the windows of a whole instance frame by frame.

    Parameters
    ----------
    n_frames : int
        Length of the sequence, at least 1.
    window : int, default=30
        Window length in frames.
    stride : int, default=20
        Frames between the starts of consecutive windows.
    tail : {"drop", "end"}, default="drop"
        What happens to the frames after the last full window: ``"drop"``
        leaves them out; ``"end"`` adds one more window ending at the last
        frame (it overlaps the previous window by more than
        ``window - stride`` frames).

    Returns
    -------
    starts : ndarray of int of shape (n_windows,)
        Increasing start frames.

    See Also
    --------
    count_windows : The number of windows only.

    Examples
    --------
    >>> from sksiam.transformations import window_starts
    >>> window_starts(75, 30, 20).tolist()
    [0, 20, 40]
    >>> window_starts(75, 30, 20, tail="end").tolist()
    [0, 20, 40, 45]
    >>> window_starts(12, 30, 20).tolist()
    [0]
    """
    if n_frames <= window:
        return np.zeros(1, dtype=int)
    starts = np.arange(0, n_frames - window + 1, stride)
    if tail == "end" and starts[-1] + window < n_frames:
        starts = np.append(starts, n_frames - window)
    return starts


@validate_params(_WINDOW_PARAMS, prefer_skip_nested_validation=True)
def count_windows(n_frames, window=30, stride=20, *, tail="drop"):
    """Number of sliding windows over a sequence of `n_frames` frames.

    Parameters
    ----------
    n_frames : int
        Length of the sequence, at least 1.
    window : int, default=30
        Window length in frames.
    stride : int, default=20
        Frames between the starts of consecutive windows.
    tail : {"drop", "end"}, default="drop"
        See :func:`window_starts`.

    Returns
    -------
    n_windows : int
        ``1`` if ``n_frames <= window``, else
        ``(n_frames - window) // stride + 1``, plus one with ``tail="end"``
        when that last window does not end at the last frame.

    See Also
    --------
    window_starts : Where the windows start.

    Examples
    --------
    >>> from sksiam.transformations import count_windows
    >>> [count_windows(n, 30, 20) for n in (1, 30, 49, 50, 75)]
    [1, 1, 1, 2, 3]
    """
    return len(window_starts(n_frames, window, stride, tail=tail))


class Downsample(_RowTransformer):
    """Keep every `factor`-th frame of each row's sequence.

    The kept frames are ``0, factor, 2 * factor, ...`` (the phase is always
    0, so the first frame is kept), which gives ``ceil(n_frames / factor)``
    frames. No low-pass filter is applied, as in the paper ("downsampled the
    input time-series with a factor of 2").

    Parameters
    ----------
    factor : int, default=2
        Keep one frame out of `factor`; ``1`` keeps all.

    Attributes
    ----------
    n_channels_in_ : int
        Channels per frame seen in ``fit``.
    n_features_in_ : int
        Number of columns seen in ``fit``, only set when `X` was a numeric
        array.
    feature_names_in_ : ndarray of shape (`n_features_in_`,)
        Column names seen in ``fit``, only set when `X` was a numeric
        DataFrame with string column names.

    See Also
    --------
    SlidingWindows : The next step of the paper's pipeline.

    Notes
    -----
    Input: rows (a DataFrame with a ``kinematics`` column, or a list of
    arrays) of sequences of shape ``(n_frames, n_channels)``; or a numeric
    2-D array, one sequence whose rows are frames (so the output has fewer
    rows than the input).

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.transformations import Downsample
    >>> X = [np.arange(10.0).reshape(5, 2)]
    >>> Downsample(2).fit_transform(X)[0]
    array([[0., 1.],
           [4., 5.],
           [8., 9.]])
    """

    _parameter_constraints: dict = {
        "factor": [Interval(Integral, 1, None, closed="left")],
    }

    def __init__(self, factor=2):
        self.factor = factor

    def transform(self, X):
        """Keep frames ``0, factor, 2 * factor, ...`` of every row.

        Parameters
        ----------
        X : DataFrame with a ``kinematics`` column, list of arrays, or ndarray
            Rows of sequences ``(n_frames, n_channels)``, or one sequence.

        Returns
        -------
        X_new : same container as `X`
            Each row of shape ``(ceil(n_frames / factor), n_channels)``.
        """
        check_is_fitted(self)
        arrays, where, kind = self._validate_rows(X, reset=False)
        self._check_finite(arrays, where)
        outputs = [a[:: self.factor].copy() for a in arrays]
        return self._wrap(X, outputs, kind)

    def stream(self):
        """The streaming form: frames pushed in chunks, kept as in one row.

        Frame ``0, factor, 2 * factor, ...`` of the stream is kept, whichever
        chunk it arrives in, so the concatenated outputs equal
        ``transform([stream])[0]``.

        Returns
        -------
        stream : object
            With ``push(frames)`` (an array ``(n_frames, n_channels)``; returns
            the kept frames), ``reset()`` and ``factor`` (see
            ``sksiam/transformations/_streaming.py``).

        Examples
        --------
        >>> import numpy as np
        >>> from sksiam.transformations import Downsample
        >>> frames = np.arange(7.0)[:, None]
        >>> s = Downsample(3).fit([frames]).stream()
        >>> [s.push(chunk).ravel().tolist() for chunk in (frames[:2], frames[2:])]
        [[0.0], [3.0, 6.0]]
        """
        check_is_fitted(self)
        return _DownsampleStream(self)


class SlidingWindows(_RowTransformer):
    """Cut each row's sequence into a stack of sliding windows.

    A row holding a sequence of shape ``(n_frames, n_channels)`` becomes a
    row holding a stack of shape ``(n_windows, n_channels, window)``:
    channels first, so that window ``k`` is
    ``sequence[starts[k]:starts[k] + window].T``. Windows start at frame 0
    and every `stride` frames after it (:func:`window_starts`). The paper
    uses windows of 30 samples with a stride of 20 after downsampling by 2.

    Parameters
    ----------
    window : int, default=30
        Window length in frames.
    stride : int, default=20
        Frames between the starts of consecutive windows. A stride larger
        than `window` leaves frames between windows out.
    padding : {"edge", "zero", "error"}, default="edge"
        What a row shorter than `window` gets, since every row keeps at
        least one window: ``"edge"`` repeats its last frame until the window
        is full (the tool holding still), ``"zero"`` appends frames of zeros,
        ``"error"`` raises a ``ValueError`` naming the row. The padding goes
        at the end, so the row's frames start the window like every other
        window. The paper chose `window` from the median length of the
        shortest gesture, so about half of those instances are shorter than
        one window; repeating the last frame adds no artificial step, while
        zeros (raw units, before scaling) do.
    tail : {"drop", "end"}, default="drop"
        Frames after the last full window: ``"drop"`` leaves them out (the
        plain sliding window the paper describes, and causal: a runtime
        monitor sees the same windows as they complete); ``"end"`` adds a
        window ending at the last frame, which needs the instance's end to be
        known.

    Attributes
    ----------
    n_channels_in_ : int
        Channels per frame seen in ``fit``.
    n_features_in_ : int
        Number of columns seen in ``fit``, only set when `X` was a numeric
        array.
    feature_names_in_ : ndarray of shape (`n_features_in_`,)
        Column names seen in ``fit``, only set when `X` was a numeric
        DataFrame with string column names.

    See Also
    --------
    window_starts : Where the windows of a sequence start.
    count_windows : How many windows a sequence gives.
    ChannelStandardScaler : The next step of the paper's pipeline.

    Notes
    -----
    Input: rows (a DataFrame with a ``kinematics`` column, or a list of
    arrays) of sequences of shape ``(n_frames, n_channels)``; or a numeric
    2-D array, one sequence whose rows are frames, which gives a 3-D array
    of shape ``(n_windows, n_channels, window)``: one window per row, the
    form a window-protocol classifier accepts as numeric input.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.transformations import SlidingWindows
    >>> X = [np.arange(14.0).reshape(7, 2), np.arange(4.0).reshape(2, 2)]
    >>> Xw = SlidingWindows(window=3, stride=2).fit_transform(X)
    >>> [w.shape for w in Xw]
    [(3, 2, 3), (1, 2, 3)]
    >>> Xw[0][1]                       # frames 2, 3, 4, channels first
    array([[4., 6., 8.],
           [5., 7., 9.]])
    >>> Xw[1][0]                       # 2 frames, padded with the last one
    array([[0., 2., 2.],
           [1., 3., 3.]])
    """

    _parameter_constraints: dict = {
        "window": [Interval(Integral, 1, None, closed="left")],
        "stride": [Interval(Integral, 1, None, closed="left")],
        "padding": [StrOptions({"edge", "zero", "error"})],
        "tail": [StrOptions(set(_TAILS))],
    }

    def __init__(self, window=30, stride=20, *, padding="edge", tail="drop"):
        self.window = window
        self.stride = stride
        self.padding = padding
        self.tail = tail

    def window_starts(self, n_frames):
        """Start frames of the windows of a sequence of `n_frames` frames.

        Parameters
        ----------
        n_frames : int
            Length of the sequence.

        Returns
        -------
        starts : ndarray of int of shape (n_windows,)
            See :func:`window_starts`.
        """
        return window_starts(n_frames, self.window, self.stride, tail=self.tail)

    def count_windows(self, n_frames):
        """Number of windows of a sequence of `n_frames` frames.

        Parameters
        ----------
        n_frames : int
            Length of the sequence.

        Returns
        -------
        n_windows : int
            See :func:`count_windows`.
        """
        return count_windows(n_frames, self.window, self.stride, tail=self.tail)

    def transform(self, X):
        """Give every row its stack of windows.

        Parameters
        ----------
        X : DataFrame with a ``kinematics`` column, list of arrays, or ndarray
            Rows of sequences ``(n_frames, n_channels)``, or one sequence.

        Returns
        -------
        X_new : same container as `X`, or ndarray
            Each row of shape ``(n_windows, n_channels, window)``; a numeric
            2-D `X` gives one such 3-D array.
        """
        check_is_fitted(self)
        arrays, where, kind = self._validate_rows(X, reset=False)
        self._check_finite(arrays, where)
        outputs = []
        for i, seq in enumerate(arrays):
            n = len(seq)
            if n < self.window:
                if self.padding == "error":
                    raise ValueError(
                        f"SlidingWindows: {where(i)} has {n} frame(s), fewer than "
                        f"one window of {self.window}, and padding='error'. Use "
                        "padding='edge' or 'zero', or a shorter window."
                    )
                if self.padding == "edge":
                    fill = np.repeat(seq[-1:], self.window - n, axis=0)
                else:
                    fill = np.zeros((self.window - n, seq.shape[1]))
                seq = np.concatenate([seq, fill], axis=0)
            starts = window_starts(n, self.window, self.stride, tail=self.tail)
            # (n - window + 1, n_channels, window): already channels first.
            view = sliding_window_view(seq, self.window, axis=0)
            outputs.append(view[starts])
        return self._wrap(X, outputs, kind)

    def stream(self):
        """The streaming form: each window as soon as its last frame arrives.

        Pushing the frames of a row in chunks gives the windows of
        ``transform([row])[0]`` in order, each in the push that completes it,
        as long as the row holds at least one full window: a stream does not
        know its end, so it makes neither the padded window of a row shorter
        than `window` nor, with ``tail="end"``, the extra last window.

        Returns
        -------
        stream : object
            With ``push(frames)`` (an array ``(n_frames, n_channels)``;
            returns the windows it completed, ``(n_new, n_channels,
            window)``), ``reset()``, ``factor`` (1) and ``n_windows`` (the
            windows made since the reset).

        Examples
        --------
        >>> import numpy as np
        >>> from sksiam.transformations import SlidingWindows
        >>> frames = np.arange(7.0)[:, None]
        >>> s = SlidingWindows(window=3, stride=2).fit([frames]).stream()
        >>> [s.push(chunk).shape for chunk in (frames[:2], frames[2:5], frames[5:])]
        [(0, 1, 3), (2, 1, 3), (1, 1, 3)]
        >>> s.push(frames[:0]).shape, s.n_windows
        ((0, 1, 3), 3)
        """
        check_is_fitted(self)
        return _WindowsStream(self)


class _DownsampleStream:
    """Downsample.stream(): keeps frames 0, factor, 2 * factor, ... of the stream."""

    def __init__(self, step):
        self.step = step
        self.factor = int(step.factor)
        self.reset()

    def reset(self):
        self.n_frames_seen = 0

    def push(self, frames):
        frames = check_chunk(self.step, frames)
        check_finite_chunk(self.step, frames, self.n_frames_seen)
        first = (-self.n_frames_seen) % self.factor
        self.n_frames_seen += len(frames)
        return frames[first :: self.factor].copy()


class _WindowsStream:
    """SlidingWindows.stream(): the full windows of the stream as they complete."""

    factor = 1

    def __init__(self, step):
        self.step = step
        self.window, self.stride = int(step.window), int(step.stride)
        self.reset()

    def reset(self):
        self.n_windows = 0
        self._buffer = np.empty((0, self.step.n_channels_in_))
        self._base = 0  # stream position of the buffer's first frame

    def push(self, frames):
        frames = check_chunk(self.step, frames)
        check_finite_chunk(self.step, frames, self._base + len(self._buffer))
        buffer = np.concatenate([self._buffer, frames]) if len(frames) else self._buffer
        end = self._base + len(buffer)
        starts = self.stride * np.arange(self.n_windows, self.n_windows + len(buffer))
        starts = starts[starts + self.window <= end]
        # (n - window + 1, n_channels, window): channels first, as in transform.
        if len(starts):
            view = sliding_window_view(buffer, self.window, axis=0)
            windows = view[starts - self._base].copy()
        else:
            windows = np.empty((0, buffer.shape[1], self.window))
        self.n_windows += len(starts)
        # Keep the frames from the next window's start on (none of a gap).
        keep = min(max(0, self.stride * self.n_windows - self._base), len(buffer))
        self._buffer, self._base = buffer[keep:], self._base + keep
        return windows
