"""Input handling shared by the sksiam transformers.

Every transformer accepts two kinds of input:

* *rows*: a DataFrame with a ``kinematics`` column, or a list (or 1-D object
  array) of per-row arrays. Each row is transformed on its own and the output
  has one row per input row; a DataFrame keeps every other column.
* *a numeric array* (what scikit-learn's own tools pass): a 2-D array is **one
  sequence** of shape ``(n_frames, n_channels)``, its rows being frames; a
  3-D array, where a transformer accepts window stacks, is one stack of shape
  ``(n_windows, n_channels, window)``. A DataFrame without a ``kinematics``
  column whose columns are all numeric is such a 2-D array with named
  channels. The output is a numeric array.

In both shapes the channel axis is axis 1, so "channels" means the same thing
for sequences and for window stacks.

Every transformer accepts ``set_output(transform="pandas")`` and honours
``sklearn.set_config(transform_output="pandas")``: rows stay rows (a DataFrame
of rows is pandas output already), one numeric sequence comes out as a
DataFrame of frames (see :meth:`_RowsOutputMixin.set_output`).
"""

import functools

import numpy as np
import pandas as pd
from scipy import sparse
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context
from sklearn.utils._param_validation import StrOptions, validate_params
from sklearn.utils._set_output import _get_output_config
from sklearn.utils.validation import check_is_fitted, validate_data

from ..utils import KINEMATICS, SIDE_FEATURES, get_sequences, replace_sequences

__all__ = []

_SHAPE_NAMES = {
    2: "a sequence of shape (n_frames, n_channels)",
    3: "a stack of windows of shape (n_windows, n_channels, window)",
}


def _is_numeric_input(X):
    """Whether `X` is a numeric array (one sequence) rather than rows."""
    if isinstance(X, pd.DataFrame):
        if KINEMATICS in X.columns:
            return False
        if X.shape[1] > 0 and all(pd.api.types.is_numeric_dtype(dt) for dt in X.dtypes):
            return True
        # Neither rows nor numbers: let get_sequences say what is expected.
        get_sequences(X)
    if sparse.issparse(X):
        # validate_data will say that sparse input is not supported.
        return True
    if isinstance(X, (list, tuple)):
        # Rows are 2-D or 3-D, so a list of 1-D lists is a nested 2-D array.
        try:
            return len(X) > 0 and all(np.ndim(x) == 1 for x in X)
        except ValueError:
            return False
    if hasattr(X, "__array__"):
        X = np.asarray(X)
        if X.dtype == object and X.ndim == 2:
            _check_object_numbers(X)
        # A 1-D object array holds rows; a 2-D object array holds numbers.
        return X.dtype != object or X.ndim >= 2
    return False


def _check_object_numbers(X):
    """Refuse a 2-D object array that holds text or arrays, not numbers.

    Such an array is most often ``DataFrame.to_numpy()`` of the rows of
    ``load_jigsaws`` (text columns and a column of arrays), which has lost
    the column names that say where the kinematics are.
    """
    for (i, j), v in np.ndenumerate(X):
        # Text and arrays are the rows' columns; other objects are left to
        # numpy's own conversion error, as scikit-learn's checks expect.
        if isinstance(v, str) or np.ndim(v) > 0:
            shown = f"an array of shape {np.shape(v)}" if np.ndim(v) else repr(v)
            raise TypeError(
                f"X is a 2-D array of objects of shape {X.shape} whose cell "
                f"[{i}, {j}] is {shown}, not a number. For rows of kinematics "
                f"pass the DataFrame itself (load_jigsaws's, with its "
                f"{KINEMATICS!r} column), not DataFrame.to_numpy(), or a list "
                "of (n_frames, n_channels) arrays."
            )


def check_choices(owner, param, values, valid=None):
    """A parameter naming several choices: non-empty, distinct, among `valid`.

    For the tuple parameters whose entries the constraints of
    ``_parameter_constraints`` cannot check (``stats``, ``aggregates``,
    ``manipulators``, ``indicators``); raises scikit-learn's
    ``InvalidParameterError`` naming the parameter, as the constraints do.
    `valid=None` accepts any entries (column names).
    """
    from sklearn.utils._param_validation import InvalidParameterError

    values = list(values)
    unknown = [] if valid is None else [v for v in values if v not in valid]
    twice = sorted({str(v) for v in values if values.count(v) > 1})
    if not values or unknown or twice:
        among = "" if valid is None else f" among {list(valid)}"
        problem = (
            "it is empty"
            if not values
            else f"{unknown} unknown"
            if unknown
            else f"{twice} named twice"
        )
        raise InvalidParameterError(
            f"The {param!r} parameter of {owner} must be a non-empty sequence of "
            f"distinct names{among}; got {tuple(values)!r}: {problem}."
        )
    return values


def _first_nonfinite(a):
    """Index along axis 0 of the first non-finite entry of `a`, or None."""
    bad = ~np.isfinite(a.reshape(len(a), -1)).all(axis=1)
    return int(np.flatnonzero(bad)[0]) if bad.any() else None


_OUTPUTS = ("default", "pandas")


def _output_container(estimator):
    """The output container: set_output's choice, else sklearn's global one."""
    dense = _get_output_config("transform", estimator)["dense"]
    if dense not in _OUTPUTS:
        raise ValueError(
            f"{type(estimator).__name__}: transform output {dense!r} (set_output or "
            "sklearn.set_config(transform_output=...)) is not supported; its rows "
            "hold one array per cell, which only pandas stores: use 'default' or "
            "'pandas'."
        )
    return dense


def _as_output(estimator, X, Xt):
    """`Xt`, the output of transform on `X`, in the configured container.

    Rows pass as they are: a DataFrame of rows is pandas output already, and a
    list of rows stays a list (the container sksiam's streaming stages pass
    and index). Only numbers, from one numeric sequence, become a DataFrame.
    """
    pandas = _output_container(estimator) == "pandas"
    if not pandas or not isinstance(Xt, np.ndarray) or Xt.dtype == object:
        return Xt
    if Xt.ndim != 2:
        raise ValueError(
            f"{type(estimator).__name__}: pandas output needs a table, but one "
            f"numeric sequence gives an array of shape {Xt.shape}; pass rows (a "
            "DataFrame with a 'kinematics' column) or use "
            "set_output(transform='default')."
        )
    # A frame per row, as sklearn's transformers give, with the input's index
    # when the output keeps the input's frames.
    same_rows = isinstance(X, pd.DataFrame) and len(X) == len(Xt)
    return pd.DataFrame(
        Xt,
        columns=estimator.get_feature_names_out(),
        index=X.index if same_rows else None,
        copy=False,
    )


def _wrap_output(method):
    @functools.wraps(method)
    def wrapped(self, X, *args, **kwargs):
        return _as_output(self, X, method(self, X, *args, **kwargs))

    return wrapped


class _RowsOutputMixin:
    """``set_output`` for steps whose output is rows of per-row arrays.

    scikit-learn's own output wrapping is switched off (it would flatten rows
    into a feature table); ``transform`` and ``fit_transform`` defined by a
    subclass are wrapped here instead, following ``set_output`` or
    ``sklearn.set_config(transform_output=...)``.
    """

    def __init_subclass__(cls, auto_wrap_output_keys=None, **kwargs):
        super().__init_subclass__(auto_wrap_output_keys=auto_wrap_output_keys, **kwargs)
        for name in ("transform", "fit_transform"):
            if name in cls.__dict__:
                setattr(cls, name, _wrap_output(cls.__dict__[name]))

    @validate_params(
        {"transform": [StrOptions(set(_OUTPUTS)), None]},
        prefer_skip_nested_validation=True,
    )
    def set_output(self, *, transform=None):
        """Set the output container of ``transform`` and ``fit_transform``.

        Rows (a DataFrame with a ``kinematics`` column, one array per
        cell) come out as rows under either setting: a DataFrame of rows is
        pandas output already. The setting decides what one numeric sequence
        (what scikit-learn's own tools pass) gives.

        Parameters
        ----------
        transform : {"default", "pandas"}, default=None
            - ``"default"``: the output follows the input: a DataFrame of rows
              gives a DataFrame of rows, a list of rows a list (the steps that
              add side features give a DataFrame, which alone carries them),
              one numeric sequence a numeric array.
            - ``"pandas"``: as ``"default"`` for rows; one numeric sequence
              gives a DataFrame of frames whose columns are
              ``get_feature_names_out()`` (with the input's index when the
              output keeps the input's frames). A numeric window stack (one
              sequence through ``SlidingWindows``) is no table and raises a
              ValueError.
            - ``None``: unchanged.

            ``"polars"`` is not supported: a cell of a row holds an array.
            Without a call, ``sklearn.set_config(transform_output=...)``
            decides, as for scikit-learn's transformers.

        Returns
        -------
        self : estimator instance
            The transformer.
        """
        if transform is not None:
            if not hasattr(self, "_sklearn_output_config"):
                self._sklearn_output_config = {}
            self._sklearn_output_config["transform"] = transform
        return self


class _RowTransformer(_RowsOutputMixin, TransformerMixin, BaseEstimator):
    """Base of the transformers that map each row to one new row.

    Subclasses set ``_row_ndims`` (the array dimensions a row may have) and
    call :meth:`_validate_rows` in ``fit`` and ``transform``; ``set_output``
    comes from :class:`_RowsOutputMixin`.
    """

    _row_ndims = (2,)

    def _where(self, X, i, kind):
        if kind == "array":
            what = "sequence" if np.ndim(X) == 2 else "window stack"
            return f"X (one {what} of shape {np.shape(X)})"
        if isinstance(X, pd.DataFrame) and X.index[i] != i:
            return f"X row {i} (index {X.index[i]!r})"
        return f"X row {i}"

    def _check_row_channels(self, n_channels, where):
        """Hook: raise if a row's channel count is not acceptable."""

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Record the channel count of `X` (the transformation itself is stateless).

        Parameters
        ----------
        X : DataFrame with a ``kinematics`` column, list of arrays, or ndarray
            Rows of sequences ``(n_frames, n_channels)``, or one sequence.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted transformer.
        """
        arrays, where, _ = self._validate_rows(X, reset=True)
        self._check_finite(arrays, where)
        return self

    def get_feature_names_out(self, input_features=None):
        """Channel names, unchanged.

        Parameters
        ----------
        input_features : array-like of str or None, default=None
            Input channel names; ``None`` means ``feature_names_in_`` if
            defined, else ``x0, x1, ...``.

        Returns
        -------
        feature_names_out : ndarray of str objects
            The channel names; after side-feature steps in a Pipeline, which
            hands on the names of the side features, those names (the step
            passes the side features through unchanged).
        """
        n_side = getattr(self, "_n_side_seen", 0)
        if (
            input_features is not None
            and n_side
            and len(input_features) == n_side != self.n_channels_in_
        ):
            return np.asarray(input_features, dtype=object)
        return self._channel_names_in(input_features)

    def _validate_rows(self, X, *, reset):
        """Validate `X`; return its arrays, a row describer and the input kind.

        Returns
        -------
        arrays : list of ndarray (float64)
            One array per row (a single one for numeric input).
        where : callable
            ``where(i)`` describes row ``i`` for error messages.
        kind : {"rows", "array"}
            Kind of input, for :meth:`_wrap`.
        """
        name = type(self).__name__
        if _is_numeric_input(X):
            kind = "array"
            X = validate_data(
                self,
                X,
                reset=reset,
                allow_nd=3 in self._row_ndims,
                ensure_all_finite=False,
                dtype=np.float64,
            )
            arrays = [X]
        else:
            kind = "rows"
            if reset:
                # A container of rows has no sklearn feature count: the channel
                # count is n_channels_in_.
                for attr in ("n_features_in_", "feature_names_in_"):
                    if hasattr(self, attr):
                        delattr(self, attr)
            arrays = get_sequences(X)
            if len(arrays) == 0:
                raise ValueError(f"{name}: X holds no rows.")
        expected = " or ".join(_SHAPE_NAMES[d] for d in self._row_ndims)
        for i, a in enumerate(arrays):
            if a.ndim not in self._row_ndims:
                hint = ""
                if a.ndim == 3 and name == "SlidingWindows":
                    hint = " The rows already hold windows: apply SlidingWindows once."
                elif a.ndim == 3:
                    hint = f" Put {name} before SlidingWindows."
                raise ValueError(
                    f"{name}: {self._where(X, i, kind)} holds an array of shape "
                    f"{a.shape}; expected {expected}.{hint}"
                )
            if a.shape[0] == 0:
                raise ValueError(
                    f"{name}: {self._where(X, i, kind)} holds no "
                    f"{'frame' if a.ndim == 2 else 'window'} (shape {a.shape})."
                )
            self._check_row_channels(a.shape[1], self._where(X, i, kind))
            n_expected = arrays[0].shape[1] if reset else self.n_channels_in_
            if a.shape[1] != n_expected:
                seen = (
                    f"row 0 has {n_expected}"
                    if reset
                    else f"{name} was fitted on {n_expected}"
                )
                raise ValueError(
                    f"{name}: {self._where(X, i, kind)} has {a.shape[1]} channels "
                    f"(axis 1 of shape {a.shape}), but {seen}; every row must have "
                    "the same channels."
                )
        if reset:
            self.n_channels_in_ = int(arrays[0].shape[1])
            # Side features the rows carried (passed through by channel steps),
            # so that the names a Pipeline hands on can be told apart.
            side = X.get(SIDE_FEATURES) if isinstance(X, pd.DataFrame) else None
            first = None if side is None else side.iloc[0]
            self._n_side_seen = 0 if first is None else int(np.shape(first)[1])
        return arrays, (lambda i: self._where(X, i, kind)), kind

    def _check_finite(self, arrays, where, columns=None):
        """Raise naming the first row and frame holding NaN or infinity."""
        for i, a in enumerate(arrays):
            sub = a if columns is None else a[:, columns]
            k = _first_nonfinite(sub)
            if k is not None:
                unit = "frame" if a.ndim == 2 else "window"
                raise ValueError(
                    f"{type(self).__name__}: {where(i)} contains NaN or infinity "
                    f"(first at {unit} {k}); clean or impute the kinematics first."
                )

    @staticmethod
    def _wrap(X, outputs, kind):
        """Put `outputs` in a container of the same kind as `X`."""
        if kind == "array":
            return outputs[0]
        return replace_sequences(X, outputs)

    def _channel_names_in(self, input_features):
        """Validated channel names of the input (sklearn's x0, x1, ... default)."""
        check_is_fitted(self)
        n = self.n_channels_in_
        if input_features is None:
            if hasattr(self, "feature_names_in_"):
                return np.asarray(self.feature_names_in_, dtype=object)
            return np.asarray([f"x{i}" for i in range(n)], dtype=object)
        names = np.asarray(input_features, dtype=object)
        if names.ndim != 1 or len(names) != n:
            raise ValueError(
                f"input_features should have length equal to the {n} input channels "
                f"{type(self).__name__} was fitted on; got {len(names)} names."
            )
        if hasattr(self, "feature_names_in_") and not np.array_equal(
            names, self.feature_names_in_
        ):
            raise ValueError("input_features is not equal to feature_names_in_")
        return names
