"""The paper profile's LSTM-family units trained in bfloat16, beside a float32 run.

Runs the units of ``lstm`` and ``siamese-lstm`` of the paper profile (every
setup, every LOSO fold, the same seeds as ``sksiam reproduce``) with the
opt-in ``train_precision="bfloat16"`` into ``--out``, then reads a finished
float32 run of the paper profile (``--float32``, the ``--out`` folder of
``sksiam reproduce --profile paper``) and prints, per detector, the unit time
of each and their ratio, the whole profile's unit time with the bfloat16
units in place of the float32 ones, and how far each Table I cell moves:
pooled micro window F1 and mean window ROC AUC per setup, task and detector.
Resumes: units already in ``--out`` are kept.

``--setups``, ``--networks`` and ``--folds`` (held-out supertrials) run a part
of it, as in ``sksiam reproduce``; the figures then cover only those units,
on both sides (the whole profile's line: every detector of ``--float32`` in
those setups and folds), so ``--float32`` needs at least those units.

Example (the figures of the performance page)::

    OMP_NUM_THREADS=1 sksiam reproduce --data-home DIR --out PAPER \\
        --profile paper --n-jobs 2 --no-figures --quiet
    OMP_NUM_THREADS=1 python benchmarks/bench_paper_precision.py \\
        --data-home DIR --float32 PAPER --out PAPER_BF16 --n-jobs 2

A check in minutes (one setup, one network, one fold)::

    OMP_NUM_THREADS=1 sksiam reproduce --data-home DIR --out PAPER1 \\
        --profile paper --setups 'G*T*' --networks lstm --baselines \\
        --folds 1 --no-figures --quiet
    OMP_NUM_THREADS=1 python benchmarks/bench_paper_precision.py \\
        --data-home DIR --float32 PAPER1 --out PAPER1_BF16 \\
        --setups 'G*T*' --networks lstm --folds 1
"""

import argparse
import dataclasses
import json
import pathlib
import warnings

import numpy as np
import pandas as pd

from sksiam.datasets import load_jigsaws
from sksiam.experiments import (
    PROFILES,
    SETUP_NAMES,
    run_experiments,
    summarize_results,
)
from sksiam.experiments._constants import ALL_GESTURES, TABLE1_GESTURES, setup_slug

NETWORKS = ("lstm", "siamese-lstm")


def unit_seconds(out, places):
    """Unit time by detector of a run folder's units in `places`.

    `places` holds the (setup slug, ``foldK``) pairs of the unit names
    (``<setup>__<detector>__foldK``) to count.
    """
    seconds = {}
    for path in pathlib.Path(out, "units").glob("*.json"):
        setup, detector, where = path.stem.split("__")
        if (setup, where) in places:
            seconds[detector] = (
                seconds.get(detector, 0.0) + json.loads(path.read_text())["seconds"]
            )
    return seconds


def cells(results):
    """Pooled micro window F1 and mean window ROC AUC per setup, task, detector.

    The F1 is :func:`~sksiam.experiments.summarize_results`' pooled micro F1
    (every test window of every fold); the ROC AUC the mean over the folds of
    the all-gesture rows' window ROC AUC.
    """
    blocks = [
        (setup, task, False)
        for setup, task in results[["setup", "task"]].drop_duplicates().to_numpy()
    ]
    summary = summarize_results(results, blocks=blocks, paper=False)
    micro = summary[summary["gesture"] == "micro"]
    f1 = micro.set_index(["setup", "task", "network"])["f1_pooled"]
    whole = results[results["gesture"] == ALL_GESTURES]
    auc = whole.groupby(["setup", "task", "network"])["window_roc_auc"].mean()
    return pd.DataFrame({"f1": f1, "auc": auc})


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data-home", required=True)
    parser.add_argument("--float32", required=True, help="a paper-profile run folder")
    parser.add_argument("--out", required=True)
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument(
        "--setups",
        nargs="+",
        choices=SETUP_NAMES,
        default=list(SETUP_NAMES),
        help="setups to run (default: all)",
    )
    parser.add_argument(
        "--networks",
        nargs="+",
        choices=NETWORKS,
        default=list(NETWORKS),
        help="networks to run (default: both)",
    )
    parser.add_argument(
        "--folds",
        nargs="+",
        type=int,
        default=None,
        metavar="K",
        help="held-out supertrials to run, e.g. --folds 1 3 (default: all)",
    )
    args = parser.parse_args()
    networks = [n for n in NETWORKS if n in args.networks]

    paper = PROFILES["paper"]
    detectors = {k: dict(v) for k, v in paper.detectors.items()}
    for name in NETWORKS:
        detectors[name]["train_precision"] = "bfloat16"
    profile = dataclasses.replace(paper, name="paper-bf16", detectors=detectors)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bunch = load_jigsaws(args.data_home, gestures=TABLE1_GESTURES)
    # The float32 side is checked first, not after the bfloat16 units train.
    held = sorted(pd.unique(bunch.data["supertrial"]).tolist())
    where = [f"fold{k}" for k in held if args.folds is None or k in args.folds]
    places = {(setup_slug(setup), w) for setup in args.setups for w in where}
    names = [f"{slug}__{n}__{w}" for slug, w in sorted(places) for n in networks]
    stored = pathlib.Path(args.float32, "units")
    missing = [name for name in names if not (stored / f"{name}.json").exists()]
    if missing:
        raise SystemExit(
            f"--float32 {args.float32} lacks the float32 unit(s) {missing[:4]}"
            f"{' ...' if len(missing) > 4 else ''} ({len(missing)} in all): run "
            "sksiam reproduce --profile paper into it with the same --setups, "
            "--networks and --folds."
        )
    results = run_experiments(
        bunch.data,
        np.asarray(bunch.target),
        args.out,
        setups=args.setups,
        networks=networks,
        folds=args.folds,
        profile=profile,
        n_jobs=args.n_jobs,
        resume=True,
        progress=False,
    )

    f32, bf16 = unit_seconds(args.float32, places), unit_seconds(args.out, places)
    for name in networks:
        print(
            f"{name:13s} unit time float32 {f32[name]:7.0f} s  bfloat16 "
            f"{bf16[name]:7.0f} s  ratio {f32[name] / bf16[name]:.2f}x"
        )
    total = sum(f32.values())
    mixed = total - sum(f32[n] for n in networks) + sum(bf16[n] for n in networks)
    print(
        f"paper profile unit time: float32 {total:.0f} s, with bfloat16 "
        f"LSTM-family units {mixed:.0f} s (ratio {total / mixed:.2f}x)"
    )
    base = pd.read_csv(pathlib.Path(args.float32, "results.csv"))
    same = (
        base["setup"].isin(args.setups)
        & base["network"].isin(networks)
        & base["fold"].isin(results["fold"].unique())
        & (base["protocol"] == "leak-free")
    )
    a = cells(base[same])
    b = cells(results)
    moved = (b - a).dropna()
    print(moved.round(3).rename(columns=lambda c: f"{c} change").to_string())
    print(
        f"{len(moved)} cells: F1 change mean {moved.f1.mean():+.3f}, largest "
        f"{moved.f1.abs().max():.3f}; ROC AUC change mean {moved.auc.mean():+.3f}, "
        f"largest {moved.auc.abs().max():.3f}"
    )


if __name__ == "__main__":
    main()
