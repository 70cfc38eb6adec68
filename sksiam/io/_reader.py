"""Decode what :mod:`._writer` wrote; every failure is a ModelFileError.

Each entry of the manifest says its kind (``"__kind__"``); one decoder per
kind (:data:`_DECODERS`) rebuilds it from plain values and the archive's
arrays. Classes come from the allow-lists only, and nothing is unpickled.
"""

import inspect
import json
import math
import warnings

import numpy as np
from sklearn.utils import Bunch

from ._allowlist import BIT_GENERATORS, class_path, lookup, lookup_ref, sksiam_networks
from ._archive import ARRAY_NAME, read_array
from ._errors import ModelFileError
from ._networks import module_builders, quiet_rng, torch
from ._sklearn_private import (
    check_estimator,
    check_object,
    lookup_private,
    sklearn_unsupported,
)

_DECODERS = {}


def _decodes(kind):
    def register(decoder):
        _DECODERS[kind] = decoder
        return decoder

    return register


class Reader:
    """The state of one load: the archive and the objects rebuilt so far."""

    def __init__(self, archive, path):
        self.archive = archive
        self.path = path
        self.names = set(archive.namelist())
        self.memo = {}
        # {class name: parameters the file does not set}, for one warning.
        self.defaulted = {}

    def at(self, where):
        return f"{self.path}: {where}"

    def fail(self, where, what):
        raise ModelFileError(f"{self.at(where)}: {what}")

    def decode(self, node, where):
        """The object that the manifest entry `node` (at `where`) stands for."""
        if node is None or isinstance(node, (bool, int, float, str)):
            return node
        if isinstance(node, list):
            return self.items(node, where)
        if not isinstance(node, dict):
            self.fail(where, f"unexpected value {str(node)[:80]!r}")
        kind = node.get("__kind__")
        decoder = _DECODERS.get(kind) if isinstance(kind, str) else None
        if decoder is None:
            self.fail(where, f"unknown entry kind {kind!r}")
        try:
            return decoder(self, node, where)
        except (ModelFileError, RecursionError, Warning):
            # (A warning raised as an error is the caller's filter, not the file.)
            raise
        except Exception as exc:
            # A file that passes the checks above can still hold values the
            # rebuilt objects reject: the file is at fault, so say where.
            raise ModelFileError(
                f"{self.at(where)}: cannot rebuild this {kind} entry "
                f"({type(exc).__name__}: {exc})"
            ) from exc

    def items(self, values, where):
        return [self.decode(v, f"{where}[{i}]") for i, v in enumerate(values)]

    def check(self, check, obj, where):
        """Run a consistency check of a rebuilt object (it raises ValueError)."""
        try:
            check(obj)
        except ValueError as exc:
            self.fail(where, f"inconsistent {type(obj).__name__}: {exc}")

    def register(self, node, obj, where):
        n = node.get("id")
        if not isinstance(n, int) or isinstance(n, bool) or n in self.memo:
            self.fail(where, f"invalid or repeated object id {n!r}")
        self.memo[n] = obj

    def shape(self, node, where):
        shape = node.get("shape")
        if not isinstance(shape, list) or not all(
            isinstance(d, int) and not isinstance(d, bool) and d >= 0 for d in shape
        ):
            self.fail(where, f"invalid array shape {shape!r}")
        return shape

    def read_npy(self, node, where):
        name = node.get("file")
        if not isinstance(name, str) or not ARRAY_NAME.fullmatch(name):
            self.fail(where, f"invalid array entry name {name!r}")
        if name not in self.names:
            self.fail(where, f"the entry {name} is missing from the file")
        expected = (node.get("descr"), self.shape(node, where))

        def check_header(dtype, shape):
            # JSON's lists for tuples, as the manifest holds it.
            descr = json.loads(json.dumps(np.lib.format.dtype_to_descr(dtype)))
            if (descr, list(shape)) != expected:
                self.fail(
                    where,
                    f"the entry {name} holds an array of dtype {dtype} and shape "
                    f"{shape}; the manifest says dtype {expected[0]!r} and shape "
                    f"{expected[1]!r}",
                )

        return read_array(
            self.archive, name, lambda what: self.fail(where, what), check_header
        )

    def checked_dtype(self, descr, where):
        try:
            dtype = np.lib.format.descr_to_dtype(
                descr if isinstance(descr, str) else _tuplify(descr)
            )
        except (TypeError, ValueError) as exc:
            self.fail(where, f"invalid dtype {descr!r} ({exc})")
        if dtype.hasobject:
            self.fail(where, f"object dtype {descr!r} refused")
        return dtype

    def set_attributes(self, obj, state, where):
        """Check the attribute names of `state` (set by the caller)."""
        if not isinstance(state, dict):
            self.fail(where, "the fitted state must be a mapping of attribute names")
        for k in state:
            if not isinstance(k, str) or not k.isidentifier() or k.startswith("__"):
                self.fail(where, f"invalid attribute name {k!r}")
            # Fitted state never replaces a method or property of the class.
            member = getattr(type(obj), k, None)
            if callable(member) or isinstance(member, property):
                self.fail(
                    where,
                    f"the fitted state sets {k!r}, which is a method or property of "
                    f"{type(obj).__name__}; sksiam.io never writes such state",
                )

    def state_items(self, node, where):
        """The ``(name, tensor entry)`` pairs of a stored ``state_dict``, checked."""
        if not isinstance(node, dict) or node.get("__kind__") != "state_dict":
            self.fail(where, "missing state_dict")
        items = node.get("items")
        if not isinstance(items, list):
            self.fail(where, "state_dict needs 'items'")
        for item in items:
            if not (isinstance(item, list) and len(item) == 2):
                self.fail(where, "state_dict items are [name, tensor] pairs")
            name, tensor = item
            if not isinstance(tensor, dict) or tensor.get("__kind__") != "tensor":
                self.fail(where, f"state_dict entry {name!r} is not a tensor")
        return items

    def state_dict(self, node, where):
        return {
            name: self.decode(tensor, f"{where}[{name!r}]")
            for name, tensor in self.state_items(node, where)
        }

    def check_shapes(self, build, node, where):
        """Refuse weights that the network `build()` makes would not take.

        The network is first built on torch's "meta" device, which allocates
        nothing, and its tensor shapes compared with the shapes the manifest
        gives (checked against each array when it is read): a small file
        cannot make the loader allocate a huge network first.
        """
        stored = {
            name: tuple(self.shape(tensor, f"{where}[{name!r}]"))
            for name, tensor in self.state_items(node, where)
        }
        try:
            with quiet_rng(), torch().device("meta"):
                probe = build()
        except (TypeError, ValueError, AttributeError, RuntimeError) as exc:
            self.fail(where, f"cannot rebuild the network: {exc}")
        built = {k: tuple(v.shape) for k, v in probe.state_dict().items()}
        if built != stored:
            wrong = sorted(
                k for k in set(built) | set(stored) if built.get(k) != stored.get(k)
            )[:3]
            self.fail(
                where,
                "the weights do not fit the rebuilt network, as its parameters "
                "build it (first "
                + ", ".join(
                    f"{k}: built {built.get(k)}, stored {stored.get(k)}" for k in wrong
                )
                + ")",
            )

    def load_weights(self, module, node, where):
        """Pour a stored ``state_dict`` into a freshly built network."""
        state = self.state_dict(node, where)
        try:
            module.load_state_dict(state, strict=True)
        except RuntimeError as exc:
            self.fail(where, f"the weights do not fit the rebuilt network: {exc}")

    def build_module(self, est, builder, node, where):
        self.check_shapes(lambda: builder(est), node.get("state_dict"), where)
        try:
            with quiet_rng():
                module = builder(est)
        except (TypeError, ValueError, AttributeError) as exc:
            self.fail(where, f"cannot rebuild the network: {exc}")
        if class_path(type(module)) != node.get("class"):
            self.fail(
                where,
                f"the file holds a {node.get('class')} but the parameters build a "
                f"{class_path(type(module))}",
            )
        self.load_weights(module, node.get("state_dict"), where)
        module.train(bool(node.get("training")))
        return module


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


def _items(reader, node, where):
    items = node.get("items")
    if not isinstance(items, list):
        reader.fail(where, "missing 'items'")
    return reader.items(items, where)


# ------------------------------------------------------------ plain values


@_decodes("memo")
def _decode_memo(reader, node, where):
    n = node.get("id")
    if not isinstance(n, int) or n not in reader.memo:
        reader.fail(where, f"refers to object {n!r}, which is not defined before")
    return reader.memo[n]


@_decodes("float")
def _decode_float(reader, node, where):
    value = node.get("value")
    if value not in ("nan", "inf", "-inf"):
        reader.fail(where, f"invalid float {value!r}")
    return float(value)


@_decodes("scalar")
def _decode_scalar(reader, node, where):
    dtype = reader.checked_dtype(node.get("dtype"), where)
    if dtype.kind not in "biufUS":
        reader.fail(where, f"a scalar of dtype {dtype} refused")
    value = reader.decode(node.get("value"), where)
    if not isinstance(value, (bool, int, float, str)):
        reader.fail(
            where, f"a scalar's value must be a number or string, not {value!r}"
        )
    if dtype.kind == "S":
        value = value.encode("latin-1")
    return dtype.type(value)


@_decodes("tuple")
def _decode_tuple(reader, node, where):
    return tuple(_items(reader, node, where))


@_decodes("bunch")
def _decode_bunch(reader, node, where):
    out = Bunch()
    out.update(_decode_dict(reader, node, where))
    return out


@_decodes("slice")
def _decode_slice(reader, node, where):
    parts = _items(reader, node, where)
    if len(parts) != 3 or not all(p is None or type(p) is int for p in parts):
        raise ModelFileError(
            f"{where}: a slice must hold three integers or nulls; got {parts!r}."
        )
    return slice(*parts)


@_decodes("set")
def _decode_set(reader, node, where):
    return set(_items(reader, node, where))


@_decodes("frozenset")
def _decode_frozenset(reader, node, where):
    return frozenset(_items(reader, node, where))


@_decodes("dict")
def _decode_dict(reader, node, where):
    items = node.get("items")
    if not isinstance(items, list) or not all(
        isinstance(kv, list) and len(kv) == 2 for kv in items
    ):
        reader.fail(where, "a dict needs 'items' as [key, value] pairs")
    out = {}
    for k, v in items:
        key = reader.decode(k, f"{where} key")
        out[key] = reader.decode(v, f"{where}[{key!r}]")
    return out


# ------------------------------------------------------------ arrays, numpy


@_decodes("ndarray")
def _decode_ndarray(reader, node, where):
    a = reader.read_npy(node, where)
    reader.register(node, a, where)
    return a


@_decodes("object_array")
def _decode_object_array(reader, node, where):
    shape = reader.shape(node, where)
    items = _items(reader, node, where)
    if math.prod(shape) != len(items):
        reader.fail(where, f"object array of shape {shape!r}, {len(items)} items")
    a = np.empty(len(items), dtype=object)
    a[:] = items
    a = a.reshape(shape)
    reader.register(node, a, where)
    return a


@_decodes("dtype")
def _decode_dtype(reader, node, where):
    return reader.checked_dtype(node.get("descr"), where)


@_decodes("nptype")
def _decode_nptype(reader, node, where):
    return reader.checked_dtype(node.get("dtype"), where).type


@_decodes("generator")
def _decode_generator(reader, node, where):
    name = node.get("bit_generator")
    if name not in BIT_GENERATORS:
        reader.fail(where, f"unknown bit generator {name!r}")
    g = np.random.Generator(getattr(np.random, name)())
    try:
        g.bit_generator.state = reader.decode(node.get("state"), where)
    except (TypeError, ValueError, KeyError) as exc:
        reader.fail(where, f"invalid {name} state ({exc})")
    return g


@_decodes("random_state")
def _decode_random_state(reader, node, where):
    rs = np.random.RandomState()
    try:
        rs.set_state(reader.decode(node.get("state"), where))
    except (TypeError, ValueError, KeyError) as exc:
        reader.fail(where, f"invalid RandomState state ({exc})")
    return rs


# ------------------------------------------------------------ torch


@_decodes("tensor")
def _decode_tensor(reader, node, where):
    a = reader.read_npy(node, where)
    t = torch().from_numpy(np.array(a, copy=True))
    if str(t.dtype) != node.get("dtype"):
        reader.fail(
            where, f"tensor of dtype {t.dtype}; manifest says {node.get('dtype')}"
        )
    if node.get("parameter"):
        return torch().nn.Parameter(t, requires_grad=bool(node.get("requires_grad")))
    return t.requires_grad_(bool(node.get("requires_grad")))


@_decodes("device")
def _decode_device(reader, node, where):
    try:
        return torch().device(node.get("value"))
    except (RuntimeError, TypeError) as exc:
        reader.fail(where, f"invalid torch device {node.get('value')!r} ({exc})")


# ------------------------------------------------------------ allow-listed


@_decodes("ref")
def _decode_ref(reader, node, where):
    return lookup_ref(node.get("path"), reader.at(where))


@_decodes("estimator")
def _decode_estimator(reader, node, where):
    cls = lookup("estimator", node.get("class"), reader.at(where))
    params = node.get("params")
    state = node.get("state")
    if not isinstance(params, dict) or not isinstance(state, dict):
        reader.fail(where, "an estimator entry needs 'params' and 'state'")
    kwargs = {k: reader.decode(v, f"{where}.{k}") for k, v in params.items()}
    kwargs.update(_added_params(reader, cls, params, where))
    try:
        est = cls(**kwargs)
    except (TypeError, ValueError) as exc:
        reader.fail(where, f"{cls.__name__}(**params) failed: {exc}")
    reader.register(node, est, where)
    reader.set_attributes(est, state, where)
    modules = {}
    for k, v in state.items():
        if isinstance(v, dict) and v.get("__kind__") == "module":
            modules[k] = v
        else:
            est.__dict__[k] = reader.decode(v, f"{where}.{k}")
    builders = module_builders().get(cls, {})
    for k, v in modules.items():
        if k not in builders:
            reader.fail(f"{where}.{k}", f"{cls.__name__} has no network {k!r}")
        est.__dict__[k] = reader.build_module(est, builders[k], v, f"{where}.{k}")
    reader.check(check_estimator, est, where)
    return est


def _added_params(reader, cls, params, where):
    """Defaults of the parameters `cls` gained after the file was written.

    A parameter is added with a default that keeps the earlier behaviour, so
    a file without it means that default. A parameter the file sets and this
    version lacks, or one without a default, is refused.
    """
    signature = inspect.signature(cls.__init__).parameters
    expected = cls._get_param_names()
    missing = [k for k in expected if k not in params]
    unknown = sorted(set(params) - set(expected))
    required = [k for k in missing if signature[k].default is inspect.Parameter.empty]
    if unknown or required:
        reader.fail(
            where,
            f"the parameters of {cls.__name__} in the file do not match this "
            f"version's (missing: {required}, unknown: {unknown})",
        )
    if missing:
        reader.defaulted.setdefault(cls.__name__, set()).update(missing)
    return {k: signature[k].default for k in missing}


#: skorch parameters a sksiam net has and the values sksiam.io writes for
#: those it never changes: anything else (compile=True, compile__*, callbacks)
#: would let a file choose code to run, so it is refused.
_SKORCH_FIXED = {
    "compile": False,
    "callbacks": None,
    "train_split": None,
    "torch_load_kwargs": None,
    "predict_nonlinearity": "auto",
    "use_caching": "auto",
    "classes": None,
}
_SKORCH_FREE = frozenset(
    {
        "batch_size",
        "criterion",
        "device",
        "lr",
        "max_epochs",
        "module",
        "optimizer",
        "threshold",
        "verbose",
        "warm_start",
        "dataset",
        "iterator_train",
        "iterator_valid",
        "criterion__pos_weight",
        "criterion__weight",
        "iterator_train__drop_last",
        "iterator_train__shuffle",
    }
)


def _check_skorch_params(reader, kwargs, where):
    from skorch.dataset import Dataset
    from torch.utils.data import DataLoader

    for key, value in kwargs.items():
        if key in _SKORCH_FIXED:
            fixed = _SKORCH_FIXED[key]
            same = (
                value is fixed
                if fixed is None or isinstance(fixed, bool)
                else (value == fixed)
            )
            if not same:
                reader.fail(
                    where,
                    f"the net sets {key}={value!r}; sksiam.io writes {key}="
                    f"{fixed!r} only, so the file was refused",
                )
        elif key not in _SKORCH_FREE and not key.startswith("module__"):
            reader.fail(
                where,
                f"the net has the parameter {key!r}, which sksiam.io never writes",
            )
    for key, expected in (
        ("dataset", Dataset),
        ("iterator_train", DataLoader),
        ("iterator_valid", DataLoader),
    ):
        if key in kwargs and kwargs[key] is not expected:
            reader.fail(where, f"the net's {key} must be {expected.__name__}")


@_decodes("skorch")
def _decode_skorch(reader, node, where):
    from skorch.history import History

    cls = lookup("skorch", node.get("class"), reader.at(where))
    params = node.get("params")
    if not isinstance(params, dict):
        reader.fail(where, "a skorch entry needs 'params'")
    kwargs = {k: reader.decode(v, f"{where}.{k}") for k, v in params.items()}
    module_class = kwargs.get("module")
    if not isinstance(module_class, type) or module_class not in sksiam_networks():
        reader.fail(where, f"the net's module {module_class!r} is not a sksiam network")
    _check_skorch_params(reader, kwargs, where)
    module_kwargs = {
        k[len("module__") :]: v for k, v in kwargs.items() if k.startswith("module__")
    }
    reader.check_shapes(
        lambda: module_class(**module_kwargs), node.get("module_state"), where
    )
    device = torch().device(kwargs.get("device", "cpu"))
    if device.type == "cuda" and not torch().cuda.is_available():
        warnings.warn(
            f"{where}: the network was saved on {device}, but CUDA is not "
            "available here; it is loaded on the CPU.",
            UserWarning,
            stacklevel=2,
        )
        kwargs["device"] = "cpu"
    try:
        net = cls(**kwargs)
        with quiet_rng():
            net.initialize()
    except (TypeError, ValueError, RuntimeError) as exc:
        reader.fail(where, f"cannot rebuild the skorch net: {exc}")
    reader.register(node, net, where)
    reader.load_weights(net.module_, node.get("module_state"), f"{where}.module_")
    net.module_.train(bool(node.get("module_training")))
    optimizer_state = reader.decode(node.get("optimizer_state"), f"{where}.optimizer_")
    try:
        net.optimizer_.load_state_dict(optimizer_state)
    except (TypeError, ValueError, KeyError, RuntimeError) as exc:
        reader.fail(where, f"the optimizer state does not fit the network: {exc}")
    history = reader.decode(node.get("history"), f"{where}.history_")
    if not isinstance(history, list):
        reader.fail(where, "the net's history must be a list")
    net.history_ = History(history)
    state = node.get("state", {})
    reader.set_attributes(net, state, where)
    for k, v in state.items():
        net.__dict__[k] = reader.decode(v, f"{where}.{k}")
    return net


@_decodes("object")
def _decode_object(reader, node, where):
    """One of scikit-learn's private classes (see :mod:`._sklearn_private`)."""
    unsupported = sklearn_unsupported()
    if unsupported is not None:
        reader.fail(where, f"sksiam.io cannot read this file here: {unsupported}")
    cls = lookup_private(node.get("class"), reader.at(where))
    args = node.get("args")
    try:
        if args is None:
            obj = cls.__new__(cls)
        else:
            args = reader.decode(args, f"{where} arguments")
            if not isinstance(args, list):
                reader.fail(where, "object arguments must be a list")
            obj = cls(*args)
    except ModelFileError:
        raise
    except (TypeError, ValueError) as exc:
        reader.fail(where, f"cannot build {cls.__name__}: {exc}")
    reader.register(node, obj, where)
    if node.get("state") is not None:
        _restore_state(reader, obj, reader.decode(node["state"], where), where)
    reader.check(check_object, obj, where)
    return obj


def _restore_state(reader, obj, state, where):
    if isinstance(state, dict):
        reader.set_attributes(obj, state, where)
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
                reader.set_attributes(obj, part, where)
        if state:
            obj.__dict__.update(state)
        for k, v in (slots or {}).items():
            setattr(obj, k, v)
    except ModelFileError:
        raise
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        reader.fail(where, f"cannot restore {type(obj).__name__}: {exc}")
