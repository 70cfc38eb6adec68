"""The classes and functions a model file may name, and their lookup.

Loading never imports a module or calls a class that a file names: a name is
looked up in these fixed tables, and anything else is refused. scikit-learn's
private classes (tree arrays, binning, predictors, losses) have their own
table in :mod:`._sklearn_private`, which depends on the scikit-learn version.
"""

import functools
import inspect

from ._errors import ModelFileError

# numpy bit generators whose state is plain data.
BIT_GENERATORS = ("MT19937", "PCG64", "PCG64DXSM", "Philox", "SFC64")


def class_path(obj):
    """``module.qualname`` of a class or function."""
    return f"{obj.__module__}.{obj.__qualname__}"


@functools.cache
def allow_list():
    """The classes and functions a model file may name, by kind.

    Returns
    -------
    table : dict
        ``{"estimator" | "skorch" | "ref": {path: object}}``. Estimators are
        rebuilt as ``cls(**params)`` then given their fitted attributes;
        skorch nets from their parameters and weights; refs are classes and
        functions that appear as parameter values and are never called by
        the loader.
    """
    import skorch
    import torch
    from sklearn import (
        compose,
        dummy,
        ensemble,
        frozen,
        linear_model,
        pipeline,
        preprocessing,
    )
    from sklearn import tree as sktree
    from sklearn.base import BaseEstimator

    from .. import classification, networks, transformations
    from .. import compose as sksiam_compose

    # Every public, concrete estimator of sksiam's own subpackages (their
    # ``__init__`` only stores parameters).
    estimators = {}
    for subpackage in (classification, sksiam_compose, transformations):
        for name in subpackage.__all__:
            obj = getattr(subpackage, name)
            if (
                isinstance(obj, type)
                and issubclass(obj, BaseEstimator)
                and not inspect.isabstract(obj)
            ):
                estimators[f"{subpackage.__name__}.{name}"] = obj
    for module, names in [
        (pipeline, ["Pipeline"]),
        (compose, ["ColumnTransformer"]),
        (preprocessing, ["FunctionTransformer", "LabelEncoder", "StandardScaler"]),
        (linear_model, ["LogisticRegression"]),
        (
            ensemble,
            [
                "HistGradientBoostingClassifier",
                "RandomForestClassifier",
                "VotingClassifier",
            ],
        ),
        (sktree, ["DecisionTreeClassifier"]),
        (dummy, ["DummyClassifier"]),
        (frozen, ["FrozenEstimator"]),
    ]:
        for name in names:
            estimators[f"{module.__name__}.{name}"] = getattr(module, name)

    nets = {
        "skorch.NeuralNetBinaryClassifier": skorch.NeuralNetBinaryClassifier,
        "skorch.NeuralNetClassifier": skorch.NeuralNetClassifier,
    }

    refs = {
        f"sksiam.networks.{name}": getattr(networks, name) for name in networks.__all__
    }
    refs["sksiam.classification.window_summary_features"] = (
        classification.window_summary_features
    )
    for name in ("Adam", "AdamW", "SGD", "RMSprop", "Adagrad"):
        refs[f"torch.optim.{name}"] = getattr(torch.optim, name)
    for name in ("BCEWithLogitsLoss", "CrossEntropyLoss"):
        refs[f"torch.nn.{name}"] = getattr(torch.nn, name)
    refs["torch.utils.data.DataLoader"] = torch.utils.data.DataLoader
    refs["skorch.dataset.Dataset"] = skorch.dataset.Dataset
    # Estimator classes may appear as values too (a class as a parameter):
    # see ``lookup_ref``.
    return {"estimator": estimators, "skorch": nets, "ref": refs}


@functools.cache
def reverse_allow_list():
    """``{kind: {id(object): path}}``: the name under which to store an object."""
    return {
        kind: {id(obj): path for path, obj in table.items()}
        for kind, table in allow_list().items()
    }


def refuse(kind, path, table, where):
    """The error for a name outside `table`, listing what is allowed."""
    return ModelFileError(
        f"{where}: the file names the {kind} {path!r}, which is not on "
        f"sksiam.io's allow-list; refusing to build it. Allowed {kind}s: "
        f"{', '.join(sorted(table))}."
    )


def lookup(kind, path, where):
    """The allow-listed object named `path`, or a ModelFileError at `where`."""
    table = allow_list()[kind]
    if not isinstance(path, str) or path not in table:
        raise refuse(kind, path, table, where)
    return table[path]


def lookup_ref(path, where):
    """A class or function stored as a value: a ref or an estimator class."""
    table = allow_list()
    if isinstance(path, str) and path in table["estimator"]:
        return table["estimator"][path]
    return lookup("ref", path, where)


def ref_path(value):
    """The allow-listed name of a class or function, or None."""
    reverse = reverse_allow_list()
    return reverse["ref"].get(id(value), reverse["estimator"].get(id(value)))


def sksiam_networks():
    """The network classes a skorch net's ``module`` may be."""
    return {
        obj
        for path, obj in allow_list()["ref"].items()
        if path.startswith("sksiam.networks.")
    }
