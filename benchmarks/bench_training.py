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

Example::

    OMP_NUM_THREADS=1 python benchmarks/bench_training.py --threads 1 \\
        --data-home DIR --held-out 1 --repeats 3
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-home", default=None)
    parser.add_argument("--held-out", type=int, default=1)
    parser.add_argument("--networks", nargs="+", default=list(NETWORKS))
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore")
    train, test = fold(args.data_home, args.held_out)
    print(
        f"{'network':14}{'windows':>8}{'float32 CPU-s':>16}{'bfloat16 CPU-s':>16}"
        f"{'ratio':>14}{'AUC f32':>9}{'AUC bf16':>9}"
    )
    for name in args.networks:
        pipe = make_detector_pipeline(name, "G*T*", args.profile)
        pre = pipe[:-1]
        X_train = pre.fit_transform(train)
        X_test = pre.transform(test)
        y_train = X_train["error"].to_numpy()
        y_test = X_test["error"].to_numpy()
        est = pipe[-1].estimator  # G*T*: one network on every window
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
        rows = window_rows(X_test)
        aucs = {}
        for key, fitted in fits.items():
            proba = fitted[-1].predict_proba_windows(X_test)
            col = list(fitted[-1].classes_).index(1)
            aucs[key] = window_roc_auc_score(y_test, proba[:, col], rows)
        ratios = np.divide(times["float32"], times["bfloat16"])
        line = f"{name:14}{n_windows:>8}"
        for key in times:
            line += f"{min(times[key]):>8.2f}-{max(times[key]):<7.2f}"
        line += f"{ratios.min():>7.2f}-{ratios.max():<5.2f}x"
        line += f"{aucs['float32']:>9.3f}{aucs['bfloat16']:>9.3f}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
