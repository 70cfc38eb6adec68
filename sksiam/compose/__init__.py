"""Meta-estimators that compose sksiam models: per-gesture routing."""

from ._ensemble import WindowStackingClassifier, WindowVotingClassifier
from ._router import SETUPS, GestureRouter, UnknownKeyWarning
from ._threshold import WindowThresholdClassifierCV

__all__ = [
    "SETUPS",
    "GestureRouter",
    "UnknownKeyWarning",
    "WindowStackingClassifier",
    "WindowThresholdClassifierCV",
    "WindowVotingClassifier",
]
