"""Datasets: the JIGSAWS loader and a synthetic generator with the same layout.

Both return a :class:`~sklearn.utils.Bunch` whose ``frame`` has one row per
gesture instance and a ``kinematics`` column holding that instance's
``(n_frames, 76)`` array, the container that every sksiam step consumes.
"""

from ._common import ERROR_MODES, MissingKinematicsWarning, summarize
from ._jigsaws import get_data_home, load_jigsaws
from ._synthetic import make_surgical_kinematics

__all__ = [
    "ERROR_MODES",
    "MissingKinematicsWarning",
    "get_data_home",
    "load_jigsaws",
    "make_surgical_kinematics",
    "summarize",
]
