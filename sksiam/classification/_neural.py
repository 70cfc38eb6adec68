"""Single-input window detectors trained with skorch: the paper's CNN and LSTM,
and two modern time-series networks (ResNet, InceptionTime)."""

from numbers import Real

import numpy as np
import torch
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.class_weight import compute_class_weight
from sklearn.utils.validation import check_is_fitted
from skorch import NeuralNetBinaryClassifier, NeuralNetClassifier

from ..networks import CNNNet, InceptionNet, LSTMNet, ResNetNet
from ._fast import INFERENCE_OPTIONS, FastWindowProba, inference_backend, run_backend
from ._torch_base import (
    ARCHITECTURE_CONSTRAINTS,
    ENCODER_PARAMS,
    TRAIN_PRECISION_CONSTRAINT,
    TRAIN_PRECISION_DOC,
    _TorchWindowClassifier,
)
from ._torch_utils import check_device, eval_mode, move_skorch_net, run_batched

__all__ = [
    "CNNClassifier",
    "InceptionTimeClassifier",
    "LSTMClassifier",
    "ResNetClassifier",
]


def _same_callable(a, b):
    """Whether two optimizers (classes, or ``functools.partial`` of one) agree."""
    if a is b or a == b:
        return True
    parts = [
        (getattr(f, "func", f), getattr(f, "args", ()), getattr(f, "keywords", {}))
        for f in (a, b)
    ]
    return parts[0] == parts[1]


def _drop_single_last(n_windows, batch_size):
    """Whether to drop a last training batch of one window (batch norm needs 2)."""
    return n_windows > batch_size and n_windows % batch_size == 1


class _NeuralWindowClassifier(_TorchWindowClassifier):
    """The skorch family of the torch window classifiers.

    Subclasses set ``_module_class`` and ``_architecture_params`` (the names
    of their flat architecture parameters, passed to the module with the head
    sizes). A subclass whose module takes ``n_side`` and
    ``forward(x, side=None)`` sets ``_supports_side = True``: its side
    features are standardised with the training windows' mean and standard
    deviation and passed to the module (through skorch as the dict
    ``{"x": windows, "side": side}``).

    A binary problem trains one logit, the log-odds of ``pos_label``.
    """

    _module_class = None
    _architecture_params = ()

    _parameter_constraints: dict = {
        **_TorchWindowClassifier._parameter_constraints,
        "optimizer": [callable],
        "pos_weight": [
            StrOptions({"auto"}),
            Interval(Real, 0, None, closed="neither"),
            None,
        ],
        "inference": [StrOptions(set(INFERENCE_OPTIONS))],
        **TRAIN_PRECISION_CONSTRAINT,
    }

    def _module_kwargs(self):
        return {
            **self._architecture(
                self._architecture_params, deprecated=self._deprecated_architecture
            ),
            "head_hidden": self._head_hidden(),
            "head_dropout": self.head_dropout,
        }

    def _logit_index(self):
        """The class a binary net's logit scores: ``pos_label``'s column.

        Without loss weights (``pos_weight=None``) the two classes play the
        same part, so labels without ``pos_label`` train on ``classes_[1]``.
        """
        if self.pos_weight is None:
            hits = np.flatnonzero([c == self.pos_label for c in self.classes_.tolist()])
            return int(hits[0]) if len(hits) == 1 else 1
        return self._positive_index(f"pos_weight={self.pos_weight!r}")

    def _loss_weights(self, y, n_classes):
        """Set ``pos_weight_`` / ``class_weight_`` from the training windows.

        `y` is the training target: 0/1 (1 for ``pos_label``) when binary.
        """
        self.pos_weight_, self.class_weight_ = None, None
        if n_classes == 2:
            if self.pos_weight == "auto":
                n_pos = np.count_nonzero(y == 1)
                self.pos_weight_ = float((len(y) - n_pos) / n_pos)
            elif self.pos_weight is not None:
                self.pos_weight_ = float(self.pos_weight)
            return (
                {}
                if self.pos_weight_ is None
                else {"criterion__pos_weight": torch.tensor(self.pos_weight_)}
            )
        if self.pos_weight == "auto":
            self.class_weight_ = compute_class_weight(
                "balanced", classes=np.arange(n_classes), y=y
            )
            return {
                "criterion__weight": torch.tensor(
                    self.class_weight_, dtype=torch.float32
                )
            }
        if self.pos_weight is not None:
            raise ValueError(
                f"pos_weight={self.pos_weight!r} weighs the positive class of a binary "
                f"problem, but y has {n_classes} classes; use pos_weight='auto' "
                "(balanced class weights) or None."
            )
        return {}

    def _is_trained(self):
        return hasattr(self, "net_")

    def _train(self, windows, y, side, *, device, seed, rng, warm):
        n_classes = len(self.classes_)
        binary = n_classes == 2
        if binary:
            logit = self._logit_index()
            target = (y == logit).astype(np.float32)
        else:
            logit, target = None, y.astype(np.int64)
        loss_kwargs = self._loss_weights(target, n_classes)
        training = {
            "lr": self.lr,
            "batch_size": self.batch_size,
            "max_epochs": self.max_epochs,
            "iterator_train__drop_last": self._drop_last(len(windows)),
        }
        if warm:
            net = self._warm_net(device, binary, logit, loss_kwargs, training)
            fit = net.partial_fit
        else:
            self._fit_side_scaling(side)
            net = self._new_net(device, binary, loss_kwargs, training)
            fit = net.fit
        windows = np.require(windows, dtype=np.float32, requirements=["C", "W"])
        X = windows if side is None else {"x": windows, "side": self._scale_side(side)}
        before = len(net.history) if warm else 0
        with self._training_precision(device):
            try:
                fit(X, target)
            except ValueError as exc:
                if "Expected more than 1 value per channel" not in str(exc):
                    raise
                # Batch norm on a batch of one window whose feature maps have
                # shrunk to one value: torch's message names neither.
                raise ValueError(
                    f"{type(self).__name__}: batch_size={self.batch_size} gives "
                    "training batches of one window whose feature maps shrink to "
                    f"one value per channel (windows of {windows.shape[2]} "
                    "samples), on which batch normalisation cannot train; use a "
                    "larger batch_size or longer windows."
                ) from exc
        # skorch ends training quietly on Ctrl-C; a caller storing finished
        # work (sksiam reproduce) must not take the shortened fit for a whole
        # one. An epoch that ended has its duration recorded.
        done = sum("dur" in epoch for epoch in net.history[before:])
        if done < self.max_epochs:
            raise KeyboardInterrupt(
                f"{type(self).__name__}: training interrupted after {done} of "
                f"{self.max_epochs} epochs."
            )
        # Left in eval mode for prediction (skorch switches modes when training).
        net.module_.eval()
        self.net_ = net
        self._net_classes = self.classes_
        self._logit = logit

    def _fit_side_scaling(self, side):
        """Set ``side_mean_`` / ``side_scale_`` from the training windows."""
        if side is None:
            self.side_mean_, self.side_scale_ = None, None
            return
        side = side.astype(np.float64)
        scale = side.std(axis=0)
        # Constant features (an indicator always off in training) stay as
        # they are, centred, rather than divided by zero.
        scale[scale < 10 * np.finfo(np.float32).eps] = 1.0
        self.side_mean_ = side.mean(axis=0).astype(np.float32)
        self.side_scale_ = scale.astype(np.float32)

    def _scale_side(self, side):
        return np.ascontiguousarray(
            (side - self.side_mean_) / self.side_scale_, dtype=np.float32
        )

    def _new_net(self, device, binary, loss_kwargs, training):
        """A fresh, uninitialised skorch net for the current parameters."""
        module_kwargs = {f"module__{k}": v for k, v in self._module_kwargs().items()}
        if self.n_side_features_:
            module_kwargs["module__n_side"] = self.n_side_features_
        if binary:
            net_class, criterion = NeuralNetBinaryClassifier, torch.nn.BCEWithLogitsLoss
        else:
            net_class, criterion = NeuralNetClassifier, torch.nn.CrossEntropyLoss
        return net_class(
            module=self._module_class,
            module__n_channels=self.n_channels_,
            module__window=self.window_length_,
            module__n_outputs=1 if binary else len(self.classes_),
            **module_kwargs,
            criterion=criterion,
            **loss_kwargs,
            optimizer=self.optimizer,
            **training,
            # skorch's default split is random over windows and would leak
            # windows of one instance into validation.
            train_split=None,
            iterator_train__shuffle=True,
            device=str(device),
            verbose=self.verbose,
        )

    def _warm_net(self, device, binary, logit, loss_kwargs, training):
        """The fitted net, checked and updated to continue training (warm_start)."""
        net = self.net_
        previous = getattr(self, "_net_classes", None)
        params = net.get_params(deep=False)
        expected = {
            "module__n_channels": self.n_channels_,
            "module__window": self.window_length_,
            "module__n_side": self.n_side_features_,
        }
        got = {k: params.get(k) for k in expected}
        got["module__n_side"] = got["module__n_side"] or 0
        if (
            got != expected
            or previous is None
            or not np.array_equal(previous, self.classes_)
            or getattr(self, "_logit", None) != logit
        ):
            raise ValueError(
                f"{type(self).__name__}(warm_start=True) continues training the "
                f"fitted network, which was built for windows of "
                f"{got['module__n_channels']} channels x {got['module__window']} "
                f"samples with {got['module__n_side']} side features and classes "
                f"{None if previous is None else list(previous)}; this fit has "
                f"{self.n_channels_} x {self.window_length_} with "
                f"{self.n_side_features_} side features and classes "
                f"{self.classes_.tolist()} (the positive class must stay the same). "
                "Use warm_start=False for a new network."
            )
        changes = self._architecture_changes()
        if changes:
            raise ValueError(
                f"{type(self).__name__}(warm_start=True) continues training the "
                "fitted network, but its architecture parameters changed since it "
                f"was built: {changes}. Use warm_start=False for a new network."
            )
        if not _same_callable(params.get("optimizer"), self.optimizer):
            raise ValueError(
                f"{type(self).__name__}(warm_start=True) continues the fitted "
                f"network's optimizer state, but optimizer changed since it was "
                f"built: {params.get('optimizer')!r} -> {self.optimizer!r}. Use "
                "warm_start=False for a new optimizer."
            )
        changed = {k: v for k, v in training.items() if params.get(k) != v}
        # skorch's set_params refuses iterator parameters on an initialised
        # net; the iterator reads them from the instance when it is built.
        for key in [k for k in changed if k.startswith("iterator_")]:
            setattr(net, key, changed.pop(key))
        if changed:  # skorch sets a new lr on the optimizer in place
            net.set_params(**changed)
        # The loss weight follows the new training windows.
        weight = next(iter(loss_kwargs.values()), None)
        setattr(
            net.criterion_,
            "pos_weight" if binary else "weight",
            None if weight is None else weight.to(device),
        )
        move_skorch_net(net, device)
        return net

    def _architecture_changes(self):
        """``"name built -> now"`` of each architecture parameter whose value
        differs from the one ``net_`` was built with ("" when none does).

        What a warm refit and :func:`sksiam.io.load` refuse: a network that
        the parameters do not describe.
        """
        built = self.net_.get_params(deep=False)

        def plain(value):  # tuples of sizes, or lists as a model file has them
            return tuple(value) if isinstance(value, (list, tuple)) else value

        return ", ".join(
            f"{k} {built.get(f'module__{k}')!r} -> {v!r}"
            for k, v in sorted(self._module_kwargs().items())
            if plain(built.get(f"module__{k}")) != plain(v)
        )

    #: Whether the network has batch normalisation, which cannot train on a
    #: last batch of one window.
    _batch_norm = False

    def _drop_last(self, n_windows):
        return self._batch_norm and _drop_single_last(n_windows, self.batch_size)

    def _predict_proba_windows(self, windows, side=None):
        n_side = getattr(self, "n_side_features_", 0)
        got = 0 if side is None else side.shape[1]
        if got != n_side:
            raise ValueError(
                f"{type(self).__name__} was fitted with {n_side} side features per "
                f"window, but got {got}."
            )
        if side is not None:
            side = self._scale_side(side)
        module = self.net_.module_
        inference = getattr(self, "inference", "float32")  # models saved before it
        if inference == "float32":
            with eval_mode(module):
                logits = run_batched(module, windows, self.net_.device, side=side)
        else:
            backend = inference_backend(
                module, inference, shape=(self.n_channels_, self.window_length_)
            )
            logits = run_backend(backend, windows, side)
        return self._logits_to_proba(logits.double())

    def _logits_to_proba(self, logits):
        """Window probabilities from the network's float64 logits (a tensor)."""
        if logits.ndim == 1:
            p = torch.sigmoid(logits).numpy()
            proba = np.empty((len(p), 2))
            # A net saved before pos_label scored classes_[1].
            logit = getattr(self, "_logit", 1)
            proba[:, logit], proba[:, 1 - logit] = p, 1.0 - p
            return proba
        return torch.softmax(logits, dim=1).numpy()

    def _window_proba_function(self, *, owner):
        """The streaming callers' per-window function (see window_proba_function)."""
        check_is_fitted(self)
        return FastWindowProba(self, owner=owner)

    def to_device(self, device):
        """Move the fitted network to `device` for prediction.

        Use it to predict on a GPU with a model trained on the CPU, or the
        reverse. A model trained on CUDA and loaded on a machine without CUDA
        needs no call: unpickling maps it to the CPU (with a skorch
        ``DeviceWarning``). The ``device`` parameter is left as is; it says
        where the next ``fit`` trains.

        Parameters
        ----------
        device : str or torch.device
            For example ``"cpu"`` or ``"cuda"``.

        Returns
        -------
        self : object
            The estimator, its network now on `device`.
        """
        check_is_fitted(self)
        move_skorch_net(self.net_, check_device(device))
        return self


_COMMON_PARAMS_DOC = """\
    lr : float, default=1e-3
        Learning rate of `optimizer` (the paper searched 1e-5 to 1e-2).
    batch_size : int, default=32
        Training windows per batch (the paper searched 10, 16 and 32).
    max_epochs : int, default=4
        Training epochs (the paper searched 2 and 4). There is no early
        stopping and no validation split: skorch's random split of windows
        would put windows of one gesture instance on both sides, so
        ``train_split`` is ``None``; tune epochs with a grouped
        cross-validation instead.
    optimizer : torch optimizer class, default=torch.optim.Adam
        Called as ``optimizer(params, lr=lr)``.
    pos_weight : "auto", float or None, default="auto"
        Binary problems train a single logit, that of `pos_label`, with
        ``BCEWithLogitsLoss``; ``"auto"`` weighs the positive (erroneous)
        windows by the ratio of negative to positive training windows, as the
        paper; a float uses that weight; ``None`` weighs nothing. Multi-class
        problems train ``CrossEntropyLoss``; ``"auto"`` uses balanced class
        weights ``n_windows / (n_classes * count)``, ``None`` none, and a
        float is an error.
    pos_label : int, bool or str, default=1
        The erroneous (positive) class of a binary problem: the class whose
        windows `pos_weight` weighs and that ``aggregate="any"`` flags. Labels
        without it (``"error"`` / ``"normal"`` with the default) are refused
        with an error naming ``pos_label``, unless nothing reads it
        (``pos_weight=None``, multi-class problems).
    device : str or torch.device, default="cpu"
        Where the network trains (``"cuda"`` needs a GPU). Prediction runs
        where the fitted network is; see :meth:`to_device`.
    inference : {"float32", "int8", "onnx", "onnx-int8"}, default="float32"
        How prediction runs the fitted network; read when predicting, so it
        can be changed on a fitted model with ``set_params`` (whatever
        `train_precision`). ``"float32"`` runs the torch module. The others
        run on the CPU, from a copy built from the float32 weights when first
        needed (and rebuilt if they change): ``"int8"``, torch's dynamic
        quantization of the LSTM and linear layers (int8 weights, activations
        quantized per call, so a window's probability depends slightly on the
        other windows of the same call: up to about 1e-3 on the demo
        networks); ``"onnx"``, the network exported to ONNX and run
        by ONNX Runtime in float32 (the same outputs to float32 rounding);
        ``"onnx-int8"``, the same with the weights of the LSTM and linear
        layers quantized to int8. The ONNX options need the ``onnx`` extra
        (``pip install 'sksiam[onnx]'``). Reduced precision changes the
        probabilities slightly; the measured effect on the window ROC AUC and
        the speed of each are in the performance page of the documentation.
        Saved models keep the option and their float32 weights.
    {train_precision}
    random_state : int, RandomState instance or None, default=None
        Seeds module initialisation, dropout and the shuffling of training
        windows; an int makes a fit on the CPU repeatable to the bit (CUDA
        kernels may not be). torch's global RNG state is restored after
        ``fit``. ``None`` draws the seed from numpy's global RNG.
    verbose : int, default=0
        skorch's per-epoch log when positive.
    aggregate : {"mean", "majority", "any"}, default="mean"
        How window probabilities become a row probability; see
        :func:`~sksiam.classification.aggregate_rows`.
    warm_start : bool, default=False
        An audit tool, not for model selection: when True, a second ``fit``
        continues training the fitted network from its current weights and
        optimizer state (with the current `lr`, `batch_size` and `max_epochs`)
        instead of building a new one;
        the windows must have the same shape and classes as before, and the
        architecture parameters and `optimizer` the same values (a change
        raises). It
        reproduces protocols where one model keeps training from fold to fold
        (see ``sksiam reproduce --audit carry-over``), which leaks each
        fold's test data into later folds' models. Keep it False for
        cross-validation.

    Attributes
    ----------
    net_ : skorch.NeuralNetBinaryClassifier or skorch.NeuralNetClassifier
        The fitted skorch net; ``net_.module_`` is the torch module.
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    pos_weight_ : float or None
        Positive-class weight used in the loss (binary problems; else None).
    class_weight_ : ndarray of shape (n_classes,) or None
        Class weights used in the loss (multi-class problems; else None).
    n_channels_ : int
        Channels of the windows seen in ``fit``.
    window_length_ : int
        Length of the windows seen in ``fit``.
    n_features_in_ : int
        Number of features, when ``fit`` got a 2-D array (one single-channel
        window per row).
    n_side_features_ : int
        Side features per window seen in ``fit`` (0: none).
    side_mean_, side_scale_ : ndarray of shape ``(n_side_features_,)`` or None
        Mean and standard deviation (1 for a constant feature) of the
        training windows' side features, which the network reads
        standardised; ``None`` without side features. A warm-started ``fit``
        keeps those of the first.
"""


class CNNClassifier(_NeuralWindowClassifier):
    """The paper's CNN error detector on windows of kinematics.

    Two blocks of Conv1d, ReLU, max-pooling, dropout and batch normalisation,
    then a fully connected head (:class:`sksiam.networks.CNNNet`), sized from
    the windows seen in ``fit``. Every window inherits its row's label in
    ``fit``; ``predict`` aggregates a row's windows. Binary problems (the
    paper's normal / erroneous) train one logit with a weighted binary cross
    entropy; more classes train a softmax.

    Side features (the ``side_features`` column of a DataFrame, see
    :mod:`sksiam.utils`) are standardised and appended to the encoded window
    before the head.

    Parameters
    ----------
    conv_channels : tuple of int, default=(64, 128)
        Output channels of each convolution block.
    kernel_size : int, default=5
        Convolution kernel size (no padding).
    pool : int, default=2
        Max-pooling size.
    dropout : float, default=0.2
        Dropout in the convolution blocks.
    head_hidden : tuple of int, default=(256, 32, 16)
        Hidden sizes of the fully connected head.
    head_dropout : float, default=0.0
        Dropout in the head.
    {common}
    See Also
    --------
    LSTMClassifier : The paper's LSTM detector.
    ResNetClassifier, InceptionTimeClassifier : Modern time-series networks.
    sksiam.networks.CNNNet : The torch module.

    Notes
    -----
    Prediction runs the torch module directly in eval mode under
    ``torch.inference_mode``, not through skorch. When the number of
    training windows leaves a last batch of one window, that batch is dropped
    (a different random window each epoch), because batch normalisation
    cannot train on one value per channel.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import CNNClassifier
    >>> rng = np.random.RandomState(0)
    >>> y = np.arange(40) % 2
    >>> X = [rng.normal(size=(3, 2, 12)) + yi for yi in y]
    >>> clf = CNNClassifier(conv_channels=(4,), head_hidden=(8,), lr=1e-2,
    ...                     max_epochs=5, random_state=0).fit(X, y)
    >>> clf.predict(X[:4])
    array([0, 1, 0, 1])
    >>> clf.predict_proba_windows(X[:2]).shape
    (6, 2)
    """

    _module_class = CNNNet
    _architecture_params = ENCODER_PARAMS["cnn"]

    _parameter_constraints: dict = {
        **_NeuralWindowClassifier._parameter_constraints,
        **{k: ARCHITECTURE_CONSTRAINTS[k] for k in _architecture_params},
    }

    _supports_side = True
    _batch_norm = True

    def __init__(
        self,
        *,
        conv_channels=(64, 128),
        kernel_size=5,
        pool=2,
        dropout=0.2,
        head_hidden=(256, 32, 16),
        head_dropout=0.0,
        lr=1e-3,
        batch_size=32,
        max_epochs=4,
        optimizer=torch.optim.Adam,
        pos_weight="auto",
        pos_label=1,
        device="cpu",
        inference="float32",
        train_precision="float32",
        random_state=None,
        verbose=0,
        aggregate="mean",
        warm_start=False,
    ):
        self.conv_channels = conv_channels
        self.kernel_size = kernel_size
        self.pool = pool
        self.dropout = dropout
        self.head_hidden = head_hidden
        self.head_dropout = head_dropout
        self.lr = lr
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.optimizer = optimizer
        self.pos_weight = pos_weight
        self.pos_label = pos_label
        self.device = device
        self.inference = inference
        self.train_precision = train_precision
        self.random_state = random_state
        self.verbose = verbose
        self.aggregate = aggregate
        self.warm_start = warm_start


class LSTMClassifier(_NeuralWindowClassifier):
    """The paper's LSTM error detector on windows of kinematics.

    Three stacked LSTM layers whose last hidden states (every time step) are
    flattened into a fully connected head with dropout
    (:class:`sksiam.networks.LSTMNet`), sized from the windows seen in
    ``fit``. Every window inherits its row's label in ``fit``; ``predict``
    aggregates a row's windows. Binary problems (the paper's normal /
    erroneous) train one logit with a weighted binary cross entropy; more
    classes train a softmax.

    Side features (the ``side_features`` column of a DataFrame, see
    :mod:`sksiam.utils`) are standardised and appended to the encoded window
    before the head.

    Parameters
    ----------
    hidden_sizes : tuple of int, default=(512, 128, 64)
        Hidden size of each LSTM layer.
    head_hidden : tuple of int, default=(960, 480, 16)
        Hidden sizes of the fully connected head.
    head_dropout : float, default=0.55
        Dropout in the head.
    {common}
    See Also
    --------
    CNNClassifier : The paper's CNN detector.
    sksiam.networks.LSTMNet : The torch module.

    Notes
    -----
    Prediction runs the torch module directly in eval mode under
    ``torch.inference_mode``, not through skorch. The LSTM's initial states
    are zeros, so predictions are deterministic.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import LSTMClassifier
    >>> rng = np.random.RandomState(0)
    >>> y = np.arange(40) % 2
    >>> X = [rng.normal(size=(3, 2, 12)) + yi for yi in y]
    >>> clf = LSTMClassifier(hidden_sizes=(8,), head_hidden=(8,), head_dropout=0,
    ...                      lr=1e-2, max_epochs=5, random_state=0).fit(X, y)
    >>> clf.predict(X[:4])
    array([0, 1, 0, 1])
    """

    _module_class = LSTMNet
    _architecture_params = ENCODER_PARAMS["lstm"]

    _parameter_constraints: dict = {
        **_NeuralWindowClassifier._parameter_constraints,
        **{k: ARCHITECTURE_CONSTRAINTS[k] for k in _architecture_params},
    }

    _supports_side = True

    def __init__(
        self,
        *,
        hidden_sizes=(512, 128, 64),
        head_hidden=(960, 480, 16),
        head_dropout=0.55,
        lr=1e-3,
        batch_size=32,
        max_epochs=4,
        optimizer=torch.optim.Adam,
        pos_weight="auto",
        pos_label=1,
        device="cpu",
        inference="float32",
        train_precision="float32",
        random_state=None,
        verbose=0,
        aggregate="mean",
        warm_start=False,
    ):
        self.hidden_sizes = hidden_sizes
        self.head_hidden = head_hidden
        self.head_dropout = head_dropout
        self.lr = lr
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.optimizer = optimizer
        self.pos_weight = pos_weight
        self.pos_label = pos_label
        self.device = device
        self.inference = inference
        self.train_precision = train_precision
        self.random_state = random_state
        self.verbose = verbose
        self.aggregate = aggregate
        self.warm_start = warm_start


class ResNetClassifier(_NeuralWindowClassifier):
    """A time-series ResNet error detector on windows of kinematics.

    The residual network of Wang et al. (2017), a strong baseline of deep
    time-series classification: residual blocks of three "same"-padded
    convolutions (kernel sizes 8, 5 and 3) with batch normalisation and ReLU,
    global average pooling over time, then a linear (or fully connected)
    head (:class:`sksiam.networks.ResNetNet`), sized from the windows seen in
    ``fit``. Training and prediction are those of :class:`CNNClassifier`:
    every window inherits its row's label in ``fit``; ``predict`` aggregates
    a row's windows; binary problems train one logit with a weighted binary
    cross entropy, more classes a softmax.

    Side features (the ``side_features`` column of a DataFrame, see
    :mod:`sksiam.utils`) are standardised and appended to the encoded window
    before the head.

    Parameters
    ----------
    conv_channels : tuple of int, default=(32, 64, 64)
        Output channels of each residual block. The original's
        ``(64, 128, 128)`` trains about twice as slowly on the CPU.
    kernel_sizes : tuple of int, default=(8, 5, 3)
        Kernel sizes of the convolutions inside every block.
    head_hidden : tuple of int, default=()
        Hidden sizes of the fully connected head; empty is the original's
        single linear layer on the pooled features.
    head_dropout : float, default=0.0
        Dropout in the head.
    {common}
    See Also
    --------
    CNNClassifier : The paper's CNN detector.
    InceptionTimeClassifier : Inception modules instead of residual blocks.
    sksiam.networks.ResNetNet : The torch module.

    Notes
    -----
    Prediction runs the torch module directly in eval mode under
    ``torch.inference_mode``, not through skorch. As for the CNN, a last
    training batch of one window is dropped (batch normalisation).

    References
    ----------
    Z. Wang, W. Yan and T. Oates, "Time series classification from scratch
    with deep neural networks: a strong baseline", IJCNN 2017.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import ResNetClassifier
    >>> rng = np.random.RandomState(0)
    >>> y = np.arange(40) % 2
    >>> X = [rng.normal(size=(3, 2, 12)) + yi for yi in y]
    >>> clf = ResNetClassifier(conv_channels=(4, 4), lr=1e-2, max_epochs=5,
    ...                        random_state=0).fit(X, y)
    >>> clf.predict(X[:4])
    array([0, 1, 0, 1])
    """

    _module_class = ResNetNet
    _architecture_params = ("conv_channels", "kernel_sizes")

    _parameter_constraints: dict = {
        **_NeuralWindowClassifier._parameter_constraints,
        **{k: ARCHITECTURE_CONSTRAINTS[k] for k in _architecture_params},
    }

    _supports_side = True
    _batch_norm = True

    def __init__(
        self,
        *,
        conv_channels=(32, 64, 64),
        kernel_sizes=(8, 5, 3),
        head_hidden=(),
        head_dropout=0.0,
        lr=1e-3,
        batch_size=32,
        max_epochs=4,
        optimizer=torch.optim.Adam,
        pos_weight="auto",
        pos_label=1,
        device="cpu",
        inference="float32",
        train_precision="float32",
        random_state=None,
        verbose=0,
        aggregate="mean",
        warm_start=False,
    ):
        self.conv_channels = conv_channels
        self.kernel_sizes = kernel_sizes
        self.head_hidden = head_hidden
        self.head_dropout = head_dropout
        self.lr = lr
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.optimizer = optimizer
        self.pos_weight = pos_weight
        self.pos_label = pos_label
        self.device = device
        self.inference = inference
        self.train_precision = train_precision
        self.random_state = random_state
        self.verbose = verbose
        self.aggregate = aggregate
        self.warm_start = warm_start


class InceptionTimeClassifier(_NeuralWindowClassifier):
    """An InceptionTime error detector on windows of kinematics.

    One Inception network of InceptionTime (Ismail Fawaz et al., 2020):
    `depth` inception modules (a 1x1 bottleneck, parallel convolutions of
    several kernel sizes and a max-pooling branch, concatenated, batch
    normalised and ReLU) with a residual connection around every 3 modules,
    global average pooling over time, then a linear (or fully connected)
    head (:class:`sksiam.networks.InceptionNet`), sized from the windows
    seen in ``fit``. Training and prediction are those of
    :class:`CNNClassifier`: every window inherits its row's label in
    ``fit``; ``predict`` aggregates a row's windows; binary problems train
    one logit with a weighted binary cross entropy, more classes a softmax.

    Side features (the ``side_features`` column of a DataFrame, see
    :mod:`sksiam.utils`) are standardised and appended to the encoded window
    before the head.

    Parameters
    ----------
    n_filters : int, default=16
        Filters of each branch of a module (the original has 32); a module
        outputs ``n_filters * (len(kernel_sizes) + 1)`` channels.
    depth : int, default=6
        Number of inception modules (a residual connection every 3).
    kernel_sizes : tuple of int, default=(3, 7, 15)
        Kernel sizes of the parallel convolutions. The original's 9, 19 and
        39 are for series of hundreds of samples; these keep its doubling
        with the largest kernel about half a 30-sample window.
    bottleneck : int, default=16
        Channels of the 1x1 bottleneck before the convolutions (0: none; the
        original has 32).
    head_hidden : tuple of int, default=()
        Hidden sizes of the fully connected head; empty is the original's
        single linear layer on the pooled features.
    head_dropout : float, default=0.0
        Dropout in the head.
    {common}
    See Also
    --------
    ResNetClassifier : Residual blocks of plain convolutions.
    CNNClassifier : The paper's CNN detector.
    sksiam.networks.InceptionNet : The torch module.

    Notes
    -----
    InceptionTime proper is an ensemble of five such networks that differ
    only in their random initialisation; average several fits with different
    ``random_state`` (for instance with
    :class:`sklearn.ensemble.VotingClassifier` on row probabilities) to
    reproduce it. Prediction runs the torch module directly in eval mode; a
    last training batch of one window is dropped (batch normalisation).

    References
    ----------
    H. Ismail Fawaz et al., "InceptionTime: finding AlexNet for time series
    classification", Data Mining and Knowledge Discovery 34, 2020.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import InceptionTimeClassifier
    >>> rng = np.random.RandomState(0)
    >>> y = np.arange(40) % 2
    >>> X = [rng.normal(size=(3, 2, 12)) + yi for yi in y]
    >>> clf = InceptionTimeClassifier(n_filters=4, depth=3, kernel_sizes=(3, 5),
    ...                               bottleneck=4, lr=1e-2, max_epochs=5,
    ...                               random_state=0).fit(X, y)
    >>> clf.predict(X[:4])
    array([0, 1, 0, 1])
    """

    _module_class = InceptionNet
    _architecture_params = ("n_filters", "depth", "kernel_sizes", "bottleneck")

    _parameter_constraints: dict = {
        **_NeuralWindowClassifier._parameter_constraints,
        **{k: ARCHITECTURE_CONSTRAINTS[k] for k in _architecture_params},
    }

    _supports_side = True
    _batch_norm = True

    def __init__(
        self,
        *,
        n_filters=16,
        depth=6,
        kernel_sizes=(3, 7, 15),
        bottleneck=16,
        head_hidden=(),
        head_dropout=0.0,
        lr=1e-3,
        batch_size=32,
        max_epochs=4,
        optimizer=torch.optim.Adam,
        pos_weight="auto",
        pos_label=1,
        device="cpu",
        inference="float32",
        train_precision="float32",
        random_state=None,
        verbose=0,
        aggregate="mean",
        warm_start=False,
    ):
        self.n_filters = n_filters
        self.depth = depth
        self.kernel_sizes = kernel_sizes
        self.bottleneck = bottleneck
        self.head_hidden = head_hidden
        self.head_dropout = head_dropout
        self.lr = lr
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.optimizer = optimizer
        self.pos_weight = pos_weight
        self.pos_label = pos_label
        self.device = device
        self.inference = inference
        self.train_precision = train_precision
        self.random_state = random_state
        self.verbose = verbose
        self.aggregate = aggregate
        self.warm_start = warm_start


# The placeholder sits at the docstrings' own indentation, as the block's lines
# do, so that formatters leave the docstrings alone.
for _cls in (CNNClassifier, LSTMClassifier, ResNetClassifier, InceptionTimeClassifier):
    _cls.__doc__ = _cls.__doc__.replace(
        "    {common}\n",
        _COMMON_PARAMS_DOC.replace("    {train_precision}\n", TRAIN_PRECISION_DOC),
    )
del _cls
