"""Tests of evaluate_end_to_end in monitor mode and of the recall threshold."""

import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.pipeline import make_pipeline

from sksiam import cli
from sksiam.classification import TrivialWindowClassifier, WindowClassifier
from sksiam.compose import CrossFitScores, UnknownKeyWarning, WindowVotingClassifier
from sksiam.datasets import make_surgical_kinematics
from sksiam.experiments import evaluate_end_to_end, format_end_to_end, make_detector
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import InstanceHistory, WindowContext, WindowStatistics

# Gestures present in every synthetic trial, so every fold has their detectors.
COMMON = ["G2", "G3", "G4", "G6"]
MAJORITY = TrivialWindowClassifier(strategy="majority")


@pytest.fixture(scope="module")
def bunch():
    # Three supertrials: each outer fold's training trials hold two, enough
    # for the inner leave-one-supertrial-out of threshold="recall".
    return make_surgical_kinematics(
        n_surgeons=2, n_trials=3, tasks="Suturing", random_state=0
    )


def context_detector():
    hgb = HistGradientBoostingClassifier(max_iter=10, random_state=0)
    return make_pipeline(
        WindowContext(indicators=("task", "gesture")),
        WindowClassifier(hgb, features=None),
    )


class SpyWindowClassifier(WindowClassifier):
    """Records the trials of every fit (the rows carry the trial column)."""

    seen = []

    def fit(self, X, y):
        SpyWindowClassifier.seen.append(frozenset(X["trial"]))
        return super().fit(X, y)


def oracle_gestures(bunch, trial, gestures, other="other"):
    """The gesture of every frame of a trial, from the labelled instances."""
    out = np.full(len(bunch.trials[trial]), other, dtype=object)
    rows = bunch.frame[
        (bunch.frame.trial == trial) & bunch.frame.gesture.isin(gestures)
    ].sort_values("start")
    for g, s, e in zip(rows.gesture, rows.start, rows.end, strict=True):
        out[s - 1 : e] = g
    return out.tolist()


def oracle_replay(monitor, bunch, trial):
    """The events of `trial` replayed with its oracle gestures, task Suturing."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnknownKeyWarning)
        return list(
            monitor.replay(
                bunch.trials[trial],
                gestures=oracle_gestures(bunch, trial, COMMON),
                context={"task": "Suturing"},
            )
        )


def test_monitor_mode_is_a_replay_of_the_fitted_pipeline(bunch):
    result = evaluate_end_to_end(
        bunch,
        detector=context_detector(),
        gesture_classifier=MAJORITY,
        gestures=COMMON,
        return_models=True,
    )
    assert result.params["mode"] == "monitor"
    assert result.params["detector"] == "WindowContext+WindowClassifier"
    w = result.windows
    trial = w.loc[w.fold == 2, "trial"].iloc[0]
    ours = w[w.trial == trial]
    # Its WindowContext encodes the task: the monitor must be told it.
    with pytest.raises(ValueError, match=r"encodes \['task'\] as indicators"):
        RuntimeMonitor(result.models[1])
    monitor = RuntimeMonitor(result.models[1], context={"task": "Suturing"})
    oracle = oracle_replay(monitor, bunch, trial)
    predicted = list(monitor.replay(bunch.trials[trial], context={"task": "Suturing"}))
    # Same windows as stream_windows, same probabilities, frame by frame.
    assert [e.end_frame for e in oracle] == ours["end_frame"].tolist()
    np.testing.assert_allclose(
        [e.probability for e in oracle], ours["proba_oracle"], equal_nan=True
    )
    np.testing.assert_allclose(
        [e.probability for e in predicted], ours["proba_predicted"], equal_nan=True
    )
    assert [e.gesture for e in predicted] == ours["predicted_gesture"].tolist()
    # Oracle `other` windows reach no detector: NaN, no alarm.
    routed_by = np.array([e.gesture for e in oracle], dtype=object)
    assert (routed_by == "other").any()
    assert np.isnan(ours["proba_oracle"].to_numpy()[routed_by == "other"]).all()
    assert not ours["alarm_oracle"].to_numpy()[routed_by == "other"].any()
    model = result.models[1]
    assert model[-1].keys_ == COMMON
    assert [name for name, _ in model.steps][-2:] == ["windowcontext", "detect"]


def test_an_ensemble_with_side_steps_in_its_members_runs_in_monitor_mode(bunch):
    # In the windows path each stream window would be a row of its own, and
    # the member's WindowContext would count every window as the first of
    # its instance; in monitor mode the members stream as in batch.
    vote = WindowVotingClassifier(
        [("context", context_detector()), ("plain", WindowClassifier())]
    )
    result = evaluate_end_to_end(
        bunch,
        detector=vote,
        gesture_classifier=MAJORITY,
        gestures=COMMON,
        return_models=True,
    )
    assert result.params["mode"] == "monitor"
    assert result.params["detector"] == "WindowVotingClassifier"
    w = result.windows
    trial = w.loc[w.fold == 1, "trial"].iloc[0]
    monitor = RuntimeMonitor(result.models[0], context={"task": "Suturing"})
    events = oracle_replay(monitor, bunch, trial)
    np.testing.assert_allclose(
        [e.probability for e in events],
        w.loc[w.trial == trial, "proba_oracle"],
        equal_nan=True,
    )


def test_monitor_mode_with_history_and_scores_runs_every_setup(bunch):
    hgb = HistGradientBoostingClassifier(max_iter=5, random_state=0)
    history = make_pipeline(
        WindowStatistics(stats=("mean", "path")),
        InstanceHistory(),
        WindowContext(),
        WindowClassifier(hgb, features=None),
    )
    scores = make_pipeline(
        CrossFitScores(WindowClassifier()),
        InstanceHistory(last=1),
        WindowClassifier(hgb, features=None),
    )
    for setup, detector in (("GSTS", history), ("G*T*", history), ("GST*", scores)):
        result = evaluate_end_to_end(
            bunch,
            detector=detector,
            gesture_classifier=MAJORITY,
            setup=setup,
            gestures=COMMON,
        )
        assert result.params["mode"] == "monitor"
        p = result.windows["proba_oracle"].to_numpy()
        ends_in = result.windows["gesture"].to_numpy()
        assert np.isfinite(p[ends_in != "other"]).mean() > 0.9
        if setup == "G*T*":
            np.testing.assert_array_equal(p, result.windows["proba_predicted"])


def test_recall_threshold_comes_from_training_trials_only(bunch):
    SpyWindowClassifier.seen = []
    hgb = HistGradientBoostingClassifier(max_iter=10, random_state=0)
    detector = make_pipeline(WindowContext(), SpyWindowClassifier(hgb, features=None))
    result = evaluate_end_to_end(
        bunch,
        detector=detector,
        gesture_classifier=MAJORITY,
        gestures=COMMON,
        threshold="recall",
        alarm_recall=0.75,
    )
    w = result.windows
    test_trials = {f: set(g.trial) for f, g in w.groupby("fold")}
    every = set(w.trial)
    # Per fold: the outer fit on its training trials (one per gesture key),
    # then an inner fit per inner fold, never on the fold's test trials.
    inner = result.inner_folds
    for fold, test in test_trials.items():
        rows = inner[inner.fold == fold]
        assert len(rows) == 2  # two training supertrials
        for tr, va in zip(rows.train_trials, rows.validation_trials, strict=True):
            assert not (set(tr) | set(va)) & test
            assert set(tr) | set(va) == every - test and not set(tr) & set(va)
        seen_inner = set(
            result.inner_instances.loc[result.inner_instances.fold == fold, "trial"]
        )
        assert not seen_inner & test
    assert SpyWindowClassifier.seen, "the spy was never fitted"
    folds_of_fits = [
        [f for f, test in test_trials.items() if not seen & test]
        for seen in SpyWindowClassifier.seen
    ]
    # Every fit saw trials of one fold's training side only.
    assert all(folds_of_fits)
    # The threshold: the largest value 75% of the inner erroneous instances reach.
    for fold, t in result.per_fold.set_index("fold")["threshold"].items():
        m = result.inner_instances.loc[
            result.inner_instances.fold == fold, "max_proba"
        ].to_numpy()
        assert (m >= t).mean() >= 0.75
        assert (m > t).mean() < 0.75
    per_fold = result.per_fold
    assert (per_fold["inner_recall"] >= 0.75).all()
    inner_i = result.inner_instances
    np.testing.assert_array_equal(
        inner_i["reaches_threshold"],
        inner_i["max_proba"]
        >= inner_i["fold"].map(per_fold.set_index("fold")["threshold"]),
    )
    # The alarms use each fold's own threshold.
    thr = w["fold"].map(per_fold.set_index("fold")["threshold"])
    np.testing.assert_array_equal(
        w["alarm_oracle"], w["proba_oracle"].fillna(-1) >= thr
    )
    assert result.params["threshold"] == "recall"
    assert "for recall 0.75" in format_end_to_end(result)


def test_recall_threshold_of_plain_detectors(bunch):
    result = evaluate_end_to_end(
        bunch,
        detector=WindowClassifier(),
        gesture_classifier=MAJORITY,
        setup="G*T*",
        gestures=COMMON,
        threshold="recall",
    )
    assert result.params["mode"] == "windows"
    assert (result.per_fold["inner_recall"] >= 0.8).all()
    assert (result.inner_instances["instance"] >= 0).all()
    assert set(result.inner_folds["unscored"]) == {0}


def test_recall_needs_two_training_supertrials():
    small = make_surgical_kinematics(
        n_surgeons=2, n_trials=2, tasks="Suturing", random_state=0
    )
    with pytest.raises(ValueError, match="needs two supertrials"):
        evaluate_end_to_end(
            small,
            detector=WindowClassifier(),
            gesture_classifier=MAJORITY,
            setup="G*T*",
            threshold="recall",
        )
    for bad in ({"threshold": "f1"}, {"threshold": 1.5}, {"alarm_recall": 0.0}):
        with pytest.raises(ValueError, match="threshold|alarm_recall"):
            evaluate_end_to_end(small, detector=WindowClassifier(), **bad)


def test_plain_pipelines_keep_the_windows_path(bunch):
    result = evaluate_end_to_end(
        bunch,
        detector=make_pipeline(WindowClassifier()),
        gesture_classifier=MAJORITY,
        setup="G*T*",
    )
    assert result.params["mode"] == "windows"
    assert result.params["threshold"] == 0.5
    assert "threshold" not in result.per_fold.columns


def test_profile_detector_in_monitor_mode():
    small = make_surgical_kinematics(
        n_surgeons=2, n_trials=2, tasks="Suturing", random_state=0
    )
    result = evaluate_end_to_end(
        small,
        detector=make_detector("context", "demo"),
        gesture_classifier=MAJORITY,
        gestures=COMMON,
    )
    assert result.params["mode"] == "monitor"
    assert 0 <= result.summary["f1_oracle"] <= 1


def test_command_with_a_side_feature_detector(tmp_path, capsys):
    args = ["end-to-end", "--synthetic", "--tasks", "Suturing", "--gestures"]
    args += [",".join(COMMON), "--detector", "context", "--profile", "demo"]
    args += ["--gesture-epochs", "1", "--threshold", "recall"]
    args += ["--alarm-recall", "0.7", "--out", str(tmp_path)]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "monitor mode" in out and "for recall 0.7" in out
    per_fold = pd.read_csv(tmp_path / "end_to_end_per_fold.csv")
    assert (per_fold["inner_recall"] >= 0.7).all()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--threshold", "f1"], "argument --threshold: must be a probability"),
        (["--threshold", "1.5"], "argument --threshold: must be a probability"),
        (["--alarm-recall", "0"], "argument --alarm-recall: must be in (0, 1]"),
        (["--detector", "svm"], "argument --detector: invalid choice"),
    ],
)
def test_command_bad_threshold_is_a_usage_error(extra, message, capsys):
    assert cli.main(["end-to-end", "--synthetic", *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: sksiam end-to-end ") and "Traceback" not in err
    assert message in err.strip().splitlines()[-1]


def test_command_help_documents_every_option(capsys):
    try:
        code = cli.main(["end-to-end", "--help"])
    except SystemExit as exc:
        code = exc.code
    assert code in (0, None)
    text = capsys.readouterr().out
    for option in ("--threshold", "--alarm-recall", "--profile", "--epochs"):
        assert option in text
    assert "recall" in text and "make_detector" in text


def test_gesture_indicators_use_predicted_gestures_without_routing(bunch):
    # G*T* does not route, but the detector's context reads the gesture: the
    # "predicted" figures take it from the gesture classifier (here one that
    # always says the most frequent gesture), the oracle ones from the labels.
    result = evaluate_end_to_end(
        bunch,
        detector=context_detector(),
        gesture_classifier=MAJORITY,
        setup="G*T*",
        gestures=COMMON,
        return_models=True,
    )
    assert result.params["gesture_classifier"] == "TrivialWindowClassifier"
    w = result.windows
    # The majority gesture of each fold's training windows, for every window.
    assert w.groupby("fold")["predicted_gesture"].nunique().eq(1).all()
    oracle, predicted = w["proba_oracle"].to_numpy(), w["proba_predicted"].to_numpy()
    assert not np.allclose(oracle, predicted, equal_nan=True)
    assert 0 < result.summary["gesture_accuracy"] < 1
    trial = w.loc[w.fold == 1, "trial"].iloc[0]
    events = list(
        RuntimeMonitor(result.models[0], context={"task": "Suturing"}).replay(
            bunch.trials[trial], context={"task": "Suturing"}
        )
    )
    assert {e.gesture_source for e in events} == {"predicted"}
    np.testing.assert_allclose(
        [e.probability for e in events], w.loc[w.trial == trial, "proba_predicted"]
    )
