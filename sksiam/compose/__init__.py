"""Meta-estimators that compose sksiam models: per-gesture routing."""

from ._ensemble import WindowStackingClassifier, WindowVotingClassifier
from ._router import SETUPS, GestureRouter, UnknownKeyWarning

__all__ = [
    "SETUPS",
    "GestureRouter",
    "UnknownKeyWarning",
    "WindowStackingClassifier",
    "WindowVotingClassifier",
]
