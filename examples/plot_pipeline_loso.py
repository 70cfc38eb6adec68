"""
=====================================================
A first pipeline, scored per window against baselines
=====================================================

The paper's preprocessing and a simple window classifier as one scikit-learn
pipeline, evaluated with Leave-One-SuperTrial-Out (LOSO) cross-validation and
the window-level F1 score, beside the trivial detectors that any result must
beat.

The data are synthetic (:func:`~sksiam.datasets.make_surgical_kinematics`):
the same columns and 76-column kinematics layout as
:func:`~sksiam.datasets.load_jigsaws`, so the code runs unchanged on your own
JIGSAWS copy.
"""

# %%
# Synthetic gestures
# ------------------
# One row per gesture instance; the ``kinematics`` column holds its
# ``(n_frames, 76)`` robot state, the other columns travel along. Erroneous
# instances carry a tremor; ``signal=0.03`` makes it faint, so that the
# detection is not trivial.
from sksiam.datasets import make_surgical_kinematics

data = make_surgical_kinematics(signal=0.03, random_state=0)
X, y = data.data, data.target
print(X[["trial", "surgeon", "supertrial", "gesture"]].head())
print(f"{len(X)} gesture instances, {y.mean():.0%} erroneous")

# %%
# The pipeline
# ------------
# Euler features of the two patient-side arms, downsampling by 2, sliding
# windows of 30 samples with a stride of 20, per-channel scaling learned from
# the training rows, and a logistic regression on per-channel summary
# statistics of every window.
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline

from sksiam.classification import WindowClassifier
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)

pipe = make_pipeline(
    EulerFeatures(),
    Downsample(2),
    SlidingWindows(30, 20),
    ChannelStandardScaler(),
    WindowClassifier(LogisticRegression(max_iter=1000), features="summary"),
)
print(pipe)

# %%
# Rows stay rows: after windowing each row holds a stack of windows.
windows = pipe[:-1].fit_transform(X, y)
print(windows["kinematics"].iloc[0].shape, "= (n_windows, n_channels, window)")

# %%
# Cross-validation per window
# ---------------------------
# :class:`~sksiam.model_selection.LeaveOneSupertrialOut` reads the
# ``supertrial`` column of ``X`` (all trials with the same number are held out
# together); the window F1 scorer gives every window its row's label.
# ``cross_validate`` clones the pipeline for every fold: a fresh model, and
# scaling statistics from the training rows only.
from sklearn.base import clone
from sklearn.model_selection import cross_validate

from sksiam.classification import TrivialWindowClassifier
from sksiam.metrics import make_window_scorer
from sksiam.model_selection import LeaveOneSupertrialOut

cv = LeaveOneSupertrialOut()
# A constant "normal" detector has no true positive: its F1 is 0, not an error.
f1 = make_window_scorer("f1", zero_division=0.0)

detectors = {
    "logistic regression": pipe,
    "all erroneous": clone(pipe).set_params(
        windowclassifier=TrivialWindowClassifier("all_erroneous")
    ),
    "majority class": clone(pipe).set_params(
        windowclassifier=TrivialWindowClassifier("majority")
    ),
}
scores = {
    name: cross_validate(est, X, y, cv=cv, scoring=f1)["test_score"]
    for name, est in detectors.items()
}
for name, s in scores.items():
    print(f"{name:>20}: window F1 {s.mean():.2f} +/- {s.std():.2f} over {len(s)} folds")

# %%
# The all-erroneous baseline is far from 0: a constant detector that flags
# every window has recall 1 and precision ``p``, the share of erroneous
# *windows*, so its F1 is ``2p / (1 + p)``. Here erroneous gestures are no
# longer than normal ones, so ``p`` is about the share of erroneous
# instances. On JIGSAWS erroneous gestures last longer (multiple attempts take
# time): 41 % of the instances but 57 % of the windows are erroneous, and the
# all-erroneous detector scores a window F1 of about 0.73.
import numpy as np

from sksiam.utils import window_rows

rows = window_rows(windows)
p = np.asarray(y)[rows].mean()
print(f"erroneous: {np.mean(y):.0%} of instances, {p:.0%} of windows")
print(f"2p / (1 + p) = {2 * p / (1 + p):.2f}")

# %%
# Plot
# ----
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6, 3.5))
names = list(scores)
means = [scores[n].mean() for n in names]
stds = [scores[n].std() for n in names]
ax.bar(names, means, yerr=stds, capsize=4, color=["C0", "C7", "C7"])
for i, (m, sd) in enumerate(zip(means, stds, strict=True)):
    ax.text(i, m + sd + 0.02, f"{m:.2f}", ha="center", va="bottom")
ax.set_ylabel("window F1 (mean over LOSO folds)")
ax.set_ylim(0, 1.1)
ax.set_title("A detector must beat the trivial baselines")
fig.tight_layout()
plt.show()
