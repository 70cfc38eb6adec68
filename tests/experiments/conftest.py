"""Fixtures of the experiment-runner tests."""

import pytest

from sksiam.datasets import make_surgical_kinematics


@pytest.fixture(scope="module")
def Xy():
    """3 supertrials x 2 surgeons x 2 tasks, a strong signal: 3 LOSO and 2 LOUO
    folds, seconds per run."""
    return make_surgical_kinematics(
        n_surgeons=2, n_trials=3, signal=1.0, random_state=0, return_X_y=True
    )
