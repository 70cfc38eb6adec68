"""scikit-learn's private classes that model files store, and their checks.

Fitted tree models keep their state in private classes: ``Tree`` (decision
trees and forests), and ``_BinMapper``, ``TreePredictor`` and the loss and
link objects of ``HistGradientBoostingClassifier``. A model file stores them
through their ``__reduce_ex__`` form (class, plain-data arguments and state),
so the format depends on their layout, which scikit-learn may change in any
release. :data:`SKLEARN_VERSIONS` says which scikit-learn versions sksiam.io
is tested with; outside them, storing or reading these classes is refused
with an error that names the versions (models without them, such as
``LogisticRegression`` or the networks, are not affected).

Tree models are traversed by compiled code that trusts its node arrays; a
file whose indices point outside them (or back up the tree) is refused here
rather than read out of bounds or looped over at predict time.
"""

import functools
import importlib

import numpy as np

from ._allowlist import class_path, refuse
from ._versions import major_minor

# The first and last scikit-learn major.minor, inclusive, whose private
# classes sksiam.io writes and reads: tests/io passes with each of them. (The
# rest of sksiam needs scikit-learn 1.9: compose imports its metadata-routing
# helpers, so 1.6 to 1.8 cannot be tested.)
SKLEARN_VERSIONS = ((1, 9), (1, 9))


def supported_sklearn():
    """The supported scikit-learn versions in words: ``"1.9"``, ``"1.9 to 1.10"``."""
    low, high = (".".join(map(str, v)) for v in SKLEARN_VERSIONS)
    return low if low == high else f"{low} to {high}"


def sklearn_unsupported():
    """Why this scikit-learn cannot store or read private classes, or None."""
    import sklearn

    version = major_minor(sklearn.__version__)
    low, high = SKLEARN_VERSIONS
    if version is not None and low <= version <= high:
        return None
    return (
        "it holds scikit-learn's private classes (the trees of tree models, the "
        "binning, predictors and losses of HistGradientBoostingClassifier), whose "
        f"layout sksiam.io supports for scikit-learn {supported_sklearn()} only; "
        f"this is scikit-learn {sklearn.__version__}. "
        "Install a supported scikit-learn, or use joblib (and load such files only "
        "from sources you trust)"
    )


# The private classes a model file may name, as ``module.qualname``.
PRIVATE_CLASSES = (
    "sklearn._loss.loss.HalfBinomialLoss",
    "sklearn._loss.loss.HalfMultinomialLoss",
    "sklearn._loss._loss.CyHalfBinomialLoss",
    "sklearn._loss._loss.CyHalfMultinomialLoss",
    "sklearn._loss.link.LogitLink",
    "sklearn._loss.link.MultinomialLogit",
    "sklearn._loss.link.Interval",
    "sklearn.ensemble._hist_gradient_boosting.binning._BinMapper",
    "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",
    "sklearn.tree._tree.Tree",
)


@functools.cache
def private_classes():
    """``{path: class}`` of :data:`PRIVATE_CLASSES`.

    Imported from this fixed table (never from a name a file gives), and
    only where :func:`sklearn_unsupported` is None: elsewhere the classes may
    have moved or changed.
    """
    table = {}
    for path in PRIVATE_CLASSES:
        module, _, name = path.rpartition(".")
        table[path] = getattr(importlib.import_module(module), name)
    return table


def private_path(cls):
    """The stored name of a private class, or None if it is not allowed."""
    path = class_path(cls)
    return path if private_classes().get(path) is cls else None


def lookup_private(path, where):
    """The private class named `path`, or a ModelFileError at `where`."""
    table = private_classes()
    if not isinstance(path, str) or path not in table:
        raise refuse("object", path, table, where)
    return table[path]


# ------------------------------------------------------------ tree checks


def _check_children(left, right, internal, n):
    parents = np.flatnonzero(internal)
    for child in (left, right):
        c = np.asarray(child, dtype=np.int64)[internal]
        if ((c <= parents) | (c >= n)).any():
            raise ValueError(
                "a node's child index is out of range (children follow their parent)"
            )


def _check_tree(tree):
    n = tree.node_count
    left, right = tree.children_left, tree.children_right
    internal = left != -1
    if not np.array_equal(internal, right != -1):
        raise ValueError("a node has one child")
    _check_children(left, right, internal, n)
    feature = tree.feature[internal]
    if ((feature < 0) | (feature >= tree.n_features)).any():
        raise ValueError("a split uses a feature index out of range")


def _check_tree_predictor(predictor):
    from sklearn.ensemble._hist_gradient_boosting.common import (
        PREDICTOR_RECORD_DTYPE,
        X_BITSET_INNER_DTYPE,
    )

    nodes = predictor.nodes
    # The compiled predictor reads the records by offset: another layout (a
    # hostile file, or one of a scikit-learn whose records differ) is refused.
    if not isinstance(nodes, np.ndarray) or nodes.dtype != PREDICTOR_RECORD_DTYPE:
        raise ValueError(
            f"its nodes are not records of this scikit-learn's layout "
            f"{PREDICTOR_RECORD_DTYPE}"
        )
    for name in ("raw_left_cat_bitsets", "binned_left_cat_bitsets"):
        bitsets = getattr(predictor, name)
        if not isinstance(bitsets, np.ndarray) or bitsets.dtype != X_BITSET_INNER_DTYPE:
            raise ValueError(f"its {name} are not {X_BITSET_INNER_DTYPE} arrays")
    internal = nodes["is_leaf"] == 0
    _check_children(nodes["left"], nodes["right"], internal, len(nodes))
    if (nodes["feature_idx"][internal] < 0).any():
        raise ValueError("a split uses a negative feature index")
    categorical = internal & (nodes["is_categorical"] != 0)
    n_bitsets = min(
        len(predictor.raw_left_cat_bitsets), len(predictor.binned_left_cat_bitsets)
    )
    if (nodes["bitset_idx"][categorical] >= n_bitsets).any():
        raise ValueError("a categorical split points past the bitsets")


_OBJECT_CHECKS = {
    "sklearn.tree._tree.Tree": _check_tree,
    "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor": (
        _check_tree_predictor
    ),
}


def check_object(obj):
    """Raise ValueError if a rebuilt private object is inconsistent."""
    check = _OBJECT_CHECKS.get(class_path(type(obj)))
    if check is not None:
        check(obj)


def check_estimator(est):
    """Cross-checks of an estimator's fitted state against its parameters:
    a sksiam network's skorch net against the architecture parameters, a
    tree model's nodes against its input size."""
    changes = getattr(est, "_architecture_changes", None)
    if callable(changes) and "net_" in getattr(est, "__dict__", {}):
        changed = changes()
        if changed:
            raise ValueError(
                f"its network was built with {changed} (the estimator's "
                "parameters on the right)"
            )
    name = type(est).__name__
    if name == "DecisionTreeClassifier" and hasattr(est, "tree_"):
        if est.tree_.n_features != est.n_features_in_:
            raise ValueError(
                f"its tree splits on {est.tree_.n_features} features but "
                f"n_features_in_ is {est.n_features_in_}"
            )
    if name == "HistGradientBoostingClassifier" and hasattr(est, "_predictors"):
        is_categorical = est.is_categorical_
        for predictors in est._predictors:
            for predictor in predictors:
                nodes = predictor.nodes
                internal = nodes["is_leaf"] == 0
                feature = nodes["feature_idx"][internal]
                if (feature >= est.n_features_in_).any():
                    raise ValueError("a split uses a feature index out of range")
                categorical = feature[nodes["is_categorical"][internal] != 0]
                if len(categorical) and (
                    is_categorical is None or not is_categorical[categorical].all()
                ):
                    raise ValueError("a categorical split on a numeric feature")
