"""Latency of the runtime monitor, end to end, for every network and setup.

For each setup (GSTS, GST*, G*TS, G*T*) and network (CNN, LSTM, Siamese-CNN,
Siamese-LSTM, at the paper's sizes), the script fits the paper's pipeline
(EulerFeatures, Downsample, SlidingWindows, ChannelStandardScaler, then a
GestureRouter of the network; the gesture-routed setups with a
GestureClassifier) on the gesture instances of every supertrial but one, then
replays one trial of the held-out supertrial through a
:class:`sksiam.runtime.RuntimeMonitor`, frame by frame as from the robot, and
reports for each:

* the per-window latency (``MonitorEvent.latency``: from the arrival of the
  frame that completes a window to its event, i.e. feature extraction of the
  frames since the previous window, gesture classification when the setup
  routes by gesture, and error detection): median, 99th percentile and max;
* the window period (``stride * factor / 30 Hz``, 1.33 s for the paper) and
  the p99 latency as a share of it (the target: below 10 %);
* the real-time factor: all the time spent in ``update()`` over the replay
  (every frame, not only the completing ones) divided by the duration of the
  replayed frames at 30 Hz.

Training only sets the models' sizes, so it is short (``--epochs``, and
``--pairs`` sampled pairs per epoch for the Siamese networks); the number of
reference windows a Siamese network votes against, which sets its cost, is
that of the real training set. The gesture classifier is trained once and
shared by the setups that route by gesture. Without ``--data-home`` the data
are synthetic (``make_surgical_kinematics``).

The figures depend on the machine and its load; on a shared machine they are
approximate. Example::

    OMP_NUM_THREADS=1 python benchmarks/bench_runtime.py \\
        --data-home ~/sksiam_data/JIGSAWS --threads 1
"""

import argparse
import time
import warnings

import numpy as np
import pandas as pd
import torch
from sklearn.frozen import FrozenEstimator
from sklearn.pipeline import Pipeline

from sksiam.classification import (
    CNNClassifier,
    GestureClassifier,
    LSTMClassifier,
    SiameseVotingClassifier,
)
from sksiam.compose import SETUPS, GestureRouter
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)

NETWORKS = ("cnn", "lstm", "siamese-cnn", "siamese-lstm")


def make_network(name, args):
    common = {"max_epochs": args.epochs, "device": args.device, "random_state": 0}
    if name == "cnn":
        return CNNClassifier(**common)
    if name == "lstm":
        return LSTMClassifier(**common)
    return SiameseVotingClassifier(name.split("-")[1], n_pairs=args.pairs, **common)


def load(args):
    if args.data_home:
        from sksiam.datasets import load_jigsaws

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the missing Suturing_G001 kinematics
            return load_jigsaws(args.data_home)
    from sksiam.datasets import make_surgical_kinematics

    return make_surgical_kinematics(random_state=0)


def preprocessing(args):
    return [
        ("euler", EulerFeatures()),
        ("downsample", Downsample(args.factor)),
        ("windows", SlidingWindows(args.window, args.stride)),
        ("scale", ChannelStandardScaler()),
    ]


def replay(monitor, frames):
    """Events and the total time spent in update() over `frames`."""
    events, total = [], 0.0
    monitor.reset()
    for frame in frames:
        t = time.perf_counter()
        events += monitor.update(frame)
        total += time.perf_counter() - t
    return events, total


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-home", default=None)
    parser.add_argument("--networks", default=",".join(NETWORKS))
    parser.add_argument("--setups", default=",".join(SETUPS))
    parser.add_argument("--held-out", type=int, default=1, help="supertrial")
    parser.add_argument("--trial", default=None, help="default: first held out")
    parser.add_argument("--frames", type=int, default=None, help="replay a prefix")
    parser.add_argument("--epochs", type=int, default=1)
    parser.add_argument("--gesture-epochs", type=int, default=1)
    parser.add_argument("--pairs", type=int, default=256)
    parser.add_argument("--window", type=int, default=30)
    parser.add_argument("--stride", type=int, default=20)
    parser.add_argument("--factor", type=int, default=2)
    parser.add_argument("--threshold", type=float, default=0.5)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--output", default=None, help="CSV of the table")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)

    bunch = load(args)
    frame = bunch.frame
    train = frame[frame.supertrial != args.held_out]
    trial = (
        args.trial or sorted(frame.loc[frame.supertrial == args.held_out, "trial"])[0]
    )
    frames = bunch.trials[trial][: args.frames]
    task = frame.loc[frame.trial == trial, "task"].iloc[0]
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} thread(s), device "
        f"{args.device}; training rows: {len(train)} instances of supertrials "
        f"other than {args.held_out}; replay: {trial} ({len(frames)} frames)."
    )

    t = time.perf_counter()
    gc_pipe = Pipeline(
        [
            *preprocessing(args),
            (
                "gesture",
                GestureClassifier(
                    max_epochs=args.gesture_epochs, device=args.device, random_state=0
                ),
            ),
        ]
    ).fit(train, train["gesture"])
    print(f"gesture classifier fitted in {time.perf_counter() - t:.1f} s")
    gc = FrozenEstimator(gc_pipe[-1])

    rows = []
    for setup in args.setups.split(","):
        by = SETUPS[setup]
        uses_gesture = by is not None and "gesture" in (
            (by,) if isinstance(by, str) else by
        )
        for name in args.networks.split(","):
            router = GestureRouter(
                make_network(name, args),
                by=by,
                gesture_classifier=gc if uses_gesture else None,
            )
            pipe = Pipeline([*preprocessing(args), ("detect", router)])
            # The gesture classifier's scaler and the detectors' must be the
            # same step: both are fitted on the same training rows.
            t = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                pipe.fit(train, train["error"])
            fit_s = time.perf_counter() - t
            np.testing.assert_allclose(
                pipe.named_steps["scale"].mean_, gc_pipe.named_steps["scale"].mean_
            )
            monitor = RuntimeMonitor(
                pipe, threshold=args.threshold, context={"task": task}
            )
            events, total = replay(monitor, frames)
            lat = np.array([e.latency for e in events]) * 1e3
            period_ms = monitor.window_period * 1e3
            refs = [
                len(est.references_)
                for est in router.estimators_.values()
                if hasattr(est, "references_")
            ]
            rows.append(
                {
                    "setup": setup,
                    "network": name,
                    "gesture_classified": uses_gesture,
                    "models": len(router.estimators_),
                    "references": f"{min(refs)}-{max(refs)}" if refs else "",
                    "fit_s": fit_s,
                    "windows": len(events),
                    "median_ms": float(np.median(lat)),
                    "p99_ms": float(np.percentile(lat, 99)),
                    "max_ms": float(lat.max()),
                    "period_ms": period_ms,
                    "p99_share": float(np.percentile(lat, 99) / period_ms),
                    "rtf": total / (len(frames) / monitor.frame_rate),
                }
            )
            r = rows[-1]
            print(
                f"{setup:5s} {name:13s} windows {r['windows']:4d}  latency median "
                f"{r['median_ms']:7.2f} ms  p99 {r['p99_ms']:7.2f} ms  max "
                f"{r['max_ms']:7.2f} ms  p99/period {r['p99_share']:6.2%}  "
                f"RTF {r['rtf']:.4f}  (fit {fit_s:.0f} s)",
                flush=True,
            )
    table = pd.DataFrame(rows)
    print()
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    target = table[table.setup == "GST*"]
    if len(target):
        ok = bool((target["p99_share"] < 0.10).all())
        print(
            f"\nGST* target (p99 below 10 % of the {target['period_ms'].iloc[0]:.0f} "
            f"ms window period) met by every network: {ok}"
        )
    if args.output:
        table.to_csv(args.output, index=False)


if __name__ == "__main__":
    main()
