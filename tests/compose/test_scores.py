"""Tests of CrossFitScores: cross-fitted window scores as a side feature."""

import joblib
import numpy as np
import pytest
from _checks import assert_row_streams_as_batch
from sklearn.base import clone
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.model_selection import KFold, StratifiedKFold, cross_val_score
from sklearn.pipeline import make_pipeline

from sksiam.classification import (
    BaseWindowClassifier,
    TrivialWindowClassifier,
    WindowClassifier,
)
from sksiam.compose import CrossFitScores, GestureRouter
from sksiam.io import load, save
from sksiam.metrics import predict_proba_windows, window_roc_auc_scorer
from sksiam.model_selection import LeaveOneSupertrialOut
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    InstanceHistory,
    SlidingWindows,
    WindowContext,
    WindowStatistics,
)
from sksiam.utils import SIDE_FEATURES


def hgb():
    return HistGradientBoostingClassifier(max_iter=10, random_state=0)


def pre_steps():
    return [
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
    ]


@pytest.fixture(scope="module")
def y(synthetic):
    return synthetic.frame["error"].to_numpy()


@pytest.fixture(scope="module")
def windowed(synthetic):
    return make_pipeline(*pre_steps()).fit_transform(synthetic.frame)


@pytest.fixture(scope="module")
def stats(windowed):
    """Windows with two side features per channel (mean, std)."""
    return WindowStatistics(stats=("mean", "std")).fit_transform(windowed)


def scores(Xt):
    """The last side feature (the score) of every window, row after row."""
    return np.concatenate([s[:, -1] for s in Xt[SIDE_FEATURES]])


def full_pipeline(detector=None, final=None):
    return make_pipeline(
        *pre_steps(),
        WindowStatistics(stats=("mean", "std")),
        CrossFitScores(detector or WindowClassifier(features="summary")),
        InstanceHistory(last=1),
        WindowContext(),
        final or WindowClassifier(hgb(), features=None),
    )


# --------------------------------------------------------------- cross-fit


def test_fit_transform_is_cross_fitted(stats, y):
    detector = WindowClassifier(features="summary")
    step = CrossFitScores(detector)
    Xt = step.fit_transform(stats, y)
    n_side = stats[SIDE_FEATURES].iloc[0].shape[1]
    assert step.n_side_in_ == n_side
    for a, b, s in zip(
        Xt[SIDE_FEATURES], stats[SIDE_FEATURES], stats["kinematics"], strict=True
    ):
        assert a.shape == (len(s), n_side + 1)
        np.testing.assert_array_equal(a[:, :-1], b)  # incoming features kept
    got = np.empty(len(stats), dtype=object)
    for train, test in LeaveOneSupertrialOut().split(stats):
        clf = clone(detector).fit(stats.iloc[train], y[train])
        proba, rows = predict_proba_windows(clf, stats.iloc[test])
        for j, i in enumerate(test):
            got[i] = proba[rows == j, 1]
    np.testing.assert_allclose(scores(Xt), np.concatenate(got), rtol=1e-6)
    # transform scores with estimator_, fitted on every row: other scores.
    full = clone(detector).fit(stats, y)
    after = step.transform(stats)
    np.testing.assert_allclose(
        scores(after), full.predict_proba_windows(stats)[:, 1], rtol=1e-6
    )
    assert not np.allclose(scores(after), scores(Xt), atol=1e-3)
    assert list(step.get_feature_names_out())[-1] == "score"
    assert len(step.get_feature_names_out()) == n_side + 1


class Recorder(BaseWindowClassifier):
    """Scores 0.5 everywhere; logs the supertrials it was fitted on and scores."""

    log = []

    def __init__(self, aggregate="mean"):
        self.aggregate = aggregate

    def fit(self, X, y):
        self.seen_ = frozenset(X["supertrial"])
        return super().fit(X, y)

    def predict_proba_windows(self, X):
        Recorder.log.append((self.seen_, list(X["supertrial"])))
        return super().predict_proba_windows(X)

    def _fit_windows(self, windows, y, rows):
        return self

    def _predict_proba_windows(self, windows):
        return np.full((len(windows), 2), 0.5)


@pytest.mark.parametrize("cv", [None, 3, KFold(3, shuffle=True, random_state=0)])
def test_no_leak_the_scored_row_was_never_seen(windowed, y, cv):
    X = windowed
    if cv is not None:  # a tag per row, so that the log tells every row apart
        X = windowed.assign(supertrial=[f"row{i}" for i in range(len(windowed))])
    Recorder.log = []
    CrossFitScores(Recorder(), cv=cv).fit_transform(X, y)
    scored = [r for _, rows in Recorder.log for r in rows]
    assert sorted(scored) == sorted(X["supertrial"])  # every row scored once
    for seen, rows in Recorder.log:
        assert not seen & set(rows)
        if cv is None:  # the fold model saw every other supertrial
            assert seen == set(X["supertrial"]) - set(rows)


# --------------------------------------------------------------- pipeline


class SideRecorder(WindowClassifier):
    """A WindowClassifier that keeps the side features it was fitted on."""

    def fit(self, X, y):
        self.fit_side_ = np.concatenate(list(X[SIDE_FEATURES]))
        return super().fit(X, y)


def test_pipeline_fits_on_cross_fitted_scores(synthetic, y):
    X = synthetic.frame
    pipe = full_pipeline(final=SideRecorder(hgb(), features=None)).fit(X, y)
    head, cf, tail = pipe[:5], pipe[5], pipe[6:-1]
    Xs = head.transform(X)
    cross = tail.transform(clone(cf).fit_transform(Xs, y))
    np.testing.assert_allclose(
        pipe[-1].fit_side_, np.concatenate(list(cross[SIDE_FEATURES])), rtol=1e-6
    )
    # predict scores with estimator_ (fitted on every row): in-sample scores.
    n = Xs[SIDE_FEATURES].iloc[0].shape[1]  # the score's column
    served = np.concatenate(list(pipe[:-1].transform(X)[SIDE_FEATURES]))[:, n]
    np.testing.assert_allclose(
        served, cf.estimator_.predict_proba_windows(Xs)[:, 1], rtol=1e-6
    )
    assert not np.allclose(served, pipe[-1].fit_side_[:, n], atol=1e-3)


def test_history_last_pools_only_the_score(synthetic, y):
    pipe = full_pipeline().fit(synthetic.frame, y)
    Xt = pipe[:7].transform(synthetic.frame)  # up to InstanceHistory
    n = pipe[4].n_side_in_ + len(pipe[4].get_feature_names_out())  # stats
    names = list(pipe[6].get_feature_names_out())
    assert names[-2:] == [f"mean_so_far_side{n}", f"max_so_far_side{n}"]
    for s in Xt[SIDE_FEATURES]:
        assert s.shape[1] == n + 1 + 2
        score = s[:, n]
        for k in range(len(s)):
            assert s[k, -2] == pytest.approx(score[: k + 1].mean())
            assert s[k, -1] == score[: k + 1].max()


def test_cross_val_score_runs(synthetic, y):
    # One supertrial per outer training fold: the inner folds are 3-fold.
    pipe = full_pipeline(detector=None)
    pipe.set_params(crossfitscores__cv=StratifiedKFold(3))
    got = cross_val_score(
        pipe,
        synthetic.frame,
        y,
        cv=LeaveOneSupertrialOut(),
        scoring=window_roc_auc_scorer,
        error_score="raise",
    )
    assert got.shape == (2,) and np.all((got >= 0) & (got <= 1))


# -------------------------------------------------------------- streaming


@pytest.mark.parametrize(
    "detector",
    [
        WindowClassifier(features="summary"),
        # Not a bare window classifier: the stream goes through a one-row frame
        # with the context columns the router routes by.
        GestureRouter(WindowClassifier(features="summary"), by="gesture"),
        # A pipeline whose WindowContext counts the windows of each instance.
        make_pipeline(
            WindowContext(indicators=("task",)), WindowClassifier(features="summary")
        ),
        # Such a pipeline per gesture: each key's model streams in its form.
        GestureRouter(
            make_pipeline(WindowContext(), WindowClassifier(features="summary")),
            by="gesture",
        ),
    ],
    ids=["classifier", "router", "pipeline", "router-of-pipelines"],
)
@pytest.mark.parametrize("data", ["windowed", "stats"])
def test_stream_equals_transform(request, y, detector, data):
    X = request.getfixturevalue(data)
    step = CrossFitScores(detector).fit(X, y)
    batch = step.transform(X)[SIDE_FEATURES]
    stream = step.stream()
    for i in range(0, len(X), 7):
        row = X.iloc[i]
        stack = row["kinematics"]
        context = {"task": row["task"], "gesture": row["gesture"]}
        for k in range(len(stack)):
            side = row[SIDE_FEATURES][k : k + 1] if data == "stats" else None
            got = stream.push(
                stack[k : k + 1], side, new_instance=k == 0, context=context
            )
            np.testing.assert_allclose(got[0], batch.iloc[i][k], rtol=1e-6, atol=1e-7)


def test_router_stream_names_an_unknown_key(windowed, y):
    router = GestureRouter(WindowClassifier(features="summary"), by="gesture")
    stream = CrossFitScores(router).fit(windowed, y).stream()
    stack = windowed["kinematics"].iloc[0][:1]
    with pytest.raises(ValueError, match=r"CrossFitScores: GestureRouter: key 'G99'"):
        stream.push(stack, None, new_instance=True, context={"gesture": "G99"})
    with pytest.raises(ValueError, match=r"routes windows by \['gesture', 'task'\]"):
        CrossFitScores(
            GestureRouter(WindowClassifier(features="summary"), by=("gesture", "task"))
        ).fit(windowed, y).stream().check_context({"gesture": None})


def test_monitor_equals_batch(synthetic, y):
    X = synthetic.frame
    pipe = full_pipeline(
        final=GestureRouter(WindowClassifier(hgb(), features=None), by="gesture")
    )
    pipe.set_params(windowcontext__indicators=("task",)).fit(X, y)
    monitor = RuntimeMonitor(pipe, context={"task": X["task"].iloc[0]})
    for i in np.argsort(X["kinematics"].map(len).to_numpy())[-2:]:  # the longest
        assert len(assert_row_streams_as_batch(monitor, pipe, X.iloc[[i]])) > 1


# ----------------------------------------------------------------- errors


def test_errors(windowed, stats, y):
    step = CrossFitScores(WindowClassifier(features="summary"))
    with pytest.raises(ValueError, match="needs y"):
        step.fit_transform(windowed)
    with pytest.raises(ValueError, match="needs y"):
        step.fit(windowed)
    one_fold = [(np.arange(40), np.arange(40, len(windowed)))]
    with pytest.raises(ValueError, match=r"partition.*40 row\(s\) are never"):
        clone(step).set_params(cv=one_fold).fit_transform(windowed, y)
    with pytest.raises(ValueError, match="pos_label=2 is not among"):
        clone(step).set_params(pos_label=2).fit_transform(windowed, y)
    with pytest.raises(ValueError, match="pos_label='yes' is not among"):
        clone(step).set_params(pos_label="yes").fit(windowed, y)
    with pytest.raises(ValueError, match="was fitted with"):
        clone(step).fit(stats, y).transform(windowed)
    with pytest.raises(ValueError, match="input_features has 1 names"):
        clone(step).fit(stats, y).get_feature_names_out(["a"])
    with pytest.raises(ValueError, match="cv"):
        clone(step).set_params(cv="loso").fit(windowed, y)


class _WeightRecorder(TrivialWindowClassifier):
    """The prior, recording the sample weights its fit was given."""

    def fit(self, X, y, sample_weight=None):
        self.weights_ = None if sample_weight is None else np.asarray(sample_weight)
        return super().fit(X, y)


def test_metadata_routing_groups_to_cv_weights_to_the_model(windowed, y):
    from sklearn import config_context
    from sklearn.exceptions import UnsetMetadataPassedError
    from sklearn.model_selection import GroupKFold

    groups = windowed["supertrial"].to_numpy() % 2
    weights = np.linspace(1.0, 2.0, len(y))
    with config_context(enable_metadata_routing=True):
        model = _WeightRecorder().set_fit_request(sample_weight=True)
        step = CrossFitScores(model, cv=GroupKFold(2))
        Xt = step.fit_transform(windowed, y, groups=groups, sample_weight=weights)
        np.testing.assert_array_equal(step.estimator_.weights_, weights)
        # Each window's score is the prior of the other group's windows.
        counts = [len(s) for s in windowed["kinematics"]]
        group, label = np.repeat(groups, counts), np.repeat(y, counts)
        for g in (0, 1):
            assert np.allclose(scores(Xt)[group == g], label[group != g].mean())
        step.fit(windowed, y, sample_weight=weights)
        np.testing.assert_array_equal(step.estimator_.weights_, weights)
        with pytest.raises(UnsetMetadataPassedError, match="sample_weight"):
            CrossFitScores(_WeightRecorder()).fit(windowed, y, sample_weight=weights)
    # Without routing, fit parameters go to the model, as before.
    step = CrossFitScores(_WeightRecorder()).fit(windowed, y, sample_weight=weights)
    np.testing.assert_array_equal(step.estimator_.weights_, weights)


def test_single_class_fold_gives_a_constant_score(windowed, y):
    # Fold 1 trains on the correct rows only, fold 2 on the erroneous ones.
    ok, bad = np.flatnonzero(y == 0), np.flatnonzero(y == 1)
    step = CrossFitScores(TrivialWindowClassifier(), cv=[(ok, bad), (bad, ok)])
    Xt = step.fit_transform(windowed, y)
    for i, s in enumerate(Xt[SIDE_FEATURES]):
        np.testing.assert_array_equal(s[:, -1], float(y[i] == 0))


# ------------------------------------------------------- params, persistence


def test_clone_and_nested_params():
    step = CrossFitScores(WindowClassifier(features="summary"), cv=3)
    params = step.get_params()
    assert params["estimator__features"] == "summary" and params["cv"] == 3
    step.set_params(estimator__aggregate="any", pos_label=0)
    assert step.estimator.aggregate == "any" and step.pos_label == 0
    twin = clone(step)
    assert twin.estimator is not step.estimator
    assert twin.estimator.get_params() == step.estimator.get_params()
    assert not hasattr(twin, "estimator_")


def test_save_load_and_joblib(synthetic, y, tmp_path):
    X = synthetic.frame
    pipe = full_pipeline().fit(X, y)
    expected = pipe.predict_proba(X)
    save(pipe, tmp_path / "model.skm")
    np.testing.assert_array_equal(
        load(tmp_path / "model.skm").predict_proba(X), expected
    )
    joblib.dump(pipe, tmp_path / "model.joblib")
    np.testing.assert_array_equal(
        joblib.load(tmp_path / "model.joblib").predict_proba(X), expected
    )


def test_a_fold_that_cannot_be_fitted_is_named(windowed):
    from sksiam.classification import WindowClassifier
    from sksiam.compose import CrossFitScores

    # Errors in one supertrial only: its fold's training rows hold one class.
    y = (windowed["supertrial"] == 1).to_numpy().astype(int)
    with pytest.raises(
        ValueError, match=r"the model of fold \d+ of cv .*classes \[0\]"
    ):
        CrossFitScores(WindowClassifier(features="summary")).fit_transform(windowed, y)
