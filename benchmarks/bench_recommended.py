"""Runtime latency of the recommended detector beside the paper's CNN, in one run.

Fits ``sksiam.make_detector("recommended")`` (one model for every gesture and
both tasks) and the paper's CNN in the GST* setup (one per gesture) on every
supertrial but one, replays one held-out trial frame by frame through a
:class:`sksiam.runtime.RuntimeMonitor` with the caller's (oracle) gestures,
and prints per-window latency (median, p99, max), p99 as a share of the
window period (target: below 10 %) and the ratio of the two detectors.

Example (one CPU core)::

    OMP_NUM_THREADS=1 python benchmarks/bench_recommended.py \\
        --data-home ../shared/jigsaws --threads 1
"""

import argparse
import time
import warnings

import numpy as np
import torch

import sksiam
from sksiam.datasets import load_jigsaws, make_surgical_kinematics
from sksiam.experiments import TABLE1_GESTURES
from sksiam.runtime import RuntimeMonitor


def frame_gestures(frame, trial, n_frames, other="other"):
    """The labelled gesture of every frame of `trial` (1-based start/end)."""
    g = np.full(n_frames, other, dtype=object)
    for _, row in frame[frame["trial"] == trial].iterrows():
        g[int(row["start"]) - 1 : int(row["end"])] = row["gesture"]
    return g


def replay(pipe, frames, gestures, context):
    monitor = RuntimeMonitor(pipe, context=context)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 'other' frames have no detector
        t0 = time.perf_counter()
        events = list(monitor.replay(frames, gestures=list(gestures)))
        total = time.perf_counter() - t0
    latency = np.array([e.latency for e in events])
    return latency, total, monitor.window_period


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data-home", default=None, help="JIGSAWS folder")
    parser.add_argument("--held-out", type=int, default=1, help="supertrial")
    parser.add_argument("--trial", default=None, help="default: first held out")
    parser.add_argument("--threads", type=int, default=None, help="torch threads")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.data_home:
        data = load_jigsaws(args.data_home, gestures=TABLE1_GESTURES)
    else:
        data = make_surgical_kinematics(random_state=0)
    frame = data.frame
    train = frame[frame["supertrial"] != args.held_out]
    trial = args.trial or sorted(set(frame["trial"]) - set(train["trial"]))[0]
    frames = np.asarray(data.trials[trial])
    gestures = frame_gestures(frame, trial, len(frames))
    # What the caller knows of the recording: the task and the operator's skill.
    first = frame[frame["trial"] == trial].iloc[0]
    context = {"task": first["task"], "skill": first["skill"]}
    results = {}
    for name, setup in (("recommended", None), ("cnn", "GST*")):
        pipe = sksiam.make_detector(name, setup, profile="quick")
        t0 = time.perf_counter()
        pipe.fit(train, train["error"])
        fit_s = time.perf_counter() - t0
        latency, total, period = replay(pipe, frames, gestures, context)
        results[name] = latency
        print(
            f"{name:12s} fit {fit_s:6.1f} s | {len(latency)} windows of {trial}: "
            f"median {np.median(latency) * 1e3:.2f} ms, p99 "
            f"{np.percentile(latency, 99) * 1e3:.2f} ms, max "
            f"{latency.max() * 1e3:.2f} ms; p99 = "
            f"{100 * np.percentile(latency, 99) / period:.2f} % of the "
            f"{period:.2f} s window period; real-time factor "
            f"{total / (len(frames) / 30.0):.4f}"
        )
    ratio = np.percentile(results["recommended"], 99) / np.percentile(
        results["cnn"], 99
    )
    print(f"p99 ratio recommended / cnn (GST*): {ratio:.2f}")


if __name__ == "__main__":
    main()
