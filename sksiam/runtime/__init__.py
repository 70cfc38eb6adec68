"""Runtime monitoring: a fitted pipeline run on a stream of kinematics frames."""

from ._monitor import (
    MonitorEvent,
    NonFiniteFrameWarning,
    RuntimeMonitor,
    events_to_frame,
)

__all__ = [
    "MonitorEvent",
    "NonFiniteFrameWarning",
    "RuntimeMonitor",
    "events_to_frame",
]
