"""One-window latency of the paper-size LSTM: today's options beside alternatives.

The paper's ``LSTMClassifier`` (512-128-64 LSTM, 960-480-16 head), fitted for
``--epochs`` on synthetic 26 x 30 windows (or real JIGSAWS ones with
``--data-home``), answers one window per call through the runtime monitor's
fast path (``FastWindowProba``). Every variant below runs in that same path
(only its backend differs), in interleaved rounds (``--rounds`` rounds of
``--calls`` calls each, in a new order each round, so load on a shared
machine hits them alike). ``onnx-int8 again``, a second session of the same
model, shows how far two identical paths differ in the same run:

* today's options: ``float32``, ``int8``, ``onnx`` and ``onnx-int8`` (the
  baseline of the ratios);
* ONNX Runtime session settings on the ``onnx-int8`` model: graph
  optimisation EXTENDED instead of ALL, no intra-op spinning, denormals as
  zero, and an IOBinding with preallocated input and output (no per-call
  allocation). One intra-op and one inter-op thread and sequential execution
  are what ``onnx-int8`` already uses under ``--threads 1``;
* ``quantize_dynamic`` variants: per-channel weights, reduced range, QUInt8
  weights, only the LSTMs, only MatMul/Gemm, ``MatMulConstBOnly`` (here the
  same graph as today's: every MatMul's B is a constant);
* export variants: a fixed batch of 1, opsets 14 and 17 (torch's default is
  20), the LSTMs' zero initial states dropped from the graph (ONNX's default
  is zeros, so the Shape/ConstantOfShape nodes that build them go);
* with ``--compile``: ``torch.compile(mode="max-autotune-no-cudagraphs")`` of
  the float32 and the torch-int8 modules (a minute or more to compile).

For each it prints the median wall-clock and CPU time per call in ms, the
range of the rounds' wall medians, the speed-up over ``onnx-int8`` (median
and range of the per-round ratios) and the largest change of a window's
probability from float32's. Then the same ``onnx-int8`` with the caches
flushed between calls (``--flush-mb`` MB touched; a monitor calls once per
window, seconds apart, with other work in between), and where its time
goes: ONNX Runtime's profile of one session, the kernel time of each node
and the share of the call, the fast path's own work (its backend replaced
by a constant), and ONNX Runtime's time for the first LSTM
layer's recurrent product alone (one step's 1 x 512 by 512 x 2048).

Example (what docs/performance.rst reports)::

    OMP_NUM_THREADS=1 python benchmarks/bench_lstm_latency.py --threads 1
"""

import argparse
import json
import tempfile
import time
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch
from bench_networks import jigsaws_windows, synthetic_windows

from sksiam.classification import LSTMClassifier
from sksiam.classification._fast import (
    FastWindowProba,
    _OnnxBackend,
    _quantize_onnx,
    _QuantizedTorchBackend,
)

TARGET_MS = 1.26  # the paper's GPU figure, the target on one CPU core


def _drop_zero_states(model):
    """Drops the LSTMs' initial states (zeros, ONNX's default) from `model`."""
    for node in model.graph.node:
        if node.op_type == "LSTM":
            inputs = list(node.input)[:5]  # X, W, R, B, sequence_lens
            while inputs and not inputs[-1]:
                inputs.pop()
            del node.input[:]
            node.input.extend(inputs)


class _Bound:
    """An ONNX backend run through an IOBinding on preallocated buffers."""

    def __init__(self, backend, shape):
        import onnxruntime as ort

        session = backend.session
        self._x = ort.OrtValue.ortvalue_from_numpy(np.zeros((1, *shape), "f4"))
        self._out = ort.OrtValue.ortvalue_from_numpy(np.zeros(1, "f4"))
        self._binding = session.io_binding()
        self._binding.bind_ortvalue_input("x", self._x)
        self._binding.bind_ortvalue_output("logits", self._out)
        self._xa, self._outa, self._run = (
            self._x.numpy(),
            self._out.numpy(),
            session.run_with_iobinding,
        )
        self._fallback = backend

    def __call__(self, x, side):
        if len(x) != 1:
            return self._fallback(x, side)
        self._xa[...] = x
        self._run(self._binding)
        return self._outa.copy()


class _Compiled:
    """``torch.compile`` of a CPU module (float32 or torch's int8)."""

    def __init__(self, module):
        self._module = torch.compile(module, mode="max-autotune-no-cudagraphs")

    def __call__(self, x, side):
        with torch.inference_mode():
            return self._module(torch.from_numpy(x)).numpy()


def onnx_variants(module, shape):
    """name -> backend builder of the ONNX Runtime alternatives."""
    import onnxruntime as ort
    from onnxruntime.quantization import QuantType

    level = ort.GraphOptimizationLevel

    def q(**kw):
        return lambda: _OnnxBackend(module, shape, quantize=True, **kw)

    return {
        "onnx-int8 again": q(),  # a second, identical session: the noise floor
        "sess: EXTENDED": q(
            session={"graph_optimization_level": level.ORT_ENABLE_EXTENDED}
        ),
        "sess: no spinning": q(session={"session.intra_op.allow_spinning": "0"}),
        "sess: denormal 0": q(session={"session.set_denormal_as_zero": "1"}),
        "sess: IOBinding": lambda: _Bound(q()(), shape),
        "quant: per_channel": q(quantization={"per_channel": True}),
        "quant: reduce_range": q(quantization={"reduce_range": True}),
        "quant: QUInt8": q(quantization={"weight_type": QuantType.QUInt8}),
        "quant: LSTM only": q(quantization={"op_types_to_quantize": ["LSTM"]}),
        "quant: MatMul/Gemm": q(
            quantization={"op_types_to_quantize": ["MatMul", "Gemm"]}
        ),
        "quant: ConstBOnly": q(
            quantization={"extra_options": {"MatMulConstBOnly": True}}
        ),
        "export: batch 1": q(export={"batch": 1}),
        "export: opset 14": q(export={"opset": 14}),
        "export: opset 17": q(export={"opset": 17}),
        "export: no h0/c0": q(transform=_drop_zero_states),
    }


def fast_paths(clf, args):
    """name -> FastWindowProba of each option and variant, and build seconds."""
    module, shape = clf.net_.module_, (clf.n_channels_, clf.window_length_)
    paths, build = {}, {}
    for option in ("onnx-int8", "float32", "int8", "onnx"):
        t = time.perf_counter()
        paths[option] = FastWindowProba(clf.set_params(inference=option))
        build[option] = time.perf_counter() - t
    clf.set_params(inference="onnx-int8")
    builders = onnx_variants(module, shape)
    if args.compile:
        builders["torch.compile f32"] = lambda: _Compiled(module.eval())
        builders["torch.compile int8"] = lambda: _Compiled(
            _QuantizedTorchBackend(module).module
        )
    for name, builder in builders.items():
        t = time.perf_counter()
        f = FastWindowProba(clf)
        f.backend = builder()  # the same path, only the network's runner differs
        f(np.zeros(shape, np.float32))  # compiles, for torch.compile
        paths[name], build[name] = f, time.perf_counter() - t
    return paths, build


def _block(fn, windows, n, flush=None):
    wall, cpu = [], []
    for i in range(n):
        w = windows[i % len(windows)]
        if flush is not None:
            flush += 1.0  # evicts the weights from the caches, as other work would
        t, c = time.perf_counter(), time.thread_time()
        fn(w)
        wall.append(time.perf_counter() - t)
        cpu.append(time.thread_time() - c)
    return np.median(wall) * 1e3, np.median(cpu) * 1e3


def interleaved(paths, windows, rounds, calls, flush=None):
    """name -> per-round (wall, cpu) medians in ms, the paths run in turn.

    Each round runs them in a new random order, so that none always follows
    the same neighbour (the caches it leaves).
    """
    for f in paths.values():
        _block(f, windows, 10)
    out = {name: [] for name in paths}
    rng = np.random.RandomState(0)
    for _ in range(rounds):
        for name in rng.permutation(list(paths)):
            out[name].append(_block(paths[name], windows, calls, flush))
    return out


def profile(clf, shape, calls):
    """ONNX Runtime's kernel time per node of the onnx-int8 network, in ms."""
    with tempfile.TemporaryDirectory() as tmp:
        backend = _OnnxBackend(
            clf.net_.module_,
            shape,
            quantize=True,
            session={"enable_profiling": True, "profile_file_prefix": f"{tmp}/p"},
        )
        x = np.zeros((1, *shape), np.float32)
        for _ in range(calls):
            backend(x, None)
        events = json.loads(Path(backend.session.end_profiling()).read_text())
    nodes, runs = defaultdict(list), []
    for e in events:
        if e.get("cat") == "Node" and e["name"].endswith("_kernel_time"):
            key = (e["name"].removesuffix("_kernel_time"), e["args"]["op_name"])
            nodes[key].append(e["dur"] / 1e3)
        elif e.get("cat") == "Session" and e["name"] == "model_run":
            runs.append(e["dur"] / 1e3)
    return {k: float(np.median(v)) for k, v in nodes.items()}, float(np.median(runs))


def step_floor(hidden, calls):
    """ms of ONNX Runtime's (1, h) x (h, 4h) product alone: float32 and int8.

    The recurrent product each step of an LSTM layer of `hidden` units makes.
    """
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    w = np.random.RandomState(0).normal(0, 0.05, (hidden, 4 * hidden))
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["h", "R"], ["y"])],
        "step",
        [helper.make_tensor_value_info("h", TensorProto.FLOAT, [1, hidden])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 4 * hidden])],
        [numpy_helper.from_array(w.astype(np.float32), "R")],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        onnx.save(model, f"{tmp}/f.onnx")
        _quantize_onnx(f"{tmp}/f.onnx", f"{tmp}/q.onnx")
        import onnxruntime as ort

        options = ort.SessionOptions()
        options.intra_op_num_threads = 1
        h = np.ones((1, hidden), np.float32)
        for name in ("f", "q"):
            s = ort.InferenceSession(f"{tmp}/{name}.onnx", options)
            wall, _ = _block(lambda _, s=s: s.run(None, {"h": h}), [None], calls)
            out["float32" if name == "f" else "int8"] = wall
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n-windows", type=int, default=300, help="to fit on")
    parser.add_argument("--epochs", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--calls", type=int, default=100, help="calls per round")
    parser.add_argument("--threads", type=int, default=None, help="torch threads")
    parser.add_argument("--compile", action="store_true", help="time torch.compile")
    parser.add_argument("--flush-mb", type=float, default=32.0)
    parser.add_argument("--data-home", default=None, help="real JIGSAWS windows")
    args = parser.parse_args(argv)
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    if args.data_home is None:
        X, y = synthetic_windows(args.n_windows, 26, 30)
    else:
        X, y = jigsaws_windows(args.data_home, args.n_windows, 30, 20, 2)
    warnings.filterwarnings("ignore")  # torch.ao's and the exporter's notices
    import onnxruntime as ort

    clf = LSTMClassifier(max_epochs=args.epochs, random_state=0).fit(X, y)
    shape = X.shape[1:]
    print(
        f"LSTMClassifier (paper size) fitted {args.epochs} epoch(s) on {len(X)} "
        f"windows of {shape[0]} x {shape[1]}; torch threads={torch.get_num_threads()}"
        f", torch {torch.__version__}, onnxruntime {ort.__version__}"
    )
    paths, build = fast_paths(clf, args)
    windows = X[np.random.RandomState(1).permutation(len(X))[:64]]
    reference = np.array([paths["float32"](w)[0, 1] for w in windows])
    change = {
        n: float(np.abs([f(w)[0, 1] for w in windows] - reference).max())
        for n, f in paths.items()
    }
    times = interleaved(paths, windows, args.rounds, args.calls)

    base = np.array(times["onnx-int8"])[:, 0]
    print(
        f"\none window per call, ms; {args.rounds} rounds x {args.calls} calls; "
        f"speed-up over onnx-int8 (today); target {TARGET_MS} ms"
    )
    header = (
        f"{'path':<20}{'wall':>8}{'rounds':>15}{'CPU':>8}{'speed-up':>10}"
        f"{'range':>13}{'max |dp|':>10}{'build s':>9}"
    )
    print(header)
    print("-" * len(header))
    for name, rows in times.items():
        wall, cpu = np.array(rows).T
        ratio = base / wall
        print(
            f"{name:<20}{np.median(wall):>8.3f}"
            f"{f'{wall.min():.2f}-{wall.max():.2f}':>15}{np.median(cpu):>8.3f}"
            f"{np.median(ratio):>9.2f}x"
            f"{f'{ratio.min():.2f}-{ratio.max():.2f}':>13}"
            f"{change[name]:>10.1e}{build[name]:>9.2f}"
        )

    flush = np.zeros(int(args.flush_mb * 2**20 / 8))
    cold = interleaved(
        {"onnx-int8": paths["onnx-int8"]}, windows, args.rounds, args.calls, flush
    )
    wall, cpu = np.array(cold["onnx-int8"]).T
    print(
        f"\nonnx-int8 with {args.flush_mb:g} MB touched between calls (cold caches): "
        f"wall {np.median(wall):.3f} ms (rounds {wall.min():.2f}-{wall.max():.2f}), "
        f"CPU {np.median(cpu):.3f} ms"
    )

    nodes, run = profile(clf, shape, 300)
    total = sum(nodes.values())
    print(
        f"\nwhere onnx-int8's time goes (ONNX Runtime profile, medians of 300 runs; "
        f"profiling adds to each node): run {run:.3f} ms, kernels {total:.3f} ms"
    )
    big = sorted(nodes.items(), key=lambda kv: -kv[1])
    for (name, op), ms in big[:7]:
        print(f"  {name:<44}{op:<24}{ms:>7.3f} ms {ms / run:>5.0%}")
    rest = big[7:]
    print(
        f"  {f'{len(rest)} other nodes':<68}{sum(ms for _, ms in rest):>7.3f} ms "
        f"{sum(ms for _, ms in rest) / run:>5.0%}"
    )
    outside = run - total
    print(f"  {'outside the kernels':<68}{outside:>7.3f} ms {outside / run:>5.0%}")
    bare = FastWindowProba(clf)
    logit = np.zeros(1, np.float32)
    bare.backend = lambda x, side: logit  # the path without the network
    wall, _ = _block(bare, windows, 2000)
    print(f"\nthe fast path's own work (no network): {wall * 1e3:.1f} microseconds")

    floor = step_floor(512, 2000)
    print(
        "\nONNX Runtime's 1 x 512 by 512 x 2048 product alone (one step of the "
        f"first LSTM layer, session call included): float32 {floor['float32']:.3f} "
        f"ms, int8 {floor['int8']:.3f} ms; x 30 steps: {30 * floor['int8']:.2f} ms"
    )


if __name__ == "__main__":
    main()
