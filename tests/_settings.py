"""Tiny estimator settings shared by the tests: import them, never redefine them.

A few units per layer and a few epochs: a fit takes well under a second on the
tests' synthetic data. Each group says what its settings must still do. Also
:func:`short_windows`, the preprocessing of the tests that fit them on
windows, and :func:`public_estimator_classes`, the estimators the tests must
cover.
"""

import importlib
import inspect
import pkgutil

from sklearn.base import BaseEstimator

import sksiam
from sksiam.classification import (
    CNNClassifier,
    InceptionTimeClassifier,
    LSTMClassifier,
    ResNetClassifier,
)
from sksiam.transformations import Downsample, EulerFeatures, SlidingWindows

# --- Networks that must run, not learn (persistence, bad input, reproducibility).
TINY_CNN = dict(conv_channels=(4,), kernel_size=3, head_hidden=(8,), max_epochs=1)
TINY_LSTM = dict(hidden_sizes=(4,), head_hidden=(8,), max_epochs=1)
TINY_SIAMESE = dict(head_hidden=(8,), n_pairs=64, max_epochs=1)
CNN_ENCODER = {"conv_channels": (4,), "kernel_size": 3}

# --- Networks that must learn the tests' synthetic window signals.
# Architectures of the neural window classifiers, by class, and their training.
NETWORKS = {
    CNNClassifier: dict(
        conv_channels=(8,), kernel_size=3, pool=2, head_hidden=(8,), dropout=0.0
    ),
    LSTMClassifier: dict(hidden_sizes=(8,), head_hidden=(8,), head_dropout=0.0),
    ResNetClassifier: dict(conv_channels=(4, 8), kernel_sizes=(4, 3)),
    InceptionTimeClassifier: dict(
        n_filters=3, depth=3, kernel_sizes=(3, 5), bottleneck=4
    ),
}
TRAIN = dict(lr=1e-2, batch_size=16, max_epochs=8)
# Encoders of the Siamese and gesture classifiers, by network name.
ENCODERS = {
    "cnn": {"conv_channels": (6,), "kernel_size": 3, "pool": 2},
    "lstm": {"hidden_sizes": (6,)},
}

# --- scikit-learn's common checks (tests/test_common.py): they must pass
# check_classifiers_train's accuracy threshold on the checks' own data.
CHECKS_CNN = dict(
    conv_channels=(8,),
    kernel_size=1,
    pool=1,
    head_hidden=(8,),
    lr=1e-2,
    max_epochs=4,
    batch_size=8,
    random_state=0,
)
CHECKS_LSTM = dict(
    hidden_sizes=(8,),
    head_hidden=(8,),
    head_dropout=0.0,
    lr=1e-2,
    max_epochs=4,
    batch_size=8,
    random_state=0,
)
CHECKS_SIAMESE = dict(
    conv_channels=(4,),
    kernel_size=1,
    pool=1,
    head_hidden=(8,),
    n_pairs=128,
    lr=0.02,
    batch_size=32,
    max_epochs=3,
    random_state=0,
)
CHECKS_TRAINING = dict(
    head_hidden=(8,), lr=1e-2, max_epochs=4, batch_size=8, random_state=0
)
CHECKS_GESTURE_ENCODERS = {
    "cnn": {"conv_channels": (8,), "kernel_size": 1, "pool": 1},
    "lstm": {"hidden_sizes": (8,)},
}
CHECKS_RESNET = dict(
    conv_channels=(8,), kernel_sizes=(3,), lr=1e-2, batch_size=8, random_state=0
)
CHECKS_INCEPTION = dict(
    n_filters=4,
    depth=3,
    kernel_sizes=(3,),
    bottleneck=4,
    lr=1e-2,
    batch_size=8,
    random_state=0,
)


# --- Preprocessing to windows short enough for the tiny networks above.
def short_windows():
    """EulerFeatures, Downsample(2) and SlidingWindows(10, 5), unfitted."""
    return [EulerFeatures(), Downsample(2), SlidingWindows(10, 5)]


# Base classes for subclassing, exported but not estimators one fits as they are.
_BASE_CLASSES = {"BaseWindowClassifier"}


def public_estimator_classes():
    """``{name: class}`` of every estimator in the ``__all__`` of sksiam's modules."""
    found = {}
    modules = [sksiam] + [
        importlib.import_module(f"sksiam.{info.name}")
        for info in pkgutil.iter_modules(sksiam.__path__)
        if not info.name.startswith("_")
    ]
    for module in modules:
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if (
                inspect.isclass(obj)
                and issubclass(obj, BaseEstimator)
                and name not in _BASE_CLASSES
            ):
                found[name] = obj
    return found
