"""Side features per window: causal context, window statistics, instance history.

These steps come after :class:`~sksiam.transformations.SlidingWindows`. They
leave the window stacks as they are and append columns to the rows' side
features (the ``side_features`` column, see :mod:`sksiam.utils`), which every
detector that reads side features receives beside the windows.

Every feature of window ``k`` of a row depends only on windows ``0..k`` of that
row (and on the row's task and gesture), so the features are *causal*: at
runtime they are known when the window's last frame arrives. Each step has a
streaming form (:meth:`stream`) that the runtime monitor composes: it gets one
window at a time and whether a new gesture instance began with it, and gives
the same features as the batch transform.
"""

import warnings
from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from ..utils import (
    SIDE_FEATURES,
    add_side_features,
    check_side_features,
    check_windows,
    get_sequences,
    side_feature_names,
)
from ._base import _RowsOutputMixin, check_choices

__all__ = ["InstanceHistory", "WindowContext", "WindowStatistics"]

#: Offset of a row's first window within its gesture instance (optional column).
WINDOW_OFFSET = "window_offset"


def _stacks(X, name):
    """The window stacks of `X` (rows only: side features need a DataFrame)."""
    if isinstance(X, np.ndarray) and X.dtype != object:
        raise TypeError(
            f"{name} adds side features to rows of window stacks (a DataFrame with "
            "a 'kinematics' column or a list of (n_windows, n_channels, window) "
            f"arrays, as SlidingWindows makes); got a numeric array of shape "
            f"{X.shape}."
        )
    stacks = get_sequences(X, name="X")
    if not stacks:
        raise ValueError(f"{name}: X holds no rows.")
    for i, s in enumerate(stacks):
        if s.ndim != 3 or s.shape[0] == 0:
            raise ValueError(
                f"{name}: X row {i} holds an array of shape {s.shape}; expected a "
                "stack of windows (n_windows, n_channels, window). Put "
                f"{name} after SlidingWindows."
            )
    return stacks


class _SideTransformer(_RowsOutputMixin, TransformerMixin, BaseEstimator):
    """Base of the steps that append side features and keep rows as rows.

    Subclasses implement ``_fit_rows(X, stacks)``, ``_row_features(X, stacks,
    side)`` (a list of ``(n_windows, k)`` arrays) and ``_feature_names(incoming)``
    (the names of the features it appends, given the incoming ones);
    and ``stream()``. They always give a DataFrame of rows, so
    ``set_output`` (of :class:`_RowsOutputMixin`) changes nothing but is
    accepted, as a Pipeline's ``set_output`` needs.
    """

    def _fit_rows(self, X, stacks):
        pass

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Learn what the features need from the training rows.

        Parameters
        ----------
        X : DataFrame or list of window stacks
            Rows after :class:`~sksiam.transformations.SlidingWindows`.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted transformer.
        """
        stacks = _stacks(X, type(self).__name__)
        _, rows, _ = check_windows(stacks)
        self.n_channels_in_ = int(stacks[0].shape[1])
        side = check_side_features(X, rows)
        self.n_side_in_ = 0 if side is None else side.shape[1]
        self._fit_rows(X, stacks)
        return self

    def transform(self, X):
        """Append this step's features to the side features of every row.

        Parameters
        ----------
        X : DataFrame or list of window stacks
            Rows after :class:`~sksiam.transformations.SlidingWindows`.

        Returns
        -------
        Xt : DataFrame
            `X` (a list becomes a DataFrame) whose ``side_features`` column
            holds the old side features followed by this step's.
        """
        check_is_fitted(self)
        name = type(self).__name__
        stacks = _stacks(X, name)
        _, rows, _ = check_windows(stacks, n_channels=self.n_channels_in_)
        side = check_side_features(X, rows, n_side=self.n_side_in_)
        per_row = (
            [None] * len(stacks)
            if side is None
            # The stored arrays, at their own precision (checked above).
            else [np.asarray(a, dtype=float) for a in X[SIDE_FEATURES]]
        )
        return add_side_features(X, self._row_features(X, stacks, per_row))

    def get_feature_names_out(self, input_features=None):
        """Names of the side features after this step (old ones first).

        Parameters
        ----------
        input_features : array-like of str, default=None
            Names of the incoming side features; ``None`` means ``side0,
            side1, ...``.

        Returns
        -------
        names : ndarray of str objects
        """
        check_is_fitted(self)
        incoming = side_feature_names(input_features, self.n_side_in_, [])
        return side_feature_names(
            incoming, self.n_side_in_, self._feature_names(list(incoming))
        )

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.input_tags.three_d_array = True
        tags.requires_fit = True
        return tags


# ------------------------------------------------------------------ context


class WindowContext(_SideTransformer):
    """Causal context of every window: its place in the gesture and its labels.

    Adds, per window, what is known when its last frame arrives:

    * ``position``: windows since the gesture instance began (0 for the first
      window of a row, plus the row's ``window_offset`` column when X has
      one). Never the instance's total duration, which lies in the future at
      runtime.
    * for each column of `indicators` (e.g. ``"task"``, ``"gesture"``,
      ``"skill"``), one 0/1 indicator per category (by default the values
      seen in ``fit``); a value that is not a category gets all zeros, with
      a ``UserWarning`` naming it in ``transform``; a
      :class:`~sksiam.runtime.RuntimeMonitor` refuses at its start such a
      value of the context the caller fixes for the stream (a misspelt task
      or skill level) where the step saw every training row (before any
      router), the gesture excepted, which may be one outside the labelled
      gestures.

    Parameters
    ----------
    position : bool, default=True
        Add the position feature.
    indicators : tuple of str, default=()
        Columns of X to encode as indicators (known to the caller or the
        gesture classifier at runtime). A streaming monitor must be given
        each of them (other than the gesture) in its ``context``.
    categories : "auto" or dict, default="auto"
        ``"auto"``: the sorted values of each indicator column seen in
        ``fit``. A dict gives each indicator column its list of categories,
        so that the number and order of the features are fixed before
        ``fit`` (as :class:`~sklearn.preprocessing.OneHotEncoder`'s
        ``categories``); ``fit`` then refuses a value outside them.

    Attributes
    ----------
    categories_ : dict
        Column -> its categories, in feature order.
    n_channels_in_ : int
        Channels of the windows seen in ``fit``.
    n_side_in_ : int
        Side features the rows carried in ``fit``.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> from sksiam.transformations import WindowContext
    >>> X = pd.DataFrame({"kinematics": [np.zeros((3, 2, 4)), np.zeros((1, 2, 4))],
    ...                   "task": ["Suturing", "Needle_Passing"]})
    >>> Xt = WindowContext(indicators=("task",)).fit_transform(X)
    >>> Xt["side_features"][0].tolist()
    [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [2.0, 0.0, 1.0]]

    Fixed categories fix the features, whatever the rows hold:

    >>> ctx = WindowContext(indicators=("task",),
    ...                     categories={"task": ["Suturing", "Knot_Tying"]})
    >>> ctx.fit(X[:1]).get_feature_names_out().tolist()
    ['position', 'task=Suturing', 'task=Knot_Tying']
    """

    _parameter_constraints: dict = {
        "position": ["boolean"],
        "indicators": [tuple, list],
        "categories": [StrOptions({"auto"}), dict],
    }

    def __init__(self, position=True, indicators=(), categories="auto"):
        self.position = position
        self.indicators = indicators
        self.categories = categories

    def _fit_rows(self, X, stacks):
        cols = list(self.indicators)
        if not self.position and not cols:
            raise ValueError(
                "WindowContext(position=False, indicators=()) adds no feature; "
                "enable position or name indicator columns."
            )
        if cols:
            check_choices("WindowContext", "indicators", cols)
        if self.categories == "auto":
            self.categories_ = {c: sorted(set(self._column(X, c))) for c in cols}
            return
        self._check_categories(cols)
        self.categories_ = {c: list(self.categories[c]) for c in cols}
        for c in cols:
            values = self._column(X, c)
            known = np.isin(values, np.asarray(self.categories_[c], dtype=object))
            if not known.all():
                i = int(np.flatnonzero(~known)[0])
                raise ValueError(
                    f"WindowContext: X row {i} has {c}={values[i]!r}, which is not "
                    f"among the categories {self.categories_[c]} given for {c!r}."
                )

    def _check_categories(self, cols):
        """A list of distinct categories for each indicator column, no other key."""
        from sklearn.utils._param_validation import InvalidParameterError

        missing = [c for c in cols if c not in self.categories]
        if missing:
            raise ValueError(
                f"WindowContext: categories has no list for the indicator "
                f"column(s) {missing}; give one per column of indicators={cols}."
            )
        extra = [c for c in self.categories if c not in cols]
        if extra:
            raise InvalidParameterError(
                f"The 'categories' parameter of WindowContext names {extra}, which "
                f"are not indicator columns (indicators={tuple(cols)!r}); give a "
                "list for each indicator column and no other."
            )
        for c in cols:
            given = self.categories[c]
            if isinstance(given, str) or not isinstance(given, (list, tuple)):
                raise InvalidParameterError(
                    f"The 'categories' parameter of WindowContext must map {c!r} "
                    f"to a list of its values, e.g. ['Suturing', 'Needle_Passing']; "
                    f"got {given!r}."
                )
            check_choices("WindowContext", f"categories[{c!r}]", given)

    def _column(self, X, col):
        if not isinstance(X, pd.DataFrame) or col not in X.columns:
            raise ValueError(
                f"WindowContext(indicators={tuple(self.indicators)!r}) needs the "
                f"column {col!r} in X; got "
                + (
                    f"columns {list(X.columns)}"
                    if isinstance(X, pd.DataFrame)
                    else type(X).__name__
                )
                + "."
            )
        values = X[col].to_numpy(dtype=object)
        absent = pd.isna(values)
        if absent.any():
            # NaN is no category: sorting it fails, and it never equals itself.
            raise ValueError(
                f"WindowContext: X row {int(np.flatnonzero(absent)[0])} has no "
                f"{col!r} (a missing value); an indicator column needs a value in "
                "every row."
            )
        return values

    def _offsets(self, X, n):
        if not (isinstance(X, pd.DataFrame) and WINDOW_OFFSET in X.columns):
            return np.zeros(n)
        column = X[WINDOW_OFFSET]
        values = column.to_numpy(dtype=object)
        if pd.api.types.is_numeric_dtype(column) and not (
            pd.api.types.is_bool_dtype(column)
        ):
            a = column.to_numpy(dtype=float, na_value=np.nan)
            numbers = np.ones(len(a), dtype=bool)
        else:  # text, objects: each value a number or not
            numbers = np.array(
                [
                    isinstance(v, Real | np.number)
                    and not isinstance(v, bool | np.bool_)
                    for v in values
                ],
                dtype=bool,
            )
            a = np.where(numbers, values, np.nan).astype(float)
        # Windows of the instance before the row's first: a count.
        with np.errstate(invalid="ignore"):
            bad = ~numbers | ~np.isfinite(a) | (a < 0) | (a != np.floor(a))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"WindowContext: X row {i} has {WINDOW_OFFSET}={values[i]!r}; the "
                f"{WINDOW_OFFSET!r} column counts the instance's windows before "
                "the row's first, a whole number >= 0."
            )
        return a

    def _indicator_row(self, values):
        out = []
        for col in self.indicators:
            cats = self.categories_[col]
            out.extend(float(values.get(col) == c) for c in cats)
        return np.asarray(out, dtype=float)

    def _row_features(self, X, stacks, side):
        offsets = self._offsets(X, len(stacks))
        columns = {c: self._column(X, c) for c in self.indicators}
        unknown = {
            c: pd.unique(v[~np.isin(v, np.asarray(self.categories_[c], dtype=object))])
            for c, v in columns.items()
        }
        unknown = {c: v.tolist() for c, v in unknown.items() if len(v)}
        if unknown:
            warnings.warn(
                "WindowContext: values not seen in fit get all-zero indicators: "
                + "; ".join(
                    f"{c}={v[:5]}{' ...' if len(v) > 5 else ''} (known: "
                    f"{self.categories_[c]})"
                    for c, v in unknown.items()
                )
                + ".",
                UserWarning,
                stacklevel=4,
            )
        out = []
        for i, s in enumerate(stacks):
            parts = []
            if self.position:
                parts.append((offsets[i] + np.arange(len(s)))[:, None])
            ind = self._indicator_row({c: v[i] for c, v in columns.items()})
            parts.append(np.broadcast_to(ind, (len(s), len(ind))))
            out.append(np.concatenate(parts, axis=1))
        return out

    def _feature_names(self, incoming=None):
        names = ["position"] if self.position else []
        for col in self.indicators:
            names += [f"{col}={c}" for c in self.categories_[col]]
        return names

    def stream(self):
        """The streaming form: one window at a time, as the runtime monitor needs.

        Returns
        -------
        stream : object
            With ``reset()`` and ``push(stack, side, *, new_instance,
            context)`` returning the side features of the window.

        Examples
        --------
        >>> import numpy as np
        >>> from sksiam.transformations import WindowContext
        >>> ctx = WindowContext().fit([np.zeros((2, 1, 3))])
        >>> s = ctx.stream()
        >>> [s.push(np.zeros((1, 1, 3)), None, new_instance=n, context={}).tolist()
        ...  for n in (True, False, True)]
        [[[0.0]], [[1.0]], [[0.0]]]
        """
        check_is_fitted(self)
        return _ContextStream(self)


class _ContextStream:
    def __init__(self, step):
        self.step = step
        self.reset()

    def reset(self):
        self.count = -1

    def check_context(self, context):
        """Raise, naming them, if `context` lacks indicator columns."""
        missing = [c for c in self.step.indicators if c not in context]
        if missing:
            raise ValueError(
                f"WindowContext encodes {missing} as indicators, but the "
                f"stream's context has no value for them (it has "
                f"{sorted(context)}): give them as context, e.g. "
                f"RuntimeMonitor(..., context={{{missing[0]!r}: ...}})."
            )

    def check_values(self, context):
        """Raise, naming it, if a fixed context value was not seen in fit.

        For a step that saw every training row (not one routed key's rows).
        The gesture may change with every window (and be one the detector
        never saw, outside the labelled gestures): only the values the
        caller gives for the whole stream are checked.
        """
        for col in self.step.indicators:
            value = context.get(col)
            if col == "gesture" or value is None:
                continue
            if value not in self.step.categories_[col]:
                raise ValueError(
                    f"WindowContext: the context gives {col}={value!r}, which is "
                    f"not among the values seen in fit {self.step.categories_[col]}"
                    "; its indicators would all be zero."
                )

    def unseen(self, column, value):
        """Whether `value` of the indicator `column` was not seen in fit."""
        return column in self.step.indicators and (
            value not in self.step.categories_[column]
        )

    def push(self, stack, side, *, new_instance, context):
        if self.count < 0:
            self.check_context(context)
        self.count = 0 if (new_instance or self.count < 0) else self.count + 1
        parts = [] if side is None else [np.asarray(side, dtype=float)]
        if self.step.position:
            parts.append(np.array([[float(self.count)]]))
        parts.append(self.step._indicator_row(context)[None])
        return np.concatenate(parts, axis=1)


# --------------------------------------------------------------- statistics

#: Statistics of :class:`WindowStatistics`, in output order.
STATISTICS = (
    "mean",
    "std",
    "min",
    "max",
    "change",
    "slope",
    "path",
    "jerk",
    "turns",
    "q10",
    "q50",
    "q90",
)


def window_statistics(windows, stats=STATISTICS):
    """Per-window, per-channel statistics beyond mean and standard deviation.

    Parameters
    ----------
    windows : ndarray of shape (n_windows, n_channels, window)
        Windows.
    stats : sequence of str, default=STATISTICS
        Which statistics, among ``"mean"``, ``"std"``, ``"min"``, ``"max"``,
        ``"change"`` (last minus first sample), ``"slope"`` (least-squares
        slope per sample), ``"path"`` (summed absolute change: path length
        of a position, amount of motion of an angle), ``"jerk"`` (mean
        absolute second difference), ``"turns"`` (sign changes between
        consecutive sample-to-sample differences, e.g. gripper open/close
        events; a flat step between two moves, a repeated value, breaks the
        count: ``0, 1, 1, 0`` has none, ``0, 1, 0`` one), ``"q10"``,
        ``"q50"``, ``"q90"`` (quantiles).

    Returns
    -------
    features : ndarray of shape (n_windows, len(stats) * n_channels)
        Grouped by statistic, channels within.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.transformations import window_statistics
    >>> w = np.array([[[0.0, 1.0, 0.0, 1.0]]])
    >>> window_statistics(w, ("change", "path", "turns")).tolist()
    [[1.0, 3.0, 2.0]]
    """
    windows = np.asarray(windows, dtype=float)
    length = windows.shape[2]
    d = np.diff(windows, axis=2)
    out = []
    for stat in stats:
        if stat == "mean":
            f = windows.mean(axis=2)
        elif stat == "std":
            f = windows.std(axis=2)
        elif stat == "min":
            f = windows.min(axis=2)
        elif stat == "max":
            f = windows.max(axis=2)
        elif stat == "change":
            f = windows[:, :, -1] - windows[:, :, 0]
        elif stat == "slope":
            t = np.arange(length) - (length - 1) / 2
            tt = float(t @ t)
            # One sample has no slope (0); two or more the least-squares one.
            f = windows @ t / (tt if tt > 0 else 1.0)
        elif stat == "path":
            f = np.abs(d).sum(axis=2)
        elif stat == "jerk":
            dd = np.diff(d, axis=2)
            f = np.abs(dd).mean(axis=2) if dd.shape[2] else np.zeros(windows.shape[:2])
        elif stat == "turns":
            s = np.sign(d)
            f = (s[:, :, 1:] * s[:, :, :-1] < 0).sum(axis=2).astype(float)
        elif stat in ("q10", "q50", "q90"):
            f = np.percentile(windows, int(stat[1:]), axis=2)
        else:
            raise ValueError(f"Unknown statistic {stat!r}; use some of {STATISTICS}.")
        out.append(f)
    return np.concatenate(out, axis=1)


class WindowStatistics(_SideTransformer):
    """Rich per-window statistics of every channel, as side features.

    See :func:`window_statistics` for the statistics. They are computed on
    each window alone (causal by construction).

    Parameters
    ----------
    stats : tuple of str or "all", default="all"
        Statistics to compute (see :data:`STATISTICS`).

    Attributes
    ----------
    n_channels_in_ : int
        Channels of the windows seen in ``fit``.
    n_side_in_ : int
        Side features the rows carried in ``fit``.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.transformations import WindowStatistics
    >>> X = [np.arange(8.0).reshape(1, 2, 4)]
    >>> Xt = WindowStatistics(stats=("mean", "path")).fit_transform(X)
    >>> Xt["side_features"][0].tolist()
    [[1.5, 5.5, 3.0, 3.0]]
    """

    _parameter_constraints: dict = {
        "stats": [StrOptions({"all"}), tuple, list],
    }

    def __init__(self, stats="all"):
        self.stats = stats

    def _stats(self):
        if self.stats == "all":
            return STATISTICS
        return tuple(check_choices("WindowStatistics", "stats", self.stats, STATISTICS))

    def _fit_rows(self, X, stacks):
        self._stats()

    def _row_features(self, X, stacks, side):
        stats = self._stats()
        return [window_statistics(s, stats) for s in stacks]

    def _feature_names(self, incoming=None):
        return [
            f"{stat}_c{c}" for stat in self._stats() for c in range(self.n_channels_in_)
        ]

    def stream(self):
        """The streaming form (see :meth:`WindowContext.stream`).

        Returns
        -------
        stream : object
            With ``reset()`` and ``push(stack, side, *, new_instance,
            context)``.
        """
        check_is_fitted(self)
        return _StatisticsStream(self)


class _StatisticsStream:
    def __init__(self, step):
        self.stats = step._stats()

    def reset(self):
        pass

    def push(self, stack, side, *, new_instance, context):
        f = window_statistics(stack, self.stats)
        return f if side is None else np.concatenate([side, f], axis=1)


# ------------------------------------------------------------------ history

_AGGREGATES = ("mean", "max", "min")


class InstanceHistory(_SideTransformer):
    """The gesture instance so far: side features aggregated over its windows.

    For window ``k`` of a row, each incoming side feature is aggregated over
    windows ``0..k`` of the row (a running mean, maximum or minimum), so that
    a detector sees how the instance has gone until now, not only the
    current window. Causal: nothing after window ``k`` is used. Put it after
    :class:`WindowStatistics` (and before :class:`WindowContext`, whose
    position needs no history).

    Parameters
    ----------
    aggregates : tuple of {"mean", "max", "min"}, default=("mean", "max")
        Running aggregates to append, each over every aggregated feature.
    last : int, default=None
        Aggregate only the last `last` incoming side features (e.g. ``1``
        for the score that :class:`~sksiam.compose.CrossFitScores` just
        appended: causal mean and max pooling of window scores); ``None``
        aggregates all of them.

    Attributes
    ----------
    n_channels_in_ : int
        Channels of the windows seen in ``fit``.
    n_side_in_ : int
        Side features the rows carried in ``fit`` (the ones aggregated).

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> from sksiam.transformations import InstanceHistory
    >>> X = pd.DataFrame({"kinematics": [np.zeros((3, 1, 2))],
    ...                   "side_features": [np.array([[1.0], [3.0], [2.0]])]})
    >>> InstanceHistory().fit_transform(X)["side_features"][0].tolist()
    [[1.0, 1.0, 1.0], [3.0, 2.0, 3.0], [2.0, 2.0, 3.0]]
    """

    _parameter_constraints: dict = {
        "aggregates": [tuple, list],
        "last": [Interval(Integral, 1, None, closed="left"), None],
    }

    def __init__(self, aggregates=("mean", "max"), last=None):
        self.aggregates = aggregates
        self.last = last

    def _first(self):
        """Index of the first aggregated side feature."""
        return 0 if self.last is None else self.n_side_in_ - self.last

    def _fit_rows(self, X, stacks):
        check_choices("InstanceHistory", "aggregates", self.aggregates, _AGGREGATES)
        if self.n_side_in_ == 0:
            raise ValueError(
                "InstanceHistory aggregates side features, but X carries none; put "
                "WindowStatistics (or another side-feature step) before it."
            )
        if self._first() < 0:
            raise ValueError(
                f"InstanceHistory(last={self.last}) aggregates the last {self.last} "
                f"side features, but X carries {self.n_side_in_}."
            )

    def _row_features(self, X, stacks, side):
        out = []
        for f in side:
            f = np.asarray(f, dtype=float)[:, self._first() :]
            parts = []
            for agg in self.aggregates:
                if agg == "mean":
                    parts.append(
                        np.cumsum(f, axis=0) / np.arange(1, len(f) + 1)[:, None]
                    )
                elif agg == "max":
                    parts.append(np.maximum.accumulate(f, axis=0))
                else:
                    parts.append(np.minimum.accumulate(f, axis=0))
            out.append(np.concatenate(parts, axis=1))
        return out

    def _feature_names(self, incoming=None):
        incoming = side_feature_names(incoming, self.n_side_in_, [])
        return [
            f"{agg}_so_far_{incoming[i]}"
            for agg in self.aggregates
            for i in range(self._first(), self.n_side_in_)
        ]

    def stream(self):
        """The streaming form (see :meth:`WindowContext.stream`).

        Returns
        -------
        stream : object
            With ``reset()`` and ``push(stack, side, *, new_instance,
            context)``; its running aggregates restart with every new
            instance.
        """
        check_is_fitted(self)
        return _HistoryStream(self)


class _HistoryStream:
    def __init__(self, step):
        self.aggregates = tuple(step.aggregates)
        self.first = step._first()
        self.reset()

    def reset(self):
        self.count, self.total, self.high, self.low = 0, None, None, None

    def push(self, stack, side, *, new_instance, context):
        f = np.asarray(side, dtype=float)[0, self.first :]
        if new_instance or self.count == 0:
            self.count, self.total, self.high, self.low = 0, np.zeros_like(f), f, f
        self.count += 1
        # The same float operations, in the same order, as np.cumsum in batch.
        self.total = self.total + f
        self.high, self.low = np.maximum(self.high, f), np.minimum(self.low, f)
        values = {"mean": self.total / self.count, "max": self.high, "min": self.low}
        new = np.concatenate([values[a] for a in self.aggregates])
        return np.concatenate([side, new[None]], axis=1)
