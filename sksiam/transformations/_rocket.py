"""Random-kernel features of every window (MiniRocket, MultiRocket) as side features."""

from numbers import Integral

import numpy as np
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from ._side import _SideTransformer

__all__ = ["RocketFeatures"]

# sktime's classes and the shortest window each accepts: MiniRocket's kernels
# have 9 taps; MultiRocket also convolves the first difference (one sample
# shorter), and sktime pads short series in fit only, not in transform.
_KINDS = {
    "minirocket": ("MiniRocketMultivariate", 9),
    "multirocket": ("MultiRocketMultivariate", 10),
}


def _sktime_class(kind):
    try:
        from sktime.transformations import rocket
    except ImportError as exc:
        raise ImportError(
            f"RocketFeatures(kind={kind!r}) needs sktime (and numba); install them "
            'with: pip install "sksiam[rocket]"'
        ) from exc
    return getattr(rocket, _KINDS[kind][0])


class RocketFeatures(_SideTransformer):
    """Random convolutional kernel features of every window, as side features.

    Wraps sktime's ``MiniRocketMultivariate`` (``kind="minirocket"``) or
    ``MultiRocketMultivariate`` (``kind="multirocket"``). ``fit`` fits the
    kernels' dilations and biases on all windows of all training rows;
    ``transform`` computes the features of every window and appends them to
    the rows' side features. The window stacks pass unchanged and rows stay
    rows, so a detector that reads side features (e.g.
    ``WindowClassifier(features=None)``) receives them beside the windows.

    Each window is transformed on its own, so the features are causal and
    the streaming form (:meth:`stream`) gives the batch features.

    Parameters
    ----------
    kind : {"minirocket", "multirocket"}, default="minirocket"
        Which transform: MiniRocket gives one feature (proportion of positive
        values) per kernel; MultiRocket four per kernel, on the window and on
        its first difference (eight per kernel in all).
    num_kernels : int, default=10_000
        Number of kernels, at least 84; sktime rounds it down to a multiple
        of 84. The side features take ``8 * n_rocket_features_`` bytes per
        window (float64): with the default, about 80 kB for MiniRocket and
        640 kB for MultiRocket.
    n_jobs : int or None, default=1
        Threads of sktime's numba kernels in ``transform``; ``None`` means 1,
        ``-1`` all processors.
    random_state : int, RandomState instance or None, default=None
        Seeds the kernels' channel combinations and the windows their biases
        are drawn from. An int gives the same features on every fit.

    Attributes
    ----------
    rocket_ : sktime transformer
        The fitted ``MiniRocketMultivariate`` or ``MultiRocketMultivariate``.
    n_rocket_features_ : int
        Features this step appends per window.
    n_channels_in_ : int
        Channels of the windows seen in ``fit``.
    window_length_ : int
        Length of the windows seen in ``fit``.
    n_side_in_ : int
        Side features the rows carried in ``fit``.

    See Also
    --------
    WindowStatistics : Hand-made per-window statistics as side features.

    Notes
    -----
    Needs the optional dependencies sktime and numba
    (``pip install "sksiam[rocket]"``). The first use compiles sktime's
    numba kernels, which takes a minute or so; numba caches them on disk.

    :func:`sksiam.io.save` refuses a fitted RocketFeatures: the sktime
    object cannot be stored as plain data. Store such pipelines with
    :mod:`joblib` (and load those files only from trusted sources).

    References
    ----------
    .. [1] Dempster, Schmidt and Webb, "MINIROCKET: A Very Fast (Almost)
       Deterministic Transform for Time Series Classification", KDD 2021.
    .. [2] Tan, Dempster, Bergmeir and Webb, "MultiRocket: multiple pooling
       operators and transformations for fast and effective time series
       classification", Data Mining and Knowledge Discovery, 2022.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.transformations import RocketFeatures
    >>> rng = np.random.RandomState(0)
    >>> X = [rng.normal(size=(4, 3, 12)), rng.normal(size=(2, 3, 12))]
    >>> Xt = RocketFeatures(num_kernels=84, random_state=0).fit_transform(X)
    >>> Xt["side_features"][0].shape, Xt["kinematics"][0].shape
    ((4, 84), (4, 3, 12))
    """

    _parameter_constraints: dict = {
        "kind": [StrOptions(set(_KINDS))],
        "num_kernels": [Interval(Integral, 84, None, closed="left")],
        "n_jobs": [Integral, None],
        "random_state": ["random_state"],
    }

    def __init__(
        self, kind="minirocket", num_kernels=10_000, n_jobs=1, random_state=None
    ):
        self.kind = kind
        self.num_kernels = num_kernels
        self.n_jobs = n_jobs
        self.random_state = random_state

    def _fit_rows(self, X, stacks):
        cls = _sktime_class(self.kind)
        length = int(stacks[0].shape[2])
        minimum = _KINDS[self.kind][1]
        if length < minimum:
            raise ValueError(
                f"RocketFeatures(kind={self.kind!r}) needs windows of at least "
                f"{minimum} samples; the rows hold windows of length {length}. Use "
                f"SlidingWindows(window>={minimum}) (after Downsample, if any)."
            )
        # sktime takes an int seed only.
        rng = check_random_state(self.random_state)
        seed = int(rng.randint(np.iinfo(np.int32).max))
        rocket = cls(
            num_kernels=self.num_kernels,
            n_jobs=1 if self.n_jobs is None else self.n_jobs,
            random_state=seed,
        )
        # MultiRocket seeds numpy's global generator: keep the caller's stream.
        state = np.random.get_state()  # noqa: NPY002
        try:
            rocket.fit(np.concatenate(stacks, axis=0))
        finally:
            np.random.set_state(state)  # noqa: NPY002
        self.rocket_ = rocket
        self.window_length_ = length
        self.n_rocket_features_ = int(self._features(stacks[0][:1]).shape[1])

    def _features(self, windows):
        if windows.shape[2] != self.window_length_:
            raise ValueError(
                f"RocketFeatures was fitted on windows of length {self.window_length_}"
                f"; got windows of length {windows.shape[2]}."
            )
        return np.asarray(self.rocket_.transform(windows), dtype=float)

    def _row_features(self, X, stacks, side):
        features = self._features(np.concatenate(stacks, axis=0))
        return np.split(features, np.cumsum([len(s) for s in stacks])[:-1])

    def _feature_names(self, incoming=None):
        return [f"rocket{i}" for i in range(self.n_rocket_features_)]

    def stream(self):
        """The streaming form (see :meth:`WindowContext.stream`).

        Returns
        -------
        stream : object
            With ``reset()`` and ``push(stack, side, *, new_instance,
            context)``, appending the features of the window.
        """
        check_is_fitted(self)
        return _RocketStream(self)


class _RocketStream:
    def __init__(self, step):
        self.step = step

    def reset(self):
        pass

    def push(self, stack, side, *, new_instance, context):
        f = self.step._features(np.asarray(stack, dtype=float))
        return f if side is None else np.concatenate([side, f], axis=1)
