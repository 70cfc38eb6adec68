"""The one fit path of the torch window classifiers (the skorch family and Siamese).

:class:`_TorchWindowClassifier` owns what every torch detector shares: the
training parameters and their validation, the class count, the device check,
the seeding of torch's generators (forked, so the caller's state is restored,
CUDA generators included), the head sizes and the architecture parameters. A
family adds its architecture (flat parameters in ``__init__``, one per size, as
everywhere in sksiam) and ``_train``, which runs inside the seeded block.
"""

import warnings
from contextlib import nullcontext
from numbers import Integral, Real

import torch
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval, StrOptions

from ._base import BaseWindowClassifier
from ._torch_utils import check_device, seed_from_random_state, seeded_torch

__all__ = []

#: Architecture parameters of the paper's two encoders, for the classifiers
#: that can build either (GestureClassifier, SiameseVotingClassifier).
ENCODER_PARAMS = {
    "cnn": ("conv_channels", "kernel_size", "pool", "dropout"),
    "lstm": ("hidden_sizes",),
}

# Parameters that are tuples of layer sizes (never empty).
_SIZE_PARAMS = ("conv_channels", "hidden_sizes", "kernel_sizes")

#: Constraints of every architecture parameter, whichever family reads it.
ARCHITECTURE_CONSTRAINTS = {
    "conv_channels": [tuple, list],
    "kernel_size": [Interval(Integral, 1, None, closed="left")],
    "kernel_sizes": [tuple, list],
    "pool": [Interval(Integral, 1, None, closed="left")],
    "dropout": [Interval(Real, 0, 1, closed="left")],
    "hidden_sizes": [tuple, list],
    "n_filters": [Interval(Integral, 1, None, closed="left")],
    "depth": [Interval(Integral, 1, None, closed="left")],
    "bottleneck": [Interval(Integral, 0, None, closed="left")],
}

#: Constraints of the paper's two encoders' parameters.
ENCODER_CONSTRAINTS = {
    k: ARCHITECTURE_CONSTRAINTS[k] for names in ENCODER_PARAMS.values() for k in names
}

#: Constraint of the dict parameters replaced by flat ones (encoder_params of
#: SiameseVotingClassifier, network_params of GestureClassifier).
DEPRECATED_DICT = [dict, None]


#: Constraint of ``train_precision``, for the families that take it.
TRAIN_PRECISION_CONSTRAINT = {"train_precision": [StrOptions({"float32", "bfloat16"})]}

#: Its docstring entry.
TRAIN_PRECISION_DOC = """\
    train_precision : {"float32", "bfloat16"}, default="float32"
        Precision of the training passes. ``"bfloat16"`` runs them under
        ``torch.autocast`` in bfloat16 (matrix products and the LSTM layers;
        parameters, gradients, loss and optimiser stay float32): measured on
        this project's CPU, 1.2-1.6x as fast for the LSTM and 1.5-2.2x for
        the Siamese-LSTM, no faster for the CNN encoders, and a different fit
        (window ROC AUC within 0.03 on two folds; see the performance page of
        the documentation). Prediction is float32 either way (see
        `inference`).
"""


def check_sizes(name, sizes, *, allow_empty):
    """Validate a tuple of layer sizes; return it as a tuple of int."""
    sizes = tuple(sizes)
    if (not sizes and not allow_empty) or not all(
        isinstance(s, Integral) and not isinstance(s, bool) and s >= 1 for s in sizes
    ):
        what = "a tuple of" if allow_empty else "a non-empty tuple of"
        raise ValueError(f"{name} must be {what} positive ints; got {sizes!r}.")
    return tuple(int(s) for s in sizes)


class _TorchWindowClassifier(BaseWindowClassifier):
    """Base of the torch window classifiers: one fit path, one parameter style.

    ``fit`` checks the classes and the device, draws a torch seed from
    `random_state` and calls ``_train(windows, y, side, device=, seed=, rng=,
    warm=)`` inside :func:`~sksiam.classification._torch_utils.seeded_torch`:
    module initialisation, dropout and shuffling are seeded, and every
    generator the block seeds is restored after it. `seed` also seeds the
    family's own torch generators (the Siamese pair sampler), `rng` (the numpy
    generator the seed came from) its numpy draws (the reference subsample).
    """

    _parameter_constraints: dict = {
        **BaseWindowClassifier._parameter_constraints,
        "head_hidden": [tuple, list],
        "head_dropout": [Interval(Real, 0, 1, closed="left")],
        "lr": [Interval(Real, 0, None, closed="neither")],
        "batch_size": [Interval(Integral, 1, None, closed="left")],
        "max_epochs": [Interval(Integral, 1, None, closed="left")],
        "device": [str, torch.device],
        "random_state": ["random_state"],
        "verbose": ["verbose"],
        "warm_start": ["boolean"],
    }

    #: Whether the family detects errors against a normal class (two classes).
    _binary_only = False

    #: The dict parameter the flat architecture parameters replace, if any.
    _deprecated_architecture = None

    def set_params(self, **params):
        """Set the parameters of this estimator (scikit-learn's ``set_params``).

        The parameters are flat (``lr``, ``conv_channels``, ...); skorch-style
        nested names of a parameter that is not an estimator
        (``optimizer__weight_decay``) are refused with what to pass instead.

        Parameters
        ----------
        **params : dict
            Estimator parameters.

        Returns
        -------
        self : estimator instance
            Estimator instance.
        """
        own = self.get_params(deep=False)
        for key in params:
            head, nested, _ = key.partition("__")
            if nested and head in own and not hasattr(own[head], "set_params"):
                hint = (
                    "e.g. optimizer=functools.partial(torch.optim.Adam, "
                    "weight_decay=1e-4)"
                    if head == "optimizer"
                    else f"a new {head}"
                )
                shown = repr(own[head])
                if len(shown) > 60 or "\n" in shown:  # a torch module, say
                    shown = f"a {type(own[head]).__name__}"
                raise ValueError(
                    f"{type(self).__name__}.set_params: {key!r} sets a parameter "
                    f"of {head} ({shown}), which is not an estimator and has none "
                    f"to set; pass {head} itself instead ({hint})."
                )
        return super().set_params(**params)

    def _train(self, windows, y, side, *, device, seed, rng, warm):
        raise NotImplementedError

    def _is_trained(self):
        """Whether a fitted network exists for ``warm_start`` to continue."""
        raise NotImplementedError

    def _check_n_classes(self):
        classes = self.classes_.tolist()
        n = len(classes)
        if self._binary_only and n != 2:
            raise ValueError(
                "Only binary classification is supported. "
                f"{type(self).__name__} needs exactly 2 classes (the normal one "
                f"and the erroneous pos_label); got {n} class"
                f"{'es' if n != 1 else ''}: {classes}."
            )
        if n < 2:
            raise ValueError(
                f"{type(self).__name__} needs at least 2 classes to fit; y holds 1 "
                f"class ({classes[0]!r})."
            )

    def _fit_windows(self, windows, y, rows, side=None):
        old = self._deprecated_architecture
        if old is not None and isinstance(getattr(self, old), dict):
            warnings.warn(
                f"{type(self).__name__}: {old} is deprecated and will be removed; "
                "pass the sizes as parameters of their own: "
                f"{', '.join(f'{k}={v!r}' for k, v in getattr(self, old).items())}.",
                FutureWarning,
                stacklevel=3,  # the caller of fit
            )
        self._check_n_classes()
        device = check_device(self.device)
        rng = check_random_state(self.random_state)
        warm = bool(self.warm_start) and self._is_trained()
        seed = seed_from_random_state(rng)
        with seeded_torch(seed, device):
            self._train(windows, y, side, device=device, seed=seed, rng=rng, warm=warm)
        return self

    def _training_precision(self, device):
        """The context the training passes run in (``train_precision``)."""
        if getattr(self, "train_precision", "float32") == "float32":
            return nullcontext()
        # The block spans the optimiser steps too, and autocast's cache keeps
        # the first bfloat16 copy of each weight until the outermost block
        # exits: cached, every forward pass would use the initial weights.
        return torch.autocast(device.type, dtype=torch.bfloat16, cache_enabled=False)

    def _head_hidden(self):
        return check_sizes("head_hidden", self.head_hidden, allow_empty=True)

    def _deprecated_dict(self, name, *, allowed=None):
        """The dict of the deprecated parameter `name` ({} when unset).

        `allowed` (if given) lists the keys it may hold. ``fit`` warns once.
        """
        old = getattr(self, name)
        if old is None:
            return {}
        unknown = sorted(set(old) - set(allowed if allowed is not None else old))
        if unknown:
            raise ValueError(
                f"{type(self).__name__}: unknown {name} {unknown}; this network "
                f"accepts {list(allowed)}."
            )
        return dict(old)

    def _architecture(self, names, *, deprecated=None):
        """The architecture parameters `names` as module keyword arguments.

        `deprecated` names the dict parameter the flat ones replace; a dict
        there overrides them, with a FutureWarning (its keys must be among
        `names`).
        """
        params = {name: getattr(self, name) for name in names}
        if deprecated is not None:
            params.update(self._deprecated_dict(deprecated, allowed=names))
        for name in set(params) & set(_SIZE_PARAMS):
            params[name] = check_sizes(name, params[name], allow_empty=False)
        return params
