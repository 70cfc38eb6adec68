"""Validation helpers and the data containers shared by every sksiam step."""

from ._windows import (
    KINEMATICS,
    check_windows,
    get_sequences,
    replace_sequences,
    window_rows,
)

__all__ = [
    "KINEMATICS",
    "check_windows",
    "get_sequences",
    "replace_sequences",
    "window_rows",
]
