"""Validation helpers and the data containers shared by every sksiam step."""

from ._layout import (
    BLOCK_FIELDS,
    BLOCK_SIZE,
    KINEMATICS_FEATURE_NAMES,
    MANIPULATORS,
    block_slice,
)
from ._sorting import natural_sort_key
from ._windows import (
    KINEMATICS,
    SIDE_FEATURES,
    add_side_features,
    check_side_features,
    check_windows,
    get_sequences,
    replace_sequences,
    side_feature_names,
    window_rows,
)

__all__ = [
    "BLOCK_FIELDS",
    "BLOCK_SIZE",
    "KINEMATICS_FEATURE_NAMES",
    "MANIPULATORS",
    "block_slice",
    "KINEMATICS",
    "SIDE_FEATURES",
    "add_side_features",
    "check_side_features",
    "check_windows",
    "natural_sort_key",
    "side_feature_names",
    "get_sequences",
    "replace_sequences",
    "window_rows",
]
