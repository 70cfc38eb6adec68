"""Runtime monitoring: a fitted pipeline run on a stream of kinematics frames."""

__all__ = [
    "MonitorEvent",
    "NonFiniteFrameWarning",
    "RuntimeMonitor",
    "events_to_frame",
]


def __getattr__(name):
    # Imported on first use, so that the ``sksiam monitor`` parser
    # (sksiam.runtime._cli) loads no torch when ``sksiam --help`` builds it.
    if name in __all__:
        from . import _monitor

        return getattr(_monitor, name)
    raise AttributeError(f"module 'sksiam.runtime' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *__all__])
