"""How far a per-gesture alarm threshold could lower the false alarms: a bound.

Reads the ``end_to_end_windows.csv`` of an ``sksiam end-to-end`` run and, for
its oracle-gesture probabilities, compares:

* the run's own alarms (thresholds set on each fold's training trials);
* one threshold over every window, chosen on these test windows so that
  ``--recall`` of the erroneous instances have a window at or above it;
* one threshold per gesture, chosen on these test windows so that
  ``--recall`` of the erroneous instances are reached in all with the fewest
  alarmed normal windows (exact: a knapsack over the gestures' candidate
  thresholds, the instances' maxima).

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


def _needed(recall, n):
    """Instances that a share `recall` of `n` asks for (at least that share)."""
    return int(np.ceil(recall * n - 1e-9))


def one_threshold_bound(maxima, normal, recall):
    """(detected, alarmed) of the largest single threshold reaching `recall`.

    An instance whose windows all lack a probability (no detector) is never
    reached; None when too many are.
    """
    reached = np.sort(maxima["proba"].dropna().to_numpy())[::-1]
    k = _needed(recall, len(maxima))
    if k == 0:
        return 0, 0
    if k > len(reached):
        return None
    t = reached[k - 1]
    return int((reached >= t).sum()), int((normal["proba_oracle"] >= t).sum())


def per_gesture_bound(maxima, normal, recall):
    """Fewest alarmed normal windows of per-gesture thresholds reaching `recall`.

    Exact: each gesture's candidates are its instances' maxima (and no alarm
    at all); a knapsack over the gestures keeps, for every number of
    instances reached, the fewest alarmed normal windows. Returns
    (detected, alarmed), or None when `recall` cannot be reached.
    """
    k = _needed(recall, len(maxima))
    # best[d]: fewest alarmed normal windows reaching exactly d instances.
    best = np.full(len(maxima) + 1, np.inf)
    best[0] = 0
    for gesture, m in maxima.groupby("gesture")["proba"]:
        m = m.dropna().to_numpy()
        p = normal.loc[normal["gesture"] == gesture, "proba_oracle"].dropna().to_numpy()
        options = {(0, 0)}
        for t in np.unique(m):
            options.add((int((m >= t).sum()), int((p >= t).sum())))
        new = np.full_like(best, np.inf)
        for detected, alarmed in options:
            shifted = np.full_like(best, np.inf)
            shifted[detected:] = best[: len(best) - detected] + alarmed
            new = np.minimum(new, shifted)
        best = new
    feasible = np.flatnonzero(np.isfinite(best[k:]))
    if not len(feasible):
        return None
    d = k + int(np.argmin(best[k:]))
    return d, int(best[d])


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
    for name, bound in [
        ("one threshold (oracle)", one_threshold_bound(maxima, normal, args.recall)),
        (
            "a threshold per gesture (oracle)",
            per_gesture_bound(maxima, normal, args.recall),
        ),
    ]:
        if bound is None:
            print(f"{name:32s} cannot reach {args.recall:.0%} of the instances")
        else:
            line(name, *bound)


if __name__ == "__main__":
    main()
