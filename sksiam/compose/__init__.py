"""Meta-estimators that compose sksiam models: routing, ensembles, thresholds."""

from ._ensemble import WindowStackingClassifier, WindowVotingClassifier
from ._router import SETUPS, GestureRouter, UnknownKeyWarning
from ._scores import CrossFitScores
from ._threshold import WindowThresholdClassifierCV

__all__ = [
    "SETUPS",
    "CrossFitScores",
    "GestureRouter",
    "UnknownKeyWarning",
    "WindowStackingClassifier",
    "WindowThresholdClassifierCV",
    "WindowVotingClassifier",
]
