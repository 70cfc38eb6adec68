"""Benchmark CNNClassifier and LSTMClassifier at the paper's network sizes.

For each model, with its full-size defaults, on windows of ``--n-channels`` x
``--window`` samples (26 x 30 in the paper), it measures:

* training time per epoch on ``--n-windows`` windows (median of skorch's
  per-epoch durations over ``--epochs`` epochs, batches of ``--batch-size``);
* per-window prediction latency of ``predict_proba_windows`` for calls of one
  window (what the runtime monitor makes), median and 99th percentile over
  ``--calls`` calls, and the share of it spent in the torch module alone;
* per-window latency of one call on ``--batch`` windows (the call's time
  divided by its windows), median and p99 over ``--batch-repeats`` calls;
* for each single-window path of ``--paths``, in the same run: today's
  ``predict_proba_windows`` on one window (``estimator``), and the fast path
  the runtime monitor uses (``window_proba_function``) with each
  ``inference`` option (``float32``, ``int8``, ``onnx``, ``onnx-int8``; the
  ONNX ones need onnxruntime and onnx): wall-clock median and p99, CPU-time
  median (steadier than wall time on a loaded machine) and the speed-up of
  the median over ``estimator``.

``--auc`` (with ``--data-home``) measures what the inference options cost in
accuracy: for each LOSO fold of ``--auc-fold``, each network is fitted once
(``--epochs``) on the windows of the other supertrials' rows (EulerFeatures,
Downsample, SlidingWindows, ChannelStandardScaler; all the data's gestures),
and the window ROC AUC on the held-out supertrial's windows (every window
labelled with its row's ``error``) is printed for each option, with its
difference from float32.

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
    OMP_NUM_THREADS=1 python benchmarks/bench_networks.py --data-home DIR --auc
"""

import argparse
import itertools
import time
import warnings

import numpy as np
import torch

from sksiam.classification import CNNClassifier, LSTMClassifier
from sksiam.classification._base import window_proba_function
from sksiam.classification._fast import INFERENCE_OPTIONS

PAPER_GPU_MS = {"cnn": 0.50, "lstm": 1.26}
MODELS = {"cnn": ("CNN", CNNClassifier), "lstm": ("LSTM", LSTMClassifier)}
PATHS = ("estimator", *INFERENCE_OPTIONS)


def synthetic_windows(n_windows, n_channels, window, seed=0):
    """Noise windows; 30 % labelled 1 carry a sine on channel 0."""
    rng = np.random.RandomState(seed)
    X = rng.normal(size=(n_windows, n_channels, window)).astype(np.float32)
    y = (rng.uniform(size=n_windows) < 0.3).astype(int)
    X[y == 1, 0] += np.sin(np.linspace(0, 2 * np.pi, window), dtype=np.float32)
    return X, y


def _jigsaws_frame(data_home):
    from sksiam.datasets import load_jigsaws

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the missing Suturing_G001 kinematics
        return load_jigsaws(data_home).frame


def _preprocessing(window, stride, downsample):
    from sklearn.pipeline import make_pipeline

    from sksiam.transformations import (
        ChannelStandardScaler,
        Downsample,
        EulerFeatures,
        SlidingWindows,
    )

    return make_pipeline(
        EulerFeatures(),
        Downsample(downsample),
        SlidingWindows(window, stride),
        ChannelStandardScaler(),
    )


def _windows_of(frame, prep, *, fit):
    stacks = (prep.fit_transform if fit else prep.transform)(frame)
    stacks = stacks["kinematics"].to_list()
    X = np.concatenate(stacks).astype(np.float32)
    y = np.repeat(frame["error"].to_numpy(int), [len(s) for s in stacks])
    return X, y


def jigsaws_windows(data_home, n_windows, window, stride, downsample):
    """Up to `n_windows` standardised real windows and their rows' error label."""
    prep = _preprocessing(window, stride, downsample)
    X, y = _windows_of(_jigsaws_frame(data_home), prep, fit=True)
    pick = np.random.RandomState(0).permutation(len(X))[:n_windows]
    return X[pick], y[pick]


def percentiles_ms(seconds):
    s = np.asarray(seconds) * 1e3
    return float(np.median(s)), float(np.percentile(s, 99))


def time_calls(fn, n_calls, warmup=5, cpu=None):
    """Wall-clock seconds of `n_calls` calls; their CPU seconds into `cpu`."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(n_calls):
        t, c = time.perf_counter(), time.thread_time()
        fn()
        out.append(time.perf_counter() - t)
        if cpu is not None:
            cpu.append(time.thread_time() - c)
    return out


def available(inference):
    """Whether `inference` can run here (the ONNX ones need onnxruntime)."""
    if not inference.startswith("onnx"):
        return True
    try:
        import onnx  # noqa: F401
        import onnxruntime  # noqa: F401
    except ImportError:
        return False
    return True


def _in_turn(fn, windows):
    """A no-argument call of `fn` on the next of `windows`, cycling."""
    draws = itertools.cycle(windows)
    return lambda: fn(next(draws))


def bench_paths(clf, windows, paths, n_calls):
    """One-window latency of each path; `windows` are drawn in turn."""
    results = {}
    for path in paths:
        if not available(path):
            print(f"  {path}: skipped (needs onnxruntime and onnx)")
            continue
        if path == "estimator":
            clf.set_params(inference="float32")

            def fn(w):
                return clf.predict_proba_windows(w[None])[0, 1]
        else:
            clf.set_params(inference=path)
            t = time.perf_counter()
            f = window_proba_function(clf, owner="bench")
            build = time.perf_counter() - t

            def fn(w, f=f):
                return f(w)[0, 1]

        cpu = []
        wall = time_calls(_in_turn(fn, windows), n_calls, cpu=cpu)
        med, p99 = percentiles_ms(wall)
        results[path] = {
            "med": med,
            "p99": p99,
            "cpu": float(np.median(cpu) * 1e3),
            "build": 0.0 if path == "estimator" else build,
        }
    clf.set_params(inference="float32")
    return results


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
    paths = bench_paths(clf, one, args.paths, args.calls)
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
        "paths": paths,
    }


def auc_check(args):
    """Window ROC AUC of each inference option on held-out supertrials."""
    from sklearn.metrics import roc_auc_score

    from sksiam.model_selection import LeaveOneSupertrialOut

    frame = _jigsaws_frame(args.data_home)
    folds = list(LeaveOneSupertrialOut().split(frame))
    options = [o for o in INFERENCE_OPTIONS if available(o)]
    print(f"\nwindow ROC AUC, {args.epochs} epoch(s)")
    print(
        f"{'model':<6}{'held out':>9}"
        + "".join(f"{o:>11}" for o in options)
        + "   change from float32"
    )
    for fold in args.auc_fold:
        train, test = folds[fold]
        (held_out,) = set(frame["supertrial"].iloc[test])
        prep = _preprocessing(args.window, args.stride, args.downsample)
        X, y = _windows_of(frame.iloc[train], prep, fit=True)
        X_test, y_test = _windows_of(frame.iloc[test], prep, fit=False)
        print(
            f"supertrial {held_out}: {len(X)} training windows, {len(X_test)} test "
            f"windows ({y_test.mean():.0%} erroneous)"
        )
        for key in args.models:
            name, cls = MODELS[key]
            clf = cls(
                batch_size=args.batch_size, max_epochs=args.epochs, random_state=0
            )
            clf.fit(X, y)
            aucs = {}
            for option in options:
                proba = clf.set_params(inference=option).predict_proba_windows(X_test)
                aucs[option] = roc_auc_score(y_test, proba[:, 1])
            print(
                f"{name:<6}{held_out:>9}"
                + "".join(f"{aucs[o]:>11.4f}" for o in options)
                + "   "
                + ", ".join(
                    f"{o} {aucs[o] - aucs['float32']:+.4f}"
                    for o in options
                    if o != "float32"
                ),
                flush=True,
            )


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
    parser.add_argument(
        "--paths",
        nargs="+",
        choices=PATHS,
        default=list(PATHS),
        help="single-window paths to time (estimator: predict_proba_windows)",
    )
    parser.add_argument(
        "--auc", action="store_true", help="AUC of each option (with --data-home)"
    )
    parser.add_argument(
        "--auc-fold", type=int, nargs="+", default=[0], help="LOSO folds of --auc"
    )
    parser.add_argument(
        "--no-latency", action="store_true", help="only the --auc check"
    )
    args = parser.parse_args(argv)
    if args.auc and args.data_home is None:
        parser.error("--auc needs --data-home (real JIGSAWS data)")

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

    if args.no_latency:
        if args.auc:
            auc_check(args)
        return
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
    print("\none window per call, ms; speed-up of the median over 'estimator'")
    header = (
        f"{'model':<6}{'path':<11}{'median':>9}{'p99':>9}{'CPU med':>9}"
        f"{'speed-up':>10}{'build s':>9}"
    )
    print(header)
    print("-" * len(header))
    for r in rows:
        base = r["paths"].get("estimator")
        for path, p in r["paths"].items():
            ratio = f"{base['med'] / p['med']:.1f}x" if base else "-"
            print(
                f"{r['model']:<6}{path:<11}{p['med']:>9.3f}{p['p99']:>9.3f}"
                f"{p['cpu']:>9.3f}{ratio:>10}{p['build']:>9.2f}"
            )
    if args.auc:
        auc_check(args)


if __name__ == "__main__":
    main()
