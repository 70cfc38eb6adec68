"""
===============================================
Siamese voting: how windows vote against normal
===============================================

:class:`~sksiam.classification.SiameseVotingClassifier` learns whether two
windows belong to the same class (normal-normal pairs) or not
(erroneous-normal pairs). To classify a new window it pairs it with every
*reference*, a normal training window, and counts the references that say
"different": the fraction of such votes is the window's error probability, and
a majority makes it erroneous.

This example trains a tiny Siamese-CNN on synthetic data, holds out one
supertrial, and plots the vote fractions of the held-out normal and erroneous
windows.
"""

# %%
# Data, and one LOSO split
# ------------------------
import numpy as np

from sksiam.datasets import make_surgical_kinematics
from sksiam.model_selection import LeaveOneSupertrialOut

data = make_surgical_kinematics(signal=0.03, random_state=0)
X, y = data.data, np.asarray(data.target)
train, test = next(LeaveOneSupertrialOut().split(X))
print(
    f"train on supertrials {sorted(X['supertrial'].iloc[train].unique().tolist())}, "
    f"test on {sorted(X['supertrial'].iloc[test].unique().tolist())}"
)

# %%
# A tiny Siamese-CNN
# ------------------
# One convolution block, a small head, 1,000 pairs per epoch and a few epochs:
# enough to run in seconds. ``max_references`` caps the normal
# training windows each input is compared with.
from sklearn.pipeline import make_pipeline

from sksiam.classification import SiameseVotingClassifier
from sksiam.experiments import preprocessing_steps
from sksiam.transformations import ChannelStandardScaler

siamese = SiameseVotingClassifier(
    encoder="cnn",
    conv_channels=(16,),
    kernel_size=5,
    head_hidden=(32, 16),
    n_pairs=1000,
    max_epochs=8,
    lr=3e-3,
    max_references=200,
    random_state=0,
)
# The paper's steps before scaling: EulerFeatures(), Downsample(2),
# SlidingWindows(30, 20).
pipe = make_pipeline(
    *preprocessing_steps(),
    ChannelStandardScaler(),
    siamese,
)
pipe.fit(X.iloc[train], y[train])
print(f"{len(siamese.references_)} reference windows, loss per epoch:")
print(np.round(siamese.loss_curve_, 3))

# %%
# Vote fractions of the held-out windows
# --------------------------------------
# :func:`~sksiam.metrics.predict_proba_windows` runs the pipeline's
# transformers and returns, for every window, ``[1 - f, f]`` with ``f`` the
# fraction of references voting "erroneous", and the row each window came
# from. Every window carries the label of its gesture instance.
from sksiam.metrics import expand_to_windows, predict_proba_windows, window_f1_score

X_test = X.iloc[test]
proba, rows = predict_proba_windows(pipe, X_test)
votes = proba[:, 1]
y_windows = expand_to_windows(y[test], rows)

y_pred = (votes > 0.5).astype(int)
f1_model = window_f1_score(y[test], y_pred, rows)
f1_all = window_f1_score(y[test], np.ones_like(y_pred), rows)
print(f"window F1 on the held-out supertrial: {f1_model:.2f}")
print(f"all-erroneous baseline:               {f1_all:.2f}")

# %%
# Plot
# ----
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6, 3.5))
bins = np.linspace(0, 1, 21)
ax.hist(votes[y_windows == 0], bins=bins, alpha=0.6, label="normal windows")
ax.hist(votes[y_windows == 1], bins=bins, alpha=0.6, label="erroneous windows")
ax.axvline(0.5, color="k", linestyle="--", linewidth=1, label="majority")
ax.set_xlabel('fraction of references voting "erroneous"')
ax.set_ylabel("held-out windows")
ax.legend()
fig.tight_layout()
plt.show()

# %%
# The cost of voting
# ------------------
# Every input window meets every reference, so the work of voting grows with
# the number of references. sksiam encodes the references once, at the end of
# ``fit`` (``reference_embeddings_``), and each input window once per call;
# only the small head runs once per (window, reference) pair.
print(
    f"{len(votes)} windows x {len(siamese.references_)} references = "
    f"{len(votes) * len(siamese.references_)} head passes, but only "
    f"{len(votes)} encoder passes"
)
