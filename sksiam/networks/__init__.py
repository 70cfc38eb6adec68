"""The paper's networks and modern time-series networks as pure torch modules.

No scikit-learn here.
"""

from ._modules import (
    CNNEncoder,
    CNNNet,
    InceptionEncoder,
    InceptionNet,
    LSTMEncoder,
    LSTMNet,
    MLPHead,
    ResNetEncoder,
    ResNetNet,
    SiameseNet,
)

__all__ = [
    "CNNEncoder",
    "CNNNet",
    "InceptionEncoder",
    "InceptionNet",
    "LSTMEncoder",
    "LSTMNet",
    "MLPHead",
    "ResNetEncoder",
    "ResNetNet",
    "SiameseNet",
]
