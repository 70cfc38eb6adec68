"""Transformers that turn JIGSAWS kinematics into the paper's network inputs.

Each transformer keeps one output row per input row and, on a DataFrame,
replaces only the ``kinematics`` column::

    make_pipeline(EulerFeatures(), Downsample(2), SlidingWindows(30, 20),
                  ChannelStandardScaler(), classifier)
"""

from ._euler import EulerFeatures
from ._rocket import RocketFeatures
from ._scaling import ChannelStandardScaler
from ._side import (
    STATISTICS,
    InstanceHistory,
    WindowContext,
    WindowStatistics,
    window_statistics,
)
from ._windowing import Downsample, SlidingWindows, count_windows, window_starts

__all__ = [
    "ChannelStandardScaler",
    "InstanceHistory",
    "RocketFeatures",
    "STATISTICS",
    "WindowContext",
    "WindowStatistics",
    "window_statistics",
    "Downsample",
    "EulerFeatures",
    "SlidingWindows",
    "count_windows",
    "window_starts",
]
