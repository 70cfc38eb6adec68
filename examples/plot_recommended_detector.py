"""
=====================================================
The recommended detector against its baselines
=====================================================

``sksiam.make_detector("recommended")`` returns an unfitted pipeline that
takes the rows of :func:`~sksiam.datasets.load_jigsaws` as they are: rich
window statistics and the causal context (windows since the gesture began,
task, gesture, the operator's skill level) in gradient boosting, soft-voted
with gradient boosting on that context alone. This example scores it
leak-free, a fresh model per leave-one-supertrial-out fold, beside the two
baselines every result must beat: calling every window erroneous (window
ROC AUC 0.5 by construction) and the skill-aware context alone
(``"context-skill"``). It then runs the detector in a
:class:`~sksiam.runtime.RuntimeMonitor` on a held-out trial, given the task
and the operator's skill as a caller would, and the gesture of every frame.

**Data.** With the environment variable ``SKSIAM_DATA_HOME`` naming a JIGSAWS
copy, the example uses the gestures of the paper's Table I in both tasks, as
the leaderboard does (:doc:`/user_guide/detection` has its full figures,
with LOUO, confidence intervals and the false alarms). Without it, it falls
back to synthetic kinematics from
:func:`~sksiam.datasets.make_surgical_kinematics`; the figures then show how
the pieces fit, not how well they do on JIGSAWS.
"""

# %%
# Data: JIGSAWS if there is a copy, else synthetic
# -------------------------------------------------
import os
import warnings

from sksiam.datasets import load_jigsaws, make_surgical_kinematics

if os.environ.get("SKSIAM_DATA_HOME"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Suturing_G001 has no kinematics
        data = load_jigsaws(gestures=("G1", "G2", "G3", "G4", "G6"))
    source = "JIGSAWS"
else:
    data = make_surgical_kinematics(n_surgeons=4, n_trials=3, random_state=0)
    source = "synthetic"
X, y = data.frame, data.frame["error"]
print(f"{source} data: {len(X)} gesture instances, {y.mean():.0%} erroneous")

# %%
# Leak-free scores, fold by fold
# ------------------------------
# ``cross_val_score`` clones the pipeline for every fold, so the scaler, the
# statistics and the models see the training supertrials only. The window
# scorer scores every window of the held-out instances.
from sklearn.model_selection import cross_val_score

import sksiam
from sksiam.metrics import window_roc_auc_scorer
from sksiam.model_selection import LeaveOneSupertrialOut

names = ["all-erroneous", "context-skill", "recommended"]
scores = {}
for name in names:
    scores[name] = cross_val_score(
        sksiam.make_detector(name),
        X,
        y,
        cv=LeaveOneSupertrialOut(),
        scoring=window_roc_auc_scorer,
    )
    print(f"{name:>14}: window ROC AUC {scores[name].mean():.3f} (fold mean)")

# %%
# The folds side by side: a detector beats a baseline where it does so in
# most folds, not only on average.
import matplotlib.pyplot as plt
import numpy as np

folds = np.arange(1, len(scores["recommended"]) + 1)
fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
for i, name in enumerate(names):
    ax.bar(folds + (i - 1) * 0.27, scores[name], width=0.27, label=name)
ax.axhline(0.5, color="k", lw=0.8)
ax.set_xticks(folds, [f"supertrial {k}" for k in folds])
ax.set_ylim(0.4, 1.0)
ax.set_ylabel("window ROC AUC")
ax.set_title(f"Leave one supertrial out ({source})")
ax.legend(loc="upper left", ncols=3, fontsize="small")
plt.show()

# %%
# At runtime, one frame at a time
# -------------------------------
# Fitted on the other supertrials, the detector streams a held-out trial. The
# monitor needs the task and the operator's skill (its side features read
# them) and, here, the caller's gesture of every frame: the one of the
# labelled instance covering it, ``"other"`` outside them.
from sksiam.runtime import RuntimeMonitor, events_to_frame

trial = "Suturing_B001"
train = X[X.supertrial != 1]
detector = sksiam.make_detector("recommended").fit(train, train["error"])

instances = X[X.trial == trial].sort_values("start")
frames = data.trials[trial]
gestures = np.full(len(frames), "other", dtype=object)
for row in instances.itertuples():
    gestures[row.start - 1 : row.end] = row.gesture
context = {"task": instances.task.iloc[0], "skill": instances.skill.iloc[0]}
monitor = RuntimeMonitor(detector, context=context)
events = events_to_frame(monitor.replay(frames, gestures=list(gestures)))
latency = events["latency"] * 1e3
print(
    f"{trial}: {len(events)} windows, latency median {latency.median():.1f} ms, "
    f"99th percentile {np.percentile(latency, 99):.1f} ms"
)

# %%
# The error probability of every window, drawn when the window completes;
# shaded: the trial's erroneous gesture instances.
fps = monitor.frame_rate
fig, ax = plt.subplots(figsize=(9, 3), layout="constrained")
for row in instances.itertuples():
    if row.error:
        ax.axvspan((row.start - 1) / fps, row.end / fps, color="tab:red", alpha=0.15)
ax.step(events["time"], events["probability"], where="post", color="k", lw=1)
ax.axhline(monitor.threshold, color="tab:red", ls="--", lw=0.8)
ax.set_ylim(-0.02, 1.02)
ax.set_xlabel("time (s)")
ax.set_ylabel("error probability")
ax.set_title(f"{trial} ({source}), recommended detector")
plt.show()
