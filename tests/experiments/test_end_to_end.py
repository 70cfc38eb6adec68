"""Tests of the end-to-end evaluation: window labels, routing, delays, command."""

import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.metrics import balanced_accuracy_score
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.utils import Bunch

from sksiam import cli
from sksiam.classification import (
    BaseWindowClassifier,
    GestureClassifier,
    TrivialWindowClassifier,
    WindowClassifier,
)
from sksiam.datasets import load_jigsaws, make_surgical_kinematics
from sksiam.experiments import evaluate_end_to_end, format_end_to_end, stream_windows
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import (
    Downsample,
    EulerFeatures,
    SlidingWindows,
    count_windows,
)

# Windows of 4 samples every 2, one sample every 2 frames: window k covers
# frames 4k, 4k + 2, 4k + 4, 4k + 6.
TOY_PREP = Pipeline([("downsample", Downsample(2)), ("windows", SlidingWindows(4, 2))])

# (trial, supertrial, gesture, start, end (1-based, inclusive), error)
TOY_INSTANCES = [
    ("Suturing_B001", 1, "G1", 1, 5, 0),  # frames 0-4
    ("Suturing_B001", 1, "G2", 6, 13, 1),  # frames 5-12, then 13-17 unlabelled
    ("Suturing_B001", 1, "G3", 19, 30, 0),  # frames 18-29
    ("Suturing_C002", 2, "G1", 1, 5, 1),  # same layout, other errors
    ("Suturing_C002", 2, "G2", 6, 13, 0),
    ("Suturing_C002", 2, "G3", 19, 30, 1),
    ("Suturing_B002", 2, "G4", 1, 4, 1),  # frames 0-3
    ("Suturing_B002", 2, "G5", 5, 11, 0),  # frames 4-10, then 11-15 unlabelled
    ("Suturing_C001", 1, "G1", 1, 6, 0),  # too short for one window
]
TOY_LENGTHS = {
    "Suturing_B001": 30,
    "Suturing_C002": 30,
    "Suturing_B002": 16,
    "Suturing_C001": 6,
}


def toy_bunch():
    frame = pd.DataFrame(
        TOY_INSTANCES,
        columns=["trial", "supertrial", "gesture", "start", "end", "error"],
    )
    frame.insert(1, "task", "Suturing")
    frame.insert(2, "surgeon", frame["trial"].str[9])
    rng = np.random.RandomState(0)
    trials = {t: rng.normal(size=(n, 3)) for t, n in TOY_LENGTHS.items()}
    frame["kinematics"] = [
        trials[t][s - 1 : e]
        for t, s, e in zip(frame.trial, frame.start, frame.end, strict=True)
    ]
    return Bunch(frame=frame, trials=trials)


def test_window_labels_on_a_hand_made_trial():
    windows = stream_windows(toy_bunch(), preprocessing=TOY_PREP)
    assert windows.attrs == {"window": 4, "stride": 2, "factor": 2, "frame_rate": 30.0}
    b001 = windows[windows.trial == "Suturing_B001"]
    assert b001["start_frame"].tolist() == [0, 4, 8, 12, 16, 20]
    assert b001["end_frame"].tolist() == [6, 10, 14, 18, 22, 26]
    # frames 0,2,4,6 -> G1 G1 G1 G2; 4..10 -> G1 G2 G2 G2; 8..14 -> G2 G2 G2 -;
    # 12..18 -> G2 - - G3 (unlabelled samples outnumber each instance's);
    # 16..22 -> - G3 G3 G3; 20..26 -> G3 x 4.
    assert b001["gesture"].tolist() == ["G1", "G2", "G2", "other", "G3", "G3"]
    assert b001["coverage"].tolist() == [0.75, 0.75, 0.75, 0.5, 0.75, 1.0]
    assert b001["error"].tolist() == [0, 1, 1, pd.NA, 0, 0]
    assert b001["instance"].tolist() == [0, 1, 1, -1, 2, 2]
    b002 = windows[windows.trial == "Suturing_B002"]
    # 0,2,4,6 -> G4 G4 G5 G5: a tie goes to the later instance; 4..10 -> G5 x 4;
    # 8..14 -> G5 G5 - -: a tie with unlabelled motion goes to the instance.
    assert b002["gesture"].tolist() == ["G5", "G5", "G5"]
    assert b002["coverage"].tolist() == [0.5, 1.0, 0.5]
    # A trial shorter than one window gives none (the monitor emits none).
    assert "Suturing_C001" not in set(windows.trial)
    assert windows["kinematics"].iloc[0].shape == (1, 3, 4)
    np.testing.assert_array_equal(
        windows["kinematics"].iloc[1][0],
        toy_bunch().trials["Suturing_B001"][[4, 6, 8, 10]].T,
    )
    assert windows.time.tolist()[:2] == [6 / 30, 10 / 30]


def test_label_options():
    bunch = toy_bunch()
    windows = stream_windows(bunch, preprocessing=TOY_PREP, gestures=["G2", "G3"])
    b001 = windows[windows.trial == "Suturing_B001"]
    # G1 is no longer labelled: its frames count as unlabelled.
    assert b001["gesture"].tolist() == ["other", "G2", "G2", "other", "G3", "G3"]
    named = stream_windows(bunch, preprocessing=TOY_PREP, other="idle")
    assert "idle" in set(named.gesture)
    with pytest.raises(ValueError, match="also a labelled gesture"):
        stream_windows(bunch, preprocessing=TOY_PREP, other="G1")
    with pytest.raises(ValueError, match=r"gestures \['G7'\] have no instance"):
        stream_windows(bunch, preprocessing=TOY_PREP, gestures=["G7"])
    with pytest.raises(ValueError, match="ending with SlidingWindows"):
        stream_windows(bunch, preprocessing=make_pipeline(Downsample(2)))
    from sksiam.transformations import ChannelStandardScaler

    leaky = make_pipeline(ChannelStandardScaler(), SlidingWindows(4, 2))
    with pytest.raises(ValueError, match="fitted on every trial"):
        stream_windows(bunch, preprocessing=leaky)
    with pytest.raises(TypeError, match="Bunch of sksiam.datasets"):
        stream_windows(bunch.frame)
    bunch.trials["Suturing_D001"] = np.zeros((40, 3))
    with pytest.warns(UserWarning, match=r"Suturing_D001.*no labelled instance"):
        stream_windows(bunch, preprocessing=TOY_PREP)


def test_stream_windows_are_the_monitor_windows():
    bunch = make_surgical_kinematics(
        n_surgeons=1, n_trials=2, tasks="Suturing", random_state=0
    )

    class Recorder(BaseWindowClassifier):
        def __init__(self, aggregate="mean"):
            self.aggregate = aggregate

        def _fit_windows(self, windows, y, rows):
            self.seen_ = []

        def _predict_proba_windows(self, windows):
            self.seen_.append(windows)
            return np.full((len(windows), 2), 0.5)

    pipe = make_pipeline(
        EulerFeatures(), Downsample(2), SlidingWindows(30, 20), Recorder()
    ).fit(bunch.frame, bunch.frame["error"])
    windows = stream_windows(bunch)
    for trial, frames in bunch.trials.items():
        events = list(RuntimeMonitor(pipe).replay(frames))
        ours = windows[windows.trial == trial]
        assert ours["end_frame"].tolist() == [e.end_frame for e in events]
        assert ours["start_frame"].tolist() == [e.start_frame for e in events]
        np.testing.assert_array_equal(
            np.concatenate(ours["kinematics"].to_list()).astype(np.float32),
            np.concatenate(pipe[-1].seen_),
        )
        pipe[-1].seen_ = []


# ------------------------------------------------------------- evaluation


class Refuses(ClassifierMixin, BaseEstimator):
    def fit(self, X, y):
        raise AssertionError("this setup must not train a gesture classifier")

    def predict(self, X):
        raise AssertionError


def evaluate_toy(**kwargs):
    params = dict(
        detector=TrivialWindowClassifier(),
        gesture_classifier=TrivialWindowClassifier(strategy="majority"),
        preprocessing=TOY_PREP,
        threshold=0.0,  # every window that reaches a detector alarms
        frame_rate=1.0,
    )
    return evaluate_end_to_end(toy_bunch(), **{**params, **kwargs})


def test_delays_and_rates_on_a_hand_made_dataset():
    result = evaluate_toy()
    windows, s = result.windows, result.summary
    assert result.per_fold["held_out"].tolist() == ["1", "2"]
    assert windows.groupby("trial")["fold"].nunique().max() == 1
    for mode in ("oracle", "predicted"):
        f1s = result.per_fold[f"f1_{mode}"].to_numpy()
        # Over the folds: the sample standard deviation, as Table I's.
        assert s[f"f1_{mode}_fold_std"] == pytest.approx(np.std(f1s, ddof=1))
    # The majority training gesture is predicted everywhere: G5 in fold 1 (3 of
    # supertrial 2's windows), G2 in fold 2 (tied with G3, the smaller wins).
    assert set(windows.loc[windows.trial == "Suturing_B001", "predicted_gesture"]) == {
        "G5"
    }
    assert set(windows.loc[windows.trial == "Suturing_B002", "predicted_gesture"]) == {
        "G2"
    }
    # Fold 2 trains on Suturing_B001 only: no G4/G5 detector, so Suturing_B002's
    # windows get no probability with their true gestures.
    b002 = windows[windows.trial == "Suturing_B002"]
    assert b002["proba_oracle"].isna().all() and not b002["alarm_oracle"].any()
    assert windows.loc[windows.gesture == "other", "proba_oracle"].isna().all()

    inst = result.instances.set_index(["trial", "gesture"])
    # Too short for a window: kept, with no window and no fold.
    assert inst.loc[("Suturing_C001", "G1"), "n_windows"] == 0
    assert np.isnan(inst.loc[("Suturing_C001", "G1"), "fold"])
    assert s["instances_without_window"] == 1
    # Instance (frames) -> first overlapping window (frames) that alarms.
    expected = {
        # G2 frames 5-12: window 0 (0-6) alarms with oracle and predicted.
        ("Suturing_B001", "G2"): (1.0, 1.0, 1.0),
        # G1 frames 0-4: window 0 ends at frame 6.
        ("Suturing_C002", "G1"): (6.0, 6.0, 6.0),
        # G3 frames 18-29: window 3 (12-18) is "other", so no oracle detector;
        # the predicted G2 detector alarms on it; with oracle, window 4 (16-22).
        ("Suturing_C002", "G3"): (4.0, 0.0, 0.0),
        # G4 frames 0-3: only window 0, labelled G5, without a G5 detector.
        ("Suturing_B002", "G4"): (np.nan, 6.0, 6.0),
    }
    for key, (oracle, predicted, earliest) in expected.items():
        row = inst.loc[key]
        np.testing.assert_equal(
            (row.delay_oracle, row.delay_predicted, row.earliest_delay),
            (oracle, predicted, earliest),
        )
    assert s["erroneous_instances"] == 4
    assert s["detected_oracle"] == 0.75 and s["detected_predicted"] == 1.0
    assert s["delay_oracle_median"] == 4.0 and s["delay_predicted_median"] == 3.5
    assert s["detected_within_oracle"] == 0.5 and s["detected_within_predicted"] == 0.5
    assert s["earliest_delay_median"] == 3.5
    # 8 normal windows of 4 s each (2 samples x 2 frames at 1 Hz) = 32 s; with
    # oracle gestures 5 of them reach a detector, with predicted ones all 8.
    assert s["normal_windows"] == 8
    assert s["false_alarms_per_minute_oracle"] == pytest.approx(5 / (32 / 60))
    assert s["false_alarms_per_minute_predicted"] == pytest.approx(8 / (32 / 60))
    # Alarms raised: no more than the alarmed windows, at least one.
    for mode in ("oracle", "predicted"):
        raised = s[f"false_alarm_onsets_per_minute_{mode}"]
        assert 0 < raised <= s[f"false_alarms_per_minute_{mode}"]
    assert s["other_windows"] == 2 and s["other_alarm_share"] == 1.0
    # Gesture accuracy: only fold 2's predicted G2 on C002's two G2 windows.
    assert s["labelled_windows"] == 13
    assert s["gesture_accuracy"] == pytest.approx(2 / 13)
    assert s["misrouting"] == pytest.approx(11 / 13)
    assert result.per_gesture.loc["G2", "gesture_accuracy"] == pytest.approx(2 / 4)
    assert result.per_gesture.loc["G1", "gesture_accuracy"] == 0.0


def test_alarm_onsets_count_each_run_of_alarmed_windows_once():
    from sksiam.experiments._e2e_summary import _alarm_onsets

    # Trial A alarms on windows 0-1 and 3-4, trial B on its first window; the
    # rows are shuffled, so the order comes from the trial and window columns.
    table = pd.DataFrame(
        {
            "trial": ["A"] * 5 + ["B"] * 2,
            "window": [0, 1, 2, 3, 4, 0, 1],
            "alarm": [True, True, False, True, True, True, False],
        }
    ).sample(frac=1.0, random_state=0)
    onset = pd.Series(_alarm_onsets(table, table["alarm"]), index=table.index)
    assert onset[onset].index.sort_values().tolist() == [0, 3, 5]
    # A run carried across two trials' boundary is two alarms.
    both = pd.DataFrame({"trial": ["A", "B"], "window": [0, 0], "alarm": [1, 1]})
    assert _alarm_onsets(both, both["alarm"]).tolist() == [True, True]


def test_thresholds_bound_the_f1():
    bunch = make_surgical_kinematics(
        n_surgeons=2, n_trials=2, tasks="Suturing", random_state=0
    )
    gc = TrivialWindowClassifier(strategy="majority")
    common = ["G2", "G3", "G4", "G6"]  # in every trial, so in every fold
    everything = evaluate_end_to_end(
        bunch,
        detector=WindowClassifier(),
        gesture_classifier=gc,
        threshold=0.0,
        gestures=common,
    )
    w = everything.windows
    labelled = w[w.gesture != "other"]
    p = labelled["error"].astype(int).mean()
    # Every labelled window has a detector with oracle gestures, so all alarm.
    assert labelled["alarm_oracle"].all()
    assert everything.summary["f1_oracle"] == pytest.approx(2 * p / (1 + p))
    assert everything.summary["f1_all_erroneous"] == pytest.approx(2 * p / (1 + p))
    # Class priors of training windows holding both classes are below 1.
    nothing = evaluate_end_to_end(
        bunch,
        detector=TrivialWindowClassifier(),
        gesture_classifier=gc,
        threshold=1.0,
        gestures=common,
    )
    s = nothing.summary
    assert s["f1_oracle"] == 0.0 and s["detected_oracle"] == 0.0
    assert s["false_alarms_per_minute_oracle"] == 0.0
    assert s["false_alarm_onsets_per_minute_oracle"] == 0.0
    assert np.isnan(s["delay_oracle_median"])
    text = format_end_to_end(nothing)
    assert "detected 0.0%" in text and "delay median - s" in text


def test_setups_without_gesture_routing_train_no_gesture_classifier():
    result = evaluate_toy(setup="G*T*", gesture_classifier=Refuses())
    w = result.windows
    np.testing.assert_array_equal(w["proba_oracle"], w["proba_predicted"])
    assert w["predicted_gesture"].isna().all()
    assert result.summary["misrouting"] == 0.0
    assert np.isnan(result.summary["gesture_accuracy"])
    assert "no gesture routing" in format_end_to_end(result)
    assert "gesture_accuracy" not in result.per_gesture.columns


def test_models_run_in_a_monitor_like_the_evaluation():
    bunch = make_surgical_kinematics(
        n_surgeons=2, n_trials=2, tasks="Suturing", random_state=0
    )
    gc = GestureClassifier(
        conv_channels=(4,),
        head_hidden=(8,),
        max_epochs=2,
        random_state=0,
    )
    result = evaluate_end_to_end(
        bunch, detector=WindowClassifier(), gesture_classifier=gc, return_models=True
    )
    assert len(result.models) == 2
    w = result.windows
    trial = w.loc[w.fold == 2, "trial"].iloc[0]
    events = list(RuntimeMonitor(result.models[1]).replay(bunch.trials[trial]))
    ours = w[w.trial == trial]
    assert [e.gesture for e in events] == ours["predicted_gesture"].tolist()
    np.testing.assert_allclose(
        [e.probability for e in events], ours["proba_predicted"], atol=1e-6
    )


def test_bad_arguments():
    with pytest.raises(ValueError, match="'setup' parameter"):
        evaluate_toy(setup="GSTX")
    with pytest.raises(ValueError, match="threshold"):
        evaluate_toy(threshold=2)


# ------------------------------------------------------------ command line


def test_command_on_synthetic_data(tmp_path, capsys):
    args = ["end-to-end", "--synthetic", "--profile", "quick", "--tasks", "Suturing"]
    args += ["--detector", "logreg-summary", "--gesture-epochs", "1"]
    args += ["--out", str(tmp_path)]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "End-to-end evaluation, setup GST*" in out
    assert "Error-detection F1 (pooled windows): oracle gestures" in out
    table = pd.read_csv(tmp_path / "end_to_end_windows.csv")
    assert {"proba_oracle", "predicted_gesture", "fold"} <= set(table.columns)
    assert (tmp_path / "end_to_end_instances.csv").is_file()


def test_command_builds_make_detectors_detector(monkeypatch, capsys, tmp_path):
    from sksiam.experiments import _end_to_end, make_detector

    seen = {}

    def fake_evaluate(data, **kwargs):
        seen.update(kwargs)
        raise KeyboardInterrupt  # stop before any fit

    monkeypatch.setattr(_end_to_end, "evaluate_end_to_end", fake_evaluate)
    args = ["end-to-end", "--synthetic", "--detector", "lstm", "--profile", "demo"]
    args += ["--epochs", "2", "--random-state", "3", "--tasks", "Suturing"]
    # Ctrl-C: a message and exit code 130, as reproduce and benchmark give.
    assert cli.main(args) == 130
    assert "interrupted; run the same command again." in capsys.readouterr().err
    (tmp_path / "end_to_end_summary.csv").write_text("old")
    assert cli.main([*args, "--out", str(tmp_path), "--resume"]) == 130
    assert "--resume to continue" in capsys.readouterr().err
    # The tables of the run resumed go: they are rewritten at its end.
    assert not (tmp_path / "end_to_end_summary.csv").exists()
    expected = make_detector("lstm", "demo", max_epochs=2, random_state=3)
    assert seen["detector"].get_params() == expected.get_params()
    assert seen["gesture_classifier"].conv_channels == (16, 32)  # shrunk by "demo"
    assert seen["threshold"] == 0.5 and seen["setup"] == "GST*"


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--setup", "GSTX"], "argument --setup: invalid choice: 'GSTX'"),
        (["--detector", "svm"], "argument --detector: invalid choice: 'svm'"),
        (["--gesture-network", "tcn"], "argument --gesture-network: invalid choice"),
        (["--cv", "kfold"], "argument --cv: invalid choice: 'kfold'"),
        (["--epochs", "0"], "argument --epochs: must be >= 1; got 0"),
    ],
)
def test_command_bad_options_are_usage_errors(extra, message, capsys):
    assert cli.main(["end-to-end", "--synthetic", *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: sksiam end-to-end ")
    last = err.strip().splitlines()[-1]
    assert last.startswith("sksiam end-to-end: error: ") and message in last


# ---------------------------------------------------------------- real data


def test_real_trials_end_to_end(data_home):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bunch = load_jigsaws(data_home, tasks="Needle_Passing")
    keep = bunch.frame.surgeon.isin(["B", "C"])
    frame = bunch.frame[keep]
    data = Bunch(frame=frame, trials={t: bunch.trials[t] for t in set(frame.trial)})
    gc = GestureClassifier(
        conv_channels=(8,),
        head_hidden=(16,),
        lr=1e-2,
        max_epochs=2,
        random_state=0,
    )
    result = evaluate_end_to_end(
        data, detector=WindowClassifier(), gesture_classifier=gc, return_models=True
    )
    s = result.summary
    assert len(result.per_fold) == 5  # five supertrials
    counts = result.windows.groupby("trial").size()
    for t, n in counts.items():
        assert n == count_windows(-(-len(data.trials[t]) // 2), 30, 20)
    # Gestures (other included) are far from chance even with a tiny two-epoch
    # classifier, trained with balanced class weights.
    w = result.windows
    chance = 1 / w["gesture"].nunique()
    assert balanced_accuracy_score(w["gesture"], w["predicted_gesture"]) > 3 * chance
    assert 0 < s["f1_oracle"] <= 1 and 0 <= s["f1_predicted"] <= 1
    erroneous = result.instances[result.instances.error == 1]
    assert s["erroneous_instances"] == len(erroneous) > 0
    seen = erroneous.dropna(subset=["delay_oracle"])
    assert (seen["delay_oracle"] >= seen["earliest_delay"]).all()
    # One fold's model streams a held-out trial as the evaluation scored it.
    trial = w.loc[w.fold == 3, "trial"].iloc[0]
    events = list(RuntimeMonitor(result.models[2]).replay(data.trials[trial][:1200]))
    ours = w[w.trial == trial].head(len(events))
    assert [e.gesture for e in events] == ours["predicted_gesture"].tolist()
    np.testing.assert_allclose(
        [e.probability for e in events], ours["proba_predicted"], atol=1e-6
    )
