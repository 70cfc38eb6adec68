"""JIGSAWS cross-validation splitters: leave one supertrial / one surgeon out."""

import numpy as np
import pandas as pd
from sklearn.model_selection import LeaveOneGroupOut
from sklearn.utils import indexable
from sklearn.utils.validation import _num_samples

__all__ = ["LeaveOneSupertrialOut", "LeaveOneUserOut"]


class _LeaveOneColumnOut(LeaveOneGroupOut):
    """Leave one group out, the groups read from a column of `X` by default."""

    #: Column of the DataFrame that holds every row's group.
    _column = None

    def _groups(self, X, groups):
        """Explicit `groups` if given, else the ``_column`` column of `X`."""
        name = type(self).__name__
        if groups is not None:
            groups = np.asarray(groups)
            if groups.ndim != 1:
                raise ValueError(
                    f"{name}: groups must be 1-D (one group per row); got shape "
                    f"{groups.shape}."
                )
            if X is not None and len(groups) != _num_samples(X):
                raise ValueError(
                    f"{name}: X has {_num_samples(X)} rows but groups has "
                    f"{len(groups)} entries; give one group per row."
                )
            source = "groups"
        elif isinstance(X, pd.DataFrame) and self._column in X.columns:
            groups = X[self._column].to_numpy()
            if groups.ndim != 1:
                raise ValueError(
                    f"{name}: X has {groups.shape[1]} columns named "
                    f"{self._column!r}; keep one."
                )
            source = f"column {self._column!r} of X"
        else:
            got = (
                f"a DataFrame with columns {list(X.columns)[:10]}"
                if isinstance(X, pd.DataFrame)
                else f"X of type {type(X).__name__}"
            )
            raise ValueError(
                f"{name} needs the {self._column} of every row: give X as a "
                f"DataFrame with a {self._column!r} column (as "
                "sksiam.datasets.load_jigsaws returns), or pass groups= (or "
                "params={'groups': ...} when metadata routing is enabled); got "
                f"{got} and no groups."
            )
        missing = pd.isna(groups)
        if missing.any():
            raise ValueError(
                f"{name}: {source} has a missing value (first in row "
                f"{int(np.flatnonzero(missing)[0])}); every row needs its "
                f"{self._column}."
            )
        return groups

    def split(self, X, y=None, groups=None):
        """Generate indices to split data into training and test set.

        Parameters
        ----------
        X : DataFrame or array-like of shape (n_samples, ...)
            Rows (gesture instances). Without `groups`, a DataFrame whose
            group column gives every row's group.
        y : array-like of shape (n_samples,), default=None
            Always ignored, exists for API compatibility.
        groups : array-like of shape (n_samples,), default=None
            Group of every row; overrides the column of `X` when given.

        Yields
        ------
        train : ndarray
            The training set indices (positions) for that split.
        test : ndarray
            The testing set indices (positions) for that split.
        """
        X, y = indexable(X, y)
        return super().split(X, y, self._groups(X, groups))

    def get_n_splits(self, X=None, y=None, groups=None):
        """Return the number of splits: the number of distinct groups.

        Parameters
        ----------
        X : DataFrame, default=None
            Rows; read for its group column when `groups` is None.
        y : object, default=None
            Always ignored, exists for API compatibility.
        groups : array-like of shape (n_samples,), default=None
            Group of every row; overrides the column of `X` when given.

        Returns
        -------
        n_splits : int
            Number of distinct groups.
        """
        return len(np.unique(self._groups(X, groups)))


class LeaveOneSupertrialOut(_LeaveOneColumnOut):
    """Leave-One-SuperTrial-Out (LOSO) cross-validator of JIGSAWS.

    A JIGSAWS supertrial gathers the trials with the same number (the i-th
    repetition of the task by every surgeon). Each fold holds out all rows
    of one supertrial and trains on the others: 5 folds on JIGSAWS. This is
    the evaluation protocol of Li et al. (ICRA 2022).

    The supertrial of every row comes from `groups` when given, else from the
    ``supertrial`` column of `X` (a DataFrame as returned by
    :func:`sksiam.datasets.load_jigsaws`). Reading the column lets the
    splitter work with no extra argument in
    :func:`~sklearn.model_selection.cross_val_score` and as the ``cv`` of a
    :class:`~sklearn.model_selection.GridSearchCV` nested inside another
    cross-validation: the inner search receives the training-fold DataFrame
    and reads its column. Explicit groups are not passed on to such an inner
    search, which reads the column, as long as scikit-learn's metadata routing
    is off. With routing on (``sklearn.set_config(enable_metadata_routing=
    True)``), ``params={"groups": ...}`` given to the outer tool reaches every
    splitter that requests groups, this one inside an inner search included,
    which then splits by those groups: there, pass no groups and let each
    splitter read its column.

    Folds come in sorted order of the supertrial held out.

    See Also
    --------
    LeaveOneUserOut : Hold out one surgeon at a time.
    sklearn.model_selection.LeaveOneGroupOut : The general splitter.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.model_selection import LeaveOneSupertrialOut
    >>> X = pd.DataFrame({"supertrial": [1, 2, 1, 3, 2]})
    >>> cv = LeaveOneSupertrialOut()
    >>> cv.get_n_splits(X)
    3
    >>> for train, test in cv.split(X):
    ...     print(train, test)
    [1 3 4] [0 2]
    [0 2 3] [1 4]
    [0 1 2 4] [3]
    """

    _column = "supertrial"


class LeaveOneUserOut(_LeaveOneColumnOut):
    """Leave-One-User-Out (LOUO) cross-validator of JIGSAWS.

    Each fold holds out all rows of one surgeon (user) and trains on the
    others: 8 folds on JIGSAWS (surgeons B to I). It measures how a detector
    generalises to a surgeon it has never seen.

    The surgeon of every row comes from `groups` when given, else from the
    ``surgeon`` column of `X` (a DataFrame as returned by
    :func:`sksiam.datasets.load_jigsaws`), so that it works with no extra
    argument in :func:`~sklearn.model_selection.cross_val_score` and as the
    ``cv`` of a nested :class:`~sklearn.model_selection.GridSearchCV`.

    Folds come in sorted order of the surgeon held out.

    See Also
    --------
    LeaveOneSupertrialOut : Hold out one supertrial at a time.
    sklearn.model_selection.LeaveOneGroupOut : The general splitter.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.model_selection import LeaveOneUserOut
    >>> X = pd.DataFrame({"surgeon": ["C", "B", "C", "D"]})
    >>> cv = LeaveOneUserOut()
    >>> cv
    LeaveOneUserOut()
    >>> [test.tolist() for _, test in cv.split(X)]
    [[1], [0, 2], [3]]
    """

    _column = "surgeon"
