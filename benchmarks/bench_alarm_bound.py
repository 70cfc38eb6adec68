"""How far a per-gesture alarm threshold could lower the false alarms: a bound.

Reads the ``end_to_end_windows.csv`` of an ``sksiam end-to-end`` run and, for
its oracle-gesture probabilities, compares:

* the run's own alarms (thresholds set on each fold's training trials);
* one threshold over every window, chosen on these test windows so that
  ``--recall`` of the erroneous instances have a window at or above it;
* one threshold per gesture, chosen on these test windows (a Lagrangian sweep:
  each gesture's threshold maximises ``detected - lambda * alarmed normal
  windows``) so that ``--recall`` of the erroneous instances are reached in
  all with the fewest alarmed normal windows.

The last two see the test folds' labels: they are bounds on what a threshold
rule could do with these scores, not methods. Each line gives the share of
erroneous instances reached (one of the windows labelled with the instance
alarms), the share of normal windows alarmed and the
alarmed normal windows per minute of normal motion (``--period``: seconds
per window). Example (the bound of docs/user_guide/detection.rst)::

    sksiam end-to-end --data-home DIR --setup 'G*T*' --detector recommended \\
        --profile quick --threshold recall --out OUT
    python benchmarks/bench_alarm_bound.py OUT/end_to_end_windows.csv
"""

import argparse

import numpy as np
import pandas as pd


def per_gesture_bound(maxima, normal, recall, lambdas):
    """Fewest alarmed normal windows of per-gesture thresholds reaching `recall`."""
    best = None
    for lam in lambdas:
        detected = alarmed = 0
        for gesture, m in maxima.groupby("gesture")["proba"]:
            p = normal.loc[normal["gesture"] == gesture, "proba_oracle"].to_numpy()
            m = m.to_numpy()
            candidates = np.unique(np.r_[m, np.inf])
            gain = [(m >= t).sum() - lam * (p >= t).sum() for t in candidates]
            t = candidates[int(np.argmax(gain))]
            detected += (m >= t).sum()
            alarmed += (p >= t).sum()
        if detected >= recall * len(maxima) and (best is None or alarmed < best[1]):
            best = (detected, alarmed)
    return best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("windows", help="end_to_end_windows.csv of a run")
    parser.add_argument("--recall", type=float, default=0.8)
    parser.add_argument("--period", type=float, default=4 / 3)
    args = parser.parse_args(argv)

    table = pd.read_csv(args.windows)
    labelled = table[table["error"].notna()]
    normal = labelled[labelled["error"] == 0]
    erroneous = labelled[labelled["error"] == 1]
    maxima = erroneous.groupby(["trial", "instance"]).agg(
        proba=("proba_oracle", "max"),
        gesture=("gesture", "first"),
        alarmed=("alarm_oracle", "any"),
    )
    per_minute = 60.0 / args.period

    def line(name, detected, alarmed):
        share = alarmed / len(normal)
        print(
            f"{name:32s} instances {detected / len(maxima):6.1%}  normal windows "
            f"alarmed {share:6.1%}  {share * per_minute:5.2f} a minute"
        )

    line("the run's alarms", maxima["alarmed"].sum(), normal["alarm_oracle"].sum())
    t = np.quantile(maxima["proba"], 1 - args.recall)
    line(
        "one threshold (oracle)",
        (maxima["proba"] >= t).sum(),
        (normal["proba_oracle"] >= t).sum(),
    )
    best = per_gesture_bound(maxima, normal, args.recall, np.linspace(1e-3, 0.2, 200))
    line("a threshold per gesture (oracle)", *best)


if __name__ == "__main__":
    main()
