"""The recommended detector and the side-feature detectors of the one factory."""

import io as _io

import joblib
import numpy as np
import pytest
from sklearn.base import clone

import sksiam
from sksiam import io as skio
from sksiam.compose import GestureRouter
from sksiam.experiments import (
    DETECTORS,
    make_detector,
    make_detector_pipeline,
    split_side_steps,
)
from sksiam.experiments._runner import _make_model
from sksiam.metrics import predict_proba_windows
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import WindowContext, WindowStatistics


@pytest.fixture(scope="module")
def fitted(synthetic):
    pipe = sksiam.make_detector("recommended", profile="demo")
    return pipe.fit(synthetic.frame, synthetic.frame["error"])


def test_every_new_name_builds():
    for name in DETECTORS:
        est = make_detector(name, "demo")
        assert clone(est).get_params()


def test_split_side_steps():
    steps, final = split_side_steps(make_detector("recommended"))
    assert [type(s) for s in steps] == [WindowStatistics, WindowContext]
    assert final.features is None  # learns from the side features alone
    cnn = make_detector("cnn")
    assert split_side_steps(cnn) == ([], cnn)


def test_pipeline_form_and_default_setup():
    pipe = make_detector_pipeline("recommended")
    assert sksiam.make_detector is make_detector_pipeline
    assert isinstance(pipe.steps[-1][1], GestureRouter)
    assert pipe.steps[-1][1].by is None  # one model that reads the gesture
    assert make_detector_pipeline("cnn").steps[-1][1].by == "gesture"
    assert make_detector_pipeline("recommended", "GST*").steps[-1][1].by == "gesture"
    # The ensembles' members read the gesture: one model for all, as G*T*.
    assert make_detector_pipeline("stack").steps[-1][1].by is None
    assert make_detector_pipeline("rocket").steps[-1][1].by is None
    with pytest.raises(ValueError, match="'setup' parameter of make_detector_pipe"):
        make_detector_pipeline("recommended", "G**")


def test_runner_hoists_side_steps_before_the_router():
    model = _make_model(make_detector("context"), "GST*", None, False)
    names = [type(s).__name__ for _, s in model.steps]
    assert names == ["ChannelStandardScaler", "WindowContext", "GestureRouter"]
    assert type(model.steps[-1][1].estimator).__name__ == "WindowClassifier"


def test_recommended_takes_load_jigsaws_rows(fitted, synthetic):
    proba = fitted.predict_proba(synthetic.frame)
    assert proba.shape == (len(synthetic.frame), 2)
    windows, rows = predict_proba_windows(fitted, synthetic.frame)
    assert len(windows) == len(rows) and rows.max() == len(synthetic.frame) - 1
    # It learns from the window statistics and the context (position, task,
    # gesture, skill), whose fixed categories make the context the last columns.
    stats, context = fitted.steps[-3][1], fitted.steps[-2][1]
    final = fitted.steps[-1][1].estimators_[None]
    n_context = len(context.get_feature_names_out()) - len(stats._feature_names())
    assert n_context == 1 + 2 + 15 + 3
    assert final.n_side_features_ == len(stats._feature_names()) + n_context
    names = list(context.get_feature_names_out())
    assert names[-n_context] == "position" and names[-1] == "skill=N"
    # The vote: one model reads every side feature, the other the context alone.
    vote = final.estimator_
    kinematics, context_only = (
        vote.named_estimators_["kinematics"],
        vote.named_estimators_["context"],
    )
    assert kinematics.n_features_in_ == final.n_side_features_
    assert context_only[-1].n_features_in_ == n_context
    side = np.concatenate(
        list(fitted[:-1].transform(synthetic.frame.iloc[:3])["side_features"])
    )
    np.testing.assert_allclose(
        vote.predict_proba(side),
        (
            kinematics.predict_proba(side)
            + context_only[-1].predict_proba(side[:, -n_context:])
        )
        / 2,
    )


def test_recommended_saves_and_loads(fitted, synthetic, tmp_path):
    expected = fitted.predict_proba(synthetic.frame)
    path = tmp_path / "recommended.sksiam"
    skio.save(fitted, path)
    np.testing.assert_array_equal(
        skio.load(path).predict_proba(synthetic.frame), expected
    )
    buffer = _io.BytesIO()
    joblib.dump(fitted, buffer)
    buffer.seek(0)
    np.testing.assert_array_equal(
        joblib.load(buffer).predict_proba(synthetic.frame), expected
    )


def test_recommended_streams_as_in_batch(fitted, synthetic):
    longest = int(synthetic.frame["kinematics"].map(len).to_numpy().argmax())
    row = synthetic.frame.iloc[[longest]]
    frames = row["kinematics"].iloc[0]
    # The monitor must be told the task and the operator's skill level.
    with pytest.raises(ValueError, match=r"encodes \['task', 'skill'\] as indicators"):
        list(RuntimeMonitor(fitted).replay(frames, gestures=["G1"] * len(frames)))
    context = {"task": row["task"].iloc[0], "skill": row["skill"].iloc[0]}
    monitor = RuntimeMonitor(fitted, context=context)
    events = list(
        monitor.replay(frames, gestures=[row["gesture"].iloc[0]] * len(frames))
    )
    batch, _ = predict_proba_windows(fitted, row)
    np.testing.assert_allclose(
        [e.probability for e in events], batch[:, 1], rtol=1e-6, atol=1e-6
    )


@pytest.mark.parametrize("name", ["vote", "stack", "rocket"])
def test_ensembles_and_rocket_fit_the_rows_as_they_are(name, synthetic):
    if name == "rocket":
        pytest.importorskip("sktime")
    pipe = make_detector_pipeline(name, "G*T*", profile="demo")
    X, y = synthetic.frame, synthetic.frame["error"]
    proba, rows = predict_proba_windows(pipe.fit(X, y), X)
    assert proba.shape == (len(rows), 2) and set(rows) == set(range(len(X)))
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    # Every member gets the rows' windows (and the context where it reads it).
    final = pipe.steps[-1][1].estimators_[None]
    if name == "rocket":
        assert final.n_side_features_ > 84  # 84 kernel features and the context
    else:
        assert [n for n, _ in make_detector(name).estimators] == final.names_
    # They stream in the monitor as in batch: the members' WindowContext
    # counts the windows of the gesture instance (the task comes as context).
    longest = int(X["kinematics"].map(len).to_numpy().argmax())
    row = X.iloc[[longest]]
    frames = row["kinematics"].iloc[0]
    monitor = RuntimeMonitor(pipe, context={"task": row["task"].iloc[0]})
    events = list(monitor.replay(frames, gestures=row["gesture"].iloc[0]))
    batch, _ = predict_proba_windows(pipe, row)
    assert len(events) == len(batch) > 1
    np.testing.assert_allclose(
        [e.probability for e in events], batch[:, 1], rtol=1e-6, atol=1e-6
    )
    with pytest.raises(ValueError, match=r"encodes \['task'"):
        RuntimeMonitor(pipe)


def test_recommended_through_sksiam_monitor(fitted, synthetic, tmp_path, capsys):
    import json

    from sksiam.cli import main
    from sksiam.utils import KINEMATICS_FEATURE_NAMES

    longest = int(synthetic.frame["kinematics"].map(len).to_numpy().argmax())
    row = synthetic.frame.iloc[[longest]]
    frames = row["kinematics"].iloc[0]
    gesture, task, skill = row[["gesture", "task", "skill"]].iloc[0]
    path = tmp_path / "trial.csv"
    lines = [",".join(["gesture", *KINEMATICS_FEATURE_NAMES])]
    lines += [",".join([gesture, *(f"{v:.17g}" for v in f)]) for f in frames]
    path.write_text("\n".join(lines) + "\n")
    model = skio.save(fitted, tmp_path / "recommended.skm")
    argv = ["monitor", "--model", str(model), "--task", task, str(path)]
    assert main([*argv, "--context", f"skill={skill}"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    monitor = RuntimeMonitor(fitted, context={"task": task, "skill": skill})
    events = list(monitor.replay(frames, gestures=[gesture] * len(frames)))
    assert len(records) == len(events) > 0
    np.testing.assert_allclose(
        [r["probability"] for r in records], [e.probability for e in events], atol=1e-6
    )
    # Without the skill level the command stops at once, naming what to give.
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "'skill'" in err and "--context KEY=VALUE" in err
