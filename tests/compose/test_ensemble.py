"""WindowVotingClassifier and WindowStackingClassifier: ensembles on windows."""

import numpy as np
import pytest
from joblib import parallel_config
from sklearn.base import clone
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.frozen import FrozenEstimator
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import roc_auc_score
from sklearn.model_selection import GridSearchCV, KFold, cross_val_score
from sklearn.pipeline import make_pipeline

from sksiam.classification import (
    BaseWindowClassifier,
    TrivialWindowClassifier,
    WindowClassifier,
    aggregate_rows,
)
from sksiam.compose import (
    GestureRouter,
    WindowStackingClassifier,
    WindowVotingClassifier,
)
from sksiam.datasets import make_surgical_kinematics
from sksiam.io import load, save
from sksiam.metrics import predict_proba_windows, window_roc_auc_scorer
from sksiam.model_selection import LeaveOneSupertrialOut
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
    WindowContext,
)
from sksiam.utils import SIDE_FEATURES, add_side_features, window_rows


def _windowing(stride=5):
    return [EulerFeatures(), Downsample(2), SlidingWindows(10, stride)]


@pytest.fixture(scope="module")
def data():
    """Synthetic rows (3 supertrials), raw and windowed."""
    X, y = make_surgical_kinematics(
        3, 3, tasks=("Suturing",), return_X_y=True, random_state=0
    )
    Xw = make_pipeline(*_windowing(), ChannelStandardScaler()).fit_transform(X)
    return X, Xw, np.asarray(y)


def _cheap():
    """Two quick members with some skill."""
    return [
        ("summary", WindowClassifier(features="summary")),
        ("flat", WindowClassifier()),
    ]


def _members():
    return [
        ("summary", WindowClassifier(features="summary")),
        ("prior", TrivialWindowClassifier()),
        (
            "hgb",
            WindowClassifier(
                HistGradientBoostingClassifier(max_iter=20, random_state=0),
                features="summary",
            ),
        ),
    ]


# ------------------------------------------------------------------- voting


def test_voting_is_the_weighted_mean_of_the_members(data):
    _, Xw, y = data
    weights = [2.0, 1.0, 3.0]
    vote = WindowVotingClassifier(_members(), weights=weights).fit(Xw, y)
    probas = [clone(est).fit(Xw, y).predict_proba_windows(Xw) for _, est in _members()]
    expected = sum(w * p for w, p in zip(weights, probas, strict=True)) / sum(weights)
    np.testing.assert_allclose(vote.predict_proba_windows(Xw), expected)
    np.testing.assert_array_equal(vote.predict_windows(Xw), expected.argmax(axis=1))
    for aggregate in ["mean", "majority", "any"]:
        vote.set_params(aggregate=aggregate)  # read at predict time only
        rows = aggregate_rows(expected, window_rows(Xw), len(Xw), aggregate)
        np.testing.assert_allclose(vote.predict_proba(Xw), rows)
        np.testing.assert_array_equal(vote.predict(Xw), rows.argmax(axis=1))
    assert list(vote.named_estimators_) == ["summary", "prior", "hgb"]


def test_voting_of_pipelines_and_a_router(data):
    X, _, y = data
    members = [
        ("pipe", make_pipeline(*_windowing(), WindowClassifier(features="summary"))),
        (
            "router",
            make_pipeline(
                *_windowing(),
                GestureRouter(WindowClassifier(features="summary"), by="gesture"),
            ),
        ),
    ]
    vote = WindowVotingClassifier(members).fit(X, y)
    probas = [predict_proba_windows(clone(e).fit(X, y), X)[0] for _, e in members]
    np.testing.assert_allclose(vote.predict_proba_windows(X), np.mean(probas, axis=0))
    # the members cut the windows: the ensemble tells scorers which they are
    proba, rows = predict_proba_windows(vote, X)
    Xw = make_pipeline(*_windowing()).fit_transform(X)
    np.testing.assert_array_equal(rows, window_rows(Xw))
    assert window_roc_auc_scorer(vote, X, y) == roc_auc_score(y[rows], proba[:, 1])


def test_members_must_cut_the_same_windows(data):
    X, _, y = data
    vote = WindowVotingClassifier(
        [
            ("five", make_pipeline(*_windowing(5), TrivialWindowClassifier())),
            ("three", make_pipeline(*_windowing(3), TrivialWindowClassifier())),
        ]
    ).fit(X, y)
    with pytest.raises(ValueError, match="member 'three' cuts .* but member 'five'"):
        vote.predict_proba_windows(X)
    stack = WindowStackingClassifier(vote.estimators)
    with pytest.raises(ValueError, match="member 'three' cuts .* held-out rows"):
        stack.fit(X, y)


def test_set_params_reaches_members_and_clone_keeps_them():
    vote = WindowVotingClassifier(_members())
    params = vote.get_params()
    assert params["hgb__estimator__max_iter"] == 20
    assert params["summary"] is vote.estimators[0][1]
    vote.set_params(
        hgb__estimator__max_iter=5, prior=TrivialWindowClassifier("majority")
    )
    assert vote.named_estimators.hgb.estimator.max_iter == 5
    assert vote.named_estimators.prior.strategy == "majority"
    twin = clone(vote)
    assert twin.get_params()["hgb__estimator__max_iter"] == 5
    assert twin.estimators[0][1] is not vote.estimators[0][1]
    stack = WindowStackingClassifier(_members(), final_estimator=LogisticRegression())
    stack.set_params(final_estimator__C=0.5, summary="drop")
    assert stack.get_params()["final_estimator__C"] == 0.5
    assert stack.named_estimators.summary == "drop"


def test_drop_and_grid_search_over_members(data):
    _, Xw, y = data
    vote = WindowVotingClassifier(_members(), weights=[1, 1, 1])
    vote.set_params(prior="drop").fit(Xw, y)
    assert vote.names_ == ["summary", "hgb"]
    search = GridSearchCV(
        WindowVotingClassifier(_members()[:2]),
        {"weights": [[1, 0], [1, 1]]},
        cv=LeaveOneSupertrialOut(),
        scoring=window_roc_auc_scorer,
    ).fit(Xw, y)
    # the trivial member alone has no skill: weighing it out scores at least as well
    assert search.best_params_ == {"weights": [1, 0]}


# ----------------------------------------------------------------- stacking

_FITS = []


class _SupertrialRecorder(BaseWindowClassifier):
    """Logs the supertrials of every fit; answers them as a bit mask per window."""

    def __init__(self, aggregate="mean"):
        self.aggregate = aggregate

    def fit(self, X, y):
        self.seen_ = sorted(int(s) for s in set(X["supertrial"]))
        _FITS.append(self.seen_)
        return super().fit(X, y)

    def _fit_windows(self, windows, y, rows):
        return self

    def _predict_proba_windows(self, windows):
        p = np.full(len(windows), sum(2 ** (s - 1) for s in self.seen_) / 8)
        return np.column_stack([1 - p, p])


class _MetaRecorder(LogisticRegression):
    def fit(self, X, y):
        self.meta_seen_ = np.array(X)
        return super().fit(X, y)


def test_stacking_out_of_fold_windows_never_saw_their_supertrial(data):
    _, Xw, y = data
    _FITS.clear()
    stack = WindowStackingClassifier(
        [
            ("rec", _SupertrialRecorder()),
            ("summary", WindowClassifier(features="summary")),
        ],
        final_estimator=_MetaRecorder(),
    ).fit(Xw, y)
    # one fit per inner fold (LeaveOneSupertrialOut: 3), then one on all rows
    assert _FITS == [[2, 3], [1, 3], [1, 2], [1, 2, 3]]
    assert stack.named_estimators_.rec.seen_ == [1, 2, 3]
    supertrial = Xw["supertrial"].to_numpy()[window_rows(Xw)]
    mask = np.rint(stack.final_estimator_.meta_seen_[:, 0] * 8).astype(int)
    # every window's meta feature comes from the model of all other supertrials
    np.testing.assert_array_equal(mask, 7 - 2 ** (supertrial - 1))
    assert stack.final_estimator_.meta_seen_.shape == (len(supertrial), 2)


def test_stacking_equals_its_recipe(data):
    _, Xw, y = data
    members = _cheap()
    stack = WindowStackingClassifier(members).fit(Xw, y)
    rows = window_rows(Xw)
    meta = np.zeros((len(rows), len(members)))
    for train, test in LeaveOneSupertrialOut().split(Xw):
        in_test = np.isin(rows, test)
        for j, (_, est) in enumerate(members):
            fitted = clone(est).fit(Xw.iloc[train], y[train])
            meta[in_test, j] = fitted.predict_proba_windows(Xw.iloc[test])[:, 1]
    final = LogisticRegression().fit(meta, y[rows])
    np.testing.assert_allclose(stack.final_estimator_.coef_, final.coef_)
    refit = [clone(e).fit(Xw, y).predict_proba_windows(Xw)[:, 1] for _, e in members]
    expected = final.predict_proba(np.column_stack(refit))
    np.testing.assert_allclose(stack.predict_proba_windows(Xw), expected)
    np.testing.assert_allclose(
        stack.predict_proba(Xw), aggregate_rows(expected, rows, len(Xw))
    )


def test_stacking_passes_side_features_on(data):
    _, Xw, y = data
    rng = np.random.RandomState(0)
    side = [rng.normal(size=(len(k), 3)) for k in Xw["kinematics"]]
    Xs = add_side_features(Xw, side)
    members = [_members()[0]]
    stack = WindowStackingClassifier(members, passthrough_side=True).fit(Xs, y)
    assert stack.n_side_features_ == 3
    assert stack.final_estimator_.coef_.shape == (1, 1 + 3)
    assert stack.predict_proba_windows(Xs).shape == (sum(map(len, side)), 2)
    with pytest.raises(ValueError, match="passthrough_side=True.*no side"):
        clone(stack).fit(Xw, y)
    with pytest.raises(ValueError, match="carries 0 side features"):
        stack.predict(Xw)
    assert WindowStackingClassifier(members).fit(Xs, y).n_side_features_ == 0


def test_multiclass_stacking_keeps_every_column(data):
    _, Xw, _ = data
    y3 = Xw["gesture"].to_numpy()
    stack = WindowStackingClassifier(_members()[:2], cv=3).fit(Xw, y3)
    assert stack.final_estimator_.n_features_in_ == 2 * len(stack.classes_)
    assert set(stack.predict(Xw)) <= set(stack.classes_)


@pytest.mark.parametrize("Ensemble", [WindowVotingClassifier, WindowStackingClassifier])
def test_cross_val_score_per_window_with_loso(data, Ensemble):
    _, Xw, y = data
    scores = cross_val_score(
        Ensemble(_cheap()),
        Xw,
        y,
        cv=LeaveOneSupertrialOut(),
        scoring=window_roc_auc_scorer,
    )
    assert scores.shape == (3,) and (scores > 0.6).all()


def test_stacking_is_reproducible(data):
    _, Xw, y = data
    stack = WindowStackingClassifier(
        _cheap(), cv=KFold(3, shuffle=True, random_state=0)
    )
    first = clone(stack).fit(Xw, y).predict_proba_windows(Xw)
    np.testing.assert_array_equal(
        clone(stack).fit(Xw, y).predict_proba_windows(Xw), first
    )
    with parallel_config(backend="threading"):  # no worker processes to start
        parallel = clone(stack).set_params(n_jobs=2).fit(Xw, y)
    np.testing.assert_array_equal(parallel.predict_proba_windows(Xw), first)
    other = stack.set_params(cv=KFold(3, shuffle=True, random_state=1)).fit(Xw, y)
    assert not np.array_equal(other.predict_proba_windows(Xw), first)


# ------------------------------------------------------------------- errors


@pytest.mark.parametrize("Ensemble", [WindowVotingClassifier, WindowStackingClassifier])
def test_errors_name_the_member_or_parameter(data, Ensemble):
    _, Xw, y = data
    with pytest.raises(TypeError, match="member 'lr' \\(LogisticRegression\\)"):
        Ensemble([("lr", LogisticRegression())]).fit(Xw, y)
    with pytest.raises(ValueError, match="not unique"):
        Ensemble([("a", TrivialWindowClassifier())] * 2).fit(Xw, y)
    with pytest.raises(ValueError, match="every member of estimators is 'drop'"):
        Ensemble([("a", "drop")]).fit(Xw, y)
    with pytest.raises(ValueError, match="estimators is empty"):
        Ensemble([]).fit(Xw, y)
    with pytest.raises(ValueError, match="requires y"):
        Ensemble(_members()[:1]).fit(Xw, None)
    with pytest.raises(ValueError, match="one label per row"):
        Ensemble(_members()[:1]).fit(Xw, y[:-1])


def test_voting_errors(data):
    _, Xw, y = data
    with pytest.raises(ValueError, match="weights has 1 entries but there are 3"):
        WindowVotingClassifier(_members(), weights=[1]).fit(Xw, y)
    with pytest.raises(ValueError, match="not all zero"):
        WindowVotingClassifier(_members()[:2], weights=[0, 0]).fit(Xw, y)
    other = TrivialWindowClassifier().fit(Xw, np.where(y == 1, 2, 0))
    members = [("frozen", FrozenEstimator(other)), ("prior", TrivialWindowClassifier())]
    with pytest.raises(ValueError, match="member 'frozen' has classes_ \\[0, 2\\]"):
        WindowVotingClassifier(members).fit(Xw, y)


def test_stacking_errors(data):
    X, Xw, y = data
    rows = np.arange(len(y))
    with pytest.raises(ValueError, match="partition"):
        WindowStackingClassifier(_members()[:1], cv=[(rows[:50], rows[50:100])]).fit(
            Xw, y
        )
    one_class = np.flatnonzero(y == 0)
    cv = [
        (one_class, np.setdiff1d(rows, one_class)),
        (np.setdiff1d(rows, one_class), one_class),
    ]
    # Named before any member is fitted (a logistic regression would stop on
    # the one class with scikit-learn's message, naming neither fold nor key).
    with pytest.raises(ValueError, match=r"inner fold 0 of cv hold the classes \[0\]"):
        WindowStackingClassifier([("summary", TrivialWindowClassifier())], cv=cv).fit(
            Xw, y
        )
    router = GestureRouter(WindowStackingClassifier(_members()[:1], cv=cv), by="task")
    with pytest.raises(ValueError, match=r"GestureRouter, the model of key 'Suturing'"):
        router.fit(Xw, y)
    with pytest.raises(ValueError, match="LeaveOneSupertrialOut needs the supertrial"):
        WindowStackingClassifier(_members()[:1]).fit(list(Xw["kinematics"]), y)


@pytest.mark.parametrize("Ensemble", [WindowVotingClassifier, WindowStackingClassifier])
def test_any_aggregation_flags_a_row_by_its_erroneous_windows(Ensemble):
    rng = np.random.RandomState(0)
    X = [rng.normal(size=(3, 2, 5)) + i % 2 for i in range(20)]
    labels = np.where(np.arange(20) % 2, "normal", "erroneous")
    cv = [
        (np.flatnonzero(np.arange(20) % 4 != k), np.flatnonzero(np.arange(20) % 4 == k))
        for k in range(4)
    ]
    kwargs = {"cv": cv} if Ensemble is WindowStackingClassifier else {}
    members = [("a", WindowClassifier()), ("b", WindowClassifier(features="summary"))]
    ens = Ensemble(members, aggregate="any", **kwargs)
    with pytest.raises(ValueError, match="pos_label=1 is not among the classes"):
        ens.fit(X, labels).predict(X[:1])
    ens.set_params(pos_label="erroneous").fit(X, labels)
    mix = [np.concatenate([X[1][:2], X[0][:1]])]  # two normal windows, one not
    windows = ens.predict_proba_windows(mix)
    np.testing.assert_allclose(ens.predict_proba(mix)[0, 0], windows[:, 0].max())
    assert (ens.predict_windows(mix) == "erroneous").any()
    assert ens.predict(mix).tolist() == ["erroneous"]


# ---------------------------------------------------------------- streaming


def _streamed(stream, X, rows):
    """`stream`'s window probabilities of `rows` of X, one window at a time."""
    out = []
    for i in rows:
        row = X.iloc[i]
        stack = row["kinematics"]
        side = row.get(SIDE_FEATURES)
        context = {"task": row["task"], "gesture": row["gesture"]}
        for k in range(len(stack)):
            out.append(
                stream.push(
                    stack[k : k + 1],
                    None if side is None else side[k : k + 1],
                    new_instance=k == 0,
                    context=context,
                )[0]
            )
    return np.array(out)


@pytest.mark.parametrize("Ensemble", [WindowVotingClassifier, WindowStackingClassifier])
def test_stream_equals_batch_over_instances(data, Ensemble):
    _, Xw, y = data
    rng = np.random.RandomState(0)
    Xs = add_side_features(Xw, [rng.normal(size=(len(k), 2)) for k in Xw["kinematics"]])
    members = [
        ("summary", WindowClassifier(features="summary")),
        # Counts the windows of each gesture instance: state the stream keeps.
        (
            "context",
            make_pipeline(
                WindowContext(indicators=("gesture",)),
                WindowClassifier(
                    HistGradientBoostingClassifier(max_iter=20, random_state=0),
                    features=None,
                ),
            ),
        ),
    ]
    params = {"passthrough_side": True} if Ensemble is WindowStackingClassifier else {}
    model = Ensemble(members, **params).fit(Xs, y)
    rows = np.argsort(Xs["kinematics"].map(len).to_numpy())[-4:]  # the longest
    expected = model.predict_proba_windows(Xs.iloc[rows])
    stream = model.stream()
    stream.check_context({"task": "Suturing", "gesture": None})
    np.testing.assert_allclose(_streamed(stream, Xs, rows), expected, rtol=1e-6)
    stream.reset()
    np.testing.assert_allclose(
        _streamed(stream, Xs, rows[:1]),
        expected[: len(Xs["kinematics"].iloc[rows[0]])],
        rtol=1e-6,
    )
    with pytest.raises(ValueError, match=r"WindowContext encodes \['gesture'\]"):
        model.stream().check_context({"task": "Suturing"})
    if Ensemble is WindowStackingClassifier:
        with pytest.raises(ValueError, match="1 side features.*fitted with 2"):
            stream.push(
                Xs["kinematics"].iloc[0][:1],
                np.zeros((1, 1)),
                new_instance=True,
                context={"gesture": "G1"},
            )


def test_a_member_that_cuts_its_own_windows_does_not_stream(data):
    X, _, y = data
    vote = WindowVotingClassifier(
        [("pipe", make_pipeline(*_windowing(), WindowClassifier(features="summary")))]
    ).fit(X, y)
    with pytest.raises(ValueError, match=r"own windows \(step 'slidingwindows'\)"):
        vote.stream()


# ----------------------------------------------------------------------- io


@pytest.mark.parametrize("Ensemble", [WindowVotingClassifier, WindowStackingClassifier])
def test_safe_model_file_round_trip(data, Ensemble, tmp_path):
    X, _, y = data
    # HistGradientBoosting's fitted trees once (voting), cheap members for stacking
    second = _members()[2 if Ensemble is WindowVotingClassifier else 1]
    members = [
        (name, make_pipeline(*_windowing(), ChannelStandardScaler(), est))
        for name, est in [_members()[0], second]
    ]
    model = Ensemble(members).fit(X, y)
    save(model, tmp_path / "ensemble.skm")
    loaded = load(tmp_path / "ensemble.skm")
    assert type(loaded) is Ensemble and loaded.names_ == model.names_
    np.testing.assert_array_equal(
        loaded.predict_proba_windows(X), model.predict_proba_windows(X)
    )
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))
