"""A profile of `sksiam reproduce`: today's code beside an earlier commit's, one run.

Runs the same ``sksiam reproduce`` command (the profile, setups, detectors,
folds and ``--n-jobs`` given) with the code of this checkout and with the code
of an earlier commit (``--baseline-rev``, checked out by ``git worktree`` into
``--out``, or a tree given by ``--baseline-src``), taking turns over
``--repeats`` rounds, each run in its own process with ``OMP_NUM_THREADS=1``.
It prints, per side, the wall seconds, the processor seconds of the run and
its workers, and the unit time (the sum of the units' fit-and-predict
seconds, as ``results.csv`` records them, and the part of it each detector
took), their ratios (today / earlier), and whether the two
``results.csv`` agree but for the ``seconds`` column (the largest difference
of any score where they do not).

Unit time is the figure of issue 12's paper-profile row and wall time that of
its quick-profile row. The default earlier commit, ``bd5dfea``, is the code
before the speed work of issue 12. Runs into ``--out`` are kept: with
``--resume`` a stopped run continues, units already finished are not
rerun (their recorded seconds still count), so a long profile can be measured
in pieces; the wall and processor seconds then cover only the last piece.

Example (the figures of the performance page)::

    python benchmarks/bench_profiles.py --data-home DIR --out /tmp/bench_quick \\
        --profile quick --n-jobs 2
"""

import argparse
import os
import pathlib
import resource
import subprocess
import sys
import time

import numpy as np
import pandas as pd

REPO = pathlib.Path(__file__).resolve().parent.parent
_RUN = "import sys; from sksiam.cli import main; sys.exit(main())"


def baseline_tree(out, rev, src):
    """The earlier code's source folder: `src`, or a worktree of `rev` in `out`."""
    if src is not None:
        return pathlib.Path(src).resolve()
    tree = out / f"src-{rev}"
    if not (tree / "sksiam" / "__init__.py").exists():
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--force", "--detach"]
            + [str(tree), rev],
            check=True,
            capture_output=True,
        )
    return tree


def run_side(tree, args, out_dir, resume):
    """Run ``sksiam reproduce`` from `tree`; wall and processor seconds."""
    command = [sys.executable, "-c", _RUN, "reproduce"]
    command += ["--data-home", str(pathlib.Path(args.data_home).resolve())]
    command += ["--out", str(out_dir)]
    command += ["--profile", args.profile, "--n-jobs", str(args.n_jobs)]
    command += ["--quiet", "--no-figures", "--random-state", str(args.random_state)]
    for option in ("setups", "networks", "baselines", "folds"):
        values = getattr(args, option)
        if values is not None:
            command += [f"--{option}", *values]
    if resume:
        command.append("--resume")
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    # From the out folder, so that neither side imports the other's code
    # through the working directory.
    done = subprocess.run(command, env=env, cwd=out_dir.parent, capture_output=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(
            f"{' '.join(command)} failed in {tree}:\n{done.stderr.decode()[-3000:]}"
        )
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def unit_seconds(out_dir):
    """This run's units' seconds, by detector, from its ``results.csv``.

    A unit's rows repeat its folds' fit-and-predict seconds; a folder resumed
    with other options may hold other units' sidecars, which do not count.
    """
    results = pd.read_csv(pathlib.Path(out_dir, "results.csv"))
    keys = ["setup", "network", "protocol", "fold"]
    per_fold = results.groupby(keys, dropna=False)["seconds"].first()
    return per_fold.groupby(level="network").sum().to_dict()


def compare_results(a, b):
    """'equal', or the largest difference of a score between two results.csv."""
    left = pd.read_csv(pathlib.Path(a, "results.csv")).drop(columns="seconds")
    right = pd.read_csv(pathlib.Path(b, "results.csv")).drop(columns="seconds")
    if list(left.columns) != list(right.columns) or len(left) != len(right):
        return "different tables (columns or rows)"
    numeric = left.select_dtypes("number").columns
    other = left.columns.difference(numeric)
    if not left[other].equals(right[other]):
        return "different tables (labels)"
    diff = np.abs(left[numeric].to_numpy(float) - right[numeric].to_numpy(float))
    diff = np.where(np.isnan(diff), 0.0, diff)
    nan_mismatch = (left[numeric].isna() != right[numeric].isna()).to_numpy().sum()
    if diff.max() == 0 and nan_mismatch == 0:
        return "equal"
    largest = diff.max(axis=0)
    cols = [numeric[i] for i in np.argsort(-largest, kind="stable") if largest[i] > 0]
    return (
        f"{int((diff > 0).any(axis=1).sum())} of {len(left)} rows differ, "
        f"largest {diff.max():.2g} (columns by largest difference: "
        f"{', '.join(cols[:4])}); "
        f"{int(nan_mismatch)} NaN mismatches"
    )


def positive(text):
    """An argparse type: a whole number of at least 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected 1 or more, got {value}")
    return value


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data-home", required=True)
    parser.add_argument("--out", required=True, help="folder for both runs")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--baseline-rev", default="bd5dfea")
    parser.add_argument("--baseline-src", default=None)
    parser.add_argument("--n-jobs", type=positive, default=2)
    parser.add_argument("--repeats", type=positive, default=1)
    parser.add_argument("--random-state", type=int, default=0)
    parser.add_argument("--setups", nargs="+", default=None)
    parser.add_argument("--networks", nargs="+", default=None)
    parser.add_argument("--baselines", nargs="*", default=None)
    parser.add_argument("--folds", nargs="+", default=None)
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args(argv)

    out = pathlib.Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    sides = {
        "earlier": baseline_tree(out, args.baseline_rev, args.baseline_src),
        "today": REPO,
    }
    label = args.baseline_src or args.baseline_rev
    print(f"profile {args.profile}, --n-jobs {args.n_jobs}; earlier: {label}")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    times = {side: [] for side in sides}
    for repeat in range(args.repeats):
        # Take turns, and start with the other side each round.
        order = list(sides) if repeat % 2 == 0 else list(sides)[::-1]
        for side in order:
            run_dir = out / f"{side}-{repeat}"
            resume = args.resume and run_dir.exists()
            if run_dir.exists() and not resume:
                raise SystemExit(f"{run_dir} exists; give --resume or another --out.")
            wall, cpu = run_side(sides[side], args, run_dir, resume)
            units = unit_seconds(run_dir)
            times[side].append((wall, cpu, units))
            print(
                f"round {repeat + 1}, {side}: wall {wall:.1f} s, processor {cpu:.1f} s,"
                f" unit time {sum(units.values()):.1f} s"
            )

    def best(side, i):
        return min(t[i] for t in times[side])

    print()
    print(f"{'':24}{'earlier':>12}{'today':>12}{'today/earlier':>16}")
    for name, i in (("wall s (best)", 0), ("processor s (best)", 1)):
        e, t = best("earlier", i), best("today", i)
        print(f"{name:24}{e:12.1f}{t:12.1f}{t / e:15.2f}x")
    e_units = min((t[2] for t in times["earlier"]), key=lambda u: sum(u.values()))
    t_units = min((t[2] for t in times["today"]), key=lambda u: sum(u.values()))
    e, t = sum(e_units.values()), sum(t_units.values())
    print(f"{'unit time s (best)':24}{e:12.1f}{t:12.1f}{t / e:15.2f}x")
    detectors = sorted(set(e_units) | set(t_units), key=lambda d: -t_units.get(d, 0))
    for detector in detectors:
        a, b = e_units.get(detector, np.nan), t_units.get(detector, np.nan)
        print(f"  {detector:22}{a:12.1f}{b:12.1f}{b / a:15.2f}x")
    print()
    print("results.csv, today against earlier (but for seconds):")
    for repeat in range(args.repeats):
        verdict = compare_results(out / f"earlier-{repeat}", out / f"today-{repeat}")
        print(f"  round {repeat + 1}: {verdict}")


if __name__ == "__main__":
    main()
