"""Kullback-Leibler divergence between samples, and between gesture classes."""

from numbers import Integral, Real

import numpy as np
import pandas as pd
from scipy.linalg import LinAlgError, cho_factor, cho_solve
from scipy.spatial import cKDTree
from sklearn.base import clone
from sklearn.utils import Bunch, check_random_state
from sklearn.utils._param_validation import (
    HasMethods,
    Interval,
    StrOptions,
    validate_params,
)
from sklearn.utils.validation import check_array

from ..transformations import EulerFeatures
from ..utils import KINEMATICS, get_sequences

__all__ = ["gaussian_kl_divergence", "gesture_kl_matrix", "knn_kl_divergence"]

# A finite ridge: np.inf, open on the right, is refused, as is NaN.
_REG = Interval(Real, 0, np.inf, closed="left")


def _check_samples(X, name, min_samples, why):
    X = check_array(X, dtype=np.float64, input_name=name)
    if len(X) < min_samples:
        raise ValueError(
            f"{name} has {len(X)} sample(s); at least {min_samples} are needed ({why})."
        )
    return X


def _check_pair(X_p, X_q, min_p=2, min_q=2, why="to estimate a covariance"):
    X_p = _check_samples(X_p, "X_p", min_p, why)
    X_q = _check_samples(X_q, "X_q", min_q, why)
    if X_p.shape[1] != X_q.shape[1]:
        raise ValueError(
            f"X_p and X_q must have the same number of features (columns); got "
            f"X_p with {X_p.shape[1]} and X_q with {X_q.shape[1]}."
        )
    return X_p, X_q


def _gaussian_stats(X):
    """Mean and (ddof=1) covariance of the rows of `X`."""
    mean = X.mean(axis=0)
    cov = np.atleast_2d(np.cov(X, rowvar=False))
    return mean, cov


def _ridge(cov_p, cov_q, reg):
    """Per-channel ridge: `reg` times the variance pooled over both samples."""
    scale = 0.5 * (np.diag(cov_p) + np.diag(cov_q))
    # A channel constant in both samples gets an absolute ridge, so that its
    # variance is not zero; it then contributes 0 when the constants agree.
    scale = np.where(scale > 0, scale, 1.0)
    return reg * scale


def _gaussian_kl(mean_p, cov_p, mean_q, cov_q, reg):
    """KL(N(mean_p, cov_p) || N(mean_q, cov_q)) after the ridge, in nats."""
    ridge = _ridge(cov_p, cov_q, reg)
    cov_p = cov_p + np.diag(ridge)
    cov_q = cov_q + np.diag(ridge)
    d = len(mean_p)
    try:
        chol_q = cho_factor(cov_q, lower=True)
        chol_p = cho_factor(cov_p, lower=True)
    except LinAlgError as exc:
        raise ValueError(
            "a covariance matrix is not positive definite even after the ridge "
            f"reg={reg:g}; increase reg (reg=0 needs full-rank samples)."
        ) from exc
    diff = mean_q - mean_p
    trace = np.trace(cho_solve(chol_q, cov_p))
    maha = diff @ cho_solve(chol_q, diff)
    logdet_q = 2.0 * np.log(np.diag(chol_q[0])).sum()
    logdet_p = 2.0 * np.log(np.diag(chol_p[0])).sum()
    kl = 0.5 * (trace + maha - d + logdet_q - logdet_p)
    # KL of two Gaussians is >= 0; only rounding makes it slightly negative.
    return max(float(kl), 0.0)


@validate_params(
    {
        "X_p": ["array-like"],
        "X_q": ["array-like"],
        "reg": [_REG],
        "symmetric": ["boolean"],
    },
    prefer_skip_nested_validation=True,
)
def gaussian_kl_divergence(X_p, X_q, *, reg=1e-6, symmetric=False):
    """KL divergence between two samples, each fitted by a multivariate Gaussian.

    Fits a Gaussian to each sample (mean and unbiased covariance) and returns
    the closed form of :math:`KL(N_p \\| N_q)`:

    .. math::

        \\frac{1}{2}\\left[\\operatorname{tr}(\\Sigma_q^{-1}\\Sigma_p)
        + (\\mu_q - \\mu_p)^\\top \\Sigma_q^{-1} (\\mu_q - \\mu_p) - d
        + \\ln\\frac{\\det\\Sigma_q}{\\det\\Sigma_p}\\right]

    in nats. This is the exact divergence between the two fitted Gaussians,
    not between the sample distributions themselves: it only sees their first
    two moments (two distributions with the same mean and covariance have
    divergence 0 here), and for non-Gaussian data it is neither an upper nor
    a lower bound of the true divergence.

    Parameters
    ----------
    X_p : array-like of shape (n_samples_p, n_features)
        Sample of P, one observation per row.
    X_q : array-like of shape (n_samples_q, n_features)
        Sample of Q, with the same features.
    reg : float, default=1e-6
        Ridge added to the diagonal of both covariances, relative to each
        feature's variance (the mean of its variance in the two samples; 1
        for a feature constant in both), so that the result does not depend
        on the features' units and a rank-deficient sample (fewer samples than
        features, or a constant feature) still gives a finite value. With
        ``reg=0`` both covariances must be full rank.
    symmetric : bool, default=False
        If True, return the symmetrised divergence
        :math:`(KL(P \\| Q) + KL(Q \\| P)) / 2` (half of Jeffreys' divergence).

    Returns
    -------
    kl : float
        :math:`KL(P \\| Q)` in nats (or the symmetrised value), >= 0.

    See Also
    --------
    knn_kl_divergence : A non-parametric estimator from nearest neighbours.
    gesture_kl_matrix : The divergence between every pair of gesture classes.

    Notes
    -----
    The divergence is asymmetric: :math:`KL(P \\| Q)` is large when P puts
    mass where Q has little, e.g. when Q is narrow and P wide.

    The plug-in estimate is biased upwards for small samples, more so in
    high dimension: even with P = Q, two independent samples of n points in d
    dimensions give about :math:`d (d + 3) / (2n)` (0.08 nats for d = 26,
    n = 5000; 0.005 for d = 2, n = 1000, measured over 20 draws). Consecutive
    frames of a trajectory are strongly correlated, which does not bias the
    moments but makes the effective sample size, and so the bias and
    variance, worse than the number of frames suggests.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.analysis import gaussian_kl_divergence
    >>> rng = np.random.default_rng(0)
    >>> X_p = rng.normal(0.0, 1.0, size=(5000, 2))
    >>> X_q = rng.normal(1.0, 1.0, size=(5000, 2))
    >>> round(gaussian_kl_divergence(X_p, X_q), 1)  # exact value: 1.0
    1.0
    """
    X_p, X_q = _check_pair(X_p, X_q)
    stats_p, stats_q = _gaussian_stats(X_p), _gaussian_stats(X_q)
    kl = _gaussian_kl(*stats_p, *stats_q, reg)
    if symmetric:
        kl = 0.5 * (kl + _gaussian_kl(*stats_q, *stats_p, reg))
    return kl


def _pooled_scale(X_p, X_q):
    scale = np.vstack([X_p, X_q]).std(axis=0)
    return np.where(scale > 0, scale, 1.0)


def _kth_distance(tree, points, k):
    dist, _ = tree.query(points, k=[k])
    return dist[:, 0]


def _within_distances(X_p, k, groups):
    """rho_k(i), and the number of points it was searched among."""
    n = len(X_p)
    if groups is None:
        # The nearest point to x_i in X_p is x_i itself: ask for k + 1.
        return _kth_distance(cKDTree(X_p), X_p, k + 1), np.full(n, n - 1.0)
    rho = np.empty(n)
    pool = np.empty(n)
    labels, codes = np.unique(groups, return_inverse=True)
    for g in range(len(labels)):
        inside = codes == g
        others = X_p[~inside]
        if len(others) < k:
            label = labels[g].item() if isinstance(labels[g], np.generic) else labels[g]
            raise ValueError(
                f"knn_kl_divergence: only {len(others)} sample(s) of X_p lie outside "
                f"group {label!r}, fewer than k={k}; use a smaller k or fewer, "
                "smaller groups."
            )
        rho[inside] = _kth_distance(cKDTree(others), X_p[inside], k)
        pool[inside] = len(others)
    return rho, pool


def _knn_kl(X_p, X_q, k, groups_p):
    d = X_p.shape[1]
    rho, pool = _within_distances(X_p, k, groups_p)
    nu = _kth_distance(cKDTree(X_q), X_p, k)
    for dist, what in ((rho, "X_p (among the other samples of X_p)"), (nu, "X_q")):
        n_zero = int(np.count_nonzero(dist == 0))
        if n_zero:
            hint = (
                " or pass groups_p, so that repeated frames of one trajectory are "
                "not each other's neighbours"
                if groups_p is None and dist is rho
                else ""
            )
            raise ValueError(
                f"knn_kl_divergence: {n_zero} sample(s) of X_p have their k-th "
                f"nearest neighbour in {what} at distance 0 (tied values), where "
                "the estimator is undefined. Ties come from duplicated rows or "
                "from values rounded to few decimals (frequent for a single "
                "feature): drop duplicated rows, use a larger k" + hint + ", or "
                "use gaussian_kl_divergence."
            )
    terms = d * (np.log(nu) - np.log(rho)) + np.log(len(X_q)) - np.log(pool)
    return float(terms.mean())


@validate_params(
    {
        "X_p": ["array-like"],
        "X_q": ["array-like"],
        "k": [Interval(Integral, 1, None, closed="left")],
        "standardize": ["boolean"],
        "groups_p": ["array-like", None],
        "groups_q": ["array-like", None],
        "symmetric": ["boolean"],
    },
    prefer_skip_nested_validation=True,
)
def knn_kl_divergence(
    X_p, X_q, *, k=5, standardize=True, groups_p=None, groups_q=None, symmetric=False
):
    """KL divergence between two samples, from k-nearest-neighbour distances.

    The estimator of Wang, Kulkarni & Verdú (2009) (also Pérez-Cruz, 2008):

    .. math::

        \\widehat{KL}(P \\| Q) = \\frac{d}{n}\\sum_{i=1}^{n}
        \\ln\\frac{\\nu_k(i)}{\\rho_k(i)} + \\ln\\frac{m}{n - 1}

    where :math:`\\rho_k(i)` is the Euclidean distance from the i-th of the
    `n` samples of P to its k-th nearest neighbour among the other samples of
    P, and :math:`\\nu_k(i)` the distance to its k-th nearest neighbour among
    the `m` samples of Q. It makes no parametric assumption and is consistent
    (as n, m grow, for fixed k) for i.i.d. samples of continuous densities.

    Parameters
    ----------
    X_p : array-like of shape (n_samples_p, n_features)
        Sample of P, one observation per row; more than `k` rows.
    X_q : array-like of shape (n_samples_q, n_features)
        Sample of Q, with the same features; at least `k` rows.
    k : int, default=5
        Which nearest neighbour: larger k lowers the variance and raises the
        bias.
    standardize : bool, default=True
        Divide each feature by its standard deviation over both samples
        pooled before measuring distances. The divergence itself does not
        change under such a rescaling, but the finite-sample estimate does:
        without it, the features with the largest units dominate the
        distances.
    groups_p, groups_q : array-like of shape (n_samples,), default=None
        Group label of each sample (e.g. the gesture instance a frame comes
        from). Given, the neighbours of a sample of P are searched only among
        the samples of P in other groups: :math:`\\rho_k(i)` is measured to
        the other groups and :math:`n - 1` becomes the number of samples
        outside the group of i. Consecutive frames of one trajectory lie a
        fraction of a millimetre apart, so without groups :math:`\\rho_k`
        measures the frame rate rather than the density and the estimate is
        inflated by several nats per feature. `groups_q` is only used for the
        reversed term when `symmetric` is True.
    symmetric : bool, default=False
        If True, return :math:`(KL(P \\| Q) + KL(Q \\| P)) / 2`.

    Returns
    -------
    kl : float
        The estimate of :math:`KL(P \\| Q)` in nats (or of the symmetrised
        value). Unlike the true divergence it can be slightly negative when
        P and Q are close.

    Raises
    ------
    ValueError
        If a k-th neighbour distance is 0 (duplicated samples), where the
        estimator is undefined.

    See Also
    --------
    gaussian_kl_divergence : A parametric estimate, exact for Gaussians.

    Notes
    -----
    The estimate is biased for finite samples, more so in high dimension
    (the bias decays like :math:`(k / n)^{1/d}`), and most where P has
    heavier tails than Q: there the density of Q changes a lot within the
    neighbour distance :math:`\\nu_k`. Measured with k=5 in 2-D, for
    :math:`KL(N(0, I) \\| N(0, 4I)) = 0.64` it gives 0.62 at n = m = 2000;
    for the reverse, :math:`KL(N(0, 4I) \\| N(0, I)) = 1.61`, it gives 0.73
    at 2000, 0.96 at 8000 and 1.12 at 32000 samples. With the 26 kinematic
    features and a few thousand frames the bias can reach the order of the
    values themselves: rank comparisons between pairs estimated with similar
    sample sizes are more reliable than absolute values. The theory assumes
    independent samples; frames of a trajectory are not, which `groups_p`
    mitigates. Each call builds k-d trees (:class:`scipy.spatial.cKDTree`);
    in 26 dimensions they search close to exhaustively, so the time grows
    like :math:`n (n + m)`: subsample large samples.

    References
    ----------
    Q. Wang, S. R. Kulkarni, S. Verdú, "Divergence estimation for
    multidimensional densities via k-nearest-neighbor distances", IEEE
    Transactions on Information Theory 55(5), 2009.

    F. Pérez-Cruz, "Kullback-Leibler divergence estimation of continuous
    distributions", IEEE ISIT 2008.

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.analysis import knn_kl_divergence
    >>> rng = np.random.default_rng(0)
    >>> X_p = rng.normal(0.0, 1.0, size=(2000, 2))
    >>> X_q = rng.normal(1.0, 1.0, size=(2000, 2))
    >>> round(knn_kl_divergence(X_p, X_q, k=5), 2)  # exact value: 1.0
    0.98
    """
    X_p, X_q = _check_pair(
        X_p,
        X_q,
        min_p=k + 1,
        min_q=k + (1 if symmetric else 0),
        why=f"k={k} neighbours, besides the sample itself in its own set",
    )
    groups = []
    for g, X, name in ((groups_p, X_p, "groups_p"), (groups_q, X_q, "groups_q")):
        if g is not None:
            g = np.asarray(g)
            if g.shape != (len(X),):
                raise ValueError(
                    f"{name} must have one label per sample, shape ({len(X)},); got "
                    f"shape {g.shape}."
                )
        groups.append(g)
    if standardize:
        scale = _pooled_scale(X_p, X_q)
        X_p, X_q = X_p / scale, X_q / scale
    kl = _knn_kl(X_p, X_q, k, groups[0])
    if symmetric:
        kl = 0.5 * (kl + _knn_kl(X_q, X_p, k, groups[1]))
    return kl


def _as_frame(data):
    if isinstance(data, Bunch) and "frame" in data:
        return data.frame
    if isinstance(data, pd.DataFrame):
        return data
    raise TypeError(
        "gesture_kl_matrix expects the DataFrame (or Bunch) of load_jigsaws or "
        f"make_surgical_kinematics; got {type(data).__name__}."
    )


def _features(rows, features):
    """Per-row 2-D arrays (n_samples, n_features) of the chosen features."""
    if features is None:
        out = EulerFeatures().fit_transform(rows)
    elif isinstance(features, str) and features == "raw":
        out = rows
    elif hasattr(features, "fit_transform"):
        out = clone(features).fit_transform(rows)
    else:  # a callable (gesture_kl_matrix's constraints)
        out = features(rows)
    if isinstance(out, pd.DataFrame) and KINEMATICS in out.columns:
        out = get_sequences(out, name="features output")
    out = list(out)
    if len(out) != len(rows):
        raise ValueError(
            f"features returned {len(out)} row(s) for {len(rows)} input row(s); it "
            "must keep one array per row."
        )
    arrays = []
    n_features = None
    for i, a in enumerate(out):
        a = np.asarray(a, dtype=np.float64)
        if a.ndim != 2:
            hint = (
                " Window stacks (n_windows, n_channels, window) are not samples: "
                "reduce each window in a callable, e.g. its mean over time, "
                "`lambda rows: [w.mean(axis=2) for w in pipe.fit_transform(rows)"
                '["kinematics"]]`.'
                if a.ndim == 3
                else ""
            )
            raise ValueError(
                f"features must give one 2-D array (n_samples, n_features) per row; "
                f"row {rows.index[i]!r} got shape {a.shape}.{hint}"
            )
        if n_features is None:
            n_features = a.shape[1]
        elif a.shape[1] != n_features:
            raise ValueError(
                f"features gave rows with different numbers of features: row "
                f"{rows.index[i]!r} has {a.shape[1]}, earlier rows {n_features}."
            )
        arrays.append(a)
    return arrays


@validate_params(
    {
        # _as_frame names what is expected.
        "data": "no_validation",
        "tasks": [str, list, tuple],
        "gestures": [str, list, tuple],
        "by": [list, tuple],
        "normal_only": ["boolean"],
        "features": [
            None,
            StrOptions({"raw"}),
            HasMethods(["fit_transform"]),
            callable,
        ],
        "estimator": [StrOptions({"gaussian", "knn"})],
        "per_feature": ["boolean"],
        "symmetric": ["boolean"],
        "reg": [_REG],
        "k": [Interval(Integral, 1, None, closed="left")],
        "max_samples": [Interval(Integral, 2, None, closed="left"), None],
        "random_state": ["random_state"],
    },
    prefer_skip_nested_validation=True,
)
def gesture_kl_matrix(
    data,
    *,
    tasks=("Suturing", "Needle_Passing"),
    gestures=("G1", "G2", "G3", "G4", "G6"),
    by=("task", "gesture"),
    normal_only=True,
    features=None,
    estimator="gaussian",
    per_feature=True,
    symmetric=False,
    reg=1e-6,
    k=5,
    max_samples=None,
    random_state=None,
):
    """KL divergence between the gesture classes of two tasks (Fig. 2b of Li et al.).

    Pools the frames of every instance of a (task, gesture) class into one
    sample (by default, the 26 Euler-angle features of every frame of every
    normal instance) and estimates the divergence :math:`KL(P \\| Q)` from
    each gesture P of ``tasks[0]`` to each gesture Q of ``tasks[1]``: by
    default, per feature with a Gaussian fit, averaged over the features.

    Parameters
    ----------
    data : DataFrame or Bunch
        Gesture instances as :func:`~sksiam.datasets.load_jigsaws` or
        :func:`~sksiam.datasets.make_surgical_kinematics` return them (their
        Bunch or its ``frame``): a ``kinematics`` column of per-instance
        ``(n_frames, 76)`` arrays, the two columns of `by` and, when
        `normal_only`, an ``error`` column.
    tasks : tuple of (str, str), default=("Suturing", "Needle_Passing")
        The task of the rows and the task of the columns. The same task twice
        compares the gestures of one task with each other (the diagonal is
        then 0).
    gestures : sequence of str, default=("G1", "G2", "G3", "G4", "G6")
        Gestures to compare, in order (rows and columns); the default is the
        paper's Table I gestures.
    by : tuple of (str, str), default=("task", "gesture")
        The column naming the task and the column naming the gesture.
    normal_only : bool, default=True
        Use only normal instances (``error == 0``), as the paper does.
    features : None, "raw", transformer or callable, default=None
        What a sample is. None: each frame's 26 kinematic features of
        :class:`~sksiam.transformations.EulerFeatures` (the paper's
        variables before downsampling and windowing). "raw": each frame's
        columns as they are (76 for JIGSAWS, or features computed
        beforehand). A transformer (cloned, then ``fit_transform`` on the
        selected instances) or a callable ``f(rows) -> list of arrays`` must
        give one 2-D array ``(n_samples, n_features)`` per instance, e.g.
        per-window means from a windowing pipeline.
    estimator : {"gaussian", "knn"}, default="gaussian"
        :func:`gaussian_kl_divergence` (moments only, fast, stable) or
        :func:`knn_kl_divergence` (non-parametric; each instance is a group,
        so that a frame's neighbours come from other instances).
    per_feature : bool, default=True
        If True, estimate the divergence between the distributions of each
        feature on its own and return the mean over features, our reading of
        the paper's "average KL divergence" among "the distributions of the
        kinematic variables". If False, estimate the divergence between the
        joint (multivariate) distributions. The mean over features ignores
        the correlations between features and is at most the joint divergence
        (a marginal's divergence never exceeds the joint one's). JIGSAWS
        values carry 6 decimals, so single features have tied values where the
        k-NN estimator is undefined: use the Gaussian estimator per feature.
    symmetric : bool, default=False
        Return :math:`(KL(P \\| Q) + KL(Q \\| P)) / 2` instead of
        :math:`KL(P \\| Q)`.
    reg : float, default=1e-6
        Relative covariance ridge of the Gaussian estimator.
    k : int, default=5
        Neighbour of the k-NN estimator.
    max_samples : int, default=None
        If set, each class is subsampled to at most this many samples
        (uniformly without replacement, seeded by `random_state`) before the
        estimate; None uses every sample. The k-NN estimator's time grows with
        the square of the sample size.
    random_state : int, RandomState instance or None, default=None
        Seed of the subsampling; unused when `max_samples` is None.

    Returns
    -------
    kl : DataFrame of shape (len(gestures), len(gestures))
        ``kl.loc[g, h]`` is the divergence (in nats) from gesture `g` of
        ``tasks[0]`` (rows) to gesture `h` of ``tasks[1]`` (columns); the
        diagonal compares the same gesture in the two tasks. ``kl.attrs``
        records ``tasks``, ``estimator``, ``per_feature``, ``normal_only``,
        ``direction``, ``n_instances`` and ``n_samples`` (per
        ``(task, gesture)``).

    Raises
    ------
    ValueError
        If a requested (task, gesture) class has no (normal) instance, or
        too few samples for the estimator.

    See Also
    --------
    gaussian_kl_divergence, knn_kl_divergence : The estimators.
    sksiam.experiments.plot_kl_matrix : Draws the matrix as in the paper.

    Notes
    -----
    Li et al. (2022, Sec. V-B, Fig. 2b) compare "the distributions of the
    kinematic variables before data pre-processing" of normal gestures across
    the two tasks, without naming their estimator or its direction; their
    figure is titled "average KL divergence", with values around 1 (0.76 and
    1.47 are quoted). The default here, the mean over the 26 Euler features
    of the Gaussian :math:`KL(\\text{row} \\| \\text{column})` of each
    feature, gives values of that order on JIGSAWS (0.2 to 2), whereas joint
    26-dimensional estimates are tens of nats. Compare patterns (is the
    diagonal the smallest in its row?) rather than values across estimators.

    On the JIGSAWS copy (normal instances of G1-G4 and G6), the default gives
    the smallest value of the row on the diagonal for G1, G2, G4 and G6, and
    the second smallest for G3; the paper reports the diagonal smallest for
    G1, G4 and G6. The joint k-NN estimate (``per_feature=False,
    estimator="knn", max_samples=3000``) puts the diagonal smallest in
    every row.

    Examples
    --------
    >>> from sksiam.analysis import gesture_kl_matrix
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> data = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0)
    >>> kl = gesture_kl_matrix(data, gestures=("G1", "G2", "G3"))
    >>> kl.round(1)
    Needle_Passing    G1   G2   G3
    Suturing
    G1               6.2  1.9  2.2
    G2              22.3  0.8  0.9
    G3              17.4  0.8  0.9

    Rows are gestures of ``tasks[0]``, columns of ``tasks[1]``; the diagonal
    compares the same gesture in the two tasks.
    """
    frame = _as_frame(data)
    tasks = tuple(tasks) if not isinstance(tasks, str) else (tasks,)
    if len(tasks) != 2 or not all(isinstance(t, str) for t in tasks):
        raise ValueError(f"tasks must be a pair of task names; got {tasks!r}.")
    gestures = [gestures] if isinstance(gestures, str) else list(gestures)
    if not gestures or len(set(gestures)) != len(gestures):
        raise ValueError(
            f"gestures must be distinct names, at least one; got {gestures}."
        )
    by = tuple(by)
    if len(by) != 2:
        raise ValueError(f"by must name two columns (task, gesture); got {by!r}.")
    needed = [*by, KINEMATICS] + (["error"] if normal_only else [])
    absent = [c for c in needed if c not in frame.columns]
    if absent:
        raise ValueError(
            f"gesture_kl_matrix: data lacks column(s) {absent}; got columns "
            f"{list(frame.columns)}."
        )
    task_col, gesture_col = by
    rows = frame[frame[task_col].isin(tasks) & frame[gesture_col].isin(gestures)]
    if normal_only:
        rows = rows[rows["error"] == 0]
    counts = rows.groupby([task_col, gesture_col], observed=True).size()
    counts = counts[counts > 0]
    empty = [
        (t, g) for t in dict.fromkeys(tasks) for g in gestures if (t, g) not in counts
    ]
    if empty:
        kind = "normal instance" if normal_only else "instance"
        raise ValueError(
            f"gesture_kl_matrix: no {kind} of (task, gesture) {empty}; the data hold "
            f"{sorted(map(tuple, counts.index.tolist()))}."
        )

    arrays = _features(rows, features)
    rng = check_random_state(random_state)
    samples = {}
    for key, idx in rows.groupby(
        [task_col, gesture_col], observed=True
    ).indices.items():
        X = np.vstack([arrays[i] for i in idx])
        groups = np.repeat(np.arange(len(idx)), [len(arrays[i]) for i in idx])
        if max_samples is not None and len(X) > max_samples:
            keep = np.sort(rng.choice(len(X), size=max_samples, replace=False))
            X, groups = X[keep], groups[keep]
        samples[tuple(key)] = (X, groups)

    def divergence(p, q):
        (X_p, g_p), (X_q, g_q) = samples[p], samples[q]
        where = f"{p[0]} {p[1]} vs {q[0]} {q[1]}"

        def one(A, B):
            if estimator == "gaussian":
                return gaussian_kl_divergence(A, B, reg=reg, symmetric=symmetric)
            return knn_kl_divergence(
                A, B, k=k, groups_p=g_p, groups_q=g_q, symmetric=symmetric
            )

        try:
            if not per_feature:
                return one(X_p, X_q)
            return float(
                np.mean([one(X_p[:, [j]], X_q[:, [j]]) for j in range(X_p.shape[1])])
            )
        except ValueError as exc:
            raise ValueError(f"gesture_kl_matrix ({where}): {exc}") from exc

    values = np.array(
        [
            [
                0.0
                if (tasks[0], g) == (tasks[1], h)
                else divergence((tasks[0], g), (tasks[1], h))
                for h in gestures
            ]
            for g in gestures
        ]
    )
    kl = pd.DataFrame(
        values,
        index=pd.Index(gestures, name=tasks[0]),
        columns=pd.Index(gestures, name=tasks[1]),
    )
    kl.attrs.update(
        tasks=tasks,
        estimator=estimator,
        per_feature=bool(per_feature),
        normal_only=bool(normal_only),
        direction="symmetric" if symmetric else "KL(row || column)",
        n_instances={key: int(n) for key, n in counts.items()},
        n_samples={key: len(X) for key, (X, _) in samples.items()},
    )
    return kl
