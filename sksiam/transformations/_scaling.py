"""Per-channel standardization of sequences and window stacks."""

import numpy as np
from sklearn.base import _fit_context
from sklearn.utils.validation import check_is_fitted

from ._base import _RowTransformer
from ._streaming import check_chunk, check_finite_chunk

__all__ = ["ChannelStandardScaler"]


def _frames(a):
    """View an array as (n_values, n_channels): frames of a sequence or stack."""
    if a.ndim == 2:
        return a
    return a.transpose(0, 2, 1).reshape(-1, a.shape[1])


def _per_channel(vector, ndim):
    """Shape a per-channel vector to broadcast over a (..., C) or (n, C, W) array."""
    return vector if ndim == 2 else vector[:, None]


def _standardize(a, mean, scale):
    """``(a - mean) / scale`` per channel of a sequence or window stack."""
    return (a - _per_channel(mean, a.ndim)) / _per_channel(scale, a.ndim)


class ChannelStandardScaler(_RowTransformer):
    """Standardize every channel with statistics of the training rows.

    ``fit`` learns each channel's mean and standard deviation over all frames
    of all rows it is given; ``transform`` subtracts the mean and divides by
    the standard deviation. Rows may hold sequences ``(n_frames, n_channels)``
    or window stacks ``(n_windows, n_channels, window)``, in ``fit`` and in
    ``transform`` independently (the channel axis is axis 1 in both). On
    window stacks every window value counts, so a frame in two overlapping
    windows counts twice: the statistics are those of the network's inputs.

    In a pipeline under cross-validation the statistics come from the
    training rows of each fold only, since ``fit`` sees only them.

    A constant channel (zero variance, up to rounding) gets scale 1, so it is
    only centred.

    Attributes
    ----------
    mean_ : ndarray of shape (n_channels,)
        Per-channel mean of the training values.
    var_ : ndarray of shape (n_channels,)
        Per-channel (biased) variance of the training values.
    scale_ : ndarray of shape (n_channels,)
        Per-channel standard deviation, 1 for constant channels.
    n_channels_ : int
        Number of channels.
    n_channels_in_ : int
        Same as `n_channels_` (the attribute every sksiam transformer has).
    n_samples_seen_ : int
        Number of values per channel used in ``fit``.
    n_features_in_ : int
        Number of columns seen in ``fit``, only set when `X` was a numeric
        array.
    feature_names_in_ : ndarray of shape (`n_features_in_`,)
        Column names seen in ``fit``, only set when `X` was a numeric
        DataFrame with string column names.

    See Also
    --------
    sklearn.preprocessing.StandardScaler : The same on a 2-D feature matrix.

    Notes
    -----
    The paper "time-normalized" its inputs without saying how; this step is
    our reading of it: each channel standardized with training statistics.

    Input: rows (a DataFrame with a ``kinematics`` column, or a list of
    arrays); or a numeric array: 2-D, one sequence whose columns are the
    channels (then this is :class:`~sklearn.preprocessing.StandardScaler`),
    or 3-D, one stack of windows ``(n_windows, n_channels, window)``.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.transformations import ChannelStandardScaler
    >>> train = [np.array([[0.0, 5.0], [2.0, 5.0]]), np.array([[4.0, 5.0]])]
    >>> scaler = ChannelStandardScaler().fit(train)
    >>> scaler.mean_, scaler.scale_
    (array([2., 5.]), array([1.63..., 1.        ]))
    >>> scaler.transform([np.array([[2.0, 6.0]])])[0]
    array([[0., 1.]])
    """

    _row_ndims = (2, 3)
    _parameter_constraints: dict = {}

    def __init__(self):
        pass

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Learn per-channel mean and standard deviation from `X`.

        Parameters
        ----------
        X : DataFrame with a ``kinematics`` column, list of arrays, or ndarray
            Training rows of sequences or window stacks, or one numeric
            sequence (2-D) or window stack (3-D).
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted scaler.
        """
        arrays, where, _ = self._validate_rows(X, reset=True)
        self._check_finite(arrays, where)
        frames = [_frames(a) for a in arrays]
        n = sum(len(f) for f in frames)
        mean = sum(f.sum(axis=0) for f in frames) / n
        # Two passes: the mean first, then squared deviations from it, which
        # is accurate for channels far from zero (positions, angles).
        var = sum(((f - mean) ** 2).sum(axis=0) for f in frames) / n
        eps = np.finfo(np.float64).eps
        # sklearn's bound on the rounding error of a constant feature's variance.
        constant = var <= n * eps * var + (n * mean * eps) ** 2
        self.mean_ = mean
        self.var_ = var
        self.scale_ = np.where(constant, 1.0, np.sqrt(var))
        self.n_channels_ = self.n_channels_in_
        self.n_samples_seen_ = int(n)
        return self

    def transform(self, X):
        """Standardize every channel with the training statistics.

        Parameters
        ----------
        X : DataFrame with a ``kinematics`` column, list of arrays, or ndarray
            Rows of sequences or window stacks, or one numeric sequence or
            window stack.

        Returns
        -------
        X_new : same container as `X`
            Same shapes as `X`.
        """
        check_is_fitted(self)
        arrays, where, kind = self._validate_rows(X, reset=False)
        self._check_finite(arrays, where)
        outputs = [_standardize(a, self.mean_, self.scale_) for a in arrays]
        return self._wrap(X, outputs, kind)

    def stream(self):
        """The streaming form: frames or windows standardized as they arrive.

        The arithmetic of :meth:`transform`, with a shape check only instead
        of its row validation (a runtime monitor calls it once per window).

        Returns
        -------
        stream : object
            With ``push(chunk)`` (frames ``(n_frames, n_channels)`` or a window
            stack ``(n_windows, n_channels, window)``; returns it
            standardized), ``reset()`` and ``factor`` (1); see
            ``sksiam/transformations/_streaming.py``.

        Examples
        --------
        >>> import numpy as np
        >>> from sksiam.transformations import ChannelStandardScaler
        >>> s = ChannelStandardScaler().fit([np.array([[0.0], [2.0]])]).stream()
        >>> s.push(np.array([[3.0]])).tolist(), s.push(np.ones((1, 1, 2))).tolist()
        ([[2.0]], [[[0.0, 0.0]]])
        """
        check_is_fitted(self)
        return _ScalerStream(self)

    def inverse_transform(self, X):
        """Undo the standardization.

        Parameters
        ----------
        X : DataFrame with a ``kinematics`` column, list of arrays, or ndarray
            Standardized rows, or one numeric sequence or window stack.

        Returns
        -------
        X_orig : same container as `X`
            Values in the original units.
        """
        check_is_fitted(self)
        arrays, where, kind = self._validate_rows(X, reset=False)
        self._check_finite(arrays, where)
        outputs = [
            a * _per_channel(self.scale_, a.ndim) + _per_channel(self.mean_, a.ndim)
            for a in arrays
        ]
        return self._wrap(X, outputs, kind)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        return tags


class _ScalerStream:
    """ChannelStandardScaler.stream(): stateless, chunk by chunk."""

    factor = 1

    def __init__(self, step):
        self.step = step

    def reset(self):
        pass

    def push(self, chunk):
        a = check_chunk(self.step, chunk, ndims=(2, 3))
        check_finite_chunk(self.step, a)
        return _standardize(a, self.step.mean_, self.step.scale_)
