"""The paper's networks as pure torch modules (no scikit-learn here)."""

from ._modules import CNNEncoder, CNNNet, LSTMEncoder, LSTMNet, MLPHead, SiameseNet

__all__ = ["CNNEncoder", "CNNNet", "LSTMEncoder", "LSTMNet", "MLPHead", "SiameseNet"]
