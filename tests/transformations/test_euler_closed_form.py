"""EulerFeatures' closed-form angles against the SVD path they replaced.

The reference is the conversion EulerFeatures used before: scipy's
``Rotation.from_matrix`` (nearest rotation by SVD) then ``as_euler``, and
:func:`numpy.unwrap` on each row. The documented tolerance is 1e-12 rad.
"""

import gzip
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sksiam.transformations import EulerFeatures
from sksiam.transformations._euler import _CONVENTIONS, _unwrap_rows
from sksiam.utils import MANIPULATORS, block_slice

ROT = slice(3, 12)
ANGLES = slice(3, 6)
TOL = 1e-12  # documented in EulerFeatures' Notes and docs/performance.rst


def _svd_reference(rows, convention, manipulators, unwrap=True):
    """Angles (per row, per manipulator) by today's SVD path."""
    out = []
    for X in rows:
        per_block = []
        for m in manipulators:
            R = X[:, block_slice(m)][:, ROT].reshape(-1, 3, 3)
            a = Rotation.from_matrix(R).as_euler(convention, suppress_warnings=True)
            per_block.append(np.unwrap(a, axis=0) if unwrap else a)
        out.append(per_block)
    return out


def _angles_of(out, k):
    return out[:, 13 * k + 3 : 13 * k + 6]


def _wrapped(d):
    return np.abs((d + np.pi) % (2 * np.pi) - np.pi)


def _with_rotations(R, seed=0):
    """76-column frames whose four rotation blocks are the (n, 3, 3) `R`."""
    X = np.random.default_rng(seed).normal(size=(len(R), 76))
    for m in MANIPULATORS:
        sl = block_slice(m)
        X[:, sl.start + 3 : sl.start + 12] = R.reshape(len(R), 9)
    return X


@pytest.mark.parametrize("convention", ["xyz", "ZXY"])
def test_real_trial_equals_svd_reference(data_home, convention):
    # The trial with the least orthonormal matrices of JIGSAWS (PSML: max
    # |R R^T - I| = 4.1e-3), so the projection is exercised, cut into rows
    # so that unwrapping restarts.
    path = (
        data_home / "Needle_Passing/kinematics/AllGestures/Needle_Passing_C005.txt.gz"
    )
    with gzip.open(path, "rt") as f:
        kin = np.loadtxt(f)
    R = kin[:, block_slice("PSML")][:, ROT].reshape(-1, 3, 3)
    assert np.abs(R @ R.transpose(0, 2, 1) - np.eye(3)).max() > 4e-3
    rows = np.array_split(kin, 7)
    est = EulerFeatures(manipulators=MANIPULATORS, convention=convention)
    out = est.fit_transform(rows)
    ref = _svd_reference(rows, convention, MANIPULATORS)
    for got, want, X in zip(out, ref, rows, strict=True):
        for k, m in enumerate(MANIPULATORS):
            np.testing.assert_allclose(_angles_of(got, k), want[k], rtol=0, atol=TOL)
            other = np.delete(got[:, 13 * k : 13 * (k + 1)], [3, 4, 5], axis=1)
            block = X[:, block_slice(m)]
            np.testing.assert_array_equal(other, np.delete(block, range(3, 12), axis=1))


@pytest.mark.parametrize("convention", sorted(_CONVENTIONS))
def test_every_convention_equals_scipy_on_noisy_rotations(convention):
    rng = np.random.default_rng(3)
    R = Rotation.random(300, random_state=4).as_matrix()
    R += rng.uniform(-2e-3, 2e-3, size=R.shape)  # like recorded, 6-decimal data
    X = _with_rotations(R)
    out = EulerFeatures(convention=convention, unwrap=False).fit_transform([X])[0]
    ref = Rotation.from_matrix(R).as_euler(convention)
    for k in range(2):
        assert _wrapped(_angles_of(out, k) - ref).max() < 1e-10


@pytest.mark.parametrize("convention", ["xyz", "XYZ", "zyx", "ZYX", "xzx", "ZXZ"])
@pytest.mark.parametrize("offset", [0.0, 1e-9, 5e-8, 1e-6, 1e-4, 1e-2])
@pytest.mark.parametrize("singular", ["low", "high"])
def test_gimbal_lock_neighbourhood_equals_scipy(convention, offset, singular):
    proper = convention[0].lower() == convention[2].lower()
    if proper:
        middle = offset if singular == "low" else np.pi - offset
    else:
        middle = (np.pi / 2 - offset) * (1 if singular == "high" else -1)
    angles = np.random.default_rng(5).uniform(-np.pi, np.pi, size=(50, 3))
    angles[:, 1] = middle
    R = Rotation.from_euler(convention, angles).as_matrix()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        out = EulerFeatures(convention=convention, unwrap=False).fit_transform(
            [_with_rotations(R)]
        )[0]
        ref = Rotation.from_matrix(R).as_euler(convention)
    got = _angles_of(out, 0)
    # First and third angles are ill-conditioned near the singularity (an
    # error of 1e-16 / offset); at the singularity both set the third to 0.
    assert _wrapped(got - ref).max() < 1e-15 / max(offset, 1e-7) + 1e-12
    if offset < 1e-7:
        np.testing.assert_array_equal(got[:, 2], 0.0)
    back = Rotation.from_euler(convention, got).as_matrix()
    np.testing.assert_allclose(back, R, atol=2.5e-7)


def test_far_from_orthogonal_is_projected_like_scipy_without_the_check():
    # Scaled, sheared and nearly singular matrices, det > 0: the polar
    # iteration must reach the same nearest rotation as scipy's SVD.
    rng = np.random.default_rng(6)
    U = Rotation.random(200, random_state=7).as_matrix()
    V = Rotation.random(200, random_state=8).as_matrix()
    s = np.exp(rng.uniform(-8, 8, size=(200, 3)))
    R = U @ (s[:, :, None] * V)
    assert (np.linalg.det(R) > 0).all()
    X = _with_rotations(R)
    out = EulerFeatures(check_rotation=False, unwrap=False).fit_transform([X])[0]
    ref = Rotation.from_matrix(R).as_euler("xyz")
    assert _wrapped(_angles_of(out, 0) - ref).max() < 1e-9


def test_rotation_check_refuses_beyond_tolerance_and_reports_it(identity_kinematics):
    X = identity_kinematics(4)
    sl = block_slice("PSMR")
    X[1, sl.start + 3 : sl.start + 12] *= 1.004  # max|R R^T - I| = 8.0e-3: accepted
    est = EulerFeatures().fit([X])
    est.transform([X])
    X[2, sl.start + 3 : sl.start + 12] *= 1.006  # 1.2e-2: refused
    with pytest.raises(
        ValueError, match=r"frame 2: the PSMR .* max\|R R\^T - I\| = 0.012 "
    ):
        est.transform([X])


def test_singular_block_is_refused_even_without_the_check(identity_kinematics):
    X = identity_kinematics(3)
    sl = block_slice("PSML")
    X[1, sl.start + 3 : sl.start + 12] = 0.0
    est = EulerFeatures(check_rotation=False).fit([X])
    with pytest.raises(ValueError, match=r"frame 1: the PSML.*det\(R\) = 0 "):
        est.transform([X])


def test_unwrap_rows_is_numpy_unwrap_per_row_exactly():
    rng = np.random.default_rng(9)
    lengths = [1, 2, 40, 7, 300, 1, 25]
    walk = np.cumsum(rng.normal(scale=1.5, size=(sum(lengths), 3)), axis=0)
    angles = (walk + np.pi) % (2 * np.pi) - np.pi
    angles[50:52, 0] = [-np.pi, 0.0]  # a step of exactly pi is no jump
    angles[60:62, 1] = [np.pi - 0.1, -np.pi + 0.1]
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    got = _unwrap_rows(angles, offsets)
    for i in range(len(lengths)):
        sl = slice(offsets[i], offsets[i + 1])
        np.testing.assert_array_equal(got[sl], np.unwrap(angles[sl], axis=0))
    # Without a jump the angles come back unchanged.
    calm = np.zeros((5, 3))
    assert _unwrap_rows(calm, np.array([0, 2, 5])) is calm
