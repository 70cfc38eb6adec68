"""
==================================================
The four setups: one model per gesture and/or task
==================================================

Li et al. (2022) compare four levels of surgical context: gesture and task
specific models (GSTS), gesture specific models pooled over tasks (GST*), task
specific models pooled over gestures (G*TS) and a single model (G*T*). In
sksiam they are four values of the ``by`` parameter of
:class:`~sksiam.compose.GestureRouter`, listed in
:data:`~sksiam.compose.SETUPS`.

This example fits the four setups with a tiny window classifier on synthetic
data and scores them per window with Leave-One-SuperTrial-Out. On synthetic
data the ranking says nothing about JIGSAWS; the point is how the setups are
written and how many models each one trains.
"""

# %%
# Data and the shared preprocessing
# ---------------------------------
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline

from sksiam.classification import WindowClassifier
from sksiam.compose import SETUPS, GestureRouter
from sksiam.datasets import make_surgical_kinematics
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)

data = make_surgical_kinematics(signal=0.03, random_state=0)
# The gestures of the paper's Table I.
keep = data.data["gesture"].isin(["G1", "G2", "G3", "G4", "G6"]).to_numpy()
X, y = data.data[keep], data.target[keep]
print(X.groupby(["task", "gesture"]).size().unstack(fill_value=0))


def make_setup(by):
    """The paper's preprocessing, then one tiny detector per key of `by`."""
    detector = WindowClassifier(
        LogisticRegression(C=0.1, max_iter=1000), features="summary"
    )
    return make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
        GestureRouter(detector, by=by),
    )


for name, by in SETUPS.items():
    print(f"{name}: GestureRouter(by={by!r})")

# %%
# Cross-validate every setup
# --------------------------
# The window scorers go through the router: it answers ``predict_windows``
# by asking each row's model.
import numpy as np
from sklearn.model_selection import cross_validate

from sksiam.metrics import make_window_scorer
from sksiam.model_selection import LeaveOneSupertrialOut

f1 = make_window_scorer("f1", zero_division=0.0)
results = {}
for name, by in SETUPS.items():
    cv = cross_validate(
        make_setup(by),
        X,
        y,
        cv=LeaveOneSupertrialOut(),
        scoring=f1,
        return_estimator=True,
    )
    # Every fold sees every key, so every fold fits the same number.
    n_models = np.mean([len(est[-1].estimators_) for est in cv["estimator"]])
    results[name] = (cv["test_score"], n_models)
    print(
        f"{name}: {n_models:.0f} model(s), window F1 "
        f"{cv['test_score'].mean():.2f} +/- {cv['test_score'].std():.2f}"
    )

# %%
# Plot
# ----
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6, 3.5))
names = list(results)
means = [results[n][0].mean() for n in names]
stds = [results[n][0].std() for n in names]
ax.bar(names, means, yerr=stds, capsize=4)
for i, n in enumerate(names):
    k = round(results[n][1])
    ax.text(i, 0.05, f"{k} model{'s' if k != 1 else ''}", ha="center", color="white")
ax.set_ylabel("window F1 (mean over LOSO folds)")
ax.set_ylim(0, 1.05)
ax.set_title("Four setups, four values of GestureRouter(by=...)")
fig.tight_layout()
plt.show()

# %%
# Here every gesture carries the same synthetic error signature, so the setup
# with the most training data per model (G*T*) does best. On JIGSAWS, where
# gestures differ in their trajectories and error modes, the paper finds the
# gesture-specific, task-nonspecific models (GST*) best: pooling the *same*
# gesture over tasks adds relevant data, pooling all gestures adds noise.
