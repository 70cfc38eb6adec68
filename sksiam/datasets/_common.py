"""What load_jigsaws and make_surgical_kinematics share: columns, Bunch, summaries."""

import numpy as np
import pandas as pd
from sklearn.utils import Bunch
from sklearn.utils._param_validation import validate_params

from ..utils import KINEMATICS, KINEMATICS_FEATURE_NAMES, natural_sort_key

__all__ = [
    "ERROR_MODES",
    "MissingKinematicsWarning",
    "summarize",
]

#: The per-mode error columns, in frame order (see the DESCR of load_jigsaws for
#: which label files fill which column).
ERROR_MODES = (
    "error_multiple_attempts",
    "error_out_of_view",
    "error_needle_drop",
    "error_needle_position",
    "error_needle_curve",
)

#: Columns of ``bunch.frame`` before the error modes and the kinematics.
ID_COLUMNS = (
    "trial",
    "task",
    "surgeon",
    "supertrial",
    "skill",
    "gesture",
    "start",
    "end",
    "error",
)

FRAME_COLUMNS = ID_COLUMNS + ERROR_MODES + (KINEMATICS,)

TARGET_NAMES = np.array(["normal", "erroneous"])


class MissingKinematicsWarning(UserWarning):
    """Labelled trials whose kinematics file is missing were left out.

    Their label rows are in the ``missing`` frame of the returned Bunch. A
    ``UserWarning``: silence it with ``warnings.filterwarnings("ignore",
    category=MissingKinematicsWarning)``.
    """


def sort_rows(frame):
    """Rows sorted by task, trial, start; fresh RangeIndex."""
    return frame.sort_values(["task", "trial", "start"], kind="stable").reset_index(
        drop=True
    )


def empty_missing_frame():
    """An empty ``missing`` table with the frame's columns (no kinematics)."""
    return _set_dtypes(pd.DataFrame({c: [] for c in FRAME_COLUMNS[:-1]}))


def _set_dtypes(frame):
    for c in ("trial", "task", "surgeon", "skill", "gesture"):
        frame[c] = frame[c].astype("str")
    for c in ("supertrial", "start", "end", "error"):
        frame[c] = frame[c].astype(np.int64)
    for c in ERROR_MODES:
        frame[c] = frame[c].astype("Int8")
    return frame


def make_bunch(frame, trials, missing, descr):
    """Assemble the Bunch returned by both loaders.

    Parameters
    ----------
    frame : DataFrame
        Gesture instances with every column of ``FRAME_COLUMNS``.
    trials : dict of str -> ndarray
        Whole-trial kinematics.
    missing : DataFrame
        Label rows without kinematics (``FRAME_COLUMNS`` less ``kinematics``).
    descr : str
        The DESCR text.
    """
    frame = sort_rows(_set_dtypes(frame.loc[:, list(FRAME_COLUMNS)].copy()))
    missing = sort_rows(_set_dtypes(missing.loc[:, list(FRAME_COLUMNS[:-1])].copy()))
    return Bunch(
        frame=frame,
        data=frame.drop(columns="error"),
        target=frame["error"].copy(),
        target_names=TARGET_NAMES.copy(),
        feature_names=list(KINEMATICS_FEATURE_NAMES),
        error_modes=list(ERROR_MODES),
        trials=trials,
        missing=missing,
        DESCR=descr,
    )


@validate_params(
    # summarize names what data must be.
    {"data": "no_validation", "include_missing": ["boolean"]},
    prefer_skip_nested_validation=True,
)
def summarize(data, *, include_missing=True):
    """Count gesture instances and erroneous ones per task and gesture.

    Parameters
    ----------
    data : Bunch or DataFrame
        What :func:`load_jigsaws` or :func:`make_surgical_kinematics` return,
        or any DataFrame with ``task``, ``gesture`` and ``error`` columns (for
        example ``bunch.frame``).
    include_missing : bool, default=True
        When `data` is a Bunch, also count the label rows of ``data.missing``
        (instances whose trial has no kinematics), so that the counts match
        the label files, as in Table I of Li et al. (2022).

    Returns
    -------
    summary : DataFrame
        Indexed by (``task``, ``gesture``), gestures in natural order
        (G2 before G10), with columns ``instances``, ``erroneous``,
        ``percent_erroneous`` and ``without_kinematics`` (how many of the
        counted instances come from ``data.missing``).

    Examples
    --------
    >>> from sksiam.datasets import make_surgical_kinematics, summarize
    >>> bunch = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0)
    >>> table = summarize(bunch)
    >>> table.loc["Suturing"].head(2)
             instances  erroneous  percent_erroneous  without_kinematics
    gesture
    G1               4          2          50.000000                   0
    G2              15          4          26.666667                   0
    """
    if isinstance(data, Bunch):
        if "frame" not in data:
            raise ValueError(
                "summarize expects the Bunch of load_jigsaws or "
                f"make_surgical_kinematics; got a Bunch with keys {sorted(data)}."
            )
        parts = [data.frame.assign(_missing=0)]
        missing = data.get("missing")
        if include_missing and missing is not None and len(missing):
            parts.append(missing.assign(_missing=1))
        rows = pd.concat([p[["task", "gesture", "error", "_missing"]] for p in parts])
    elif isinstance(data, pd.DataFrame):
        lacking = [c for c in ("task", "gesture", "error") if c not in data.columns]
        if lacking:
            raise ValueError(
                f"summarize needs the columns 'task', 'gesture' and 'error'; the "
                f"DataFrame lacks {lacking}."
            )
        rows = data[["task", "gesture", "error"]].assign(_missing=0)
    else:
        raise TypeError(
            "summarize expects a Bunch from load_jigsaws/make_surgical_kinematics or "
            f"a DataFrame; got {type(data).__name__}."
        )
    rows = rows.assign(error=rows["error"].astype(np.int64))
    table = rows.groupby(["task", "gesture"], sort=False).agg(
        instances=("error", "size"),
        erroneous=("error", "sum"),
        without_kinematics=("_missing", "sum"),
    )
    table = table.astype(np.int64)
    table.insert(
        2, "percent_erroneous", 100.0 * table["erroneous"] / table["instances"]
    )
    order = table.index.to_frame(index=False)
    order = order.sort_values(["task", "gesture"], key=_sort_key, kind="stable")
    return table.loc[pd.MultiIndex.from_frame(order)]


def _sort_key(col):
    if col.name != "gesture":
        return col
    # Rank gestures in natural order; pandas sorts the ranks.
    ranks = {g: i for i, g in enumerate(sorted(set(col), key=natural_sort_key))}
    return col.map(ranks)
