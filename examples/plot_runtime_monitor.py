"""
=====================================================
Streaming one trial through a runtime monitor
=====================================================

A runtime monitor sees one frame of kinematics at a time. Every ``stride``
samples (after downsampling) a window completes, and the monitor must say,
before the next one, which gesture the surgeon is performing and whether the
window looks erroneous. :class:`~sksiam.runtime.RuntimeMonitor` runs a fitted
sksiam pipeline that way: its windows, and their probabilities, are those of
the batch pipeline on the same frames.

This example trains the paper's pipeline with gesture-specific detectors
(the GST* setup) and a :class:`~sksiam.classification.GestureClassifier` that
routes each window to the detector of its predicted gesture, then streams a
held-out trial frame by frame and plots the error probability over time, with
the trial's erroneous gesture instances shaded.

**Data.** With the environment variable ``SKSIAM_DATA_HOME`` naming a JIGSAWS
copy, the example streams the real trial ``Suturing_B001`` (trained on the
other supertrials of the Suturing task); the documentation build sets it
where the data lies beside the checkout. Without it, the example falls back to
synthetic kinematics from
:func:`~sksiam.datasets.make_surgical_kinematics`, whose erroneous gestures
carry an artificial tremor; the plot then shows how the monitor works, not how
well it does on JIGSAWS. The networks are small and briefly trained, to keep
the example fast.
"""

# %%
# Data: a real trial if there is a JIGSAWS copy, else synthetic
# --------------------------------------------------------------
import os
import warnings

from sksiam.datasets import load_jigsaws, make_surgical_kinematics

if os.environ.get("SKSIAM_DATA_HOME"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Suturing_G001 has no kinematics
        data = load_jigsaws(tasks="Suturing")
    source = "JIGSAWS"
else:
    data = make_surgical_kinematics(
        n_surgeons=4, n_trials=3, tasks="Suturing", random_state=0
    )
    source = "synthetic"

trial = "Suturing_B001"
frame = data.frame
train = frame[frame.supertrial != 1]  # the trial's supertrial is held out
print(f"{source} data: {len(train)} training instances; streaming {trial}")

# %%
# The pipeline: features, windows, gesture classifier and detectors
# -----------------------------------------------------------------
# The router fits the gesture classifier on the labelled gestures and one
# detector per gesture; at predict time it routes by the predicted gesture.
from sklearn.pipeline import make_pipeline

from sksiam.classification import CNNClassifier, GestureClassifier
from sksiam.compose import GestureRouter
from sksiam.experiments import preprocessing_steps
from sksiam.transformations import ChannelStandardScaler

detector = CNNClassifier(
    conv_channels=(16, 32), head_hidden=(32,), lr=3e-3, max_epochs=5, random_state=0
)
gestures = GestureClassifier(
    conv_channels=(16, 32),
    head_hidden=(32,),
    lr=3e-3,
    max_epochs=5,
    random_state=0,
)
# The paper's steps before scaling: EulerFeatures(), Downsample(2),
# SlidingWindows(30, 20).
pipe = make_pipeline(
    *preprocessing_steps(),
    ChannelStandardScaler(),
    GestureRouter(detector, by="gesture", gesture_classifier=gestures),
)
with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # gestures with one class in training
    pipe.fit(train, train["error"])

# %%
# Stream the trial frame by frame
# -------------------------------
# The monitor reads the window, stride and downsampling factor from the
# pipeline; ``update`` returns an event whenever a window completes.
import numpy as np

from sksiam.runtime import RuntimeMonitor, events_to_frame

monitor = RuntimeMonitor(pipe, threshold=0.5)
kinematics = data.trials[trial]
events = []
for sample in kinematics:  # one 76-value frame at a time, as from the robot
    events += monitor.update(sample)
events = events_to_frame(events)
print(
    f"{len(kinematics)} frames -> {len(events)} windows, one every "
    f"{monitor.window_period:.2f} s"
)
latency = events["latency"] * 1e3
print(
    f"latency per window: median {latency.median():.1f} ms, "
    f"99th percentile {np.percentile(latency, 99):.1f} ms, max {latency.max():.1f} ms"
)
print(events[["window", "time", "gesture", "probability", "alarm"]].head())

# %%
# The same windows in batch
# -------------------------
# The row holding the whole trial, cut into one-window rows, gives the same
# probabilities (up to float32 rounding of batched network calls).
import pandas as pd

stack = pipe[:-1].transform([kinematics])[0]
rows = pd.DataFrame({"kinematics": list(stack[:, None])})
batch = pipe[-1].predict_proba_windows(rows)[:, 1]
print(
    "largest difference, stream vs batch:",
    float(np.nanmax(np.abs(batch - events["probability"]))),
)

# %%
# Error probability over time
# ---------------------------
# Each event is drawn at the time its window completes; the shaded spans are
# the trial's erroneous gesture instances, the bar below the true (top) and
# predicted (bottom) gestures.
import matplotlib.pyplot as plt

instances = frame[frame.trial == trial]
fps = monitor.frame_rate
names = sorted(set(instances.gesture) | set(events.gesture.dropna()))
colors = dict(zip(names, plt.cm.tab10(np.arange(len(names)) % 10), strict=True))

fig, (ax, bar) = plt.subplots(
    2, 1, figsize=(9, 4.5), sharex=True, height_ratios=[4, 1], layout="constrained"
)
for row in instances.itertuples():
    if row.error:
        ax.axvspan((row.start - 1) / fps, row.end / fps, color="tab:red", alpha=0.15)
    bar.axvspan((row.start - 1) / fps, row.end / fps, 0.5, 1, color=colors[row.gesture])
ax.step(events["time"], events["probability"], where="post", color="k", lw=1)
alarms = events[events["alarm"]]
ax.plot(alarms["time"], alarms["probability"], "v", color="tab:red", ms=4)
ax.axhline(monitor.threshold, color="tab:red", ls="--", lw=0.8)
ax.set_ylim(-0.02, 1.02)
ax.set_ylabel("error probability")
ax.set_title(f"{trial} ({source}): shaded = erroneous instances, v = alarms")
period = monitor.window_period
for row in events.itertuples():
    if row.gesture in colors:
        bar.axvspan(row.time - period, row.time, 0, 0.5, color=colors[row.gesture])
bar.set_yticks([0.25, 0.75], ["predicted", "true"])
bar.set_xlabel("time (s)")
handles = [plt.Rectangle((0, 0), 1, 1, color=colors[g]) for g in names]
bar.legend(
    handles,
    names,
    ncols=len(names),
    loc="upper center",
    bbox_to_anchor=(0.5, -0.6),
    frameon=False,
    fontsize="small",
)
plt.show()
