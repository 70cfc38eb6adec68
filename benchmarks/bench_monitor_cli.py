"""Throughput and latency of ``sksiam monitor`` through a pipe, beside replay.

The script fits a small detector pipeline on synthetic data (EulerFeatures,
Downsample(2), SlidingWindows(30, 20), ChannelStandardScaler and a
WindowClassifier, or the paper's CNN with ``--detector cnn``) and saves it
with :mod:`sksiam.io`, or takes ``--model``. Then, on one trial (``--trial``,
a JIGSAWS kinematics file; else Suturing_B001 of ``--data-home``; else a
synthetic trial), it measures:

* in-process: :meth:`RuntimeMonitor.replay` frame by frame (the fastest of
  ``--repeats`` replays), its frames per second and the per-window latency
  (``MonitorEvent.latency``) p50 / p99;
* through a pipe, throughput: ``python -m sksiam monitor --model M -`` in a
  subprocess, the trial's text lines written to its stdin as fast as it reads
  them; frames per second between the first and the last JSON line (so the
  start-up, reported apart, is left out), and the command's own
  ``latency_ms`` p50 / p99;
* through a pipe, latency: the same command, the lines written at ``--pace``
  frames per second (30: real time); per window, from writing the line that
  completes it to reading its JSON line back, p50 / p99.

and prints each pipe figure beside the in-process one, with their ratio.
The figures depend on the machine and its load. Example::

    OMP_NUM_THREADS=1 python benchmarks/bench_monitor_cli.py \\
        --data-home ~/sksiam_data/JIGSAWS
"""

import argparse
import gzip
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from sklearn.pipeline import make_pipeline

from sksiam.classification import CNNClassifier, WindowClassifier
from sksiam.datasets import make_surgical_kinematics
from sksiam.datasets._jigsaws import _parse_kinematics
from sksiam.io import load, save
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)


def fit_model(detector, folder):
    data = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0)
    final = (
        CNNClassifier(max_epochs=1, random_state=0)
        if detector == "cnn"
        else WindowClassifier()
    )
    pipe = make_pipeline(
        EulerFeatures(), Downsample(2), SlidingWindows(30, 20), ChannelStandardScaler()
    )
    pipe.steps.append(("detector", final))
    pipe.fit(data.frame, data.frame["error"])
    return save(pipe, Path(folder) / f"{detector}.skm")


def trial_lines(args, folder):
    """(frames, text lines, name) of the trial to stream."""
    path = args.trial
    if path is None and args.data_home:
        folder_ = Path(args.data_home) / "Suturing" / "kinematics" / "AllGestures"
        path = next(iter(sorted(folder_.glob("Suturing_B001.txt*"))), None)
    if path is not None:
        path = Path(path)
        raw = path.read_bytes()
        if path.name.endswith(".gz"):
            raw = gzip.decompress(raw)
        lines = [line + "\n" for line in raw.decode().splitlines() if line.strip()]
        return _parse_kinematics(path), lines, path.name
    data = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=1)
    frames = np.asarray(data.trials["Suturing_B001"], dtype=float)
    lines = [" ".join(f"{v:.17g}" for v in row) + "\n" for row in frames]
    return frames, lines, "synthetic Suturing_B001"


def in_process(model, frames, repeats):
    """Frames/s and latencies (ms) of the fastest of `repeats` replays."""
    monitor = RuntimeMonitor(load(model))
    list(monitor.replay(frames[:200]))  # warm-up
    best = None
    for _ in range(repeats):
        start = time.perf_counter()
        events = list(monitor.replay(frames))
        fps = len(frames) / (time.perf_counter() - start)
        if best is None or fps > best[0]:
            best = fps, np.array([e.latency for e in events]) * 1e3
    return best


def through_pipe(model, lines, pace, batch):
    """Write `lines` to ``sksiam monitor``; return write times, records, times."""
    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    command = [sys.executable, "-m", "sksiam", "monitor", "--model", str(model)]
    command += ["--batch", str(batch), "-"]
    spawned = time.perf_counter()
    proc = subprocess.Popen(
        command,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        bufsize=1,
        env=env,
    )
    written = np.full(len(lines), np.nan)

    def write():
        start = time.perf_counter()
        for i, line in enumerate(lines):
            if pace:
                delay = start + i / pace - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            proc.stdin.write(line)
            proc.stdin.flush()
            written[i] = time.perf_counter()
        proc.stdin.close()

    writer = threading.Thread(target=write)
    writer.start()
    records, received = [], []
    for out in proc.stdout:
        received.append(time.perf_counter())
        records.append(json.loads(out))
    writer.join()
    if proc.wait() != 0:
        raise RuntimeError(f"sksiam monitor exited with code {proc.returncode}")
    return spawned, written, records, np.array(received)


def percentiles(ms):
    p50, p99 = np.percentile(ms, [50, 99])
    return f"p50 {p50:6.2f} ms, p99 {p99:6.2f} ms"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", default=None, help="a sksiam.io or joblib model")
    parser.add_argument("--detector", choices=("logreg", "cnn"), default="logreg")
    parser.add_argument("--trial", default=None, help="a JIGSAWS kinematics file")
    parser.add_argument("--data-home", default=None, help="JIGSAWS folder")
    parser.add_argument("--pace", type=float, default=30.0, help="latency run, Hz")
    parser.add_argument(
        "--latency-frames",
        type=int,
        default=900,
        help="frames of the paced run (default: 900, 30 s at 30 Hz)",
    )
    parser.add_argument("--batch", type=int, default=1, help="--batch of the command")
    parser.add_argument(
        "--repeats", type=int, default=3, help="in-process replays, the fastest kept"
    )
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as folder:
        model = args.model or fit_model(args.detector, folder)
        frames, lines, name = trial_lines(args, folder)
        print(f"model: {Path(model).name}; trial: {name}, {len(frames)} frames")

        fps, latency = in_process(model, frames, args.repeats)
        print(f"in-process replay: {fps:8.0f} frames/s; latency {percentiles(latency)}")

        spawned, _, records, received = through_pipe(model, lines, 0, args.batch)
        steady = (records[-1]["frame"] - records[0]["frame"]) / (
            received[-1] - received[0]
        )
        own = np.array([r["latency_ms"] for r in records])
        print(
            f"pipe, as fast as possible: {steady:8.0f} frames/s "
            f"({steady / fps:.2f} x in-process); command's latency_ms "
            f"{percentiles(own)}; start-up {received[0] - spawned:.1f} s to the "
            "first window"
        )

        n = min(args.latency_frames, len(lines))
        _, written, records, received = through_pipe(
            model, lines[:n], args.pace, args.batch
        )
        completing = np.array([written[r["line"] - 1] for r in records])
        pipe_ms = (received - completing) * 1e3
        p50 = np.median(pipe_ms) / np.median(latency)
        p99 = np.percentile(pipe_ms, 99) / np.percentile(latency, 99)
        print(
            f"pipe, paced at {args.pace:g} Hz ({len(records)} windows): write to "
            f"read {percentiles(pipe_ms)} ({p50:.2f} x / {p99:.2f} x in-process)"
        )


if __name__ == "__main__":
    main()
