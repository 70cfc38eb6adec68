"""Encode an estimator as JSON values plus a table of arrays.

One encoder per type (:func:`encode`, a ``functools.singledispatch``):
plain values as themselves, containers item by item, arrays and tensors as
entries of the archive, numpy and torch value types by their description,
and every other object by its allow-listed class (estimators, skorch nets,
scikit-learn's private classes); anything else is refused with a
``TypeError`` that says where it is.
"""

import copyreg
import functools
import inspect
import math

import numpy as np
from sklearn.utils import Bunch

from ._allowlist import BIT_GENERATORS, class_path, ref_path, reverse_allow_list
from ._networks import SKORCH_REBUILT, architecture, module_builders, quiet_rng, torch
from ._sklearn_private import PRIVATE_CLASSES, private_path, sklearn_unsupported


class Writer:
    """The state of one save: arrays written so far and objects seen."""

    def __init__(self):
        _register_torch_types()
        self.arrays = {}
        self.memo = {}
        self.active = set()
        # Keep every encoded object alive so that ``id`` values stay unique.
        self._alive = []

    def encode(self, value, where):
        """The JSON value that stands for `value` (found at `where`)."""
        return encode(value, self, where)

    def fail(self, where, what, error=TypeError):
        raise error(
            f"sksiam.io cannot store {where}: {what}. Only the estimators sksiam "
            "ships or composes, with plain-data parameters, can be stored as data; "
            "use joblib for other models (and load such files only from trusted "
            "sources)."
        )

    def memo_start(self, value, where):
        """``(reference, None)`` for an object seen before, else ``(None, id)``."""
        key = id(value)
        if key in self.active:
            self.fail(where, "it refers to itself (a cycle)")
        if key in self.memo:
            return {"__kind__": "memo", "id": self.memo[key]}, None
        n = len(self.memo)
        self.memo[key] = n
        self._alive.append(value)
        return None, n

    def add_array(self, a):
        name = f"arrays/{len(self.arrays)}.npy"
        self.arrays[name] = a
        return name

    def items(self, values, where):
        return [self.encode(v, f"{where}[{i}]") for i, v in enumerate(values)]

    def state_dict(self, module, where):
        return {
            "__kind__": "state_dict",
            "items": [
                [k, _encode_tensor(v, self, f"{where}.state_dict()[{k!r}]")]
                for k, v in module.state_dict().items()
            ],
        }


# ------------------------------------------------------------ by class


@functools.singledispatch
def encode(value, writer, where):
    """Objects of allow-listed classes; everything else is refused."""
    if inspect.isroutine(value):
        return _encode_ref(value, writer, where)
    cls = type(value)
    reverse = reverse_allow_list()
    if id(cls) in reverse["skorch"]:
        return _encode_skorch(value, writer, where)
    if id(cls) in reverse["estimator"]:
        return _encode_estimator(value, writer, where)
    if class_path(cls) in PRIVATE_CLASSES:
        return _encode_private(value, writer, where)
    if isinstance(value, torch().nn.Module):
        writer.fail(
            where,
            f"a torch module ({cls.__name__}) outside an estimator that sksiam.io "
            "knows how to rebuild it from",
        )
    _refuse(value, writer, where)


def _refuse(value, writer, where):
    cls = class_path(type(value))
    writer.fail(where, f"an object of type {cls}, not on the allow-list")


def _exactly(cls):
    """Register an encoder for `cls` itself; its subclasses go to the default
    (a ``namedtuple`` or an ``OrderedDict`` is not a plain tuple or dict)."""

    def register(handler):
        def exact(value, writer, where):
            if type(value) is not cls:
                return encode.dispatch(object)(value, writer, where)
            return handler(value, writer, where)

        encode.register(cls, exact)
        return handler

    return register


@encode.register(type(None))
@encode.register(bool)
@encode.register(str)
def _encode_plain(value, writer, where):
    return value


@encode.register(int)
def _encode_int(value, writer, where):
    return int(value)


@encode.register(float)
def _encode_float(value, writer, where):
    if math.isfinite(value):
        return value
    return {"__kind__": "float", "value": repr(value)}


@encode.register(list)
def _encode_list(value, writer, where):
    return writer.items(value, where)


@_exactly(tuple)
def _encode_tuple(value, writer, where):
    return {"__kind__": "tuple", "items": writer.items(value, where)}


@_exactly(dict)
def _encode_dict(value, writer, where):
    items = [
        [writer.encode(k, f"{where} key"), writer.encode(v, f"{where}[{k!r}]")]
        for k, v in value.items()
    ]
    return {"__kind__": "dict", "items": items}


@_exactly(Bunch)
def _encode_bunch(value, writer, where):
    # VotingClassifier's named_estimators_: a dict with attribute access.
    return {**_encode_dict(dict(value), writer, where), "__kind__": "bunch"}


@encode.register(slice)
def _encode_slice(value, writer, where):
    # A fitted ColumnTransformer's output_indices_ holds slices.
    parts = (value.start, value.stop, value.step)
    return {"__kind__": "slice", "items": writer.items(parts, where)}


@_exactly(set)
@_exactly(frozenset)
def _encode_set(value, writer, where):
    return {
        "__kind__": type(value).__name__,
        "items": [writer.encode(v, f"{where} item") for v in sorted(value, key=repr)],
    }


# np.float64 and np.str_ also subclass float and str: their MRO puts
# np.generic first, so this encoder wins.
@encode.register(np.generic)
def _encode_scalar(value, writer, where):
    if value.dtype.hasobject or value.dtype.kind not in "biufUS":
        writer.fail(where, f"a numpy scalar of dtype {value.dtype}")
    item = value.item()
    if isinstance(item, bytes):
        item = item.decode("latin-1")
    return {
        "__kind__": "scalar",
        "dtype": value.dtype.str,
        "value": writer.encode(item, where),
    }


@encode.register(np.ndarray)
def _encode_array(a, writer, where):
    if type(a) is not np.ndarray:
        writer.fail(where, f"an array subclass {type(a).__name__}")
    ref, n = writer.memo_start(a, where)
    if ref is not None:
        return ref
    if a.dtype.hasobject:
        if a.dtype != object:
            writer.fail(where, f"a structured array with object fields ({a.dtype})")
        return {
            "__kind__": "object_array",
            "id": n,
            "shape": list(a.shape),
            "items": writer.items(a.ravel(), where),
        }
    return {
        "__kind__": "ndarray",
        "id": n,
        "file": writer.add_array(a),
        "descr": np.lib.format.dtype_to_descr(a.dtype),
        "shape": list(a.shape),
    }


@encode.register(np.dtype)
def _encode_dtype(value, writer, where):
    if value.hasobject:
        writer.fail(where, f"the object dtype {value}")
    return {"__kind__": "dtype", "descr": np.lib.format.dtype_to_descr(value)}


@encode.register(np.random.Generator)
def _encode_generator(g, writer, where):
    bit_generator = type(g.bit_generator).__name__
    if bit_generator not in BIT_GENERATORS:
        writer.fail(where, f"a numpy Generator on {bit_generator}")
    return {
        "__kind__": "generator",
        "bit_generator": bit_generator,
        "state": writer.encode(g.bit_generator.state, where),
    }


@encode.register(np.random.RandomState)
def _encode_random_state(value, writer, where):
    return {
        "__kind__": "random_state",
        "state": writer.encode(value.get_state(legacy=False), where),
    }


@encode.register(type)
def _encode_class(value, writer, where):
    if issubclass(value, np.generic):
        return {"__kind__": "nptype", "dtype": np.dtype(value).str}
    return _encode_ref(value, writer, where)


def _encode_ref(value, writer, where):
    """A class or function: stored by its allow-listed name, never as code."""
    path = ref_path(value)
    if path is None:
        name = getattr(value, "__qualname__", repr(value))
        writer.fail(
            where,
            f"the class or function {getattr(value, '__module__', '?')}.{name} is "
            "code, and is not on the allow-list of classes and functions a model "
            "file may name",
        )
    return {"__kind__": "ref", "path": path}


# ------------------------------------------------------------ torch


@functools.cache
def _register_torch_types():
    """torch's types join the dispatch when the first save needs them."""
    encode.register(torch().Tensor, _encode_tensor)
    encode.register(torch().device, _encode_device)


def _encode_tensor(t, writer, where):
    if type(t) not in (torch().Tensor, torch().nn.Parameter):
        writer.fail(where, f"a tensor subclass {type(t).__name__}")
    try:
        a = t.detach().cpu().resolve_conj().resolve_neg().numpy()
    except (TypeError, RuntimeError) as exc:
        writer.fail(where, f"a tensor of dtype {t.dtype} ({exc})")
    return {
        "__kind__": "tensor",
        "file": writer.add_array(a),
        "descr": np.lib.format.dtype_to_descr(a.dtype),
        "shape": list(a.shape),
        "dtype": str(t.dtype),
        "device": str(t.device),
        "requires_grad": bool(t.requires_grad),
        "parameter": isinstance(t, torch().nn.Parameter),
    }


def _encode_device(value, writer, where):
    return {"__kind__": "device", "value": str(value)}


# ------------------------------------------------------------ allow-listed


def _encode_estimator(est, writer, where):
    ref, n = writer.memo_start(est, where)
    if ref is not None:
        return ref
    writer.active.add(id(est))
    cls = type(est)
    params = est.get_params(deep=False)
    out = {
        "__kind__": "estimator",
        "class": reverse_allow_list()["estimator"][id(cls)],
        "id": n,
        "params": {k: writer.encode(v, f"{where}.{k}") for k, v in params.items()},
    }
    builders = module_builders().get(cls, {})
    state = {}
    for k, v in vars(est).items():
        if k in params:
            continue
        if k in builders:
            state[k] = _encode_module(est, k, v, builders[k], writer, where)
        else:
            state[k] = writer.encode(v, f"{where}.{k}")
    out["state"] = state
    writer.active.discard(id(est))
    return out


def _encode_module(est, attr, module, builder, writer, where):
    where = f"{where}.{attr}"
    try:
        with quiet_rng():
            fresh = builder(est)
    except (TypeError, ValueError) as exc:
        writer.fail(where, f"its network cannot be rebuilt from parameters ({exc})")
    if architecture(fresh) != architecture(module):
        writer.fail(
            where,
            "its network differs from the one its parameters build (a custom or "
            "modified module)",
        )
    return {
        "__kind__": "module",
        "class": class_path(type(module)),
        "training": bool(module.training),
        "state_dict": writer.state_dict(module, where),
    }


def _encode_skorch(net, writer, where):
    ref, n = writer.memo_start(net, where)
    if ref is not None:
        return ref
    if not getattr(net, "initialized_", False):
        writer.fail(where, "an uninitialised skorch net")
    for attr, expected in [
        ("_modules", ["module"]),
        ("_criteria", ["criterion"]),
        ("_optimizers", ["optimizer"]),
    ]:
        if list(getattr(net, attr, [])) != expected:
            writer.fail(where, f"a skorch net with {attr}={getattr(net, attr)!r}")
    params = {
        k: v for k, v in net.get_params(deep=False).items() if not k.startswith("_")
    }
    module = net.module_
    if not isinstance(net.module, type) or type(module) is not net.module:
        writer.fail(where, "a skorch net whose module is not built from its class")
    return {
        "__kind__": "skorch",
        "class": reverse_allow_list()["skorch"][id(type(net))],
        "id": n,
        "params": {k: writer.encode(v, f"{where}.{k}") for k, v in params.items()},
        "module_training": bool(module.training),
        "module_state": writer.state_dict(module, f"{where}.module_"),
        # Kept so that a warm-started refit continues as it would have.
        "optimizer_state": writer.encode(
            net.optimizer_.state_dict(), f"{where}.optimizer_"
        ),
        "history": writer.encode(list(net.history_), f"{where}.history_"),
        "state": {
            k: writer.encode(v, f"{where}.{k}")
            for k, v in vars(net).items()
            if k not in params and k not in SKORCH_REBUILT and k.endswith("_")
        },
    }


def _encode_private(value, writer, where):
    """One of scikit-learn's private classes, from its ``__reduce_ex__`` form."""
    unsupported = sklearn_unsupported()
    if unsupported is not None:
        writer.fail(where, unsupported, error=RuntimeError)
    cls = type(value)
    path = private_path(cls)
    if path is None:
        _refuse(value, writer, where)
    ref, n = writer.memo_start(value, where)
    if ref is not None:
        return ref
    writer.active.add(id(value))
    rv = value.__reduce_ex__(4)
    if not isinstance(rv, tuple) or len(rv) < 2 or any(x is not None for x in rv[3:]):
        writer.fail(where, f"{cls.__qualname__} reduces to an unsupported form")
    func, args = rv[0], rv[1]
    if func is copyreg.__newobj__ and tuple(args) == (cls,):
        enc_args = None
    elif func is cls:
        enc_args = writer.encode(list(args), f"{where} arguments")
    else:
        writer.fail(where, f"{cls.__qualname__} reduces to {func!r}")
    state = rv[2] if len(rv) > 2 else None
    out = {
        "__kind__": "object",
        "class": path,
        "id": n,
        "args": enc_args,
        "state": None if state is None else writer.encode(state, where),
    }
    writer.active.discard(id(value))
    return out
