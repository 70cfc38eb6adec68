"""KL divergence estimators and the gesture-by-gesture matrix."""

import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import InvalidParameterError

from sksiam.analysis import (
    gaussian_kl_divergence,
    gesture_kl_matrix,
    knn_kl_divergence,
)
from sksiam.datasets import load_jigsaws, make_surgical_kinematics
from sksiam.transformations import EulerFeatures, SlidingWindows


def kl_normal(mean_p, cov_p, mean_q, cov_q):
    """Closed-form KL(N_p || N_q), written with plain inverses and determinants."""
    mean_p, mean_q = np.atleast_1d(mean_p), np.atleast_1d(mean_q)
    cov_p, cov_q = np.atleast_2d(cov_p), np.atleast_2d(cov_q)
    inv_q = np.linalg.inv(cov_q)
    diff = mean_q - mean_p
    return 0.5 * (
        np.trace(inv_q @ cov_p)
        + diff @ inv_q @ diff
        - len(mean_p)
        + np.log(np.linalg.det(cov_q) / np.linalg.det(cov_p))
    )


def sample_with_moments(rng, n, mean, cov):
    """n points whose sample mean and (ddof=1) covariance are exactly `mean`, `cov`."""
    d = len(mean)
    Z = rng.standard_normal((n, d))
    Z -= Z.mean(axis=0)
    # Whiten Z exactly, then colour it with cov.
    Z = Z @ np.linalg.inv(np.linalg.cholesky(np.atleast_2d(np.cov(Z, rowvar=False))).T)
    return Z @ np.linalg.cholesky(cov).T + mean


MEAN_P, COV_P = (
    np.array([0.0, 1.0, -1.0]),
    np.array([[1.0, 0.3, 0.0], [0.3, 2.0, -0.4], [0.0, -0.4, 0.5]]),
)
MEAN_Q, COV_Q = (
    np.array([0.5, 0.0, -1.5]),
    np.array([[1.5, -0.2, 0.1], [-0.2, 1.0, 0.0], [0.1, 0.0, 0.8]]),
)


# --- Gaussian estimator ------------------------------------------------------


def test_gaussian_matches_closed_form_on_exact_moments():
    rng = np.random.default_rng(0)
    X_p = sample_with_moments(rng, 50, MEAN_P, COV_P)
    X_q = sample_with_moments(rng, 80, MEAN_Q, COV_Q)
    expected = kl_normal(MEAN_P, COV_P, MEAN_Q, COV_Q)
    assert gaussian_kl_divergence(X_p, X_q, reg=0) == pytest.approx(expected, rel=1e-9)
    reverse = kl_normal(MEAN_Q, COV_Q, MEAN_P, COV_P)
    assert gaussian_kl_divergence(X_q, X_p, reg=0) == pytest.approx(reverse, rel=1e-9)
    assert gaussian_kl_divergence(X_p, X_q, reg=0, symmetric=True) == pytest.approx(
        0.5 * (expected + reverse), rel=1e-9
    )
    # The default ridge (1e-6 of the variances) moves the value by ~1e-6.
    assert gaussian_kl_divergence(X_p, X_q) == pytest.approx(expected, rel=1e-4)


def test_gaussian_converges_on_random_samples():
    rng = np.random.default_rng(1)
    X_p = rng.multivariate_normal(MEAN_P, COV_P, size=20000)
    X_q = rng.multivariate_normal(MEAN_Q, COV_Q, size=20000)
    expected = kl_normal(MEAN_P, COV_P, MEAN_Q, COV_Q)
    assert gaussian_kl_divergence(X_p, X_q) == pytest.approx(expected, abs=0.03)


def test_gaussian_asymmetric_one_dimensional():
    # N(0, 1) vs N(0, 4): ln 2 + 1/8 - 1/2 one way, -ln 2 + 2 - 1/2 the other.
    rng = np.random.default_rng(2)
    X_p = sample_with_moments(rng, 100, np.zeros(1), np.eye(1))
    X_q = sample_with_moments(rng, 100, np.zeros(1), 4 * np.eye(1))
    forward = gaussian_kl_divergence(X_p, X_q, reg=0)
    backward = gaussian_kl_divergence(X_q, X_p, reg=0)
    assert forward == pytest.approx(np.log(2) + 1 / 8 - 1 / 2)
    assert backward == pytest.approx(-np.log(2) + 2 - 1 / 2)
    assert backward > 2 * forward


def test_gaussian_same_sample_is_zero():
    X = np.random.default_rng(3).normal(size=(200, 4))
    assert gaussian_kl_divergence(X, X) == pytest.approx(0.0, abs=1e-12)
    assert gaussian_kl_divergence(X, X, symmetric=True) == pytest.approx(0.0, abs=1e-12)


def test_gaussian_unit_invariant():
    rng = np.random.default_rng(4)
    X_p, X_q = rng.normal(size=(300, 3)), rng.normal(0.5, 2.0, size=(300, 3))
    scale = np.array([1e-3, 1.0, 1e3])
    a = gaussian_kl_divergence(X_p, X_q)
    b = gaussian_kl_divergence(X_p * scale, X_q * scale)
    assert b == pytest.approx(a, rel=1e-9)


def test_gaussian_rank_deficient_needs_ridge():
    rng = np.random.default_rng(5)
    X_p, X_q = rng.normal(size=(3, 5)), rng.normal(size=(40, 5))
    assert np.isfinite(gaussian_kl_divergence(X_p, X_q))
    with pytest.raises(ValueError, match="not positive definite.*increase reg"):
        gaussian_kl_divergence(X_p, X_q, reg=0)


def test_gaussian_constant_feature():
    rng = np.random.default_rng(6)
    X_p, X_q = rng.normal(size=(100, 2)), rng.normal(size=(100, 2))
    X_p[:, 1] = X_q[:, 1] = 7.0
    # The shared constant adds nothing: same as the first feature alone.
    assert gaussian_kl_divergence(X_p, X_q) == pytest.approx(
        gaussian_kl_divergence(X_p[:, :1], X_q[:, :1]), abs=1e-9
    )


@pytest.mark.parametrize("func", [gaussian_kl_divergence, knn_kl_divergence])
def test_input_errors(func):
    X = np.random.default_rng(7).normal(size=(20, 2))
    with pytest.raises(ValueError, match="same number of features.*2 and X_q with 3"):
        func(X, np.zeros((20, 3)))
    bad = X.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="X_p"):
        func(bad, X)
    with pytest.raises(ValueError, match="X_q"):
        func(X, X[:1])


def test_parameter_errors():
    X = np.random.default_rng(8).normal(size=(20, 2))
    with pytest.raises(InvalidParameterError, match="'reg' parameter .*range"):
        gaussian_kl_divergence(X, X, reg=-1)
    with pytest.raises(InvalidParameterError, match="'reg' parameter"):
        gaussian_kl_divergence(X, X, reg=np.inf)
    with pytest.raises(InvalidParameterError, match="'k' parameter .*range"):
        knn_kl_divergence(X, X, k=0)
    with pytest.raises(InvalidParameterError, match="'symmetric' parameter"):
        knn_kl_divergence(X, X, symmetric="yes")
    with pytest.raises(ValueError, match="groups_p must have one label per sample"):
        knn_kl_divergence(X, X, groups_p=np.zeros(3))


# --- k-NN estimator ----------------------------------------------------------


def test_knn_close_to_truth():
    # Q wider than P in every direction, where the estimator is least biased
    # (five draws: mean 0.82, std 0.035).
    rng = np.random.default_rng(10)
    X_p = rng.multivariate_normal(MEAN_P, COV_P, size=2000)
    X_q = rng.multivariate_normal(MEAN_Q, COV_P + COV_Q, size=2000)
    expected = kl_normal(MEAN_P, COV_P, MEAN_Q, COV_P + COV_Q)
    assert knn_kl_divergence(X_p, X_q, k=5) == pytest.approx(expected, abs=0.1)


def test_knn_same_distribution_near_zero():
    rng = np.random.default_rng(11)
    X_p, X_q = rng.normal(size=(2000, 2)), rng.normal(size=(2000, 2))
    assert abs(knn_kl_divergence(X_p, X_q)) < 0.08
    assert abs(knn_kl_divergence(X_p, X_q, symmetric=True)) < 0.08


def test_knn_asymmetric():
    # N(0, I) vs N(0, 4I) in 2-D: 2 (ln 2 - 3/8) = 0.64 and 2 (3/2 - ln 2) = 1.61.
    rng = np.random.default_rng(12)
    X_p, X_q = rng.normal(size=(2000, 2)), rng.normal(scale=2.0, size=(2000, 2))
    forward, backward = knn_kl_divergence(X_p, X_q), knn_kl_divergence(X_q, X_p)
    assert forward == pytest.approx(2 * (np.log(2) - 3 / 8), abs=0.1)
    # The wide-to-narrow direction is underestimated at this size (see the
    # docstring), but still larger than the other.
    assert forward + 0.05 < backward < 2 * (3 / 2 - np.log(2))
    assert knn_kl_divergence(X_p, X_q, symmetric=True) == pytest.approx(
        0.5 * (forward + backward)
    )


def test_knn_standardize_makes_units_irrelevant():
    # P and Q differ only in the first feature: KL = 1.5**2 / 2.
    rng = np.random.default_rng(13)
    X_p, X_q = rng.normal(size=(500, 2)), rng.normal(size=(500, 2)) + [1.5, 0.0]
    scale = np.array([1e-3, 1e3])
    a = knn_kl_divergence(X_p, X_q)
    assert a == pytest.approx(1.125, abs=0.25)
    assert knn_kl_divergence(X_p * scale, X_q * scale) == pytest.approx(a, rel=1e-9)
    # Without standardising, the distances see only the second feature.
    raw = knn_kl_divergence(X_p * scale, X_q * scale, standardize=False)
    assert raw < 0.5 * a


def _trajectories(rng, n_traj, length, shift=0.0):
    """Smooth 2-D paths from N((shift, 0), I) starts: frames of a trajectory."""
    start = rng.normal(size=(n_traj, 1, 2)) + [shift, 0.0]
    steps = np.cumsum(rng.normal(scale=0.01, size=(n_traj, length, 2)), axis=1)
    X = (start + steps).reshape(-1, 2)
    return X, np.repeat(np.arange(n_traj), length)


@pytest.mark.parametrize("shift, truth", [(0.0, 0.0), (1.0, 0.5)])
def test_knn_groups_remove_the_trajectory_bias(shift, truth):
    # The frames of a path are each other's nearest neighbours, so without
    # groups rho_k measures the step size, not the density.
    rng = np.random.default_rng(14)
    X_p, g_p = _trajectories(rng, 200, 20)
    X_q, _ = _trajectories(rng, 200, 20, shift)
    assert knn_kl_divergence(X_p, X_q) > truth + 2.0
    assert knn_kl_divergence(X_p, X_q, groups_p=g_p) == pytest.approx(truth, abs=0.35)


def test_knn_groups_need_enough_other_samples():
    X = np.random.default_rng(15).normal(size=(10, 2))
    with pytest.raises(ValueError, match="outside group 0, fewer than k=5"):
        knn_kl_divergence(X, X, groups_p=np.repeat([0, 1], [7, 3]))


def test_knn_duplicates_raise():
    rng = np.random.default_rng(16)
    X_p = np.repeat(rng.normal(size=(50, 2)), 6, axis=0)
    X_q = rng.normal(size=(300, 2))
    with pytest.raises(ValueError, match="distance 0 .*or pass groups_p"):
        knn_kl_divergence(X_p, X_q)
    # Each point's copies form its group: the others are at positive distance.
    groups = np.repeat(np.arange(50), 6)
    assert np.isfinite(knn_kl_divergence(X_p, X_q, groups_p=groups))
    # A sample of P that is also in Q: nu is 0, groups do not help.
    with pytest.raises(ValueError, match="neighbour in X_q at distance 0") as info:
        knn_kl_divergence(X_p, np.vstack([X_q, X_p]), groups_p=groups)
    assert "groups_p" not in str(info.value)


# --- gesture_kl_matrix -------------------------------------------------------


@pytest.fixture(scope="module")
def synthetic():
    return make_surgical_kinematics(n_surgeons=3, n_trials=3, random_state=0)


def _class_sample(frame, task, gesture, normal_only=True):
    rows = frame[(frame.task == task) & (frame.gesture == gesture)]
    if normal_only:
        rows = rows[rows.error == 0]
    return np.vstack(list(EulerFeatures().fit_transform(rows)["kinematics"]))


def test_matrix_layout_and_values(synthetic):
    gestures = ("G1", "G3", "G6")
    kl = gesture_kl_matrix(synthetic, gestures=gestures)
    assert list(kl.index) == list(kl.columns) == list(gestures)
    assert (kl.index.name, kl.columns.name) == ("Suturing", "Needle_Passing")
    frame = synthetic.frame
    X_p = _class_sample(frame, "Suturing", "G3")
    X_q = _class_sample(frame, "Needle_Passing", "G1")
    per_feature = np.mean(
        [gaussian_kl_divergence(X_p[:, [j]], X_q[:, [j]]) for j in range(X_p.shape[1])]
    )
    assert kl.loc["G3", "G1"] == pytest.approx(per_feature)
    joint = gesture_kl_matrix(synthetic, gestures=gestures, per_feature=False)
    assert joint.loc["G3", "G1"] == pytest.approx(gaussian_kl_divergence(X_p, X_q))
    # A marginal never diverges more than the joint distribution.
    assert (kl.to_numpy() <= joint.to_numpy() + 1e-9).all()
    normal = frame[frame.error == 0]
    assert kl.attrs["n_instances"][("Suturing", "G3")] == int(
        ((normal.task == "Suturing") & (normal.gesture == "G3")).sum()
    )
    assert kl.attrs["n_samples"][("Suturing", "G3")] == len(X_p)
    assert kl.attrs["direction"] == "KL(row || column)"
    assert kl.attrs["normal_only"] and kl.attrs["per_feature"]


def test_matrix_direction_and_symmetry(synthetic):
    gestures = ("G1", "G2", "G4")
    forward = gesture_kl_matrix(synthetic, gestures=gestures)
    backward = gesture_kl_matrix(
        synthetic, gestures=gestures, tasks=("Needle_Passing", "Suturing")
    )
    # backward.loc[h, g] = KL(NP h || S g), the reverse of forward.loc[g, h].
    assert not np.allclose(backward.to_numpy().T, forward.to_numpy(), rtol=0.05)
    frame = synthetic.frame
    X_s = _class_sample(frame, "Suturing", "G2")
    X_n = _class_sample(frame, "Needle_Passing", "G4")
    assert backward.loc["G4", "G2"] == pytest.approx(
        np.mean([gaussian_kl_divergence(X_n[:, [j]], X_s[:, [j]]) for j in range(26)])
    )
    sym = gesture_kl_matrix(synthetic, gestures=gestures, symmetric=True)
    np.testing.assert_allclose(
        sym.to_numpy(), 0.5 * (forward.to_numpy() + backward.to_numpy().T)
    )


def test_matrix_same_task_has_zero_diagonal(synthetic):
    kl = gesture_kl_matrix(synthetic, tasks=("Suturing", "Suturing"))
    assert (np.diag(kl.to_numpy()) == 0).all()
    off = kl.to_numpy()[~np.eye(len(kl), dtype=bool)]
    assert (off > 0).all()


def test_matrix_normal_only(synthetic):
    frame = synthetic.frame
    every = gesture_kl_matrix(frame, gestures=("G2", "G3"), normal_only=False)
    X_p = _class_sample(frame, "Suturing", "G2", normal_only=False)
    X_q = _class_sample(frame, "Needle_Passing", "G3", normal_only=False)
    assert every.attrs["n_samples"][("Suturing", "G2")] == len(X_p)
    assert every.loc["G2", "G3"] == pytest.approx(
        np.mean([gaussian_kl_divergence(X_p[:, [j]], X_q[:, [j]]) for j in range(26)])
    )
    normal = gesture_kl_matrix(frame, gestures=("G2", "G3"))
    assert normal.attrs["n_samples"][("Suturing", "G2")] < len(X_p)


def test_matrix_features_options(synthetic):
    frame = synthetic.frame
    gestures = ("G1", "G2")
    euler = EulerFeatures().fit_transform(frame)
    default = gesture_kl_matrix(frame, gestures=gestures)
    raw = gesture_kl_matrix(euler, gestures=gestures, features="raw")
    pd.testing.assert_frame_equal(default, raw)
    as_transformer = gesture_kl_matrix(
        frame, gestures=gestures, features=EulerFeatures()
    )
    pd.testing.assert_frame_equal(default, as_transformer)
    # Per-window means: a callable turning window stacks into samples.
    pipe = make_pipeline(EulerFeatures(), SlidingWindows(10, 5))

    def window_means(rows):
        return [w.mean(axis=2) for w in pipe.fit_transform(rows)["kinematics"]]

    means = gesture_kl_matrix(frame, gestures=gestures, features=window_means)
    n_frames = default.attrs["n_samples"][("Suturing", "G1")]
    assert means.attrs["n_samples"][("Suturing", "G1")] < n_frames / 4
    with pytest.raises(ValueError, match="2-D array .*Window stacks.*mean over time"):
        gesture_kl_matrix(frame, gestures=gestures, features=pipe)


def test_matrix_knn(synthetic):
    params = dict(
        gestures=("G1", "G3"),
        estimator="knn",
        per_feature=False,
        max_samples=300,
        random_state=0,
    )
    kl = gesture_kl_matrix(synthetic, **params)
    assert np.isfinite(kl.to_numpy()).all()
    assert kl.attrs["n_samples"][("Suturing", "G3")] == 300
    pd.testing.assert_frame_equal(kl, gesture_kl_matrix(synthetic, **params))


def test_matrix_errors(synthetic):
    frame = synthetic.frame
    with pytest.raises(
        ValueError, match=r"no normal instance of .*\('Suturing', 'G9'\)"
    ):
        gesture_kl_matrix(frame, gestures=("G1", "G9"))
    with pytest.raises(ValueError, match="lacks column.*'error'"):
        gesture_kl_matrix(frame.drop(columns="error"))
    with pytest.raises(InvalidParameterError, match="'estimator' parameter"):
        gesture_kl_matrix(frame, estimator="histogram")
    with pytest.raises(InvalidParameterError, match="'features' parameter"):
        gesture_kl_matrix(frame, features=3)
    with pytest.raises(ValueError, match="tasks must be a pair"):
        gesture_kl_matrix(frame, tasks="Suturing")
    with pytest.raises(InvalidParameterError, match="'max_samples' parameter"):
        gesture_kl_matrix(frame, max_samples=1)
    with pytest.raises(TypeError, match="DataFrame \\(or Bunch\\)"):
        gesture_kl_matrix(np.zeros((3, 3)))
    with pytest.raises(
        ValueError, match=r"\(Suturing G1 vs Needle_Passing G1\): X_p has 4 .* 6"
    ):
        gesture_kl_matrix(frame, gestures=("G1",), estimator="knn", max_samples=4)


def test_matrix_on_jigsaws_diagonal_pattern(data_home):
    # The paper's observation (Fig. 2b): the same gesture across tasks is the
    # least divergent in the rows of G1, G4 and G6.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        data = load_jigsaws(data_home, gestures=["G1", "G2", "G3", "G4", "G6"])
    kl = gesture_kl_matrix(data)
    for g in ("G1", "G4", "G6"):
        assert kl.loc[g].idxmin() == g, kl.round(2)
