"""The network classifiers' fast window path and their opt-in inference backends."""

import pickle

import numpy as np
import pandas as pd
import pytest
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import InvalidParameterError

from sksiam.classification import (
    CNNClassifier,
    InceptionTimeClassifier,
    LSTMClassifier,
    ResNetClassifier,
    _fast,
)
from sksiam.classification._base import window_proba_function
from sksiam.classification._fast import FastWindowProba, inference_backend
from sksiam.datasets import make_surgical_kinematics
from sksiam.metrics import predict_proba_windows
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import ChannelStandardScaler, Downsample, SlidingWindows

TINY = {
    CNNClassifier: {"conv_channels": (4, 4), "head_hidden": (8,)},
    LSTMClassifier: {"hidden_sizes": (8, 4), "head_hidden": (8,), "head_dropout": 0},
    ResNetClassifier: {"conv_channels": (4, 4)},
    InceptionTimeClassifier: {
        "n_filters": 4,
        "depth": 3,
        "kernel_sizes": (3, 5),
        "bottleneck": 4,
    },
}

#: Largest change of a window probability the int8 options make on these
#: tiny networks (measured: at most 0.004).
INT8_ATOL = 0.02


def rows(n_rows=24, n_windows=3, n_channels=3, window=20, side=False, seed=0):
    rng = np.random.RandomState(seed)
    y = np.arange(n_rows) % 2
    stacks = [
        rng.normal(size=(n_windows, n_channels, window)).astype(np.float32) + yi
        for yi in y
    ]
    frame = pd.DataFrame({"kinematics": stacks})
    if side:
        frame["side_features"] = [
            rng.normal(3.0, 2.0, size=(n_windows, 2)) + yi for yi in y
        ]
    return frame, y


_FITTED = {}


def fitted(cls, side=False, **params):
    key = (cls, side, tuple(sorted(params.items())))
    if key not in _FITTED:
        X, y = rows(side=side)
        clf = cls(**TINY[cls], max_epochs=1, random_state=0, **params)
        _FITTED[key] = (clf.fit(X, y), X)
    return _FITTED[key]


def streamed(f, X):
    """Every row's windows through `f`, one window per call."""
    sides = X["side_features"] if "side_features" in X else [None] * len(X)
    out = []
    for stack, side in zip(X["kinematics"], sides, strict=True):
        for i in range(len(stack)):
            out.append(f(stack[i], None if side is None else side[i]))
    return np.concatenate(out)


# ----------------------------------------------------------- fast == normal


@pytest.mark.parametrize("side", [False, True], ids=["no-side", "side"])
@pytest.mark.parametrize("cls", list(TINY), ids=lambda c: c.__name__)
def test_fast_path_equals_predict_proba_windows(cls, side):
    clf, X = fitted(cls, side)
    expected = clf.predict_proba_windows(X)
    f = window_proba_function(clf, owner="test")
    assert isinstance(f, FastWindowProba)
    np.testing.assert_allclose(streamed(f, X), expected, atol=1e-6, rtol=0)
    # a row's stack at once, float64 (copied into the buffer) and float32
    stack = X["kinematics"][1]
    side1 = X["side_features"][1] if side else None
    np.testing.assert_allclose(f(stack, side1), expected[3:6], atol=1e-6, rtol=0)
    np.testing.assert_allclose(
        f(stack.astype(np.float64), side1), expected[3:6], atol=1e-6, rtol=0
    )


def test_fast_path_batches_beyond_its_buffers_and_strided_inputs():
    clf, X = fitted(CNNClassifier, side=True)
    windows = np.concatenate(X["kinematics"].to_list())
    side = np.concatenate(X["side_features"].to_list())
    expected = clf.predict_proba_windows(X)
    f = FastWindowProba(clf, max_batch=4)
    np.testing.assert_allclose(f(windows, side), expected, atol=1e-6, rtol=0)
    strided = np.asfortranarray(windows[:3])
    np.testing.assert_allclose(f(strided, side[:3]), expected[:3], atol=1e-6)
    assert repr(f) == "FastWindowProba(CNNClassifier, inference='float32')"


def test_fast_path_errors_name_the_caller():
    clf, X = fitted(CNNClassifier, side=True)
    f = window_proba_function(clf, owner="RuntimeMonitor")
    stack = X["kinematics"][0]
    with pytest.raises(
        ValueError, match=r"RuntimeMonitor: .*shape \(3, 19\).*\(3, 20\)"
    ):
        f(stack[:, :, :19], X["side_features"][0])
    with pytest.raises(ValueError, match="RuntimeMonitor: .* 0 side features .* 2"):
        f(stack)


def test_fast_path_puts_a_training_module_in_eval_mode():
    clf, X = fitted(CNNClassifier)
    expected = clf.predict_proba_windows(X)
    f = FastWindowProba(clf)
    clf.net_.module_.train()
    try:
        np.testing.assert_allclose(streamed(f, X), expected, atol=1e-6)
        assert clf.net_.module_.training
    finally:
        clf.net_.module_.eval()


# ------------------------------------------------------ RuntimeMonitor uses it


def test_runtime_monitor_uses_the_fast_path_and_equals_batch(monkeypatch):
    data = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0)
    pipe = make_pipeline(
        Downsample(2),
        SlidingWindows(20, 10),
        ChannelStandardScaler(),
        CNNClassifier(**TINY[CNNClassifier], max_epochs=1, random_state=0),
    ).fit(data.frame, data.frame["error"])
    calls = []
    call = FastWindowProba.__call__

    def counting(self, *args, **kwargs):
        calls.append(self.owner)
        return call(self, *args, **kwargs)

    monkeypatch.setattr(FastWindowProba, "__call__", counting)
    trial = next(iter(data.trials.values()))[:300]
    events = list(RuntimeMonitor(pipe).replay(trial))
    proba, _ = predict_proba_windows(pipe, [trial])
    assert len(events) == len(proba) > 5
    assert calls == ["RuntimeMonitor"] * len(events)
    np.testing.assert_allclose([e.probability for e in events], proba[:, 1], atol=1e-6)


# ---------------------------------------------------------- inference options


def test_inference_defaults_to_float32_and_is_validated():
    assert CNNClassifier().inference == "float32"
    assert "inference='int8'" in repr(LSTMClassifier(inference="int8"))
    X, y = rows()
    with pytest.raises(InvalidParameterError, match="'inference' parameter"):
        CNNClassifier(inference="float16").fit(X, y)
    clf, X = fitted(CNNClassifier)
    clf = pickle.loads(pickle.dumps(clf)).set_params(inference="float16")
    with pytest.raises(ValueError, match="inference='float16' is not a known"):
        clf.predict_proba_windows(X)


def _with_inference(cls, side, inference):
    clf, X = fitted(cls, side)
    other = pickle.loads(pickle.dumps(clf)).set_params(inference=inference)
    return clf.predict_proba_windows(X), other, X


@pytest.mark.parametrize("side", [False, True], ids=["no-side", "side"])
@pytest.mark.parametrize("cls", list(TINY), ids=lambda c: c.__name__)
def test_int8_is_close_to_float32(cls, side):
    expected, clf, X = _with_inference(cls, side, "int8")
    proba = clf.predict_proba_windows(X)
    np.testing.assert_allclose(proba, expected, atol=INT8_ATOL, rtol=0)
    assert not np.array_equal(proba, expected)  # it did run quantized
    f = window_proba_function(clf, owner="test")
    assert repr(f).endswith("inference='int8')")
    # Activations are quantized per call: one window alone is scaled apart.
    np.testing.assert_allclose(streamed(f, X), expected, atol=INT8_ATOL, rtol=0)


@pytest.mark.parametrize("side", [False, True], ids=["no-side", "side"])
@pytest.mark.parametrize("cls", [CNNClassifier, LSTMClassifier], ids=["CNN", "LSTM"])
def test_onnx_options(cls, side):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    expected, clf, X = _with_inference(cls, side, "onnx")
    np.testing.assert_allclose(clf.predict_proba_windows(X), expected, atol=1e-6)
    np.testing.assert_allclose(
        streamed(window_proba_function(clf, owner="test"), X), expected, atol=1e-6
    )
    clf.set_params(inference="onnx-int8")
    proba = clf.predict_proba_windows(X)
    np.testing.assert_allclose(proba, expected, atol=INT8_ATOL, rtol=0)
    assert not np.array_equal(proba, expected)
    f = window_proba_function(clf, owner="test")
    np.testing.assert_allclose(streamed(f, X), expected, atol=INT8_ATOL, rtol=0)


def test_onnx_backend_alternatives_keep_the_outputs():
    # The knobs benchmarks/bench_lstm_latency.py measures alternatives with.
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    import onnxruntime as ort

    clf, X = fitted(LSTMClassifier)
    module, shape = clf.net_.module_, (clf.n_channels_, clf.window_length_)
    x = np.ascontiguousarray(X["kinematics"].iloc[0][:1], dtype=np.float32)
    expected = inference_backend(module, "onnx", shape=shape)(x, None)
    opsets = []
    fixed = _fast._OnnxBackend(
        module,
        shape,
        quantize=False,
        export={"batch": 1, "opset": 17},
        transform=lambda model: opsets.append(model.opset_import[0].version),
        session={
            "graph_optimization_level": ort.GraphOptimizationLevel.ORT_ENABLE_EXTENDED,
            "session.set_denormal_as_zero": "1",
        },
    )
    assert opsets == [17]
    np.testing.assert_allclose(fixed(x, None), expected, atol=1e-6)
    with pytest.raises(Exception, match="dimensions for input: x"):
        fixed(np.concatenate([x, x]), None)  # the batch is fixed at 1
    per_channel = _fast._OnnxBackend(
        module, shape, quantize=True, quantization={"per_channel": True}
    )
    got = per_channel(x, None)
    np.testing.assert_allclose(got, expected, atol=INT8_ATOL, rtol=0)
    assert not np.array_equal(got, expected)


def test_onnx_options_say_what_is_missing(monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_onnxruntime(name, *args, **kwargs):
        if name.startswith("onnxruntime"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_onnxruntime)
    _, clf, X = _with_inference(CNNClassifier, False, "onnx")
    with pytest.raises(ImportError, match=r"inference='onnx'.*sksiam\[onnx\]"):
        clf.predict_proba_windows(X)


def test_backends_are_cached_and_rebuilt_when_the_weights_change():
    clf, X = fitted(CNNClassifier, warm_start=True, inference="int8")
    module = clf.net_.module_
    shape = (clf.n_channels_, clf.window_length_)
    first = inference_backend(module, "int8", shape=shape)
    assert inference_backend(module, "int8", shape=shape) is first
    assert _fast._CACHE[module]["int8"][1] is first
    clf.fit(X, np.arange(len(X)) % 2)  # warm start: the same module, trained on
    assert clf.net_.module_ is module
    assert inference_backend(module, "int8", shape=shape) is not first
    float32 = pickle.loads(pickle.dumps(clf)).set_params(inference="float32")
    np.testing.assert_allclose(
        clf.predict_proba_windows(X),
        float32.predict_proba_windows(X),
        atol=INT8_ATOL,
    )


def test_saved_models_keep_the_option_and_rebuild_the_backend(tmp_path):
    from sksiam.io import load, save

    expected, clf, X = _with_inference(LSTMClassifier, True, "int8")
    proba = clf.predict_proba_windows(X)
    save(clf, tmp_path / "m.sksiam")
    loaded = load(tmp_path / "m.sksiam")
    assert loaded.inference == "int8"
    np.testing.assert_allclose(loaded.predict_proba_windows(X), proba, atol=1e-6)
    again = pickle.loads(pickle.dumps(clf))
    np.testing.assert_allclose(again.predict_proba_windows(X), proba, atol=1e-6)
    loaded.set_params(inference="float32")
    np.testing.assert_allclose(loaded.predict_proba_windows(X), expected, atol=1e-6)
