"""Benchmark CNNClassifier and LSTMClassifier at the paper's network sizes.

For each model, with its full-size defaults, on windows of ``--n-channels`` x
``--window`` samples (26 x 30 in the paper), it measures:

* training time per epoch on ``--n-windows`` windows (median of skorch's
  per-epoch durations over ``--epochs`` epochs, batches of ``--batch-size``);
* per-window prediction latency of ``predict_proba_windows`` for calls of one
  window (what the runtime monitor makes), median and 99th percentile over
  ``--calls`` calls, and the share of it spent in the torch module alone;
* per-window latency of one call on ``--batch`` windows (the call's time
  divided by its windows), median and p99 over ``--batch-repeats`` calls.

Windows are synthetic by default: Gaussian noise with a sine on the first
channel of the erroneous (label 1) windows, 30 % of them. ``--data-home``
uses real JIGSAWS windows instead (EulerFeatures, Downsample, SlidingWindows,
ChannelStandardScaler; needs ``sksiam.datasets`` and
``sksiam.transformations``), labelled by their gesture's ``error``; the
channel count and window length then come from the data.

The paper reports (RTX 2080 Ti GPU) 0.50 ms per window for the CNN and
1.26 ms for the LSTM. The script sets no thread count unless ``--threads``
says so; timings on a shared machine are approximate.

Example::

    OMP_NUM_THREADS=2 python benchmarks/bench_networks.py --n-windows 2000
"""

import argparse
import time
import warnings

import numpy as np
import torch

from sksiam.classification import CNNClassifier, LSTMClassifier

PAPER_GPU_MS = {"cnn": 0.50, "lstm": 1.26}
MODELS = {"cnn": ("CNN", CNNClassifier), "lstm": ("LSTM", LSTMClassifier)}


def synthetic_windows(n_windows, n_channels, window, seed=0):
    """Noise windows; 30 % labelled 1 carry a sine on channel 0."""
    rng = np.random.RandomState(seed)
    X = rng.normal(size=(n_windows, n_channels, window)).astype(np.float32)
    y = (rng.uniform(size=n_windows) < 0.3).astype(int)
    X[y == 1, 0] += np.sin(np.linspace(0, 2 * np.pi, window), dtype=np.float32)
    return X, y


def jigsaws_windows(data_home, n_windows, window, stride, downsample):
    """Up to `n_windows` standardised real windows and their rows' error label."""
    from sklearn.pipeline import make_pipeline

    from sksiam.datasets import load_jigsaws
    from sksiam.transformations import (
        ChannelStandardScaler,
        Downsample,
        EulerFeatures,
        SlidingWindows,
    )

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the missing Suturing_G001 kinematics
        frame = load_jigsaws(data_home).frame
    prep = make_pipeline(
        EulerFeatures(),
        Downsample(downsample),
        SlidingWindows(window, stride),
        ChannelStandardScaler(),
    )
    stacks = prep.fit_transform(frame)["kinematics"].to_list()
    X = np.concatenate(stacks).astype(np.float32)
    y = np.repeat(frame["error"].to_numpy(int), [len(s) for s in stacks])
    pick = np.random.RandomState(0).permutation(len(X))[:n_windows]
    return X[pick], y[pick]


def percentiles_ms(seconds):
    s = np.asarray(seconds) * 1e3
    return float(np.median(s)), float(np.percentile(s, 99))


def time_calls(fn, n_calls, warmup=5):
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(n_calls):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def bench(key, X, y, args):
    name, cls = MODELS[key]
    clf = cls(
        batch_size=args.batch_size,
        max_epochs=args.epochs,
        device=args.device,
        random_state=0,
    )
    t = time.perf_counter()
    clf.fit(X, y)
    fit_s = time.perf_counter() - t
    epoch_s = float(np.median(clf.net_.history[:, "dur"]))

    rng = np.random.RandomState(1)
    one = X[rng.randint(len(X), size=args.calls)]
    it = iter(range(10**9))

    def single():
        i = next(it) % args.calls
        clf.predict_proba_windows(one[i : i + 1])

    single_med, single_p99 = percentiles_ms(time_calls(single, args.calls))

    module, device = clf.net_.module_.eval(), clf.net_.device
    x1 = torch.from_numpy(one[:1]).to(device)

    def module_only():
        with torch.inference_mode():
            module(x1)
            if torch.device(device).type == "cuda":
                torch.cuda.synchronize()

    module_med, _ = percentiles_ms(time_calls(module_only, args.calls))

    batch = X[rng.randint(len(X), size=args.batch)]
    per_window = [
        s / args.batch
        for s in time_calls(
            lambda: clf.predict_proba_windows(batch), args.batch_repeats, warmup=2
        )
    ]
    batch_med, batch_p99 = percentiles_ms(per_window)
    return {
        "model": name,
        "params": sum(p.numel() for p in module.parameters()),
        "fit_s": fit_s,
        "epoch_s": epoch_s,
        "single_med": single_med,
        "single_p99": single_p99,
        "module_med": module_med,
        "batch_med": batch_med,
        "batch_p99": batch_p99,
        "paper": PAPER_GPU_MS[key],
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--models", nargs="+", choices=list(MODELS), default=["cnn", "lstm"]
    )
    parser.add_argument("--n-windows", type=int, default=2000)
    parser.add_argument("--n-channels", type=int, default=26)
    parser.add_argument("--window", type=int, default=30)
    parser.add_argument("--epochs", type=int, default=2)
    parser.add_argument("--batch-size", type=int, default=32, help="training batch")
    parser.add_argument("--calls", type=int, default=300, help="single-window calls")
    parser.add_argument("--batch", type=int, default=256, help="windows per batch call")
    parser.add_argument("--batch-repeats", type=int, default=20)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=None, help="torch threads")
    parser.add_argument("--data-home", default=None, help="real JIGSAWS windows")
    parser.add_argument("--stride", type=int, default=20, help="with --data-home")
    parser.add_argument("--downsample", type=int, default=2, help="with --data-home")
    args = parser.parse_args(argv)

    if args.threads is not None:
        torch.set_num_threads(args.threads)
    if args.data_home is None:
        X, y = synthetic_windows(args.n_windows, args.n_channels, args.window)
        source = "synthetic"
    else:
        X, y = jigsaws_windows(
            args.data_home, args.n_windows, args.window, args.stride, args.downsample
        )
        source = f"JIGSAWS ({args.data_home})"
    print(
        f"{len(X)} {source} windows of {X.shape[1]} x {X.shape[2]}, "
        f"{y.mean():.0%} erroneous; device={args.device}, "
        f"torch threads={torch.get_num_threads()}, torch {torch.__version__}"
    )

    rows = [bench(key, X, y, args) for key in args.models]
    header = (
        f"{'model':<6}{'params':>10}{'s/epoch':>9}{'1-win med':>11}{'1-win p99':>11}"
        f"{'module':>9}{'batch med':>11}{'batch p99':>11}{'paper GPU':>11}"
    )
    print(f"\nlatencies in ms per window; batch calls of {args.batch} windows")
    print(header)
    print("-" * len(header))
    for r in rows:
        print(
            f"{r['model']:<6}{r['params']:>10,}{r['epoch_s']:>9.2f}"
            f"{r['single_med']:>11.3f}{r['single_p99']:>11.3f}{r['module_med']:>9.3f}"
            f"{r['batch_med']:>11.4f}{r['batch_p99']:>11.4f}{r['paper']:>11.2f}"
        )


if __name__ == "__main__":
    main()
