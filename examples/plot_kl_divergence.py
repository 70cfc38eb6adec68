"""
=================================================
How alike are the same gestures in two tasks?
=================================================

Li et al. (2022, Fig. 2b) explain why gesture-specific models pooled over
tasks (GST*) work best: the *normal* instances of a gesture in Suturing are
distributed more like the same gesture in Needle Passing than like other
gestures. They measure it with the Kullback-Leibler (KL) divergence between
the distributions of the kinematic variables, without saying how they
estimated it.

:func:`sksiam.analysis.gesture_kl_matrix` computes that matrix with two
documented estimators: a Gaussian fit per feature, averaged over the 26
Euler-angle features (the default, on the paper's scale), and the
non-parametric k-nearest-neighbour estimator of Wang, Kulkarni & Verdú (2009)
on the joint 26-dimensional distribution. This example runs both on
synthetic data (no download) in a few seconds; on JIGSAWS, pass the result of
:func:`~sksiam.datasets.load_jigsaws` instead.
"""

# %%
# Data
# ----
# ``make_surgical_kinematics`` has the layout of JIGSAWS. Its gestures differ
# in duration and in how far the gripper opens (wide in G1 and G4), not in
# the paths themselves: expect G1 and G4 to look alike, and G2, G3 and G6.
from sksiam.datasets import make_surgical_kinematics

data = make_surgical_kinematics(random_state=0)
normal = data.frame[data.frame["error"] == 0]
print(normal.groupby(["task", "gesture"]).size().unstack(fill_value=0))

# %%
# Two estimates of KL(Suturing gesture || Needle Passing gesture)
# ---------------------------------------------------------------
# Rows are the gestures of the first task, columns those of the second;
# ``kl.loc["G2", "G3"]`` is the divergence *from* Suturing G2 *to* Needle
# Passing G3. The k-NN estimate treats each instance as a group, so that the
# neighbours of a frame come from other instances, not from the next frame of
# its own trajectory; ``max_samples`` bounds its cost.
from sksiam.analysis import gesture_kl_matrix

gaussian = gesture_kl_matrix(data)
knn = gesture_kl_matrix(
    data, estimator="knn", per_feature=False, max_samples=1000, random_state=0
)
for name, kl in [("Gaussian, mean over features", gaussian), ("k-NN, joint", knn)]:
    print(f"\n{name}:\n{kl.round(2)}")
    rows = [g for g in kl.index if kl.loc[g].idxmin() == g]
    print(f"rows whose smallest value is the same gesture: {rows}")

# %%
# The divergence is not symmetric
# -------------------------------
# Swapping the tasks gives the reverse divergence, from Needle Passing to
# Suturing. ``symmetric=True`` averages both directions.
reverse = gesture_kl_matrix(data, tasks=("Needle_Passing", "Suturing"))
print((gaussian - reverse.T).abs().round(2))

# %%
# Plot
# ----
# The outlined cells compare a gesture with itself across the tasks, as in
# the paper's figure. ``sksiam reproduce`` draws this figure for the real
# data (``fig2b_kl.png``).
import matplotlib.pyplot as plt
from matplotlib.patches import Rectangle

fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
for ax, (title, kl) in zip(
    axes,
    [("Gaussian, mean over features", gaussian), ("k-NN, joint", knn)],
    strict=True,
):
    image = ax.imshow(kl.to_numpy())
    fig.colorbar(image, ax=ax, shrink=0.8, label="nats")
    for i in range(len(kl)):
        ax.add_patch(Rectangle((i - 0.5, i - 0.5), 1, 1, fill=False, lw=2.5))
        for j in range(len(kl)):
            ax.text(j, i, f"{kl.iat[i, j]:.2f}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(kl)), kl.columns)
    ax.set_yticks(range(len(kl)), kl.index)
    ax.set_xlabel(kl.columns.name)
    ax.set_ylabel(kl.index.name)
    ax.set_title(title, fontsize=10)
fig.tight_layout()
plt.show()

# %%
# The two estimators disagree in scale: a mean over single features ignores
# the correlations between them and is never larger than the joint
# divergence, and the k-NN estimate is biased in 26 dimensions. Compare their
# patterns, not their values. On JIGSAWS the Gaussian default puts the
# diagonal lowest in the rows of G1, G2, G4 and G6 (the paper reports G1, G4
# and G6), the joint k-NN estimate in every row.
