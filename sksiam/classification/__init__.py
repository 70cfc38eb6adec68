"""Final estimators of a sksiam pipeline, all following the window protocol."""

from ._base import BaseWindowClassifier, aggregate_rows
from ._dummy import TrivialWindowClassifier
from ._gesture import GestureClassifier
from ._neural import (
    CNNClassifier,
    InceptionTimeClassifier,
    LSTMClassifier,
    ResNetClassifier,
)
from ._siamese import SiameseVotingClassifier
from ._window import WindowClassifier, window_summary_features

__all__ = [
    "BaseWindowClassifier",
    "CNNClassifier",
    "GestureClassifier",
    "InceptionTimeClassifier",
    "LSTMClassifier",
    "ResNetClassifier",
    "SiameseVotingClassifier",
    "TrivialWindowClassifier",
    "WindowClassifier",
    "aggregate_rows",
    "window_summary_features",
]
