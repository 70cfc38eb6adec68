"""Shared fixtures: the real JIGSAWS copy and a small synthetic dataset."""

import os
from pathlib import Path

import numpy as np
import pytest

SKIP_REASON = (
    "real JIGSAWS data not found: set SKSIAM_DATA_HOME to a JIGSAWS copy "
    "(e.g. SKSIAM_DATA_HOME=../shared/jigsaws) to run this test"
)


# The slowest tests (each above ~5 s on a 2-core CPU, from --durations=30), marked
# `slow` here in one list, by file and function (all parameters), so that
# `pytest -m "not slow"` is a fast local run; CI runs everything.
SLOW_TESTS = {
    "experiments/test_runner.py": [
        "test_parallel_backends_give_the_sequential_results",
        "test_resume_after_a_partial_run_gives_the_full_run",
        "test_same_seed_same_results",
        "test_carry_over_of_baselines_equals_leak_free",
        "test_a_fold_alone_scores_as_within_all_folds",
        "test_carry_over_network_differs_from_leak_free",
        "test_results_layout",
        "test_train_error_pct_is_that_of_the_scoring_model",
        "test_resume_reruns_units_whose_configuration_changed",
    ],
    "experiments/test_end_to_end_monitor.py": [
        "test_command_with_a_side_feature_detector",
        "test_monitor_mode_with_history_and_scores_runs_every_setup",
        "test_recall_threshold_comes_from_training_trials_only",
        "test_profile_detector_in_monitor_mode",
    ],
    "experiments/test_end_to_end.py": [
        "test_models_run_in_a_monitor_like_the_evaluation",
    ],
    "experiments/test_leaderboard.py": ["test_real_threshold_tuner"],
    "classification/test_gesture.py": ["test_fit_predict_multiclass"],
    "classification/test_networks_modern.py": ["test_random_state_repeatable"],
    "transformations/test_side.py": ["test_monitor_with_side_steps_equals_batch"],
    "test_cli_reproduce.py": [
        "test_demo_prints_its_table",
        "test_reproduce_writes_the_outputs_and_resumes",
        "test_reproduce_audit_is_labelled",
    ],
}


def pytest_collection_modifyitems(config, items):
    tests_dir = Path(__file__).parent
    slow = {(file, name) for file, names in SLOW_TESTS.items() for name in names}
    for item in items:
        path = Path(str(item.path))
        if tests_dir not in path.parents:
            continue
        key = (path.relative_to(tests_dir).as_posix(), item.originalname)
        if key in slow:
            item.add_marker(pytest.mark.slow)


def pytest_configure(config):
    """Make a relative ``SKSIAM_DATA_HOME`` absolute, against where pytest started.

    The README's ``SKSIAM_DATA_HOME=../shared/jigsaws`` is relative to the
    directory the command runs in; tests that change directory, and the
    Sphinx build of test_docs (whose gallery runs the examples from docs/),
    inherit the absolute path instead.
    """
    home = os.environ.get("SKSIAM_DATA_HOME")
    if home and not Path(home).expanduser().is_absolute():
        os.environ["SKSIAM_DATA_HOME"] = str(Path(home).expanduser().resolve())


@pytest.fixture(scope="session")
def data_home():
    """Path of the real JIGSAWS copy named by ``SKSIAM_DATA_HOME``, else skip."""
    home = os.environ.get("SKSIAM_DATA_HOME")
    if not home or not Path(home).is_dir():
        if os.environ.get("SKSIAM_REQUIRE_DATA"):
            pytest.fail("SKSIAM_REQUIRE_DATA is set but " + SKIP_REASON)
        pytest.skip(SKIP_REASON)
    return Path(home)


# Module-scoped, as each module had them: a module that changes the data
# cannot reach another's.
@pytest.fixture(scope="module")
def synthetic():
    """A small synthetic dataset: 2 surgeons x 2 trials of both tasks."""
    from sksiam.datasets import make_surgical_kinematics

    return make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0)


@pytest.fixture(scope="module")
def synthetic_Xy(synthetic):
    """``synthetic`` as ``(X, y)``: its rows (no label column) and labels."""
    return synthetic.data, np.asarray(synthetic.target)


@pytest.fixture(scope="module")
def synthetic_windows(synthetic_Xy):
    """``synthetic_Xy`` with its rows as scaled stacks of short windows."""
    from _settings import short_windows
    from sklearn.pipeline import make_pipeline

    from sksiam.transformations import ChannelStandardScaler

    X, y = synthetic_Xy
    pipe = make_pipeline(*short_windows(), ChannelStandardScaler())
    return pipe.fit_transform(X), y
