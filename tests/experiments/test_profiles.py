"""make_detector: the one detector factory, by name and profile."""

import pytest
from sklearn.linear_model import LogisticRegression
from sklearn.utils._param_validation import InvalidParameterError

from sksiam.experiments import (
    BASELINES,
    DETECTORS,
    NETWORKS,
    make_detector,
    make_detector_pipeline,
)


@pytest.mark.parametrize("name", NETWORKS + BASELINES + DETECTORS)
def test_every_name_builds_seeded_and_placed(name):
    est = make_detector(name, "demo", random_state=3, device="cpu")
    params = est.get_params(deep=True)
    # Every seed and device inside the detector (members of a vote, steps of
    # a pipeline), not only the outermost: an unseeded member would make the
    # unit irreproducible without a word.
    seeds = {k: v for k, v in params.items() if k.split("__")[-1] == "random_state"}
    devices = {k: v for k, v in params.items() if k.split("__")[-1] == "device"}
    unseeded = [k for k, v in seeds.items() if not isinstance(v, int)]
    # A seed a deterministic solver never reads may stay None.
    owners = [params[k.rpartition("__")[0]] for k in unseeded]
    assert all(
        isinstance(owner, LogisticRegression)
        and owner.solver in ("lbfgs", "newton-cg", "newton-cholesky")
        for owner in owners
    ), unseeded
    assert all(v == "cpu" for v in devices.values()), devices
    if "random_state" in params:
        assert params["random_state"] == 3


def test_max_epochs_overrides_the_profile_of_networks_only():
    assert make_detector("cnn", "paper").max_epochs == 4
    assert make_detector("cnn", "paper", max_epochs=1).max_epochs == 1
    siamese = make_detector("siamese-lstm", "quick", max_epochs=2)
    assert siamese.max_epochs == 2 and siamese.max_references == 200
    # No epochs to set: the baselines are unchanged.
    assert repr(make_detector("hgb-summary", max_epochs=2)) == repr(
        make_detector("hgb-summary")
    )
    pipe = make_detector_pipeline("lstm", "GST*", "demo", max_epochs=1)
    assert pipe.steps[-1][1].estimator.max_epochs == 1


def test_warm_start_reaches_networks():
    assert make_detector("lstm", "demo", warm_start=True).warm_start
    assert "warm_start" not in make_detector("majority", warm_start=True).get_params()


def test_ensembles_pass_epochs_and_warm_start_to_their_networks():
    """``--detector vote --epochs N`` trains the vote's CNN N epochs."""
    vote = make_detector("vote", "quick", max_epochs=1, warm_start=True)
    cnn = vote.get_params()["cnn"][-1]
    assert cnn.max_epochs == 1 and cnn.warm_start
    default = make_detector("vote", "quick").get_params()["cnn"][-1]
    assert default.max_epochs == make_detector("cnn", "quick").max_epochs
    assert not default.warm_start
    assert repr(make_detector("stack", max_epochs=2)) == repr(make_detector("stack"))


def test_former_and_unknown_names():
    with pytest.raises(ValueError, match="'logreg'.*called 'logreg-summary'"):
        make_detector("logreg")
    with pytest.raises(ValueError, match=r"Unknown detector 'svm'.*'cnn'"):
        make_detector("svm")
    with pytest.raises(ValueError, match="called 'logreg-summary'"):
        make_detector_pipeline("logreg")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"profile": "fast"}, "'profile' parameter"),
        ({"max_epochs": 0}, "'max_epochs' parameter"),
        ({"warm_start": "yes"}, "'warm_start' parameter"),
    ],
)
def test_parameter_validation(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        make_detector("cnn", **kwargs)


def test_leaderboard_profile_builds_every_default_detector():
    from sksiam.experiments import LEADERBOARD_DETECTORS, PROFILES
    from sksiam.experiments._leaderboard import _tunes

    profile = PROFILES["leaderboard"]
    assert profile.inner_folds == 3
    for name in LEADERBOARD_DETECTORS:
        est = make_detector(name, "leaderboard", random_state=1)
        params = est.get_params()
        for key, value in profile.detectors.get(name, {}).items():
            if key in params:  # rocket's kernel count sits on its first step
                assert params[key] == value, (name, key)
    assert make_detector("cnn", "leaderboard").max_epochs == 2
    assert make_detector("rocket", "leaderboard").steps[0][1].num_kernels == 2000
    # The networks and ensembles get no tuned threshold; the rest do.
    tuned = {n for n in LEADERBOARD_DETECTORS if _tunes(profile, n, None)}
    assert tuned == {
        "hgb-summary",
        "logreg-summary",
        "rocket",
        "context",
        "context-skill",
        "recommended",
    }
