"""GestureClassifier: which gesture a window of kinematics belongs to."""

import numpy as np
import torch
from sklearn.utils._param_validation import StrOptions

from ..networks import CNNNet, LSTMNet
from ._neural import _NeuralWindowClassifier
from ._torch_base import DEPRECATED_DICT, ENCODER_CONSTRAINTS, ENCODER_PARAMS

__all__ = ["GestureClassifier"]

_NETWORKS = {"cnn": CNNNet, "lstm": LSTMNet}


class GestureClassifier(_NeuralWindowClassifier):
    """Multi-class window classifier that tells the gesture of a window.

    A CNN or LSTM encoder (the paper's error-detector encoders,
    :class:`~sksiam.networks.CNNNet` / :class:`~sksiam.networks.LSTMNet`)
    with a softmax head, trained with skorch on every window, each window
    inheriting its row's gesture label; it follows the window protocol, so
    ``predict`` answers per row and ``predict_windows`` per window. Give it
    to :class:`~sksiam.compose.GestureRouter` as ``gesture_classifier`` to
    route windows to the error detector of their *predicted* gesture, as a
    runtime monitor must (:class:`sksiam.runtime.RuntimeMonitor`).

    Labels may be any strings (``"G1"``, ``"G2"``, ..., and for instance
    ``"other"`` for motion outside every labelled gesture instance, see
    :func:`sksiam.experiments.stream_windows`).

    Parameters
    ----------
    network : {"cnn", "lstm"}, default="cnn"
        The encoder: the paper's CNN (two convolution blocks) or its LSTM
        (stacked LSTM layers).
    conv_channels : tuple of int, default=(64, 128)
        Output channels of each convolution block (``network="cnn"``).
    kernel_size : int, default=5
        Convolution kernel size, no padding (``network="cnn"``).
    pool : int, default=2
        Max-pooling size (``network="cnn"``).
    dropout : float, default=0.2
        Dropout in the convolution blocks (``network="cnn"``).
    hidden_sizes : tuple of int, default=(512, 128, 64)
        Hidden size of each LSTM layer (``network="lstm"``).

        The defaults are the paper's sizes
        (:class:`~sksiam.networks.CNNNet`, :class:`~sksiam.networks.LSTMNet`);
        the sizes of the other network are ignored.
    network_params : dict, default=None
        Deprecated: the dict these sizes were given in; it still overrides
        them, with a ``FutureWarning``.
    head_hidden : tuple of int, default=(256, 64)
        Hidden sizes of the fully connected head before the softmax.
    head_dropout : float, default=0.0
        Dropout in the head.
    lr : float, default=1e-3
        Learning rate of `optimizer`.
    batch_size : int, default=32
        Training windows per batch.
    max_epochs : int, default=10
        Training epochs; no validation split (skorch's random split would put
        windows of one instance on both sides), so tune it with a grouped
        cross-validation.
    optimizer : torch optimizer class, default=torch.optim.Adam
        Called as ``optimizer(params, lr=lr)``.
    class_weight : "balanced", dict or None, default="balanced"
        ``"balanced"`` weighs the cross-entropy of each gesture by
        ``n_windows / (n_classes * count)`` over the training windows, so that
        short, rare gestures (G1, G5 on JIGSAWS) are not drowned by the long
        ones; a dict ``{gesture: weight}`` sets the weights (1 for a gesture
        it leaves out); ``None`` weighs nothing. With two gestures the loss is
        a binary cross-entropy whose positive (``classes_[1]``) windows weigh
        ``weight[1] / weight[0]``.
    device : str or torch.device, default="cpu"
        Where the network trains; prediction runs where the fitted network
        is (see :meth:`to_device`).
    random_state : int, RandomState instance or None, default=None
        Seeds initialisation, dropout and shuffling; an int makes a CPU fit
        repeatable.
    verbose : int, default=0
        skorch's per-epoch log when positive.
    aggregate : {"mean", "majority"}, default="mean"
        How window probabilities become a row's probabilities in
        ``predict_proba`` (a row of one window, as the runtime monitor makes,
        is that window's).

    Attributes
    ----------
    net_ : skorch.NeuralNetClassifier
        The fitted skorch net (``NeuralNetBinaryClassifier`` when there are
        two gestures); ``net_.module_`` is the torch module.
    classes_ : ndarray of shape (n_classes,)
        The gestures, sorted.
    class_weight_ : ndarray of shape (n_classes,) or None
        Class weights used in the loss (more than two classes).
    pos_weight_ : float or None
        Positive-class weight used in the loss (two classes).
    n_channels_ : int
        Channels of the windows seen in ``fit``.
    window_length_ : int
        Length of the windows seen in ``fit``.
    n_features_in_ : int
        Number of features, when ``fit`` got a 2-D array.

    See Also
    --------
    sksiam.compose.GestureRouter : Routes rows by the gesture this predicts.
    sksiam.classification.CNNClassifier : The same network as error detector.

    Notes
    -----
    Prediction runs the torch module directly in eval mode, not through
    skorch, as for :class:`~sksiam.classification.CNNClassifier`. With the
    CNN, a last training batch of a single window is dropped (batch
    normalisation cannot train on it).

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import GestureClassifier
    >>> rng = np.random.RandomState(0)
    >>> y = np.array(["G1", "G2", "G3"] * 10)
    >>> X = [rng.normal(size=(2, 2, 12)) + 2 * int(g[1]) for g in y]
    >>> clf = GestureClassifier(
    ...     conv_channels=(4,), kernel_size=3,
    ...     head_hidden=(8,), lr=1e-2, max_epochs=20, random_state=0,
    ... ).fit(X, y)
    >>> clf.classes_.tolist()
    ['G1', 'G2', 'G3']
    >>> clf.predict(X[:3]).tolist()
    ['G1', 'G2', 'G3']
    >>> clf.predict_proba_windows(X[:1]).shape
    (2, 3)
    """

    _parameter_constraints: dict = {
        **{
            k: v
            for k, v in _NeuralWindowClassifier._parameter_constraints.items()
            if k != "pos_weight"
        },
        **ENCODER_CONSTRAINTS,
        "network": [StrOptions(set(_NETWORKS))],
        "network_params": DEPRECATED_DICT,
        "class_weight": [StrOptions({"balanced"}), dict, None],
        "aggregate": [StrOptions({"mean", "majority"})],
    }

    def __init__(
        self,
        network="cnn",
        *,
        conv_channels=(64, 128),
        kernel_size=5,
        pool=2,
        dropout=0.2,
        hidden_sizes=(512, 128, 64),
        network_params=None,
        head_hidden=(256, 64),
        head_dropout=0.0,
        lr=1e-3,
        batch_size=32,
        max_epochs=10,
        optimizer=torch.optim.Adam,
        class_weight="balanced",
        device="cpu",
        random_state=None,
        verbose=0,
        aggregate="mean",
    ):
        self.network = network
        self.conv_channels = conv_channels
        self.kernel_size = kernel_size
        self.pool = pool
        self.dropout = dropout
        self.hidden_sizes = hidden_sizes
        self.network_params = network_params
        self.head_hidden = head_hidden
        self.head_dropout = head_dropout
        self.lr = lr
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.optimizer = optimizer
        self.class_weight = class_weight
        self.device = device
        self.random_state = random_state
        self.verbose = verbose
        self.aggregate = aggregate

    # The shared training loop reads these. A gesture classifier always
    # trains a new network (no warm_start audit parameter).
    warm_start = False

    def _logit_index(self):
        # Gestures have no erroneous class: with two, the logit is classes_[1]'s,
        # weighed by class_weight as its own class.
        return 1

    @property
    def _module_class(self):
        return _NETWORKS[self.network]

    @property
    def pos_weight(self):
        # "auto" is balanced class weights (or the negative/positive ratio
        # with two classes) in the shared training loop.
        return "auto" if self.class_weight == "balanced" else None

    def _loss_weights(self, y, n_classes):
        if not isinstance(self.class_weight, dict):
            return super()._loss_weights(y, n_classes)
        unknown = [c for c in self.class_weight if c not in set(self.classes_)]
        if unknown:
            raise ValueError(
                f"GestureClassifier: class_weight names {unknown}, which are not "
                f"among the training labels {self.classes_.tolist()}."
            )
        weights = np.array(
            [float(self.class_weight.get(c, 1.0)) for c in self.classes_]
        )
        if not (np.isfinite(weights).all() and (weights > 0).all()):
            raise ValueError(
                "GestureClassifier: class_weight must give positive finite weights; "
                f"got {weights.tolist()} for {self.classes_.tolist()}."
            )
        if n_classes == 2:
            self.pos_weight_, self.class_weight_ = float(weights[1] / weights[0]), None
            return {"criterion__pos_weight": torch.tensor(self.pos_weight_)}
        self.pos_weight_, self.class_weight_ = None, weights
        return {"criterion__weight": torch.tensor(weights, dtype=torch.float32)}

    _deprecated_architecture = "network_params"

    @property
    def _architecture_params(self):
        return ENCODER_PARAMS[self.network]

    def _drop_last(self, n_windows):
        return (
            self.network == "cnn"
            and n_windows > self.batch_size
            and n_windows % self.batch_size == 1
        )
