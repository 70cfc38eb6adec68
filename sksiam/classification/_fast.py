"""Fast window inference of the skorch network classifiers, and opt-in backends.

Two things live here:

* :class:`FastWindowProba`, the callable that streaming callers (the runtime
  monitor, through :func:`~sksiam.classification._base.window_proba_function`)
  run on every window: the fitted state is read once, inputs are converted
  with ``torch.from_numpy`` (copied only into preallocated buffers when they
  are not float32 and C-contiguous), side features are standardised into a
  buffer, and the network runs in eval mode under ``torch.inference_mode``,
  without skorch or the window protocol's row validation.
* the inference backends the classifiers' ``inference`` parameter selects:
  ``"float32"`` (the torch module, the default), ``"int8"`` (torch's dynamic
  quantization of the LSTM and linear layers), ``"onnx"`` (ONNX Runtime,
  float32) and ``"onnx-int8"`` (ONNX Runtime, dynamically quantized weights).
  The reduced-precision and ONNX backends are built from the fitted float32
  network when first needed and cached per network (rebuilt when its weights
  change); nothing of them is stored on the estimator, so saving a model
  stores its float32 weights and the option, and loading rebuilds the backend.
"""

import copy
import logging
import tempfile
import warnings
import weakref
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ._base import check_stream_input
from ._torch_utils import eval_mode

__all__ = ["INFERENCE_OPTIONS", "FastWindowProba", "inference_backend"]

#: The values of the network classifiers' ``inference`` parameter.
INFERENCE_OPTIONS = ("float32", "int8", "onnx", "onnx-int8")

#: Inputs per backend call on the batch path (bounds memory, not results).
_CHUNK = 4096

# network -> {inference: (stamp, backend)}; weak, so a dropped model frees it.
_CACHE = weakref.WeakKeyDictionary()


def _stamp(module):
    """What identifies the weights a backend was built from (device, versions)."""
    tensors = list(module.state_dict(keep_vars=True).values())
    # A module without weights (an encoder of fixed arithmetic) runs on the CPU.
    device = str(tensors[0].device) if tensors else "cpu"
    return (device, *(t._version for t in tensors))


class _TorchBackend:
    """The torch module itself: float32, where the fitted network is."""

    name = "float32"

    def __init__(self, module):
        self.module = module

    def __call__(self, x, side):
        device = self._device()
        with torch.inference_mode():
            xt = torch.from_numpy(x).to(device)
            if side is None:
                out = self.module(xt)
            else:
                out = self.module(xt, torch.from_numpy(side).to(device))
            return out.cpu().numpy()

    def _device(self):
        # Read per call: to_device may have moved the network since.
        return next(self.module.parameters()).device


class _QuantizedTorchBackend(_TorchBackend):
    """A CPU copy of the network, its LSTM and linear layers dynamically int8.

    Weights are int8 (per tensor), activations quantized per call; the
    convolutions and batch normalisation stay float32.
    """

    name = "int8"

    def __init__(self, module):
        module = copy.deepcopy(module).cpu().eval()
        with warnings.catch_warnings():
            # torch marks torch.ao.quantization deprecated in favour of torchao,
            # which has no CPU kernels for nn.LSTM; the option is documented.
            warnings.simplefilter("ignore", DeprecationWarning)
            warnings.simplefilter("ignore", UserWarning)
            quantized = torch.ao.quantization.quantize_dynamic(
                module, {nn.LSTM, nn.Linear}, dtype=torch.qint8
            )
        super().__init__(quantized)

    def _device(self):
        return torch.device("cpu")  # quantized layers hold no parameters


def _import_onnxruntime(inference):
    try:
        import onnx  # noqa: F401  (the quantizer and the exporter need it)
        import onnxruntime
    except ImportError as exc:
        raise ImportError(
            f"inference={inference!r} runs the network with ONNX Runtime, which is "
            "not installed; install the optional extra: pip install 'sksiam[onnx]' "
            "(onnxruntime and onnx), or use inference='float32' or 'int8'."
        ) from exc
    return onnxruntime


class _DropRecords(logging.Filter):
    """Drops the quantizer's advice to pre-process (shape inference) the model."""

    def filter(self, record):
        return "pre-processing before quantization" not in record.getMessage()


class _OnnxBackend:
    """The network exported to ONNX and run by ONNX Runtime on the CPU.

    ``quantize=True`` quantizes the weights of its matrix products and LSTMs
    to int8 (dynamic quantization: activations are quantized per call); the
    convolutions stay float32, where int8 kernels were slower.

    The other keywords exist to measure alternatives
    (``benchmarks/bench_lstm_latency.py``); the inference options use their
    defaults. `export` goes to :func:`_export_onnx` (``batch``, ``opset``),
    `transform` edits the exported ``onnx.ModelProto`` in place before
    quantization, `quantization` overrides :func:`_quantize_onnx`'s arguments
    and `session` sets ``SessionOptions`` attributes (keys with a dot are
    session config entries, such as ``"session.set_denormal_as_zero"``).
    """

    def __init__(
        self,
        module,
        shape,
        *,
        quantize,
        export=None,
        transform=None,
        quantization=None,
        session=None,
    ):
        ort = _import_onnxruntime("onnx-int8" if quantize else "onnx")
        self.name = "onnx-int8" if quantize else "onnx"
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "net.onnx"
            _export_onnx(module, shape, path, **(export or {}))
            if transform is not None:
                import onnx

                model = onnx.load(path)
                transform(model)
                onnx.save(model, path)
            if quantize:
                quantized = Path(tmp) / "net.int8.onnx"
                _quantize_onnx(path, quantized, **(quantization or {}))
                path = quantized
            options = ort.SessionOptions()
            # Follow torch's thread setting (OMP_NUM_THREADS, set_num_threads).
            options.intra_op_num_threads = torch.get_num_threads()
            options.inter_op_num_threads = 1
            for key, value in (session or {}).items():
                if "." in key:
                    options.add_session_config_entry(key, value)
                else:
                    setattr(options, key, value)
            self.session = ort.InferenceSession(
                path.read_bytes(), options, providers=["CPUExecutionProvider"]
            )

    def __call__(self, x, side):
        feed = {"x": x} if side is None else {"x": x, "side": side}
        return self.session.run(None, feed)[0]


def _export_onnx(module, shape, path, *, batch=None, opset=None):
    """Export a CPU copy of `module` to ONNX at `path` (TorchScript exporter).

    Inputs ``x`` (and ``side`` when the network takes side features), output
    ``logits``; ``batch=None`` leaves the batch axis dynamic, an int fixes
    it; ``opset=None`` is torch's default.
    """
    module = copy.deepcopy(module).cpu().eval()
    n_side = getattr(module, "n_side", 0)
    n = 2 if batch is None else batch
    args = (torch.zeros(n, *shape),)
    names = ["x"]
    if n_side:
        args += (torch.zeros(n, n_side),)
        names.append("side")
    axes = [*names, "logits"]
    dynamic = None if batch is not None else {k: {0: "batch"} for k in axes}
    with warnings.catch_warnings():
        # The TorchScript exporter: fast, no onnxscript, deprecated in favour
        # of torch.export's (tens of seconds for the LSTM). Its trace warning
        # is about the side-feature count, fixed here.
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        # The LSTMs' zero initial states follow the batch (tested).
        warnings.filterwarnings(
            "ignore", "Exporting a model to ONNX with a batch_size", UserWarning
        )
        torch.onnx.export(
            module,
            args,
            str(path),
            dynamo=False,
            input_names=names,
            output_names=["logits"],
            dynamic_axes=dynamic,
            **({} if opset is None else {"opset_version": opset}),
        )


def _quantize_onnx(path, out, **options):
    """ONNX Runtime's dynamic quantization of `path` into `out`.

    int8 weights (``QInt8``) of the MatMul, Gemm and LSTM nodes unless
    `options` (``quantize_dynamic``'s keywords) say otherwise.
    """
    from onnxruntime.quantization import QuantType, quantize_dynamic

    options = {
        "weight_type": QuantType.QInt8,
        "op_types_to_quantize": ["MatMul", "Gemm", "LSTM"],
        **options,
    }
    drop = _DropRecords()
    logging.getLogger().addFilter(drop)
    try:
        quantize_dynamic(path, out, **options)
    finally:
        logging.getLogger().removeFilter(drop)


def inference_backend(module, inference, *, shape):
    """The callable ``(x, side) -> logits`` that runs `module` as `inference` says.

    Parameters
    ----------
    module : torch.nn.Module
        A fitted sksiam network (``net_.module_`` of a network classifier).
    inference : {"float32", "int8", "onnx", "onnx-int8"}
        The backend. ``"float32"`` is the module itself; the others are built
        once per module and cached while its weights stay the same.
    shape : tuple of int
        ``(n_channels, window)`` of the windows it was fitted on.

    Returns
    -------
    backend : callable
        Takes a float32 C-contiguous array ``(n, n_channels, window)`` and the
        standardised side features ``(n, n_side)`` or None; returns the logits
        as an array. Its ``name`` is `inference`.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.networks import CNNNet
    >>> from sksiam.classification._fast import inference_backend
    >>> net = CNNNet(3, 20, conv_channels=(4, 4), head_hidden=(8,)).eval()
    >>> x = np.ones((2, 3, 20), np.float32)
    >>> a = inference_backend(net, "float32", shape=(3, 20))(x, None)
    >>> b = inference_backend(net, "int8", shape=(3, 20))(x, None)
    >>> a.shape, bool(np.abs(a - b).max() < 0.05)
    ((2,), True)
    """
    if inference == "float32":
        return _TorchBackend(module)
    builders = {
        "int8": _QuantizedTorchBackend,
        "onnx": lambda m: _OnnxBackend(m, shape, quantize=False),
        "onnx-int8": lambda m: _OnnxBackend(m, shape, quantize=True),
    }
    if inference not in builders:
        raise ValueError(
            f"inference={inference!r} is not a known backend; use one of "
            f"{list(INFERENCE_OPTIONS)}."
        )
    stamp = _stamp(module)
    cached = _CACHE.setdefault(module, {}).get(inference)
    if cached is not None and cached[0] == stamp:
        return cached[1]
    # Building may draw from torch's global generator (a quantized LSTM's
    # constructor initialises weights it then replaces): the caller's stream
    # stays as it was.
    with torch.random.fork_rng(devices=[]):
        backend = builders[inference](module)
    _CACHE[module][inference] = (stamp, backend)
    return backend


def run_backend(backend, windows, side=None):
    """`backend` over `windows` in chunks; the logits as a float64 tensor."""
    windows = np.require(windows, dtype=np.float32, requirements=["C", "W"])
    if side is not None:
        side = np.require(side, dtype=np.float32, requirements=["C", "W"])
    outs = [
        np.asarray(
            backend(
                windows[i : i + _CHUNK], None if side is None else side[i : i + _CHUNK]
            )
        )
        for i in range(0, len(windows), _CHUNK)
    ]
    return torch.from_numpy(np.concatenate(outs).astype(np.float64))


class FastWindowProba:
    """Window probabilities of a fitted network classifier, for streaming calls.

    Built once per stream (by :func:`~sksiam.classification._base.
    window_proba_function`, which the runtime monitor calls): the fitted
    state is read here, so a call checks only the input's shape and side
    feature count, standardises the side features into a preallocated
    buffer and runs the network (see the classifier's ``inference``) on the
    arrays directly. Its outputs equal ``predict_proba_windows``'s on the
    same windows to float32 rounding; with the int8 options, to their
    tolerance only, as they quantize the activations of each call apart.

    Parameters
    ----------
    estimator : fitted network classifier
        :class:`~sksiam.classification.CNNClassifier`, ``LSTMClassifier``,
        ``ResNetClassifier`` or ``InceptionTimeClassifier``. The function
        keeps its side-feature standardisation and (but for ``"float32"``)
        its backend: build a new one after refitting.
    owner : str, default="FastWindowProba"
        The caller, named in errors.
    max_batch : int, default=64
        Windows the preallocated buffers hold; larger calls allocate.

    Notes
    -----
    Not thread-safe (the buffers are shared between calls): build one per
    stream.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import CNNClassifier
    >>> from sksiam.classification._fast import FastWindowProba
    >>> rng = np.random.RandomState(0)
    >>> X = rng.normal(size=(20, 3, 20)).astype(np.float32)
    >>> clf = CNNClassifier(conv_channels=(4, 4), head_hidden=(8,), max_epochs=1,
    ...                     random_state=0).fit(X, np.arange(20) % 2)
    >>> f = FastWindowProba(clf)
    >>> bool(np.allclose(f(X[0]), clf.predict_proba_windows(X[:1]), atol=1e-6))
    True
    >>> f(X[:3]).shape
    (3, 2)
    """

    def __init__(self, estimator, *, owner="FastWindowProba", max_batch=64):
        self.estimator = estimator
        self.owner = owner
        self.inference = getattr(estimator, "inference", "float32")
        module = estimator.net_.module_
        self._shape = (estimator.n_channels_, estimator.window_length_)
        self.backend = inference_backend(module, self.inference, shape=self._shape)
        self._module = module
        self._n_side = getattr(estimator, "n_side_features_", 0)
        self._mean = getattr(estimator, "side_mean_", None)
        self._scale = getattr(estimator, "side_scale_", None)
        self._x = np.empty((max_batch, *self._shape), np.float32)
        self._side = np.empty((max_batch, self._n_side), np.float32)
        self._to_proba = estimator._logits_to_proba

    def __repr__(self):
        return (
            f"{type(self).__name__}({type(self.estimator).__name__}, "
            f"inference={self.inference!r})"
        )

    def _window_input(self, stack):
        n = len(stack)
        if (
            stack.dtype == np.float32
            and stack.flags.c_contiguous
            and stack.flags.writeable
        ):
            return stack
        if n <= len(self._x):
            np.copyto(self._x[:n], stack, casting="unsafe")
            return self._x[:n]
        return np.array(stack, dtype=np.float32, order="C")

    def _side_input(self, side, n):
        if side is None:
            return None
        side = np.asarray(side).reshape(n, self._n_side)
        out = (
            self._side[:n]
            if n <= len(self._side)
            else np.empty((n, self._n_side), "f4")
        )
        np.subtract(side, self._mean, out=out, casting="unsafe")
        np.divide(out, self._scale, out=out)
        return out

    def __call__(self, stack, side=None, context=None):
        """Probabilities ``(n_windows, n_classes)`` of one window or a stack.

        Parameters
        ----------
        stack : ndarray of shape (n_channels, window) or (n, n_channels, window)
            One window or a small stack of them.
        side : ndarray of shape (n_side,) or (n, n_side), default=None
            Their side features, unstandardised (as the pipeline makes them).
        context : dict, default=None
            Ignored (the routing context of other final estimators).

        Returns
        -------
        proba : ndarray of shape (n, n_classes)
        """
        stack = np.asarray(stack)
        if stack.ndim == 2:
            stack = stack[None]
        n_side = 0 if side is None else np.shape(side)[-1]
        if stack.shape[1:] != self._shape or n_side != self._n_side:
            check_stream_input(self.owner, self.estimator, stack.shape[1:], n_side)
        n = len(stack)
        x = self._window_input(stack)
        s = self._side_input(side, n)
        if self.inference == "float32" and self._module.training:
            with eval_mode(self._module):
                logits = self.backend(x, s)
        else:
            logits = self.backend(x, s)
        return self._to_proba(torch.from_numpy(logits.astype(np.float64)))
