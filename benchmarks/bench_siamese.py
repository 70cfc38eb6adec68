"""Benchmark SiameseVotingClassifier at the paper's network sizes.

For Siamese-CNN and Siamese-LSTM on synthetic windows of ``--n-channels`` x
``--window`` samples, with ``--references`` normal reference windows, it
measures:

* training time per epoch (``--n-pairs`` pairs, batches of ``--batch-size``);
* per-window prediction latency through ``predict_proba_windows``, for calls
  of one window and calls of ``--batch`` windows (median and p99);
* the voting cost of the cached path (each input encoded once, compared with
  the cached reference embeddings) against the naive path of the original
  code (``net(x_i repeated, references)``, re-encoding every pair), with a
  check that both give identical votes.

The paper reports (RTX 2080 Ti GPU) 1.86 ms per window for Siamese-CNN and
14.95 ms for Siamese-LSTM; the targets here are those latencies on the CPU and
a cached path at least 10x faster than the naive one.

``--data-home`` replaces ``--references`` by the real figure: the largest
normal reference set of the gesture-specific, task-nonspecific (GST*) setup
over the LOSO folds, counted from the JIGSAWS labels after downsampling by
``--downsample`` and windowing (needs ``sksiam.datasets`` and
``sksiam.transformations``).

``--prototypes K ...`` adds a table of bounded reference sets: for each model
above, the same fitted network with ``references=--method`` and
``n_prototypes=K`` (the selection of the end of ``fit``, run on the fitted
reference embeddings), its one-window latency measured in alternation with
the full vote's (wall and thread CPU time), the ratio, and the seconds the
selection took.

``--auc --data-home DIR`` measures accuracy instead, on one LOSO fold of the
real data (supertrial ``--held-out`` left out; all gestures and tasks, the
G*T* setup, or the rows of ``--gesture``): a quick-profile Siamese network
(:func:`sksiam.experiments.make_detector`, every normal training window a
reference), then the window ROC AUC of voting against all references and
against the prototypes of ``--methods`` for each ``--prototypes`` count,
weighted (cluster sizes) and unweighted, with the mean gap between the
prototype and full vote fractions and how often they agree on the label.

``--inference OPT ...`` adds a table of the ``inference`` options: for each
model above (against its prototypes when ``--prototypes`` is given, else all
its references), the same fitted network predicting in float32 and with each
option, their one-window calls in alternating blocks, median / p99 wall ms,
median thread CPU ms, the ratio to float32, the seconds the first call took
(it builds the backend) and the largest change of a window's probability
from float32's over 256 jittered training windows. With ``--auc`` it adds,
for the full vote and each prototype count of the first method, the window
ROC AUC with each option, its change from float32's, the mean change of the
vote fraction and the share of windows keeping their label.

``--training`` measures only training: seconds per epoch at
``--train-windows`` training windows, today's fit against the fit before
issue 12 (each window re-encoded once per pair it is in, reproduced here as
``per_pair_logits``), as a ratio, with the windows encoded per batch and the
largest relative difference of the epoch losses; ``--pair-pool`` adds a fit
whose batches draw their pairs among that many windows.

Examples::

    OMP_NUM_THREADS=1 python benchmarks/bench_siamese.py --threads 1 \\
        --references 409 1410 2500 --prototypes 64 --naive-windows 1
    OMP_NUM_THREADS=1 python benchmarks/bench_siamese.py --threads 1 --auc \\
        --data-home /work/shared/jigsaws --prototypes 16 32 64 128 256
    OMP_NUM_THREADS=1 python benchmarks/bench_siamese.py --threads 1 \\
        --references 409 --prototypes 32 64 --naive-windows 1 \\
        --inference int8 onnx onnx-int8
    OMP_NUM_THREADS=1 python benchmarks/bench_siamese.py --threads 1 --training \\
        --train-windows 190 --batch-size 32 --pair-pool 16
"""

import argparse
import copy
import math
import os
import time
import warnings

import numpy as np
import torch
from sklearn.base import clone

from sksiam.classification import SiameseVotingClassifier, _siamese
from sksiam.classification._fast import INFERENCE_OPTIONS
from sksiam.classification._siamese import (
    _ENCODE_BATCH,
    _cached_votes,
    _encode,
    _encodes_per_window,
    _naive_votes,
    _sample_pairs,
    _sample_pooled_pairs,
)

PAPER_GPU_MS = {"cnn": 1.86, "lstm": 14.95}
NAMES = {"cnn": "Siamese-CNN", "lstm": "Siamese-LSTM"}


def gst_reference_size(data_home, downsample, window, stride):
    """Largest number of normal training windows of one GST* model under LOSO."""
    from sksiam.datasets import load_jigsaws
    from sksiam.transformations import count_windows

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the missing Suturing_G001 kinematics
        frame = load_jigsaws(data_home).frame
    frames = frame["kinematics"].map(len).to_numpy()
    frame = frame.assign(
        n_windows=[
            count_windows(math.ceil(n / downsample), window, stride) for n in frames
        ]
    )
    best = (0, None, None)
    for gesture, rows in frame.groupby("gesture"):
        for held_out in sorted(rows["supertrial"].unique()):
            train = rows[(rows["supertrial"] != held_out) & (rows["error"] == 0)]
            best = max(best, (int(train["n_windows"].sum()), gesture, int(held_out)))
    return best


def per_pair_logits(net, X, first, second, *, unique):
    """Training logits as computed before issue 12 (the reference): both sides
    of every pair through the encoder in one pass, each window once per use."""
    xa, xb = X[first], X[second]
    e = net.encode(torch.cat([xa, xb]))
    return net.compare(e[: len(xa)], e[len(xa) :])


def windows_per_batch(clf, y, unique):
    """Mean number of windows one epoch's batches put through the encoder."""
    generator = torch.Generator().manual_seed(0)
    y = torch.as_tensor(y)
    if clf.pair_pool is None:
        first, second, _ = _sample_pairs(y, clf.n_pairs, clf.pair_balance, generator)
    else:
        first, second, _ = _sample_pooled_pairs(
            y, clf.n_pairs, clf.batch_size, clf.pair_pool, clf.pair_balance, generator
        )
    counts = []
    for start in range(0, clf.n_pairs, clf.batch_size):
        stop = start + clf.batch_size
        index = torch.cat([first[start:stop], second[start:stop]])
        counts.append(len(torch.unique(index)) if unique else len(index))
    return float(np.mean(counts))


def timed_fit(clf, X, y, pair_logits=None):
    """Seconds of one fit, with `pair_logits` standing in for the package's."""
    saved = _siamese._pair_logits
    if pair_logits is not None:
        _siamese._pair_logits = pair_logits
    try:
        start = time.perf_counter()
        clf.fit(X, y)
        return time.perf_counter() - start
    finally:
        _siamese._pair_logits = saved


def bench_training(encoder, n_windows, args, rng):
    """Seconds per training epoch: per-pair encoding (before) against now.

    Fits run interleaved, `--repeats` times each, on the same synthetic
    windows (half of them erroneous); the median is kept. With
    ``--pair-pool`` a third fit draws each batch's pairs among that many
    windows (a different fit, not only a faster one).
    """
    shape = (args.n_channels, args.window)
    n_err = n_windows // 2
    X = rng.normal(size=(n_windows, *shape)).astype(np.float32)
    X[:n_err] += 0.5
    y = np.r_[np.ones(n_err, int), np.zeros(n_windows - n_err, int)]
    clf = SiameseVotingClassifier(
        encoder,
        n_pairs=args.n_pairs,
        batch_size=args.batch_size,
        max_epochs=args.epochs,
        random_state=0,
    )
    clone(clf).set_params(n_pairs=2 * args.batch_size, max_epochs=1).fit(X, y)
    variants = {"before": (clf, per_pair_logits), "now": (clone(clf), None)}
    if args.pair_pool:
        variants["pool"] = (clone(clf).set_params(pair_pool=args.pair_pool), None)
    times = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name, (model, pair_logits) in variants.items():
            times[name].append(timed_fit(model, X, y, pair_logits))
    # The fits end by encoding the normal windows once; not part of an epoch.
    fitted = variants["now"][0]
    start = time.perf_counter()
    _encode(fitted.module_, torch.tensor(fitted.references_), _ENCODE_BATCH)
    encode_s = time.perf_counter() - start
    epoch = {
        k: (float(np.median(t)) - encode_s) / args.epochs for k, t in times.items()
    }
    unique = _encodes_per_window(fitted.module_.encoder)
    before, now = variants["before"][0], fitted
    result = {
        "model": NAMES[encoder],
        "windows": n_windows,
        "batch": args.batch_size,
        "enc_before": windows_per_batch(before, y, unique=False),
        "enc_now": windows_per_batch(now, y, unique=unique),
        "before_s": epoch["before"],
        "now_s": epoch["now"],
        "ratio": epoch["before"] / epoch["now"],
        "loss_diff": float(
            np.max(
                np.abs(np.subtract(now.loss_curve_, before.loss_curve_))
                / np.abs(before.loss_curve_)
            )
        ),
    }
    if args.pair_pool:
        pool = variants["pool"][0]
        result["enc_pool"] = windows_per_batch(pool, y, unique=unique)
        result["pool_s"] = epoch["pool"]
        result["pool_ratio"] = epoch["before"] / epoch["pool"]
    return result


def print_training(results):
    keys = [
        ("model", "{:<12}", "model"),
        ("windows", "{:>7}", "windows"),
        ("batch", "{:>5}", "batch"),
        ("enc_before", "{:>10.1f}", "enc before"),
        ("enc_now", "{:>7.1f}", "enc now"),
        ("before_s", "{:>10.2f}", "s/ep before"),
        ("now_s", "{:>9.2f}", "s/ep now"),
        ("ratio", "{:>6.2f}x", "ratio"),
        ("loss_diff", "{:>9.1e}", "loss diff"),
        ("enc_pool", "{:>8.1f}", "enc pool"),
        ("pool_s", "{:>9.2f}", "s/ep pool"),
        ("pool_ratio", "{:>6.2f}x", "ratio"),
    ]
    keys = [k for k in keys if k[0] in results[0]]
    widths = [max(len(h), len(f.format(results[0][k]))) for k, f, h in keys]
    heads = [h.rjust(w) for (_, _, h), w in zip(keys, widths, strict=True)]
    print("  ".join([heads[0].strip().ljust(widths[0]), *heads[1:]]))
    for r in results:
        cells = zip(keys, widths, strict=True)
        print("  ".join(f.format(r[k]).rjust(w) for (k, f, _), w in cells))
    print(
        "\nenc: windows through the encoder per batch (mean over an epoch); "
        "s/ep: seconds per epoch (median fit less the final reference "
        "encoding); ratio: before / now; loss diff: largest relative "
        "difference of the epoch losses, before vs now."
    )


def percentile_ms(times, q):
    return 1e3 * float(np.percentile(times, q))


def bench_one(encoder, n_refs, args, rng):
    shape = (args.n_channels, args.window)
    n_err = max(1, n_refs // 2)
    X = rng.normal(size=(n_refs + n_err, *shape)).astype(np.float32)
    X[n_refs:] += 0.5
    y = np.r_[np.zeros(n_refs, int), np.ones(n_err, int)]
    clf = SiameseVotingClassifier(
        encoder,
        n_pairs=args.n_pairs,
        batch_size=args.batch_size,
        max_epochs=args.epochs,
        predict_batch_size=args.predict_batch_size,
        random_state=0,
    )
    # Warm-up fit (first calls into torch's kernels are slow), not timed.
    clone(clf).set_params(n_pairs=2 * args.batch_size, max_epochs=1).fit(X, y)
    start = time.perf_counter()
    clf.fit(X, y)
    fit_s = time.perf_counter() - start
    net, refs = clf.module_, torch.tensor(clf.references_)
    start = time.perf_counter()
    _encode(net, refs, _ENCODE_BATCH)
    encode_s = time.perf_counter() - start
    epoch_s = (fit_s - encode_s) / args.epochs

    # Public API latency, one window per call.
    inputs = rng.normal(size=(args.single_calls + 3, 1, *shape)).astype(np.float32)
    single = []
    for i, x in enumerate(inputs):
        start = time.perf_counter()
        clf.predict_proba_windows(x)
        if i >= 3:  # warm-up calls not counted
            single.append(time.perf_counter() - start)
    # Public API latency per window, `batch` windows per call.
    batches = rng.normal(size=(args.batch_calls + 1, args.batch, *shape))
    batches = batches.astype(np.float32)
    batch = []
    for i, xb in enumerate(batches):
        start = time.perf_counter()
        clf.predict_proba_windows(xb)
        if i >= 1:
            batch.append((time.perf_counter() - start) / args.batch)

    # Cached vs naive voting on the same windows, one window at a time.
    windows = torch.tensor(
        rng.normal(size=(args.naive_windows, *shape)), dtype=torch.float32
    )
    emb = clf.reference_embeddings_
    start = time.perf_counter()
    naive = _naive_votes(net, windows, refs)
    naive_s = (time.perf_counter() - start) / len(windows)
    cached_times, cached = [], []
    for _ in range(3):
        start = time.perf_counter()
        cached = torch.cat(
            [_cached_votes(net, w[None], emb, args.predict_batch_size) for w in windows]
        )
        cached_times.append((time.perf_counter() - start) / len(windows))
    cached_s = float(np.median(cached_times))
    return {
        "model": NAMES[encoder],
        "refs": n_refs,
        "d": emb.shape[1],
        "epoch_s": epoch_s,
        "single_med": percentile_ms(single, 50),
        "single_p99": percentile_ms(single, 99),
        "batch_med": percentile_ms(batch, 50),
        "batch_p99": percentile_ms(batch, 99),
        "naive_ms": 1e3 * naive_s,
        "cached_ms": 1e3 * cached_s,
        "speedup": naive_s / cached_s,
        "equal": bool(torch.equal(naive, cached)),
        "paper_ms": PAPER_GPU_MS[encoder],
        "fitted": (clf, X),
    }


COLUMNS = [
    ("model", "{:<12}"),
    ("refs", "{:>5}"),
    ("d", "{:>5}"),
    ("epoch_s", "{:>8.2f}"),
    ("single_med", "{:>10.2f}"),
    ("single_p99", "{:>10.2f}"),
    ("batch_med", "{:>9.2f}"),
    ("batch_p99", "{:>9.2f}"),
    ("naive_ms", "{:>9.1f}"),
    ("cached_ms", "{:>9.2f}"),
    ("speedup", "{:>7.1f}x"),
    ("equal", "{!s:>6}"),
    ("paper_ms", "{:>8.2f}"),
]
HEADERS = [
    "model",
    "refs",
    "d",
    "s/epoch",
    "1-win med",
    "1-win p99",
    "batch med",
    "batch p99",
    "naive ms",
    "cached ms",
    "speedup",
    "equal",
    "paper ms",
]


def print_table(results):
    widths = [len(fmt.format(results[0][key])) for key, fmt in COLUMNS]
    print("  ".join(h.rjust(w) for h, w in zip(HEADERS, widths, strict=True)))
    for r in results:
        print("  ".join(fmt.format(r[key]) for key, fmt in COLUMNS))
    print(
        "\nLatencies in ms per window (batch: per window of a call of the given "
        "size); naive/cached: voting only, one window at a time; paper ms: the "
        "paper's GPU latency per window."
    )
    for r in results:
        verdict = []
        verdict.append(
            f"speed-up {r['speedup']:.1f}x "
            + ("meets" if r["speedup"] >= 10 else "MISSES")
            + " the 10x target"
        )
        verdict.append(
            f"single-window median {r['single_med']:.2f} ms "
            + ("meets" if r["single_med"] <= r["paper_ms"] else "MISSES")
            + f" the paper's {r['paper_ms']} ms"
        )
        if not r["equal"]:
            verdict.append("VOTES DIFFER between cached and naive")
        print(f"{r['model']} with {r['refs']} references: " + "; ".join(verdict))


def with_prototypes(clf, windows, method, k):
    """`clf` voting against `k` prototypes chosen by `method`, and the seconds
    the selection took (the end of ``fit``, on its reference embeddings)."""
    proto = copy.deepcopy(clf).set_params(references=method, n_prototypes=k)
    start = time.perf_counter()
    proto._set_references(
        windows,
        clf.reference_indices_,
        clf.reference_embeddings_,
        np.random.RandomState(0),
    )
    return proto, time.perf_counter() - start


def one_window_latency(models, inputs, block=10):
    """Wall and thread CPU seconds of one-window calls, the models in turn.

    The models take turns in blocks of `block` calls, so that they see the
    same load; the first call of each block, which finds the caches holding
    the other model's data, is not counted.
    """
    wall = {name: [] for name in models}
    cpu = {name: [] for name in models}
    for start in range(0, len(inputs), block):
        for name, clf in models.items():
            for i, x in enumerate(inputs[start : start + block]):
                w, c = time.perf_counter(), time.thread_time()
                clf.predict_proba_windows(x)
                c, w = time.thread_time() - c, time.perf_counter() - w
                if i:
                    wall[name].append(w)
                    cpu[name].append(c)
    return wall, cpu


def bench_prototypes(result, args, rng):
    """Full vote against prototypes on one of `bench_one`'s fitted models."""
    clf, X = result["fitted"]
    rows = []
    for k in args.prototypes:
        proto, select_s = with_prototypes(clf, X, args.method, k)
        inputs = rng.normal(size=(args.single_calls, 1, *X.shape[1:]))
        wall, cpu = one_window_latency(
            {"full": clf, "proto": proto}, inputs.astype(np.float32)
        )
        rows.append(
            {
                "model": result["model"],
                "refs": result["refs"],
                "method": args.method,
                "k": len(proto.references_),
                "full_med": percentile_ms(wall["full"], 50),
                "full_p99": percentile_ms(wall["full"], 99),
                "full_cpu": percentile_ms(cpu["full"], 50),
                "proto_med": percentile_ms(wall["proto"], 50),
                "proto_p99": percentile_ms(wall["proto"], 99),
                "proto_cpu": percentile_ms(cpu["proto"], 50),
                "ratio": np.median(wall["full"]) / np.median(wall["proto"]),
                "select_s": select_s,
            }
        )
    return rows


PROTOTYPE_COLUMNS = [
    ("model", "{:<12}", "model"),
    ("refs", "{:>5}", "refs"),
    ("method", "{:<8}", "method"),
    ("k", "{:>4}", "k"),
    ("full_med", "{:>8.2f}", "full med"),
    ("full_p99", "{:>8.2f}", "full p99"),
    ("full_cpu", "{:>8.2f}", "full cpu"),
    ("proto_med", "{:>9.2f}", "proto med"),
    ("proto_p99", "{:>9.2f}", "proto p99"),
    ("proto_cpu", "{:>9.2f}", "proto cpu"),
    ("ratio", "{:>6.1f}x", "ratio"),
    ("select_s", "{:>8.2f}", "select s"),
]


def print_columns(rows, columns):
    widths = [max(len(h), len(f.format(rows[0][k]))) for k, f, h in columns]
    print("  ".join(h.rjust(w) for (_, _, h), w in zip(columns, widths, strict=True)))
    for r in rows:
        cells = zip(columns, widths, strict=True)
        print("  ".join(f.format(r[k]).rjust(w) for (k, f, _), w in cells))


def print_prototypes(rows):
    print()
    print_columns(rows, PROTOTYPE_COLUMNS)
    print(
        "\nOne-window predict_proba_windows calls, full vote and prototypes in "
        "alternating blocks of 10 (9 counted): median / p99 wall ms, median "
        "thread CPU ms (cpu); ratio: full / prototypes (wall medians); select "
        "s: the selection at the end of fit."
    )
    for k in sorted({r["k"] for r in rows}):
        for model in dict.fromkeys(r["model"] for r in rows):
            mine = [r for r in rows if r["model"] == model and r["k"] == k]
            if len(mine) > 1:
                small, large = mine[0], mine[-1]
                wall = large["proto_med"] / small["proto_med"]
                cpu = large["proto_cpu"] / small["proto_cpu"]
                full = large["full_med"] / small["full_med"]
                print(
                    f"{model}, {k} prototypes: {large['refs']} references cost "
                    f"{wall:.2f}x the median of {small['refs']} ({cpu:.2f}x in CPU "
                    f"time); the full vote {full:.2f}x"
                )


def bench_inference(result, args, rng):
    """Each ``inference`` option against float32 on one of `bench_one`'s models."""
    clf, X = result["fitted"]
    rows = []
    for k in args.prototypes or [None]:
        base = clf if k is None else with_prototypes(clf, X, args.method, k)[0]
        # Training windows, jittered: pairs near the head's threshold, as in
        # real data (random windows are far from every reference).
        probe = X[rng.choice(len(X), 256)] + 0.1 * rng.normal(size=(256, *X.shape[1:]))
        probe = probe.astype(np.float32)
        expected = base.predict_proba_windows(probe)[:, 1]
        models, build_s, diff = {"float32": base}, {"float32": 0.0}, {}
        for inference in args.inference:
            model = copy.deepcopy(base).set_params(inference=inference)
            start = time.perf_counter()
            model.predict_proba_windows(probe[:1])
            build_s[inference] = time.perf_counter() - start
            got = model.predict_proba_windows(probe)[:, 1]
            diff[inference] = float(np.max(np.abs(got - expected)))
            models[inference] = model
        inputs = rng.normal(size=(args.single_calls, 1, *X.shape[1:]))
        wall, cpu = one_window_latency(models, inputs.astype(np.float32))
        for name in models:
            rows.append(
                {
                    "model": result["model"],
                    "refs": result["refs"],
                    "k": len(base.references_),
                    "inference": name,
                    "med": percentile_ms(wall[name], 50),
                    "p99": percentile_ms(wall[name], 99),
                    "cpu": percentile_ms(cpu[name], 50),
                    "ratio": np.median(wall["float32"]) / np.median(wall[name]),
                    "cpu_ratio": np.median(cpu["float32"]) / np.median(cpu[name]),
                    "build_s": build_s[name],
                    "diff": diff.get(name, 0.0),
                }
            )
    return rows


INFERENCE_COLUMNS = [
    ("model", "{:<12}", "model"),
    ("refs", "{:>5}", "refs"),
    ("k", "{:>4}", "k"),
    ("inference", "{:<9}", "inference"),
    ("med", "{:>7.2f}", "med ms"),
    ("p99", "{:>7.2f}", "p99 ms"),
    ("cpu", "{:>7.2f}", "cpu ms"),
    ("ratio", "{:>6.1f}x", "ratio"),
    ("cpu_ratio", "{:>6.1f}x", "cpu ratio"),
    ("build_s", "{:>7.2f}", "build s"),
    ("diff", "{:>8.4f}", "max |dp|"),
]


def print_inference(rows):
    print()
    print_columns(rows, INFERENCE_COLUMNS)
    print(
        "\nOne-window predict_proba_windows calls of the same fitted model with "
        "each inference option, in alternating blocks of 10 (9 counted): median / "
        "p99 wall ms, median thread CPU ms; ratio: float32 / option (wall, then "
        "CPU medians); build s: the first call (builds the backend); max |dp|: "
        "largest change of a window's probability from float32's (256 jittered "
        "training windows in one call)."
    )


def auc_inference_rows(model, name, X_test, y_test, rows_test, options, k):
    """Window ROC AUC of `model` with each of `options` against its float32."""
    from sksiam.metrics import window_roc_auc_score

    expected = model.predict_proba_windows(X_test)[:, 1]
    auc = window_roc_auc_score(y_test, expected, rows_test)
    rows = []
    for inference in options:
        other = copy.deepcopy(model).set_params(inference=inference)
        got = other.predict_proba_windows(X_test)[:, 1]
        rows.append(
            {
                "model": name,
                "k": k,
                "inference": inference,
                "auc_f32": auc,
                "auc": window_roc_auc_score(y_test, got, rows_test),
                "gap": float(np.mean(np.abs(got - expected))),
                "agree": float(np.mean((got > 0.5) == (expected > 0.5))),
            }
        )
        rows[-1]["delta"] = rows[-1]["auc"] - auc
    return rows


AUC_INFERENCE_COLUMNS = [
    ("model", "{:<12}", "model"),
    ("k", "{:>4}", "k"),
    ("inference", "{:<9}", "inference"),
    ("auc_f32", "{:>11.4f}", "AUC float32"),
    ("auc", "{:>8.4f}", "AUC"),
    ("delta", "{:>+8.4f}", "change"),
    ("gap", "{:>6.4f}", "gap"),
    ("agree", "{:>6.3f}", "agree"),
]


def bench_auc(args):
    """Window ROC AUC of the full vote against prototypes, on one LOSO fold."""
    from sklearn.pipeline import make_pipeline

    from sksiam.datasets import load_jigsaws
    from sksiam.experiments import make_detector, preprocessing_steps
    from sksiam.metrics import window_roc_auc_score
    from sksiam.transformations import ChannelStandardScaler
    from sksiam.utils import check_windows, window_rows

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the missing Suturing_G001 kinematics
        frame = load_jigsaws(args.data_home).frame
    if args.gesture:
        frame = frame[frame["gesture"] == args.gesture]
    test = (frame["supertrial"] == args.held_out).to_numpy()
    pre = make_pipeline(*preprocessing_steps("quick"), ChannelStandardScaler())
    X_train = pre.fit_transform(frame[~test])
    X_test = pre.transform(frame[test])
    y_train, y_test = frame["error"][~test], frame["error"][test]
    windows, _, _ = check_windows(X_train)
    rows_test = window_rows(X_test)
    results, inference_rows = [], []
    for encoder in args.encoders:
        clf = make_detector(f"siamese-{encoder}", "quick", max_epochs=args.auc_epochs)
        clf.set_params(max_references=None)
        start = time.perf_counter()
        clf.fit(X_train, y_train)
        fit_s = time.perf_counter() - start
        full = clf.predict_proba_windows(X_test)[:, 1]
        auc_full = window_roc_auc_score(y_test, full, rows_test)
        print(
            f"{NAMES[encoder]} (quick profile, {args.auc_epochs} epochs, fit "
            f"{fit_s:.0f} s): {len(clf.references_)} references, "
            f"{len(full)} test windows, AUC with all references {auc_full:.4f}"
        )
        if args.inference:
            inference_rows += auc_inference_rows(
                clf, NAMES[encoder], X_test, y_test, rows_test, args.inference, "all"
            )
            for k in args.prototypes:
                proto, _ = with_prototypes(clf, windows, args.methods[0], k)
                inference_rows += auc_inference_rows(
                    proto, NAMES[encoder], X_test, y_test, rows_test, args.inference, k
                )
        for method in args.methods:
            for k in args.prototypes:
                proto, select_s = with_prototypes(clf, windows, method, k)
                weighted = proto.predict_proba_windows(X_test)[:, 1]
                weights = proto.reference_weights_
                proto.reference_weights_ = np.ones_like(weights)
                flat = proto.predict_proba_windows(X_test)[:, 1]
                results.append(
                    {
                        "model": NAMES[encoder],
                        "refs": len(clf.references_),
                        "method": method,
                        "k": len(weights),
                        "auc_full": auc_full,
                        "auc": window_roc_auc_score(y_test, weighted, rows_test),
                        "auc_flat": window_roc_auc_score(y_test, flat, rows_test),
                        "gap": float(np.mean(np.abs(weighted - full))),
                        "gap_flat": float(np.mean(np.abs(flat - full))),
                        "agree": float(np.mean((weighted > 0.5) == (full > 0.5))),
                        "select_s": select_s,
                    }
                )
    print()
    print_columns(results, AUC_COLUMNS)
    print(
        "\nauc: weighted prototype vote (the estimator's); flat: every prototype "
        "counts once; gap: mean |f_prototypes - f_all| over the test windows; "
        "agree: fraction of test windows given the same label as by all "
        "references."
    )
    if inference_rows:
        print()
        print_columns(inference_rows, AUC_INFERENCE_COLUMNS)
        print(
            f"\nk: all references or {args.methods[0]} prototypes; change: AUC "
            "less float32's; gap: mean |f_option - f_float32| over the test "
            "windows; agree: share of windows keeping float32's label."
        )


AUC_COLUMNS = [
    ("model", "{:<12}", "model"),
    ("refs", "{:>5}", "refs"),
    ("method", "{:<8}", "method"),
    ("k", "{:>4}", "k"),
    ("auc_full", "{:>8.4f}", "AUC all"),
    ("auc", "{:>8.4f}", "AUC"),
    ("auc_flat", "{:>8.4f}", "AUC flat"),
    ("gap", "{:>6.3f}", "gap"),
    ("gap_flat", "{:>8.3f}", "gap flat"),
    ("agree", "{:>6.3f}", "agree"),
    ("select_s", "{:>8.2f}", "select s"),
]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--encoders", nargs="+", default=["cnn", "lstm"], choices=["cnn", "lstm"]
    )
    parser.add_argument("--references", nargs="+", type=int, default=[2500])
    parser.add_argument("--data-home", help="JIGSAWS copy: use the real GST* figure")
    parser.add_argument("--downsample", type=int, default=2)
    parser.add_argument("--stride", type=int, default=20)
    parser.add_argument("--n-channels", type=int, default=26)
    parser.add_argument("--window", type=int, default=30)
    parser.add_argument("--n-pairs", type=int, default=2000)
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--epochs", type=int, default=1)
    parser.add_argument("--predict-batch-size", type=int, default=16384)
    parser.add_argument("--single-calls", type=int, default=50)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--batch-calls", type=int, default=5)
    parser.add_argument("--naive-windows", type=int, default=4)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument(
        "--training",
        action="store_true",
        help="only time training epochs, before (per-pair encoding) and now",
    )
    parser.add_argument("--train-windows", nargs="+", type=int, default=[2000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--pair-pool", type=int, default=None)
    parser.add_argument(
        "--prototypes", nargs="+", type=int, default=[], help="n_prototypes to try"
    )
    parser.add_argument(
        "--method", default="kmeans", choices=["kmeans", "kmedoids", "farthest"]
    )
    parser.add_argument(
        "--auc", action="store_true", help="accuracy on one real LOSO fold"
    )
    parser.add_argument(
        "--methods", nargs="+", default=["kmeans", "kmedoids", "farthest"]
    )
    parser.add_argument("--held-out", type=int, default=1)
    parser.add_argument("--gesture", help="only this gesture's rows (--auc)")
    parser.add_argument("--auc-epochs", type=int, default=4)
    parser.add_argument(
        "--inference",
        nargs="+",
        default=[],
        choices=[o for o in INFERENCE_OPTIONS if o != "float32"],
        help="inference options to compare with float32",
    )
    args = parser.parse_args(argv)

    if args.threads:
        torch.set_num_threads(args.threads)
    if args.training:
        print(
            f"torch {torch.__version__}, {torch.get_num_threads()} threads, windows "
            f"{args.n_channels} x {args.window}, {args.n_pairs} pairs/epoch, "
            f"{args.epochs} epoch(s), median of {args.repeats}\n"
        )
        rng = np.random.default_rng(0)
        load_before = os.getloadavg()[0]
        print_training(
            [
                bench_training(enc, n, args, rng)
                for n in args.train_windows
                for enc in args.encoders
            ]
        )
        print(
            f"\n1-minute load average: {load_before:.2f} before, "
            f"{os.getloadavg()[0]:.2f} after ({os.cpu_count()} CPUs)"
        )
        return
    if args.auc:
        if not args.data_home:
            parser.error("--auc needs --data-home")
        bench_auc(args)
        return
    refs = args.references
    if args.data_home:
        n, gesture, held_out = gst_reference_size(
            args.data_home, args.downsample, args.window, args.stride
        )
        print(
            f"Largest GST* normal reference set: {n} windows "
            f"(gesture {gesture}, supertrial {held_out} held out)"
        )
        refs = [n]
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, windows "
        f"{args.n_channels} x {args.window}, {args.n_pairs} pairs/epoch, "
        f"batch {args.batch_size}\n"
    )
    rng = np.random.default_rng(0)
    load_before = os.getloadavg()[0]
    results = [bench_one(enc, n, args, rng) for n in refs for enc in args.encoders]
    print_table(results)
    if args.prototypes:
        print_prototypes(
            [row for r in results for row in bench_prototypes(r, args, rng)]
        )
    if args.inference:
        print_inference([row for r in results for row in bench_inference(r, args, rng)])
    # A shared machine skews every figure: say how busy it was.
    print(
        f"\n1-minute load average: {load_before:.2f} before, "
        f"{os.getloadavg()[0]:.2f} after ({os.cpu_count()} CPUs)"
    )


if __name__ == "__main__":
    main()
