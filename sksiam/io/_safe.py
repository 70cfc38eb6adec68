"""Safe model files: estimators stored as data, loaded without unpickling.

A model file is a zip archive holding

* ``manifest.json``: the format, the versions of sksiam, scikit-learn, skorch,
  torch and numpy that wrote it, and the estimator as a tree of plain JSON
  values: for each estimator its class (a name on an allow-list), its
  ``get_params(deep=False)`` and its fitted attributes;
* ``arrays/<n>.npy``: every numpy array and torch tensor of the tree, in
  numpy's ``.npy`` format, read back with ``allow_pickle=False``.

Loading never imports a module or calls a class that the file names: a class
name is looked up in a fixed table of the classes sksiam ships or composes
(:func:`_allow_list`), and anything else is refused. Network weights are
``state_dict`` tensors poured into a network that sksiam rebuilds from the
estimator's own parameters.
"""

import copyreg
import functools
import inspect
import io
import json
import math
import os
import re
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np

from .. import __version__
from ..utils._validation import check_int

__all__ = ["ModelFileError", "ModelVersionWarning", "load", "read_manifest", "save"]

FORMAT = "sksiam-model"
FORMAT_VERSION = 1
_MANIFEST = "manifest.json"
_ARRAY_NAME = re.compile(r"arrays/[0-9]+\.npy")
# Fixed zip timestamps: the same model gives the same bytes.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
# sksiam.io stores arrays uncompressed and deflates only the JSON manifest,
# which compresses about 10x; a member claiming more than this ratio (beyond a
# small allowance) is a decompression bomb, refused before it is inflated.
_MAX_RATIO = 100
_RATIO_ALLOWANCE = 1 << 20
# Attributes that skorch's ``initialize()`` rebuilds from the net's parameters.
_SKORCH_REBUILT = frozenset(
    {
        "initialized_",
        "init_context_",
        "callbacks_",
        "prefixes_",
        "cuda_dependent_attributes_",
        "virtual_params_",
        "_modules",
        "_criteria",
        "_optimizers",
        "module_",
        "criterion_",
        "optimizer_",
        "history_",
    }
)


class ModelFileError(ValueError):
    """A model file that :func:`sksiam.io.load` refuses to rebuild.

    Raised for a file that is not a sksiam model file, was written by another
    sksiam major.minor version, names a class outside the allow-list, holds
    pickled data, or lacks an entry it refers to. The message says which
    entry and why.

    Examples
    --------
    >>> from sksiam.io import ModelFileError
    >>> issubclass(ModelFileError, ValueError)
    True
    """


class ModelVersionWarning(UserWarning):
    """A model file written with other versions of sksiam's dependencies.

    The file loads, but scikit-learn, skorch, torch or numpy (or sksiam's
    patch level) differ from the ones that wrote it, so predictions may
    differ slightly.

    Examples
    --------
    >>> from sksiam.io import ModelVersionWarning
    >>> issubclass(ModelVersionWarning, UserWarning)
    True
    """


# ------------------------------------------------------------------ allow-list


def _path(obj):
    return f"{obj.__module__}.{obj.__qualname__}"


@functools.cache
def _allow_list():
    """The classes and functions a model file may name, by kind.

    Returns
    -------
    table : dict
        ``{"estimator" | "object" | "skorch" | "ref": {path: object}}``.
        Estimators are rebuilt as ``cls(**params)`` then given their fitted
        attributes; objects are rebuilt from their ``__reduce_ex__`` form
        (class and plain-data arguments and state); skorch nets from their
        parameters and weights; refs are classes and functions that appear as
        parameter values and are never called by the loader.
    """
    import skorch
    import torch
    from sklearn import dummy, ensemble, frozen, linear_model, pipeline, preprocessing
    from sklearn import tree as sktree
    from sklearn._loss import _loss as cyloss
    from sklearn._loss import link, loss
    from sklearn.base import BaseEstimator
    from sklearn.ensemble._hist_gradient_boosting import binning, predictor
    from sklearn.tree import _tree

    from .. import classification, compose, networks, transformations

    # Every public, concrete estimator of sksiam's own subpackages (their
    # ``__init__`` only stores parameters).
    estimators = {}
    for subpackage in (classification, compose, transformations):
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
        (preprocessing, ["LabelEncoder", "StandardScaler"]),
        (linear_model, ["LogisticRegression"]),
        (ensemble, ["HistGradientBoostingClassifier", "RandomForestClassifier"]),
        (sktree, ["DecisionTreeClassifier"]),
        (dummy, ["DummyClassifier"]),
        (frozen, ["FrozenEstimator"]),
    ]:
        for name in names:
            estimators[f"{module.__name__}.{name}"] = getattr(module, name)

    objects = {
        _path(cls): cls
        for cls in (
            loss.HalfBinomialLoss,
            loss.HalfMultinomialLoss,
            cyloss.CyHalfBinomialLoss,
            cyloss.CyHalfMultinomialLoss,
            link.LogitLink,
            link.MultinomialLogit,
            link.Interval,
            binning._BinMapper,
            predictor.TreePredictor,
            _tree.Tree,
        )
    }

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
    # Estimator classes may appear as values too (e.g. a class as a parameter).
    return {"estimator": estimators, "object": objects, "skorch": nets, "ref": refs}


@functools.cache
def _reverse_allow_list():
    return {
        kind: {id(obj): path for path, obj in table.items()}
        for kind, table in _allow_list().items()
    }


def _lookup(kind, path, where):
    table = _allow_list()[kind]
    if not isinstance(path, str) or path not in table:
        allowed = sorted(table)
        raise ModelFileError(
            f"{where}: the file names the {kind} {path!r}, which is not on "
            f"sksiam.io's allow-list; refusing to build it. Allowed {kind}s: "
            f"{', '.join(allowed)}."
        )
    return table[path]


# ----------------------------------------------------------- module builders


def _siamese_module(est):
    """A fresh SiameseNet of `est`'s architecture (weights are loaded after)."""
    from ..networks import SiameseNet

    return SiameseNet(
        est._build_encoder(est.n_channels_, est.window_length_),
        est._head_hidden(),
        est.head_dropout,
    )


def _module_builders():
    """``{estimator class: {attribute: builder(estimator) -> nn.Module}}``."""
    from ..classification import SiameseVotingClassifier

    return {SiameseVotingClassifier: {"module_": _siamese_module}}


def _architecture(module):
    """What must match for a ``state_dict`` to mean the same network."""
    return (
        [(name, type(m)) for name, m in module.named_modules()],
        {k: tuple(v.shape) for k, v in module.state_dict().items()},
    )


@functools.cache
def _torch():
    import torch

    return torch


def _quiet_rng():
    """Fork torch's CPU RNG: building a network to load weights into must not
    change the caller's random stream."""
    return _torch().random.fork_rng(devices=[])


# -------------------------------------------------------------------- writer


class _Writer:
    """Encode an object tree as JSON values plus a table of arrays."""

    def __init__(self):
        self.arrays = {}
        self.memo = {}
        self.active = set()
        # Keep every encoded object alive so that ``id`` values stay unique.
        self._alive = []

    def _fail(self, where, what):
        raise TypeError(
            f"sksiam.io cannot store {where}: {what}. Only the estimators sksiam "
            "ships or composes, with plain-data parameters, can be stored as data; "
            "use joblib for other models (and load such files only from trusted "
            "sources)."
        )

    def _memo_start(self, value, where):
        key = id(value)
        if key in self.active:
            self._fail(where, "it refers to itself (a cycle)")
        if key in self.memo:
            return {"__kind__": "memo", "id": self.memo[key]}, None
        n = len(self.memo)
        self.memo[key] = n
        self._alive.append(value)
        return None, n

    def _add_array(self, a):
        name = f"arrays/{len(self.arrays)}.npy"
        self.arrays[name] = a
        return name

    def encode(self, value, where):
        torch = _torch()
        # numpy scalars first: np.float64 and np.str_ also subclass float and str.
        if isinstance(value, np.generic):
            return self._encode_scalar(value, where)
        if value is None or isinstance(value, (bool, str)):
            return value
        if isinstance(value, int):
            return int(value)
        if isinstance(value, float):
            if math.isfinite(value):
                return value
            return {"__kind__": "float", "value": repr(value)}
        if isinstance(value, list):
            return [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if type(value) is tuple:
            items = [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
            return {"__kind__": "tuple", "items": items}
        if type(value) is dict:
            items = [
                [self.encode(k, f"{where} key"), self.encode(v, f"{where}[{k!r}]")]
                for k, v in value.items()
            ]
            return {"__kind__": "dict", "items": items}
        if type(value) in (set, frozenset):
            items = sorted(value, key=repr)
            return {
                "__kind__": type(value).__name__,
                "items": [self.encode(v, f"{where} item") for v in items],
            }
        if isinstance(value, np.ndarray):
            return self._encode_array(value, where)
        if isinstance(value, torch.Tensor):
            return self._encode_tensor(value, where)
        if isinstance(value, torch.device):
            return {"__kind__": "device", "value": str(value)}
        if isinstance(value, np.dtype):
            if value.hasobject:
                self._fail(where, f"the object dtype {value}")
            return {"__kind__": "dtype", "descr": np.lib.format.dtype_to_descr(value)}
        if isinstance(value, np.random.Generator):
            return self._encode_generator(value, where)
        if isinstance(value, np.random.RandomState):
            return {
                "__kind__": "random_state",
                "state": self.encode(value.get_state(legacy=False), where),
            }
        if isinstance(value, type) and issubclass(value, np.generic):
            return {"__kind__": "nptype", "dtype": np.dtype(value).str}
        reverse = _reverse_allow_list()
        if isinstance(value, type) or inspect.isroutine(value):
            for kind in ("ref", "estimator"):
                if id(value) in reverse[kind]:
                    return {"__kind__": "ref", "path": reverse[kind][id(value)]}
            name = getattr(value, "__qualname__", repr(value))
            self._fail(
                where,
                f"the class or function {getattr(value, '__module__', '?')}.{name} is "
                "code, and is not on the allow-list of classes and functions a model "
                "file may name",
            )
        if id(type(value)) in reverse["skorch"]:
            return self._encode_skorch(value, where)
        if id(type(value)) in reverse["estimator"]:
            return self._encode_estimator(value, where)
        if id(type(value)) in reverse["object"]:
            return self._encode_object(value, where)
        if isinstance(value, torch.nn.Module):
            self._fail(
                where,
                f"a torch module ({type(value).__name__}) outside an estimator that "
                "sksiam.io knows how to rebuild it from",
            )
        self._fail(
            where, f"an object of type {_path(type(value))}, not on the allow-list"
        )

    def _encode_scalar(self, value, where):
        if value.dtype.hasobject or value.dtype.kind not in "biufUS":
            self._fail(where, f"a numpy scalar of dtype {value.dtype}")
        item = value.item()
        if isinstance(item, bytes):
            item = item.decode("latin-1")
        return {
            "__kind__": "scalar",
            "dtype": value.dtype.str,
            "value": self.encode(item, where),
        }

    def _encode_array(self, a, where):
        if type(a) is not np.ndarray:
            self._fail(where, f"an array subclass {type(a).__name__}")
        ref, n = self._memo_start(a, where)
        if ref is not None:
            return ref
        if a.dtype.hasobject:
            if a.dtype != object:
                self._fail(where, f"a structured array with object fields ({a.dtype})")
            items = [self.encode(v, f"{where}[{i}]") for i, v in enumerate(a.ravel())]
            return {
                "__kind__": "object_array",
                "id": n,
                "shape": list(a.shape),
                "items": items,
            }
        name = self._add_array(a)
        return {
            "__kind__": "ndarray",
            "id": n,
            "file": name,
            "descr": np.lib.format.dtype_to_descr(a.dtype),
            "shape": list(a.shape),
        }

    def _encode_tensor(self, t, where):
        torch = _torch()
        if type(t) not in (torch.Tensor, torch.nn.Parameter):
            self._fail(where, f"a tensor subclass {type(t).__name__}")
        try:
            a = t.detach().cpu().resolve_conj().resolve_neg().numpy()
        except (TypeError, RuntimeError) as exc:
            self._fail(where, f"a tensor of dtype {t.dtype} ({exc})")
        name = self._add_array(a)
        return {
            "__kind__": "tensor",
            "file": name,
            "descr": np.lib.format.dtype_to_descr(a.dtype),
            "shape": list(a.shape),
            "dtype": str(t.dtype),
            "device": str(t.device),
            "requires_grad": bool(t.requires_grad),
            "parameter": isinstance(t, torch.nn.Parameter),
        }

    def _encode_generator(self, g, where):
        bit_generator = type(g.bit_generator).__name__
        if bit_generator not in _BIT_GENERATORS:
            self._fail(where, f"a numpy Generator on {bit_generator}")
        return {
            "__kind__": "generator",
            "bit_generator": bit_generator,
            "state": self.encode(g.bit_generator.state, where),
        }

    def _state_dict(self, module, where):
        return {
            "__kind__": "state_dict",
            "items": [
                [k, self._encode_tensor(v, f"{where}.state_dict()[{k!r}]")]
                for k, v in module.state_dict().items()
            ],
        }

    def _encode_estimator(self, est, where):
        ref, n = self._memo_start(est, where)
        if ref is not None:
            return ref
        self.active.add(id(est))
        cls = type(est)
        params = est.get_params(deep=False)
        out = {
            "__kind__": "estimator",
            "class": _reverse_allow_list()["estimator"][id(cls)],
            "id": n,
            "params": {k: self.encode(v, f"{where}.{k}") for k, v in params.items()},
        }
        builders = _module_builders().get(cls, {})
        state = {}
        for k, v in vars(est).items():
            if k in params:
                continue
            if k in builders:
                state[k] = self._encode_module(est, k, v, builders[k], where)
            else:
                state[k] = self.encode(v, f"{where}.{k}")
        out["state"] = state
        self.active.discard(id(est))
        return out

    def _encode_module(self, est, attr, module, builder, where):
        where = f"{where}.{attr}"
        try:
            with _quiet_rng():
                fresh = builder(est)
        except (TypeError, ValueError) as exc:
            self._fail(where, f"its network cannot be rebuilt from parameters ({exc})")
        if _architecture(fresh) != _architecture(module):
            self._fail(
                where,
                "its network differs from the one its parameters build (a custom or "
                "modified module)",
            )
        return {
            "__kind__": "module",
            "class": _path(type(module)),
            "training": bool(module.training),
            "state_dict": self._state_dict(module, where),
        }

    def _encode_skorch(self, net, where):
        ref, n = self._memo_start(net, where)
        if ref is not None:
            return ref
        cls = type(net)
        if not getattr(net, "initialized_", False):
            self._fail(where, "an uninitialised skorch net")
        for attr, expected in [
            ("_modules", ["module"]),
            ("_criteria", ["criterion"]),
            ("_optimizers", ["optimizer"]),
        ]:
            if list(getattr(net, attr, [])) != expected:
                self._fail(where, f"a skorch net with {attr}={getattr(net, attr)!r}")
        params = {
            k: v for k, v in net.get_params(deep=False).items() if not k.startswith("_")
        }
        module = net.module_
        if not isinstance(net.module, type) or type(module) is not net.module:
            self._fail(where, "a skorch net whose module is not built from its class")
        out = {
            "__kind__": "skorch",
            "class": _reverse_allow_list()["skorch"][id(cls)],
            "id": n,
            "params": {k: self.encode(v, f"{where}.{k}") for k, v in params.items()},
            "module_training": bool(module.training),
            "module_state": self._state_dict(module, f"{where}.module_"),
            # Kept so that a warm-started refit continues as it would have.
            "optimizer_state": self.encode(
                net.optimizer_.state_dict(), f"{where}.optimizer_"
            ),
            "history": self.encode(list(net.history_), f"{where}.history_"),
            "state": {
                k: self.encode(v, f"{where}.{k}")
                for k, v in vars(net).items()
                if k not in params and k not in _SKORCH_REBUILT and k.endswith("_")
            },
        }
        return out

    def _encode_object(self, value, where):
        ref, n = self._memo_start(value, where)
        if ref is not None:
            return ref
        self.active.add(id(value))
        cls = type(value)
        rv = value.__reduce_ex__(4)
        if (
            not isinstance(rv, tuple)
            or len(rv) < 2
            or any(x is not None for x in rv[3:])
        ):
            self._fail(where, f"{cls.__qualname__} reduces to an unsupported form")
        func, args = rv[0], rv[1]
        if func is copyreg.__newobj__ and tuple(args) == (cls,):
            enc_args = None
        elif func is cls:
            enc_args = self.encode(list(args), f"{where} arguments")
        else:
            self._fail(where, f"{cls.__qualname__} reduces to {func!r}")
        state = rv[2] if len(rv) > 2 else None
        out = {
            "__kind__": "object",
            "class": _reverse_allow_list()["object"][id(cls)],
            "id": n,
            "args": enc_args,
            "state": None if state is None else self.encode(state, where),
        }
        self.active.discard(id(value))
        return out


_BIT_GENERATORS = ("MT19937", "PCG64", "PCG64DXSM", "Philox", "SFC64")


# -------------------------------------------------------------------- reader


class _Reader:
    """Decode what :class:`_Writer` wrote; every failure is a ModelFileError."""

    def __init__(self, archive, path):
        self.archive = archive
        self.path = path
        self.names = set(archive.namelist())
        self.memo = {}

    def _at(self, where):
        return f"{self.path}: {where}"

    def _fail(self, where, what):
        raise ModelFileError(f"{self._at(where)}: {what}")

    def _register(self, node, obj, where):
        n = node.get("id")
        if not isinstance(n, int) or n in self.memo:
            self._fail(where, f"invalid or repeated object id {n!r}")
        self.memo[n] = obj

    def _read_npy(self, node, where):
        name = node.get("file")
        if not isinstance(name, str) or not _ARRAY_NAME.fullmatch(name):
            self._fail(where, f"invalid array entry name {name!r}")
        if name not in self.names:
            self._fail(where, f"the entry {name} is missing from the file")
        info = self.archive.getinfo(name)
        fmt = np.lib.format
        with self.archive.open(info) as f:
            # The header first: dtype, shape and size are checked before any
            # data is read or memory allocated for it.
            try:
                version = fmt.read_magic(f)
                if version == (1, 0):
                    shape, fortran, dtype = fmt.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, fortran, dtype = fmt.read_array_header_2_0(f)
                else:
                    raise ValueError(f"unsupported .npy version {version}")
            except ValueError as exc:
                self._fail(where, f"the entry {name} is not a .npy array ({exc})")
            if dtype.hasobject:
                self._fail(
                    where,
                    f"the entry {name} holds pickled Python objects; sksiam.io never "
                    "unpickles, so the file was refused (it was not written by "
                    "sksiam.io.save, or was tampered with)",
                )
            descr = json.loads(json.dumps(fmt.dtype_to_descr(dtype)))
            if descr != node.get("descr") or list(shape) != node.get("shape"):
                self._fail(
                    where,
                    f"the entry {name} holds an array of dtype {dtype} and shape "
                    f"{shape}; the manifest says dtype {node.get('descr')!r} and "
                    f"shape {node.get('shape')!r}",
                )
            size = math.prod(shape) * dtype.itemsize
            if info.file_size - f.tell() != size:
                self._fail(
                    where,
                    f"the entry {name} holds {info.file_size - f.tell()} bytes of "
                    f"data; its header says {size}",
                )
            a = np.frombuffer(bytearray(f.read(size)), dtype=dtype)
        if fortran:
            return a.reshape(shape[::-1]).transpose()
        return a.reshape(shape)

    def decode(self, node, where):
        if node is None or isinstance(node, (bool, int, float, str)):
            return node
        if isinstance(node, list):
            return [self.decode(v, f"{where}[{i}]") for i, v in enumerate(node)]
        if not isinstance(node, dict) or "__kind__" not in node:
            self._fail(where, f"unexpected value {str(node)[:80]!r}")
        kind = node["__kind__"]
        method = getattr(self, f"_decode_{kind}", None)
        if method is None or not isinstance(kind, str):
            self._fail(where, f"unknown entry kind {kind!r}")
        return method(node, where)

    def _decode_memo(self, node, where):
        n = node.get("id")
        if n not in self.memo:
            self._fail(where, f"refers to object {n!r}, which is not defined before")
        return self.memo[n]

    def _decode_float(self, node, where):
        value = node.get("value")
        if value not in ("nan", "inf", "-inf"):
            self._fail(where, f"invalid float {value!r}")
        return float(value)

    def _decode_scalar(self, node, where):
        dtype = np.dtype(self._checked_dtype(node.get("dtype"), where))
        value = self.decode(node.get("value"), where)
        if dtype.kind == "S":
            value = value.encode("latin-1")
        return dtype.type(value)

    def _checked_dtype(self, descr, where):
        try:
            dtype = np.lib.format.descr_to_dtype(
                descr if isinstance(descr, str) else _tuplify(descr)
            )
        except (TypeError, ValueError) as exc:
            self._fail(where, f"invalid dtype {descr!r} ({exc})")
        if dtype.hasobject:
            self._fail(where, f"object dtype {descr!r} refused")
        return dtype

    def _decode_tuple(self, node, where):
        return tuple(self._items(node, where))

    def _decode_set(self, node, where):
        return set(self._items(node, where))

    def _decode_frozenset(self, node, where):
        return frozenset(self._items(node, where))

    def _items(self, node, where):
        items = node.get("items")
        if not isinstance(items, list):
            self._fail(where, "missing 'items'")
        return [self.decode(v, f"{where}[{i}]") for i, v in enumerate(items)]

    def _decode_dict(self, node, where):
        items = node.get("items")
        if not isinstance(items, list) or not all(
            isinstance(kv, list) and len(kv) == 2 for kv in items
        ):
            self._fail(where, "a dict needs 'items' as [key, value] pairs")
        out = {}
        for k, v in items:
            key = self.decode(k, f"{where} key")
            out[key] = self.decode(v, f"{where}[{key!r}]")
        return out

    def _decode_ndarray(self, node, where):
        a = self._read_npy(node, where)
        self._register(node, a, where)
        return a

    def _decode_object_array(self, node, where):
        shape = node.get("shape")
        items = self._items(node, where)
        if not isinstance(shape, list) or math.prod(shape) != len(items):
            self._fail(where, f"object array of shape {shape!r}, {len(items)} items")
        a = np.empty(len(items), dtype=object)
        a[:] = items
        a = a.reshape(shape)
        self._register(node, a, where)
        return a

    def _decode_tensor(self, node, where):
        torch = _torch()
        a = self._read_npy(node, where)
        t = torch.from_numpy(np.array(a, copy=True))
        if str(t.dtype) != node.get("dtype"):
            self._fail(
                where, f"tensor of dtype {t.dtype}; manifest says {node.get('dtype')}"
            )
        if node.get("parameter"):
            return torch.nn.Parameter(t, requires_grad=bool(node.get("requires_grad")))
        return t.requires_grad_(bool(node.get("requires_grad")))

    def _decode_device(self, node, where):
        try:
            return _torch().device(node.get("value"))
        except (RuntimeError, TypeError) as exc:
            self._fail(where, f"invalid torch device {node.get('value')!r} ({exc})")

    def _decode_dtype(self, node, where):
        return self._checked_dtype(node.get("descr"), where)

    def _decode_nptype(self, node, where):
        return self._checked_dtype(node.get("dtype"), where).type

    def _decode_generator(self, node, where):
        name = node.get("bit_generator")
        if name not in _BIT_GENERATORS:
            self._fail(where, f"unknown bit generator {name!r}")
        g = np.random.Generator(getattr(np.random, name)())
        try:
            g.bit_generator.state = self.decode(node.get("state"), where)
        except (TypeError, ValueError, KeyError) as exc:
            self._fail(where, f"invalid {name} state ({exc})")
        return g

    def _decode_random_state(self, node, where):
        rs = np.random.RandomState()
        try:
            rs.set_state(self.decode(node.get("state"), where))
        except (TypeError, ValueError, KeyError) as exc:
            self._fail(where, f"invalid RandomState state ({exc})")
        return rs

    def _decode_ref(self, node, where):
        path = node.get("path")
        table = _allow_list()
        for kind in ("ref", "estimator"):
            if path in table[kind]:
                return table[kind][path]
        return _lookup("ref", path, self._at(where))

    def _set_attributes(self, obj, state, where):
        if not isinstance(state, dict):
            self._fail(where, "the fitted state must be a mapping of attribute names")
        for k in state:
            if not isinstance(k, str) or not k.isidentifier() or k.startswith("__"):
                self._fail(where, f"invalid attribute name {k!r}")

    def _decode_estimator(self, node, where):
        cls = _lookup("estimator", node.get("class"), self._at(where))
        params = node.get("params")
        state = node.get("state")
        if not isinstance(params, dict) or not isinstance(state, dict):
            self._fail(where, "an estimator entry needs 'params' and 'state'")
        expected = set(cls._get_param_names())
        if set(params) != expected:
            missing = sorted(expected - set(params))
            unknown = sorted(set(params) - expected)
            self._fail(
                where,
                f"the parameters of {cls.__name__} in the file do not match this "
                f"version's (missing: {missing}, unknown: {unknown})",
            )
        kwargs = {k: self.decode(v, f"{where}.{k}") for k, v in params.items()}
        try:
            est = cls(**kwargs)
        except (TypeError, ValueError) as exc:
            self._fail(where, f"{cls.__name__}(**params) failed: {exc}")
        self._register(node, est, where)
        self._set_attributes(est, state, where)
        modules = {}
        for k, v in state.items():
            if isinstance(v, dict) and v.get("__kind__") == "module":
                modules[k] = v
            else:
                est.__dict__[k] = self.decode(v, f"{where}.{k}")
        builders = _module_builders().get(cls, {})
        for k, v in modules.items():
            if k not in builders:
                self._fail(f"{where}.{k}", f"{cls.__name__} has no network {k!r}")
            est.__dict__[k] = self._build_module(est, builders[k], v, f"{where}.{k}")
        try:
            _check_estimator(est)
        except ValueError as exc:
            self._fail(where, f"inconsistent {cls.__name__}: {exc}")
        return est

    def _state_dict(self, node, where):
        if not isinstance(node, dict) or node.get("__kind__") != "state_dict":
            self._fail(where, "missing state_dict")
        items = node.get("items")
        if not isinstance(items, list):
            self._fail(where, "state_dict needs 'items'")
        out = {}
        for item in items:
            if not (isinstance(item, list) and len(item) == 2):
                self._fail(where, "state_dict items are [name, tensor] pairs")
            name, tensor = item
            if not isinstance(tensor, dict) or tensor.get("__kind__") != "tensor":
                self._fail(where, f"state_dict entry {name!r} is not a tensor")
            out[name] = self._decode_tensor(tensor, f"{where}[{name!r}]")
        return out

    def _load_weights(self, module, node, where):
        state = self._state_dict(node, where)
        try:
            module.load_state_dict(state, strict=True)
        except RuntimeError as exc:
            self._fail(where, f"the weights do not fit the rebuilt network: {exc}")

    def _build_module(self, est, builder, node, where):
        try:
            with _quiet_rng():
                module = builder(est)
        except (TypeError, ValueError, AttributeError) as exc:
            self._fail(where, f"cannot rebuild the network: {exc}")
        if _path(type(module)) != node.get("class"):
            self._fail(
                where,
                f"the file holds a {node.get('class')} but the parameters build a "
                f"{_path(type(module))}",
            )
        self._load_weights(module, node.get("state_dict"), where)
        module.train(bool(node.get("training")))
        return module

    def _decode_skorch(self, node, where):
        torch = _torch()
        from skorch.history import History

        cls = _lookup("skorch", node.get("class"), self._at(where))
        params = node.get("params")
        if not isinstance(params, dict):
            self._fail(where, "a skorch entry needs 'params'")
        kwargs = {k: self.decode(v, f"{where}.{k}") for k, v in params.items()}
        module_class = kwargs.get("module")
        networks = {
            obj
            for path, obj in _allow_list()["ref"].items()
            if path.startswith("sksiam.networks.")
        }
        if not isinstance(module_class, type) or module_class not in networks:
            self._fail(
                where, f"the net's module {module_class!r} is not a sksiam network"
            )
        device = torch.device(kwargs.get("device", "cpu"))
        if device.type == "cuda" and not torch.cuda.is_available():
            warnings.warn(
                f"{where}: the network was saved on {device}, but CUDA is not "
                "available here; it is loaded on the CPU.",
                UserWarning,
                stacklevel=2,
            )
            kwargs["device"] = "cpu"
        try:
            net = cls(**kwargs)
            with _quiet_rng():
                net.initialize()
        except (TypeError, ValueError, RuntimeError) as exc:
            self._fail(where, f"cannot rebuild the skorch net: {exc}")
        self._register(node, net, where)
        self._load_weights(net.module_, node.get("module_state"), f"{where}.module_")
        net.module_.train(bool(node.get("module_training")))
        optimizer_state = self.decode(
            node.get("optimizer_state"), f"{where}.optimizer_"
        )
        try:
            net.optimizer_.load_state_dict(optimizer_state)
        except (TypeError, ValueError, KeyError, RuntimeError) as exc:
            self._fail(where, f"the optimizer state does not fit the network: {exc}")
        history = self.decode(node.get("history"), f"{where}.history_")
        if not isinstance(history, list):
            self._fail(where, "the net's history must be a list")
        net.history_ = History(history)
        state = node.get("state", {})
        self._set_attributes(net, state, where)
        for k, v in state.items():
            net.__dict__[k] = self.decode(v, f"{where}.{k}")
        return net

    def _decode_object(self, node, where):
        cls = _lookup("object", node.get("class"), self._at(where))
        args = node.get("args")
        try:
            if args is None:
                obj = cls.__new__(cls)
            else:
                args = self.decode(args, f"{where} arguments")
                if not isinstance(args, list):
                    self._fail(where, "object arguments must be a list")
                obj = cls(*args)
        except ModelFileError:
            raise
        except (TypeError, ValueError) as exc:
            self._fail(where, f"cannot build {cls.__name__}: {exc}")
        self._register(node, obj, where)
        if node.get("state") is not None:
            self._restore_state(obj, self.decode(node["state"], where), where)
        check = _OBJECT_CHECKS.get(_path(cls))
        if check is not None:
            try:
                check(obj)
            except ValueError as exc:
                self._fail(where, f"inconsistent {cls.__name__}: {exc}")
        return obj

    def _restore_state(self, obj, state, where):
        if isinstance(state, dict):
            self._set_attributes(obj, state, where)
        try:
            setstate = getattr(obj, "__setstate__", None)
            if setstate is not None:
                setstate(state)
                return
            slots = None
            if isinstance(state, tuple) and len(state) == 2:
                state, slots = state
            for part in (state, slots):
                if part is not None:
                    self._set_attributes(obj, part, where)
            if state:
                obj.__dict__.update(state)
            for k, v in (slots or {}).items():
                setattr(obj, k, v)
        except ModelFileError:
            raise
        except (TypeError, ValueError, KeyError, AttributeError) as exc:
            self._fail(where, f"cannot restore {type(obj).__name__}: {exc}")


# ------------------------------------------------- consistency of tree models
# Tree models are traversed by compiled code that trusts its node arrays; a
# file whose indices point outside them (or back up the tree) is refused here
# rather than read out of bounds or looped over at predict time.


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
    nodes = predictor.nodes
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


def _check_estimator(est):
    """Cross-checks of an estimator's fitted trees against its input size."""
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


def _tuplify(descr):
    """Undo JSON's lists-for-tuples in a structured dtype's ``descr``."""
    if not isinstance(descr, list):
        return descr
    fields = []
    for field in descr:
        if not isinstance(field, list) or len(field) not in (2, 3):
            raise ValueError(f"invalid structured dtype field {field!r}")
        name = tuple(field[0]) if isinstance(field[0], list) else field[0]
        out = (name, _tuplify(field[1]))
        if len(field) == 3:
            out += (tuple(field[2]),)
        fields.append(out)
    return fields


# ------------------------------------------------------------------ versions


def _versions():
    import scipy
    import sklearn
    import skorch

    return {
        "sksiam": __version__,
        "scikit-learn": sklearn.__version__,
        "skorch": skorch.__version__,
        "torch": _torch().__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": ".".join(map(str, sys.version_info[:3])),
    }


def _major_minor(version):
    m = re.match(r"(\d+)\.(\d+)", str(version))
    return (int(m[1]), int(m[2])) if m else None


def _check_versions(manifest, path):
    versions = manifest.get("versions")
    if not isinstance(versions, dict) or "sksiam" not in versions:
        raise ModelFileError(f"{path}: the manifest does not say which sksiam wrote it")
    theirs = versions["sksiam"]
    if _major_minor(theirs) != _major_minor(__version__):
        raise ModelFileError(
            f"{path} was written by sksiam {theirs}; this is sksiam {__version__}. "
            "sksiam.io only reads files of its own major.minor version (the "
            "estimators' parameters and fitted attributes change between them). "
            f"Load it with sksiam {theirs}, or refit the model."
        )
    here = _versions()
    differ = [
        f"{name} {versions.get(name)} (here {here[name]})"
        for name in ("sksiam", "scikit-learn", "skorch", "torch", "numpy")
        if versions.get(name) != here[name]
    ]
    if differ:
        warnings.warn(
            f"{path} was written with other versions: {', '.join(differ)}. It loads, "
            "but predictions may differ slightly; refit to be sure.",
            ModelVersionWarning,
            stacklevel=3,
        )


# ------------------------------------------------------------------ public


def save(estimator, path):
    """Save an estimator to a safe model file: data only, no pickle.

    The file holds the estimator's structure and parameters as JSON (each
    class named from an allow-list of the classes sksiam ships or composes),
    its fitted attributes as JSON values and ``.npy`` arrays, and network
    weights as tensors; plus the versions of sksiam, scikit-learn, skorch,
    torch and numpy that wrote it. :func:`load` rebuilds it without
    unpickling anything, so a file from a stranger can fail to load but
    cannot run code.

    Parameters
    ----------
    estimator : estimator
        A (fitted or not) sksiam estimator or pipeline: the transformers,
        :class:`~sksiam.classification.WindowClassifier` (with
        ``LogisticRegression``, ``HistGradientBoostingClassifier``,
        ``RandomForestClassifier``, ``DecisionTreeClassifier``,
        ``DummyClassifier`` or a ``Pipeline`` of ``StandardScaler`` and
        those), :class:`~sksiam.classification.TrivialWindowClassifier`,
        :class:`~sksiam.classification.CNNClassifier`,
        :class:`~sksiam.classification.LSTMClassifier`,
        :class:`~sksiam.classification.SiameseVotingClassifier` (with the
        ``"cnn"`` or ``"lstm"`` encoder), :class:`~sksiam.compose.GestureRouter`
        and :class:`~sklearn.pipeline.Pipeline` of them.
    path : str or path-like
        Where to write (replaced if it exists). The file is a zip archive;
        ``.skm`` is a fine suffix.

    Returns
    -------
    path : pathlib.Path
        The path written.

    Raises
    ------
    TypeError
        If the estimator holds something that cannot be stored as data (a
        class outside the allow-list, a custom function or torch module, an
        arbitrary Python object); the message names where it is.

    See Also
    --------
    load : Read the file back.
    joblib.dump : Stores anything, but its files run code when loaded.

    Notes
    -----
    Stored with a skorch network: its weights, its optimizer state (so that a
    ``warm_start`` refit continues as it would have) and its training
    history. Not stored: torch's or numpy's global random state. A network
    trained on a GPU is stored from a CPU copy of its weights.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import WindowClassifier
    >>> from sksiam.io import load, save
    >>> rng = np.random.RandomState(0)
    >>> X = [rng.normal(size=(3, 2, 5)) + i % 2 for i in range(20)]
    >>> y = np.arange(20) % 2
    >>> clf = WindowClassifier().fit(X, y)
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "model.skm"
    >>> _ = save(clf, path)
    >>> bool((load(path).predict_proba(X) == clf.predict_proba(X)).all())
    True
    """
    writer = _Writer()
    root = writer.encode(estimator, type(estimator).__name__)
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "versions": _versions(),
        "estimator": _reverse_allow_list()["estimator"].get(
            id(type(estimator)), _path(type(estimator))
        ),
        "root": root,
    }
    path = Path(os.fspath(path))
    # Written next to the target, then renamed: a failed save leaves no half
    # file. open() (unlike mkstemp) gives the file the usual permissions.
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{id(writer)}.tmp")
    try:
        with open(tmp, "xb") as f, zipfile.ZipFile(f, "w") as archive:
            info = zipfile.ZipInfo(_MANIFEST, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, json.dumps(manifest, indent=1, allow_nan=False))
            for name, a in writer.arrays.items():
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, a, allow_pickle=False)
                info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_STORED  # weights barely compress
                archive.writestr(info, buffer.getvalue())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _check_sizes(archive, path, max_bytes):
    """Refuse members that would inflate far beyond their size on disk."""
    total = 0
    for info in archive.infolist():
        if info.file_size > _MAX_RATIO * info.compress_size + _RATIO_ALLOWANCE:
            raise ModelFileError(
                f"{path}: the entry {info.filename} would inflate from "
                f"{info.compress_size} to {info.file_size} bytes (more than "
                f"{_MAX_RATIO}x); sksiam.io never writes such entries, so the file "
                "was refused"
            )
        total += info.file_size
    if max_bytes is not None and total > max_bytes:
        raise ModelFileError(
            f"{path}: its entries hold {total} bytes, more than max_bytes={max_bytes}"
        )


def _open(path, max_bytes=None):
    path = Path(os.fspath(path))
    if not path.is_file():
        raise FileNotFoundError(f"No sksiam model file at {path}.")
    try:
        archive = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise ModelFileError(
            f"{path} is not a sksiam model file (not a zip archive: {exc}). A "
            "joblib/pickle file cannot be read by sksiam.io; load it with joblib "
            "only if you trust its source."
        ) from None
    try:
        _check_sizes(archive, path, max_bytes)
    except ModelFileError:
        archive.close()
        raise
    try:
        raw = archive.read(_MANIFEST)
    except KeyError:
        archive.close()
        raise ModelFileError(
            f"{path} is not a sksiam model file: it has no {_MANIFEST}."
        ) from None
    try:
        manifest = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        archive.close()
        raise ModelFileError(f"{path}: {_MANIFEST} is not valid JSON ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        archive.close()
        raise ModelFileError(f"{path}: {_MANIFEST} does not describe a {FORMAT} file.")
    if manifest.get("format_version") != FORMAT_VERSION:
        archive.close()
        raise ModelFileError(
            f"{path} uses format version {manifest.get('format_version')!r}; this "
            f"sksiam reads version {FORMAT_VERSION}."
        )
    return archive, manifest, path


def read_manifest(path):
    """Read the description of a model file without building the estimator.

    Parameters
    ----------
    path : str or path-like
        A file written by :func:`save`.

    Returns
    -------
    info : dict
        ``"format"``, ``"format_version"``, ``"versions"`` (the versions of
        sksiam, scikit-learn, skorch, torch, numpy, scipy and Python that
        wrote it) and ``"estimator"`` (the class path of the saved object).

    Raises
    ------
    ModelFileError
        If `path` is not a sksiam model file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from sksiam.io import read_manifest, save
    >>> from sksiam.transformations import SlidingWindows
    >>> path = save(SlidingWindows(30, 20), pathlib.Path(tempfile.mkdtemp()) / "w.skm")
    >>> info = read_manifest(path)
    >>> info["estimator"]
    'sksiam.transformations.SlidingWindows'
    >>> sorted(info["versions"])
    ['numpy', 'python', 'scikit-learn', 'scipy', 'skorch', 'sksiam', 'torch']
    """
    archive, manifest, _ = _open(path)
    archive.close()
    return {
        k: manifest.get(k)
        for k in ("format", "format_version", "versions", "estimator")
    }


def load(path, *, max_bytes=None):
    """Load an estimator saved by :func:`save`, without unpickling anything.

    Every class the file names must be on sksiam.io's allow-list; arrays are
    read with ``allow_pickle=False``; networks are rebuilt from the
    estimator's parameters and their weights loaded with
    ``load_state_dict(strict=True)``. Loading does not change torch's or
    numpy's global random state. Memory stays close to the file's size: an
    entry that would inflate more than 100x (a decompression bomb) is
    refused before it is read, and every array's header is checked against
    its data before memory is allocated for it.

    Parameters
    ----------
    path : str or path-like
        A file written by :func:`save`.
    max_bytes : int, default=None
        Refuse a file whose entries hold more than this many bytes in all
        (uncompressed), before reading any of them; None sets no limit
        beyond the inflation check.

    Returns
    -------
    estimator : estimator
        The estimator, fitted as it was saved. A network saved on a GPU is
        loaded on the CPU when CUDA is not available (with a warning); its
        ``device`` parameter is left as it was.

    Raises
    ------
    ModelFileError
        If the file is not a sksiam model file, was written by another sksiam
        major.minor version, names a class outside the allow-list, holds
        pickled data, lacks an entry it refers to, does not fit the rebuilt
        estimator, or is larger than `max_bytes` or an entry would inflate
        more than 100x. Nothing from the file runs.

    Warns
    -----
    ModelVersionWarning
        When scikit-learn, skorch, torch, numpy or sksiam's patch level differ
        from those that wrote the file.

    See Also
    --------
    save : Write a model file.
    read_manifest : Versions and class of a file, without loading it.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from sksiam.classification import TrivialWindowClassifier
    >>> from sksiam.io import load, save
    >>> X = [np.zeros((3, 2, 5)), np.zeros((1, 2, 5))]
    >>> clf = TrivialWindowClassifier().fit(X, [1, 0])
    >>> path = save(clf, pathlib.Path(tempfile.mkdtemp()) / "trivial.skm")
    >>> load(path).class_prior_
    array([0.25, 0.75])
    """
    max_bytes = check_int(max_bytes, "max_bytes", low=0, allow_none=True)
    archive, manifest, path = _open(path, max_bytes)
    with archive:
        _check_versions(manifest, path)
        if "root" not in manifest:
            raise ModelFileError(f"{path}: the manifest has no 'root' entry.")
        reader = _Reader(archive, path)
        try:
            return reader.decode(manifest["root"], "root")
        except RecursionError:
            raise ModelFileError(f"{path}: the manifest is nested too deeply") from None
