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

Example::

    OMP_NUM_THREADS=2 python benchmarks/bench_siamese.py --references 409 2500
"""

import argparse
import math
import os
import time
import warnings

import numpy as np
import torch
from sklearn.base import clone

from sksiam.classification import SiameseVotingClassifier
from sksiam.classification._siamese import (
    _ENCODE_BATCH,
    _cached_votes,
    _encode,
    _naive_votes,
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
    args = parser.parse_args(argv)

    if args.threads:
        torch.set_num_threads(args.threads)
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
    # A shared machine skews every figure: say how busy it was.
    print(
        f"\n1-minute load average: {load_before:.2f} before, "
        f"{os.getloadavg()[0]:.2f} after ({os.cpu_count()} CPUs)"
    )


if __name__ == "__main__":
    main()
