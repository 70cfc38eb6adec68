"""The paper's networks as plain torch modules.

Every module takes windows of shape ``(batch, n_channels, window)`` and sizes
its layers from ``n_channels`` and ``window``; nothing here knows about
scikit-learn or the JIGSAWS layout.
"""

import torch
from torch import nn

__all__ = [
    "CNNEncoder",
    "LSTMEncoder",
    "MLPHead",
    "CNNNet",
    "LSTMNet",
    "SiameseNet",
]


class CNNEncoder(nn.Module):
    """Two (or more) blocks of Conv1d -> ReLU -> MaxPool -> Dropout -> BatchNorm.

    Parameters
    ----------
    n_channels : int
        Input channels (kinematic features).
    window : int
        Window length in samples.
    conv_channels : tuple of int, default=(64, 128)
        Output channels of each block.
    kernel_size : int, default=5
        Convolution kernel size (no padding, as in the paper).
    pool : int, default=2
        Max-pooling size.
    dropout : float, default=0.2
        Dropout probability.

    Attributes
    ----------
    output_dim : int
        Size of the flattened output.

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import CNNEncoder
    >>> enc = CNNEncoder(26, 30)
    >>> enc(torch.zeros(4, 26, 30)).shape, enc.output_dim
    (torch.Size([4, 512]), 512)
    """

    def __init__(
        self,
        n_channels,
        window,
        conv_channels=(64, 128),
        kernel_size=5,
        pool=2,
        dropout=0.2,
    ):
        super().__init__()
        layers = []
        length, in_ch = window, n_channels
        for out_ch in conv_channels:
            length = (length - kernel_size + 1) // pool
            if length < 1:
                raise ValueError(
                    f"Windows of length {window} are too short for {len(conv_channels)}"
                    f" convolution blocks with kernel_size={kernel_size} and "
                    f"pool={pool}; use longer windows or a smaller kernel."
                )
            layers += [
                nn.Conv1d(in_ch, out_ch, kernel_size),
                nn.ReLU(),
                nn.MaxPool1d(pool),
                nn.Dropout(dropout),
                nn.BatchNorm1d(out_ch),
            ]
            in_ch = out_ch
        self.blocks = nn.Sequential(*layers)
        with torch.no_grad():
            was_training = self.training
            self.eval()
            self.output_dim = int(
                self.blocks(torch.zeros(1, n_channels, window)).numel()
            )
            self.train(was_training)

    def forward(self, x):
        return self.blocks(x).flatten(1)


class LSTMEncoder(nn.Module):
    """Stacked LSTM layers; all hidden states of the last layer, flattened.

    Initial states are zeros, so the output is a deterministic function of the
    input (the original code drew random initial states at every call).

    Parameters
    ----------
    n_channels : int
        Input channels.
    window : int
        Window length.
    hidden_sizes : tuple of int, default=(512, 128, 64)
        Hidden size of each LSTM layer.

    Attributes
    ----------
    output_dim : int
        ``window * hidden_sizes[-1]``.

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import LSTMEncoder
    >>> enc = LSTMEncoder(26, 30, hidden_sizes=(16, 8))
    >>> enc(torch.zeros(2, 26, 30)).shape
    torch.Size([2, 240])
    """

    def __init__(self, n_channels, window, hidden_sizes=(512, 128, 64)):
        super().__init__()
        sizes = [n_channels, *hidden_sizes]
        self.lstms = nn.ModuleList(
            nn.LSTM(a, b, batch_first=True)
            for a, b in zip(sizes[:-1], sizes[1:], strict=True)
        )
        self.output_dim = int(window * hidden_sizes[-1])

    def forward(self, x):
        h = x.transpose(1, 2)  # (batch, window, channels)
        for lstm in self.lstms:
            h, _ = lstm(h)  # zero initial states
        return h.flatten(1)


class MLPHead(nn.Module):
    """Fully connected layers with ReLU (and dropout), ending in raw logits.

    Parameters
    ----------
    in_features : int
        Input size.
    hidden_sizes : tuple of int, default=(256, 32, 16)
        Sizes of the hidden layers; one more linear layer maps to `n_outputs`.
    dropout : float, default=0.0
        Dropout after each hidden layer.
    n_outputs : int, default=1
        1 for a binary logit, the number of classes otherwise.

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import MLPHead
    >>> MLPHead(8, (4,))(torch.zeros(3, 8)).shape
    torch.Size([3, 1])
    """

    def __init__(
        self, in_features, hidden_sizes=(256, 32, 16), dropout=0.0, n_outputs=1
    ):
        super().__init__()
        layers, size = [], in_features
        for h in hidden_sizes:
            layers += [nn.Linear(size, h), nn.ReLU()]
            if dropout:
                layers.append(nn.Dropout(dropout))
            size = h
        layers.append(nn.Linear(size, n_outputs))
        self.layers = nn.Sequential(*layers)

    def forward(self, x):
        return self.layers(x)


class _EncoderHead(nn.Module):
    def __init__(self, encoder, head_hidden, dropout, n_outputs):
        super().__init__()
        self.encoder = encoder
        self.head = MLPHead(encoder.output_dim, head_hidden, dropout, n_outputs)
        self.n_outputs = n_outputs

    def forward(self, x):
        out = self.head(self.encoder(x))
        return out.squeeze(1) if self.n_outputs == 1 else out


class CNNNet(_EncoderHead):
    """The paper's CNN: :class:`CNNEncoder` then a 256-32-16 head.

    Parameters
    ----------
    n_channels, window : int
        Input shape.
    conv_channels, kernel_size, pool, dropout :
        See :class:`CNNEncoder`.
    head_hidden : tuple of int, default=(256, 32, 16)
        Hidden sizes of the fully connected head.
    head_dropout : float, default=0.0
        Dropout in the head.
    n_outputs : int, default=1
        1: a binary logit of shape (batch,); k: logits of shape (batch, k).

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import CNNNet
    >>> CNNNet(26, 30)(torch.zeros(5, 26, 30)).shape
    torch.Size([5])
    """

    def __init__(
        self,
        n_channels,
        window,
        conv_channels=(64, 128),
        kernel_size=5,
        pool=2,
        dropout=0.2,
        head_hidden=(256, 32, 16),
        head_dropout=0.0,
        n_outputs=1,
    ):
        encoder = CNNEncoder(
            n_channels, window, conv_channels, kernel_size, pool, dropout
        )
        super().__init__(encoder, head_hidden, head_dropout, n_outputs)


class LSTMNet(_EncoderHead):
    """The paper's LSTM: :class:`LSTMEncoder` then a 960-480-16 head with dropout.

    Parameters
    ----------
    n_channels, window : int
        Input shape.
    hidden_sizes : tuple of int, default=(512, 128, 64)
        LSTM hidden sizes.
    head_hidden : tuple of int, default=(960, 480, 16)
        Hidden sizes of the fully connected head.
    head_dropout : float, default=0.55
        Dropout in the head.
    n_outputs : int, default=1
        1: a binary logit of shape (batch,); k: logits of shape (batch, k).

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import LSTMNet
    >>> net = LSTMNet(26, 30, hidden_sizes=(8,), head_hidden=(4,))
    >>> net(torch.zeros(2, 26, 30)).shape
    torch.Size([2])
    """

    def __init__(
        self,
        n_channels,
        window,
        hidden_sizes=(512, 128, 64),
        head_hidden=(960, 480, 16),
        head_dropout=0.55,
        n_outputs=1,
    ):
        encoder = LSTMEncoder(n_channels, window, hidden_sizes)
        super().__init__(encoder, head_hidden, head_dropout, n_outputs)


class SiameseNet(nn.Module):
    """One shared encoder on both inputs, ``|e1 - e2|``, then a head.

    ``forward(x1, x2)`` returns the logit that the two windows belong to
    different classes. :meth:`encode` and :meth:`compare` split that into the
    two halves, so a caller can encode a reference set once and compare many
    inputs against it.

    Parameters
    ----------
    encoder : nn.Module
        Maps ``(batch, n_channels, window)`` to ``(batch, d)``; must have an
        ``output_dim`` attribute.
    head_hidden : tuple of int, default=(256, 32, 16)
        Hidden sizes of the head.
    head_dropout : float, default=0.0
        Dropout in the head.

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import CNNEncoder, SiameseNet
    >>> net = SiameseNet(CNNEncoder(26, 30)).eval()
    >>> x = torch.zeros(3, 26, 30)
    >>> net(x, x).shape
    torch.Size([3])
    """

    def __init__(self, encoder, head_hidden=(256, 32, 16), head_dropout=0.0):
        super().__init__()
        self.encoder = encoder
        self.head = MLPHead(encoder.output_dim, head_hidden, head_dropout, 1)

    def encode(self, x):
        return self.encoder(x)

    def compare(self, e1, e2):
        return self.head(torch.abs(e1 - e2)).squeeze(-1)

    def forward(self, x1, x2):
        return self.compare(self.encode(x1), self.encode(x2))
