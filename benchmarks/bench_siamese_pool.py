"""Accuracy and training time of SiameseVotingClassifier's ``pair_pool`` option.

Runs the leak-free Table I evaluation (LOSO folds of the real JIGSAWS data)
for one setup with two Siamese-LSTM detectors that differ only in
``pair_pool``: ``None`` (each pair's windows drawn from all training windows,
the default) and ``--pair-pool`` (each batch's pairs drawn among that many
windows). The detectors are the ``--profile`` ones with ``--n-pairs`` pairs
per epoch. It prints, per detector, the pooled window F1 and the mean over
folds of the window F1 and ROC AUC, and the wall time of its run.

Example::

    OMP_NUM_THREADS=1 python benchmarks/bench_siamese_pool.py \\
        --data-home DIR --setup 'GST*' --pair-pool 16
"""

import argparse
import tempfile
import time
import warnings

import torch
from sklearn.base import clone

from sksiam.datasets import load_jigsaws
from sksiam.experiments import make_detector, run_experiments


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-home", required=True)
    parser.add_argument("--setup", default="GST*")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--n-pairs", type=float, default=2000)
    parser.add_argument("--pair-pool", type=int, default=16)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the missing Suturing_G001 kinematics
        X, y = load_jigsaws(args.data_home, return_X_y=True)
    n_pairs = int(args.n_pairs) if args.n_pairs.is_integer() else args.n_pairs
    base = make_detector("siamese-lstm", args.profile).set_params(n_pairs=n_pairs)
    detectors = {
        "pool-none": base,
        f"pool-{args.pair_pool}": clone(base).set_params(pair_pool=args.pair_pool),
    }
    print(f"{args.setup}, {args.profile} profile Siamese-LSTM, n_pairs={n_pairs}")
    for name, detector in detectors.items():
        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as out:
            results = run_experiments(
                X,
                y,
                out,
                setups=[args.setup],
                networks=[name],
                detectors={name: detector},
                profile=args.profile,
                progress=False,
            )
        wall = time.perf_counter() - start
        tp, fp, fn = (results[f"window_{k}"].sum() for k in ("tp", "fp", "fn"))
        print(
            f"{name:>10}  pooled window F1 {2 * tp / (2 * tp + fp + fn):.3f}  "
            f"mean window F1 {results['window_f1'].mean():.3f}  mean window ROC "
            f"AUC {results['window_roc_auc'].mean():.3f}  {wall:.0f} s wall",
            flush=True,
        )


if __name__ == "__main__":
    main()
