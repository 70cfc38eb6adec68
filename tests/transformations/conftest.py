"""Builders of synthetic 76-column JIGSAWS kinematics with known rotations."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sksiam.utils import KINEMATICS_FEATURE_NAMES, MANIPULATORS, block_slice


def kinematics_from_angles(angles, convention="xyz", *, seed=0):
    """Frames whose rotation blocks are built from known Euler angles.

    Parameters
    ----------
    angles : array of shape (n_frames, 3) or (n_frames, 4, 3)
        Angles (radians) of every manipulator, in MANIPULATORS order; a
        (n_frames, 3) array gives all four manipulators the same angles.
    convention : str
        Axis sequence of `angles`.
    seed : int
        Seed of the random positions, velocities and gripper angles.

    Returns
    -------
    X : ndarray of shape (n_frames, 76)
    """
    angles = np.asarray(angles, dtype=float)
    if angles.ndim == 2:
        angles = np.repeat(angles[:, None, :], len(MANIPULATORS), axis=1)
    n = len(angles)
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, len(KINEMATICS_FEATURE_NAMES)))
    for k, m in enumerate(MANIPULATORS):
        sl = block_slice(m)
        R = Rotation.from_euler(convention, angles[:, k]).as_matrix()
        X[:, sl.start + 3 : sl.start + 12] = R.reshape(n, 9)
    return X


@pytest.fixture
def make_kinematics():
    """The :func:`kinematics_from_angles` builder."""
    return kinematics_from_angles


@pytest.fixture
def identity_kinematics():
    """Builder of `n` frames with identity rotations and random other columns."""

    def build(n, seed=0):
        return kinematics_from_angles(np.zeros((n, 3)), seed=seed)

    return build
