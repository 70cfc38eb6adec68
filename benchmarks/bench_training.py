"""Seconds per fit of the quick profile's networks: float32 and bfloat16 training.

Fits each network of ``make_detector(name, "quick")`` (or ``--profile``; the
G*T* model: one network on every training window) on the training rows of
one LOSO fold,
alternating the default fit (``train_precision="float32"``) and the opt-in
``train_precision="bfloat16"`` (forward passes under ``torch.autocast`` in
bfloat16, parameters and optimiser in float32), and prints the CPU seconds per
fit of each (the process's CPU time, steadier than wall time on shared
cores), the range of their ratio over the repeats, and the window ROC AUC of
the last fit of each on the held-out supertrial. It also checks that two
default fits are equal to the bit.

Without ``--data-home`` it fits synthetic kinematics of about the size of a
G*T* fold instead (timings only; the AUC means nothing there).

``--batches B:LR ...`` compares batch sizes instead (issue 12's "larger
effective batches where accuracy allows"): for each network, each fold of
``--held-out`` and each batch size and learning rate, one float32 fit, its CPU
seconds and the window ROC AUC of the held-out supertrial; then per setting
the mean CPU seconds, their ratio to the first setting's, and the mean and
per-fold AUC.

Examples::

    OMP_NUM_THREADS=1 python benchmarks/bench_training.py --threads 1 \\
        --data-home DIR --held-out 1 --repeats 3
    OMP_NUM_THREADS=1 python benchmarks/bench_training.py --threads 1 \\
        --data-home DIR --held-out 1 2 3 4 5 --batches 32:1e-3 64:1e-3 64:2e-3
"""

import argparse
import time
import warnings

import numpy as np
import torch
from sklearn.base import clone

from sksiam.datasets import load_jigsaws, make_surgical_kinematics
from sksiam.experiments import make_detector_pipeline
from sksiam.metrics import window_roc_auc_score
from sksiam.utils import window_rows

NETWORKS = ("cnn", "lstm", "siamese-cnn", "siamese-lstm")


def fold(data_home, held_out):
    """Training and held-out rows (and error labels) of one LOSO fold."""
    if data_home is None:
        frame = make_surgical_kinematics(n_surgeons=8, n_trials=5, random_state=0).frame
        held_out = frame["supertrial"].iloc[0] if held_out is None else held_out
    else:
        frame = load_jigsaws(data_home).frame
    test = (frame["supertrial"] == held_out).to_numpy()
    return frame[~test], frame[test]


def parameters(est):
    module = est.net_.module_ if hasattr(est, "net_") else est.module_
    return [p.detach().clone() for p in module.state_dict().values()]


def held_out_auc(fitted, X_test):
    """Window ROC AUC of a fitted network on prepared held-out rows."""
    proba = fitted.predict_proba_windows(X_test)
    col = list(fitted.classes_).index(1)
    y_test = X_test["error"].to_numpy()
    return window_roc_auc_score(y_test, proba[:, col], window_rows(X_test))


def prepared(name, profile, train, test):
    """The G*T* network of `name` and the training and held-out rows it reads."""
    pipe = make_detector_pipeline(name, "G*T*", profile)
    pre = pipe[:-1]
    X_train = pre.fit_transform(train)
    return pipe[-1].estimator, X_train, pre.transform(test)


def compare_batches(args):
    """CPU seconds and held-out window AUC of each batch size and learning rate."""
    settings = []
    for text in args.batches:
        batch, _, lr = text.partition(":")
        settings.append((int(batch), float(lr)))
    folds = {held: fold(args.data_home, held) for held in args.held_out}
    print(
        f"{'network':14}{'batch':>6}{'lr':>8}{'CPU-s':>8}{'ratio':>7}{'AUC':>7}"
        "  AUC per fold"
    )
    for name in args.networks:
        cpu = {s: [] for s in settings}
        auc = {s: [] for s in settings}
        for train, test in folds.values():
            est, X_train, X_test = prepared(name, args.profile, train, test)
            y_train = X_train["error"].to_numpy()
            clone(est).set_params(max_epochs=1).fit(X_train, y_train)  # imports
            for batch, lr in settings:
                fitted = clone(est).set_params(batch_size=batch, lr=lr)
                start = time.process_time()
                fitted.fit(X_train, y_train)
                cpu[(batch, lr)].append(time.process_time() - start)
                auc[(batch, lr)].append(held_out_auc(fitted, X_test))
        base = np.mean(cpu[settings[0]])
        for setting in settings:
            mean = np.mean(cpu[setting])
            per_fold = " ".join(f"{a:.3f}" for a in auc[setting])
            print(
                f"{name:14}{setting[0]:>6}{setting[1]:>8.0e}{mean:>8.2f}"
                f"{base / mean:>6.2f}x{np.mean(auc[setting]):>7.3f}  {per_fold}",
                flush=True,
            )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-home", default=None)
    parser.add_argument("--held-out", type=int, nargs="+", default=[1])
    parser.add_argument("--networks", nargs="+", default=list(NETWORKS))
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--batches", nargs="+", metavar="B:LR", help="compare batch sizes instead"
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore")
    if args.batches:
        return compare_batches(args)
    if len(args.held_out) > 1:
        parser.error("--held-out takes one fold without --batches")
    train, test = fold(args.data_home, args.held_out[0])
    print(
        f"{'network':14}{'windows':>8}{'float32 CPU-s':>16}{'bfloat16 CPU-s':>16}"
        f"{'ratio':>14}{'AUC f32':>9}{'AUC bf16':>9}"
    )
    for name in args.networks:
        est, X_train, X_test = prepared(name, args.profile, train, test)
        y_train = X_train["error"].to_numpy()
        n_windows = sum(len(w) for w in X_train["kinematics"])
        clone(est).set_params(max_epochs=1).fit(X_train, y_train)  # imports
        times = {"float32": [], "bfloat16": []}
        fits = {key: [] for key in times}
        for _ in range(args.repeats):
            for key in times:
                fitted = clone(est).set_params(train_precision=key)
                start = time.process_time()
                fitted.fit(X_train, y_train)
                times[key].append(time.process_time() - start)
                fits[key].append(fitted)
        first, last = fits["float32"][0], fits["float32"][-1]
        if args.repeats > 1 and not all(
            torch.equal(a, b)
            for a, b in zip(parameters(first), parameters(last), strict=True)
        ):
            raise AssertionError(f"{name}: two default fits differ")
        aucs = {key: held_out_auc(fitted[-1], X_test) for key, fitted in fits.items()}
        ratios = np.divide(times["float32"], times["bfloat16"])
        line = f"{name:14}{n_windows:>8}"
        for key in times:
            line += f"{min(times[key]):>8.2f}-{max(times[key]):<7.2f}"
        line += f"{ratios.min():>7.2f}-{ratios.max():<5.2f}x"
        line += f"{aucs['float32']:>9.3f}{aucs['bfloat16']:>9.3f}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
