"""The paper's networks, and two modern time-series networks, as torch modules.

Every module takes windows of shape ``(batch, n_channels, window)`` and sizes
its layers from ``n_channels`` and ``window``; nothing here knows about
scikit-learn or the JIGSAWS layout. The single-input networks (``CNNNet``,
``LSTMNet``, ``ResNetNet``, ``InceptionNet``) optionally take per-window side
features, appended to the encoded window before the head.
"""

from numbers import Integral

import numpy as np
import torch
from torch import nn

__all__ = [
    "CNNEncoder",
    "LSTMEncoder",
    "MLPHead",
    "ResNetEncoder",
    "InceptionEncoder",
    "CNNNet",
    "LSTMNet",
    "ResNetNet",
    "InceptionNet",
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
    >>> CNNEncoder(26, 15)
    Traceback (most recent call last):
    ...
    ValueError: Windows of length 15 are too short ... need at least 16 samples; ...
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
        # Each block keeps (length - kernel_size + 1) // pool samples.
        shortest = 1
        for _ in conv_channels:
            shortest = shortest * pool + kernel_size - 1
        if window < shortest:
            raise ValueError(
                f"Windows of length {window} are too short for {len(conv_channels)} "
                f"convolution blocks with kernel_size={kernel_size} and pool={pool}, "
                f"which need at least {shortest} samples; use longer windows or "
                "smaller conv_channels / kernel_size / pool."
            )
        layers = []
        in_ch = n_channels
        for out_ch in conv_channels:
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


class _SameConv1d(nn.Conv1d):
    """A bias-free Conv1d (a batch norm follows) that keeps the length.

    An even kernel is padded by ``k // 2`` on both sides and the last output
    dropped (one more input sample on the left than on the right); torch's
    ``padding="same"`` would copy the input, and warn, for it.
    """

    def __init__(self, in_ch, out_ch, kernel_size):
        super().__init__(
            in_ch, out_ch, kernel_size, padding=kernel_size // 2, bias=False
        )
        self._trim = kernel_size % 2 == 0

    def forward(self, x):
        out = super().forward(x)
        return out[..., :-1] if self._trim else out


def _check_window(window, name):
    if window < 1:
        raise ValueError(f"{name} needs windows of at least 1 sample; got {window}.")


class _ResidualBlock(nn.Module):
    """Conv-BN-ReLU layers with a shortcut, ReLU after the sum (Wang et al.)."""

    def __init__(self, in_ch, out_ch, kernel_sizes):
        super().__init__()
        layers, ch = [], in_ch
        for i, k in enumerate(kernel_sizes):
            layers += [_SameConv1d(ch, out_ch, k), nn.BatchNorm1d(out_ch)]
            if i < len(kernel_sizes) - 1:
                layers.append(nn.ReLU())
            ch = out_ch
        self.body = nn.Sequential(*layers)
        # A 1x1 convolution matches the channels where they change; batch
        # normalisation only where they do not, as in the original code.
        self.shortcut = (
            nn.BatchNorm1d(out_ch)
            if in_ch == out_ch
            else nn.Sequential(
                nn.Conv1d(in_ch, out_ch, 1, bias=False), nn.BatchNorm1d(out_ch)
            )
        )

    def forward(self, x):
        return torch.relu(self.body(x) + self.shortcut(x))


class ResNetEncoder(nn.Module):
    """The time-series ResNet of Wang et al. (2017), up to global average pooling.

    Residual blocks of "same"-padded convolutions, each followed by batch
    normalisation and ReLU (the last one's ReLU after the shortcut sum), then
    the mean over time.

    Parameters
    ----------
    n_channels : int
        Input channels.
    window : int
        Window length (any length works: the convolutions keep it).
    conv_channels : tuple of int, default=(32, 64, 64)
        Output channels of each residual block (the original has
        ``(64, 128, 128)``).
    kernel_sizes : tuple of int, default=(8, 5, 3)
        Kernel sizes of the convolutions inside every block.

    Attributes
    ----------
    output_dim : int
        ``conv_channels[-1]``.

    References
    ----------
    Z. Wang, W. Yan and T. Oates, "Time series classification from scratch
    with deep neural networks: a strong baseline", IJCNN 2017.

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import ResNetEncoder
    >>> enc = ResNetEncoder(26, 30)
    >>> enc(torch.zeros(4, 26, 30)).shape
    torch.Size([4, 64])
    """

    def __init__(
        self, n_channels, window, conv_channels=(32, 64, 64), kernel_sizes=(8, 5, 3)
    ):
        super().__init__()
        _check_window(window, "ResNetEncoder")
        blocks, ch = [], n_channels
        for out_ch in conv_channels:
            blocks.append(_ResidualBlock(ch, out_ch, kernel_sizes))
            ch = out_ch
        self.blocks = nn.Sequential(*blocks)
        self.output_dim = int(conv_channels[-1])

    def forward(self, x):
        return self.blocks(x).mean(dim=2)


class _InceptionModule(nn.Module):
    """Bottleneck, parallel convolutions and a max-pool branch, concatenated."""

    def __init__(self, in_ch, n_filters, kernel_sizes, bottleneck):
        super().__init__()
        # No bottleneck on a single input channel, as in the original.
        use_bottleneck = bottleneck > 0 and in_ch > 1
        self.bottleneck = (
            nn.Conv1d(in_ch, bottleneck, 1, bias=False)
            if use_bottleneck
            else nn.Identity()
        )
        mid = bottleneck if use_bottleneck else in_ch
        self.convs = nn.ModuleList(_SameConv1d(mid, n_filters, k) for k in kernel_sizes)
        self.pool_conv = nn.Sequential(
            nn.MaxPool1d(3, stride=1, padding=1),
            nn.Conv1d(in_ch, n_filters, 1, bias=False),
        )
        self.bn = nn.BatchNorm1d(n_filters * (len(kernel_sizes) + 1))

    def forward(self, x):
        b = self.bottleneck(x)
        out = torch.cat([conv(b) for conv in self.convs] + [self.pool_conv(x)], 1)
        return torch.relu(self.bn(out))


class InceptionEncoder(nn.Module):
    """The Inception network of InceptionTime, up to global average pooling.

    `depth` inception modules (a 1x1 bottleneck, parallel convolutions of
    several kernel sizes and a max-pooling branch, concatenated, batch
    normalised and ReLU), with a residual connection around every 3 modules,
    then the mean over time.

    Parameters
    ----------
    n_channels : int
        Input channels.
    window : int
        Window length (any length works: the convolutions keep it).
    n_filters : int, default=16
        Filters of each branch (the original has 32); a module outputs
        ``n_filters * (len(kernel_sizes) + 1)`` channels.
    depth : int, default=6
        Number of inception modules.
    kernel_sizes : tuple of int, default=(3, 7, 15)
        Kernel sizes of the parallel convolutions. The original's 9, 19 and
        39 are for series of hundreds of samples; these keep its doubling
        with the largest kernel about half a 30-sample window.
    bottleneck : int, default=16
        Channels of the 1x1 bottleneck (0: none; the original has 32).

    Attributes
    ----------
    output_dim : int
        ``n_filters * (len(kernel_sizes) + 1)``.

    References
    ----------
    H. Ismail Fawaz et al., "InceptionTime: finding AlexNet for time series
    classification", Data Mining and Knowledge Discovery 34, 2020.

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import InceptionEncoder
    >>> enc = InceptionEncoder(26, 30)
    >>> enc(torch.zeros(4, 26, 30)).shape
    torch.Size([4, 64])
    """

    def __init__(
        self,
        n_channels,
        window,
        n_filters=16,
        depth=6,
        kernel_sizes=(3, 7, 15),
        bottleneck=16,
    ):
        super().__init__()
        _check_window(window, "InceptionEncoder")
        width = n_filters * (len(kernel_sizes) + 1)
        modules, shortcuts, ch, res_ch = [], [], n_channels, n_channels
        for d in range(depth):
            modules.append(_InceptionModule(ch, n_filters, kernel_sizes, bottleneck))
            ch = width
            if d % 3 == 2:
                shortcuts.append(
                    nn.Sequential(
                        nn.Conv1d(res_ch, width, 1, bias=False), nn.BatchNorm1d(width)
                    )
                )
                res_ch = width
        self.inception = nn.ModuleList(modules)
        self.shortcuts = nn.ModuleList(shortcuts)
        self.output_dim = int(width)

    def forward(self, x):
        res = x
        for d, module in enumerate(self.inception):
            x = module(x)
            if d % 3 == 2:
                x = torch.relu(x + self.shortcuts[d // 3](res))
                res = x
        return x.mean(dim=2)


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
    """An encoder, optionally side features appended, then an :class:`MLPHead`."""

    def __init__(self, encoder, head_hidden, dropout, n_outputs, n_side=0):
        super().__init__()
        if isinstance(n_side, bool) or not isinstance(n_side, Integral) or n_side < 0:
            raise ValueError(f"n_side must be a non-negative int; got {n_side!r}.")
        n_side = int(n_side)
        self.encoder = encoder
        self.head = MLPHead(
            encoder.output_dim + n_side, head_hidden, dropout, n_outputs
        )
        self.n_outputs = n_outputs
        self.n_side = n_side

    def forward(self, x, side=None):
        z = self.encoder(x)
        got = 0 if side is None else side.shape[-1]
        if got != self.n_side:
            raise ValueError(
                f"{type(self).__name__} was built for {self.n_side} side features "
                f"per window, but forward got {got}."
            )
        if side is not None and self.n_side:
            z = torch.cat([z, side.to(z.dtype)], dim=1)
        out = self.head(z)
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
    n_side : int, default=0
        Side features per window: ``forward(x, side)`` appends ``side`` of
        shape (batch, n_side) to the encoded window before the head.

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
        n_side=0,
    ):
        encoder = CNNEncoder(
            n_channels, window, conv_channels, kernel_size, pool, dropout
        )
        super().__init__(encoder, head_hidden, head_dropout, n_outputs, n_side)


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
    n_side : int, default=0
        Side features per window, appended to the encoded window.

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import LSTMNet
    >>> net = LSTMNet(26, 30, hidden_sizes=(8,), head_hidden=(4,), n_side=2)
    >>> net(torch.zeros(2, 26, 30), torch.zeros(2, 2)).shape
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
        n_side=0,
    ):
        encoder = LSTMEncoder(n_channels, window, hidden_sizes)
        super().__init__(encoder, head_hidden, head_dropout, n_outputs, n_side)


class ResNetNet(_EncoderHead):
    """A time-series ResNet: :class:`ResNetEncoder`, then a head.

    Parameters
    ----------
    n_channels, window : int
        Input shape.
    conv_channels, kernel_sizes :
        See :class:`ResNetEncoder`.
    head_hidden : tuple of int, default=()
        Hidden sizes of the fully connected head; empty is the original's
        single linear layer on the pooled features.
    head_dropout : float, default=0.0
        Dropout in the head.
    n_outputs : int, default=1
        1: a binary logit of shape (batch,); k: logits of shape (batch, k).
    n_side : int, default=0
        Side features per window, appended to the pooled features.

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import ResNetNet
    >>> ResNetNet(26, 30)(torch.zeros(5, 26, 30)).shape
    torch.Size([5])
    """

    def __init__(
        self,
        n_channels,
        window,
        conv_channels=(32, 64, 64),
        kernel_sizes=(8, 5, 3),
        head_hidden=(),
        head_dropout=0.0,
        n_outputs=1,
        n_side=0,
    ):
        encoder = ResNetEncoder(n_channels, window, conv_channels, kernel_sizes)
        super().__init__(encoder, head_hidden, head_dropout, n_outputs, n_side)


class InceptionNet(_EncoderHead):
    """One InceptionTime network: :class:`InceptionEncoder`, then a head.

    Parameters
    ----------
    n_channels, window : int
        Input shape.
    n_filters, depth, kernel_sizes, bottleneck :
        See :class:`InceptionEncoder`.
    head_hidden : tuple of int, default=()
        Hidden sizes of the fully connected head; empty is the original's
        single linear layer on the pooled features.
    head_dropout : float, default=0.0
        Dropout in the head.
    n_outputs : int, default=1
        1: a binary logit of shape (batch,); k: logits of shape (batch, k).
    n_side : int, default=0
        Side features per window, appended to the pooled features.

    Examples
    --------
    >>> import torch
    >>> from sksiam.networks import InceptionNet
    >>> InceptionNet(26, 30, depth=3)(torch.zeros(5, 26, 30)).shape
    torch.Size([5])
    """

    def __init__(
        self,
        n_channels,
        window,
        n_filters=16,
        depth=6,
        kernel_sizes=(3, 7, 15),
        bottleneck=16,
        head_hidden=(),
        head_dropout=0.0,
        n_outputs=1,
        n_side=0,
    ):
        encoder = InceptionEncoder(
            n_channels, window, n_filters, depth, kernel_sizes, bottleneck
        )
        super().__init__(encoder, head_hidden, head_dropout, n_outputs, n_side)


class SiameseNet(nn.Module):
    """One shared encoder on both inputs, ``|e1 - e2|``, then a head.

    ``forward(x1, x2)`` returns the logit that the two windows belong to
    different classes. ``encode`` and ``compare`` split that into the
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

    @staticmethod
    def pair_features(e1, e2):
        """What the head reads of a pair of embeddings: ``|e1 - e2|``.

        Tensors or arrays alike, so the inference backends that run the head
        outside torch form the same input. Where no gradient is needed, the
        absolute value is taken in place: the same values, without a second
        array of every pair (a fifth of the Siamese vote's time).
        """
        diff = e1 - e2
        if isinstance(diff, torch.Tensor):
            if diff.requires_grad:
                return diff.abs()
            return diff.abs_()
        return np.abs(diff, out=diff) if isinstance(diff, np.ndarray) else abs(diff)

    def compare(self, e1, e2):
        return self.head(self.pair_features(e1, e2)).squeeze(-1)

    def forward(self, x1, x2):
        return self.compare(self.encode(x1), self.encode(x2))
