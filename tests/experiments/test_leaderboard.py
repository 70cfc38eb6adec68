"""The leaderboard: units, same folds, thresholds, summary, bootstrap, CLI."""

import json
import os
import shutil

import numpy as np
import pandas as pd
import pytest
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.metrics import (
    average_precision_score,
    balanced_accuracy_score,
    f1_score,
    matthews_corrcoef,
    roc_auc_score,
)

from sksiam import cli, compose
from sksiam.datasets import load_jigsaws
from sksiam.experiments import (
    LEADERBOARD_DETECTORS,
    format_leaderboard,
    run_leaderboard,
    summarize_leaderboard,
)
from sksiam.experiments import _leaderboard as lb
from sksiam.metrics import predict_proba_windows

CHEAP = ["all-erroneous", "hgb-summary", "logreg-summary"]


def _run(Xy, out, **kwargs):
    kwargs.setdefault("progress", False)
    kwargs.setdefault("profile", "demo")
    kwargs.setdefault("figures", False)
    kwargs.setdefault("n_bootstraps", 50)
    kwargs.setdefault("tune_threshold", "none")
    return run_leaderboard(*Xy, out, **kwargs)


@pytest.fixture(scope="module")
def board(Xy, tmp_path_factory):
    out = tmp_path_factory.mktemp("board")
    return out, _run(Xy, out, setups=["GST*", "G*T*"], detectors=CHEAP[::2])


def test_units_written_and_resumed(Xy, board, tmp_path):
    out, first = board
    names = sorted(p.stem for p in (out / "units").glob("*.json"))
    # 2 cv x 2 setups x 2 detectors x (3 LOSO + 2 LOUO folds) / 2 cv
    assert len(names) == 2 * 2 * (3 + 2)
    assert "loso__GSTx__logreg-summary__fold1" in names
    assert "louo__GxTx__all-erroneous__foldB" in names
    assert first.attrs["n_run"] == 20
    with pytest.raises(ValueError, match="resume"):
        _run(Xy, out, setups=["GST*", "G*T*"], detectors=CHEAP[::2])
    again = _run(Xy, out, setups=["GST*", "G*T*"], detectors=CHEAP[::2], resume=True)
    assert again.attrs["n_run"] == 0
    pd.testing.assert_frame_equal(again, first)
    for name in ("leaderboard.csv", "leaderboard.md", "paired.csv", "predictions.csv"):
        assert (out / name).exists()
    # Another detector: only its units run.
    shutil.copytree(out / "units", tmp_path / "units")
    more = _run(
        Xy, tmp_path, setups=["G*T*"], detectors=CHEAP, cv=["loso"], resume=True
    )
    assert more.attrs["n_run"] == 3 and more.attrs["n_units"] == 9


def test_same_folds_for_every_detector(Xy, board):
    out, _ = board
    pred = pd.read_csv(out / "predictions.csv", dtype={"fold": str})
    for (cv, _setup, fold), block in pred.groupby(["cv", "setup", "fold"]):
        keys = [
            set(zip(d["row"], d["position"], strict=True))
            for _, d in block.groupby("detector")
        ]
        assert len(keys) == 2 and keys[0] == keys[1]
        held = block["supertrial" if cv == "loso" else "surgeon"].astype(str)
        assert set(held) == {fold}
    # Each window is tested once per cv, setup and detector.
    per = pred.groupby(["cv", "setup", "detector"]).size()
    assert per.nunique() == 1
    assert sorted(pred.loc[pred.cv == "loso", "fold"].unique()) == ["1", "2", "3"]
    assert sorted(pred.loc[pred.cv == "louo", "fold"].unique()) == ["B", "C"]
    labels = pred.groupby(["cv", "setup", "detector", "row"])["label"].nunique()
    assert (labels == 1).all()


def test_loso_units_match_the_runner(Xy, board, tmp_path):
    """Same preprocessing, seeds and model as reproduce's leak-free units."""
    from sksiam.experiments import run_experiments

    out, _ = board
    pred = pd.read_csv(out / "predictions.csv", dtype={"fold": str})
    res = run_experiments(
        *Xy,
        tmp_path,
        setups=["G*T*"],
        networks=["logreg-summary"],
        profile="demo",
        progress=False,
    )
    pooled = res[(res.task == "both") & (res.gesture == "all")]
    for fold, line in pooled.set_index("fold").iterrows():
        w = pred[
            (pred.cv == "loso")
            & (pred.setup == "G*T*")
            & (pred.detector == "logreg-summary")
            & (pred.fold == str(fold))
        ]
        f1 = f1_score(w["label"], w["proba"] > 0.5, zero_division=0.0)
        assert f1 == pytest.approx(line["window_f1"])
        assert roc_auc_score(w["label"], w["proba"]) == pytest.approx(
            line["window_roc_auc"]
        )


def _hand_predictions():
    """Two folds, three trials, one detector and a reference."""
    rows = [
        # fold, row, trial, task, label, proba(d), proba(ref), threshold(d)
        ("1", 0, "a", "Suturing", 1, 0.9, 0.6),
        ("1", 0, "a", "Suturing", 1, 0.4, 0.5),
        ("1", 1, "a", "Suturing", 0, 0.3, 0.7),
        ("1", 2, "b", "Needle_Passing", 0, 0.6, 0.2),
        ("2", 3, "c", "Suturing", 1, 0.8, 0.4),
        ("2", 4, "c", "Suturing", 0, 0.2, 0.45),
        ("2", 4, "c", "Suturing", 0, 0.55, 0.3),
        ("2", 5, "d", "Needle_Passing", 1, 0.7, 0.65),
    ]
    base = pd.DataFrame(
        rows, columns=["fold", "row", "trial", "task", "label", "d", "ref"]
    )
    base["position"] = base.groupby("row").cumcount()
    frames = []
    for det, thresholds in (("d", {"1": 0.35, "2": 0.6}), ("ref", None)):
        f = base.drop(columns=["d", "ref"]).assign(
            cv="loso", setup="G*T*", detector=det, proba=base[det]
        )
        f["threshold"] = f["fold"].map(thresholds) if thresholds else np.nan
        frames.append(f)
    return pd.concat(frames, ignore_index=True)


def test_summary_equals_a_hand_computation():
    pred = _hand_predictions()
    board, paired = summarize_leaderboard(
        pred, n_bootstraps=200, references=["ref"], random_state=0
    )
    assert len(board) == 2 * 3  # detectors x (Suturing, Needle_Passing, both)
    line = board[(board.detector == "d") & (board.task == "both")].iloc[0]
    w = pred[pred.detector == "d"]
    y, p, thr = w["label"], w["proba"], w["threshold"]
    assert line["window_roc_auc"] == pytest.approx(roc_auc_score(y, p))
    assert line["window_average_precision"] == pytest.approx(
        average_precision_score(y, p)
    )
    assert line["window_f1"] == pytest.approx(f1_score(y, p > 0.5))
    assert line["window_f1_tuned"] == pytest.approx(f1_score(y, p >= thr))
    assert line["window_f1_gain"] == pytest.approx(
        f1_score(y, p > 0.5) - f1_score(y, np.ones(len(y)))
    )
    assert line["window_mcc"] == pytest.approx(matthews_corrcoef(y, p > 0.5))
    assert line["window_balanced_accuracy_tuned"] == pytest.approx(
        balanced_accuracy_score(y, p >= thr)
    )
    # Mean over folds, as results.csv of reproduce.
    per_fold = [roc_auc_score(f["label"], f["proba"]) for _, f in w.groupby("fold")]
    assert line["window_roc_auc_fold_mean"] == pytest.approx(np.mean(per_fold))
    # Instances: a row's probability is the mean of its windows'.
    inst = w.groupby("row").agg(label=("label", "first"), proba=("proba", "mean"))
    inst_thr = w.groupby("row")["threshold"].first()
    assert line["instance_roc_auc"] == pytest.approx(
        roc_auc_score(inst["label"], inst["proba"])
    )
    assert line["instance_f1_tuned"] == pytest.approx(
        f1_score(inst["label"], inst["proba"] >= inst_thr)
    )
    # Row 4's windows (0.2, 0.55) average below 0.5, though one is above it.
    assert line["instance_f1"] == pytest.approx(
        f1_score(inst["label"], inst["proba"] > 0.5)
    )
    assert line["n_windows"] == 8 and line["n_instances"] == 6 and line["n_trials"] == 4
    # Per task: only that task's windows.
    sut = board[(board.detector == "d") & (board.task == "Suturing")].iloc[0]
    ws = w[w.task == "Suturing"]
    assert sut["window_roc_auc"] == pytest.approx(roc_auc_score(ws.label, ws.proba))
    # Untuned: no tuned scores.
    ref = board[(board.detector == "ref") & (board.task == "both")].iloc[0]
    assert np.isnan(ref["window_f1_tuned"]) and not np.isnan(ref["window_f1"])
    # The paired comparison's point estimate is the difference of the two.
    pair = paired[(paired.task == "both") & (paired.detector == "d")].iloc[0]
    assert pair["difference"] == pytest.approx(
        line["window_roc_auc"] - ref["window_roc_auc"]
    )
    text = format_leaderboard(board, paired, command="sksiam benchmark --x")
    assert "sksiam benchmark --x" in text and "AUC vs ref" in text


def test_undefined_and_non_finite_predictions():
    pred = _hand_predictions()
    # Needle Passing without an erroneous window: its AUCs and their paired
    # difference are undefined, and printed as "-".
    one_class = pred.assign(
        label=np.where(pred["task"] == "Needle_Passing", 0, pred["label"])
    )
    board, paired = summarize_leaderboard(
        one_class, n_bootstraps=20, references=["ref"], random_state=0
    )
    text = format_leaderboard(board, paired)
    assert "nan" not in text.lower()
    # A NaN probability has no score: named by its unit, not sklearn's message.
    broken = pred.copy()
    broken.loc[5, "proba"] = np.nan
    with pytest.raises(ValueError, match=r"1 non-finite .* unit cv=loso, setup=G\*T\*"):
        summarize_leaderboard(broken, n_bootstraps=20, references=["ref"])


def test_bootstrap_equals_weighted_sklearn():
    """The vectorised resamples score like sklearn with the trials' counts."""
    rng = np.random.default_rng(0)
    n, n_trials = 300, 12
    trial = rng.integers(0, n_trials, n)
    y = rng.random(n) < 0.4
    p = np.round(rng.random(n) * 0.5 + 0.4 * y, 1)  # ties on purpose
    thr = np.full(n, 0.45)
    mult = lb._resamples(n_trials, 30, seed=1)
    boot = lb._bootstrap_scores(mult, trial, y, p, thr)
    for b in range(len(mult)):
        w = mult[b, trial]
        assert boot["roc_auc"][b] == pytest.approx(roc_auc_score(y, p, sample_weight=w))
        assert boot["average_precision"][b] == pytest.approx(
            average_precision_score(y, p, sample_weight=w)
        )
        keep = w > 0
        yy, pp = (
            np.repeat(y[keep], w[keep].astype(int)),
            np.repeat(p[keep], w[keep].astype(int)),
        )
        assert boot["f1_tuned"][b] == pytest.approx(f1_score(yy, pp >= 0.45))
        assert boot["mcc"][b] == pytest.approx(matthews_corrcoef(yy, pp > 0.5))
        assert boot["balanced_accuracy"][b] == pytest.approx(
            balanced_accuracy_score(yy, pp > 0.5)
        )
    # One resample drawing every trial once is the pooled metric itself.
    once = lb._bootstrap_scores(np.ones((1, n_trials)), trial, y, p, thr)
    assert once["roc_auc"][0] == pytest.approx(roc_auc_score(y, p))


def test_bootstrap_interval_is_seeded_and_holds_the_estimate():
    pred = _hand_predictions()
    a, pa = summarize_leaderboard(pred, n_bootstraps=300, random_state=3)
    b, pb = summarize_leaderboard(pred, n_bootstraps=300, random_state=3)
    c, _ = summarize_leaderboard(pred, n_bootstraps=300, random_state=4)
    pd.testing.assert_frame_equal(a, b)
    pd.testing.assert_frame_equal(pa, pb)
    cols = [col for col in a.columns if col.endswith("_ci_low")]
    assert not a[cols].equals(c[cols])
    for col in cols:
        name = col.removesuffix("_ci_low")
        ok = a[name].notna() & a[col].notna()
        assert (a.loc[ok, col] <= a.loc[ok, name] + 1e-12).all(), name
        assert (a.loc[ok, name] <= a.loc[ok, f"{name}_ci_high"] + 1e-12).all(), name


def test_bootstrap_interval_is_the_percentile_interval_of_the_resamples():
    rng = np.random.default_rng(1)
    n, n_boot, confidence = 240, 300, 0.8
    y = rng.random(n) < 0.4
    pred = pd.DataFrame(
        {
            "cv": "loso",
            "setup": "G*T*",
            "detector": "d",
            "fold": "1",
            "row": np.arange(n),
            "trial": [f"t{i % 24:02d}" for i in range(n)],
            "task": "Suturing",
            "label": y.astype(int),
            "proba": np.clip(0.3 * y + rng.random(n), 0, 1),
            "threshold": np.nan,
        }
    )
    board, _ = summarize_leaderboard(
        pred, n_bootstraps=n_boot, confidence=confidence, random_state=0
    )
    line = board[board.task == "both"].iloc[0]
    # The same resamples of the trials, scored by sklearn with the trials' counts.
    trials = np.array(sorted(pred["trial"].unique()))
    seed = lb.unit_seed(0, "loso|G*T*", "bootstrap", "both")
    weights = lb._resamples(len(trials), n_boot, seed)[
        :, np.searchsorted(trials, pred["trial"])
    ]
    aucs = [roc_auc_score(y, pred["proba"], sample_weight=w) for w in weights]
    # confidence 0.8: from the 10th to the 90th percentile.
    low, high = np.quantile(aucs, [0.1, 0.9])
    assert line["window_roc_auc_ci_low"] == pytest.approx(low)
    assert line["window_roc_auc_ci_high"] == pytest.approx(high)


def test_paired_comparison_sign():
    rng = np.random.default_rng(0)
    n = 400
    y = rng.random(n) < 0.5
    base = pd.DataFrame(
        {
            "cv": "louo",
            "setup": "GST*",
            "fold": np.where(np.arange(n) < n // 2, "B", "C"),
            "row": np.arange(n),
            "trial": [f"t{i % 20}" for i in range(n)],
            "task": "Suturing",
            "label": y.astype(int),
            "threshold": np.nan,
        }
    )
    good = base.assign(detector="good", proba=np.clip(0.3 * y + rng.random(n), 0, 1))
    ref = base.assign(detector="hgb-summary", proba=rng.random(n))
    bad = base.assign(detector="bad", proba=1 - good["proba"])
    _, paired = summarize_leaderboard(
        pd.concat([good, ref, bad]), n_bootstraps=200, random_state=0
    )
    both = paired[paired.task == "both"].set_index("detector")
    assert set(both["reference"]) == {"hgb-summary"}
    assert both.loc["good", "difference"] > 0 and both.loc["good", "ci_low"] > 0
    assert both.loc["good", "fraction_better"] > 0.95
    assert both.loc["bad", "difference"] < 0 and both.loc["bad", "ci_high"] < 0
    assert both.loc["bad", "fraction_better"] < 0.05


class _RecordingThreshold(ClassifierMixin, BaseEstimator):
    """Stand-in for WindowThresholdClassifierCV that records what it saw."""

    seen = []

    def __init__(self, estimator, *, scoring="f1", cv=None):
        self.estimator = estimator
        self.scoring = scoring
        self.cv = cv

    def fit(self, X, y):
        splits = list(self.cv)
        type(self).seen.append(
            {
                "fit_supertrials": sorted(set(X["supertrial"])),
                "inner_test": [
                    sorted(set(X["supertrial"].iloc[te])) for _, te in splits
                ],
                "n_rows": len(X),
                "max_index": max(max(tr.max(), te.max()) for tr, te in splits),
            }
        )
        self.estimator_ = clone(self.estimator).fit(X, y)
        self.classes_ = self.estimator_.classes_
        self.best_threshold_ = 0.25
        return self

    def predict_proba_windows(self, X):
        return predict_proba_windows(self.estimator_, X)[0]


def test_threshold_comes_from_training_supertrials_only(Xy, tmp_path, monkeypatch):
    monkeypatch.setattr(
        compose, "WindowThresholdClassifierCV", _RecordingThreshold, raising=False
    )
    _RecordingThreshold.seen = []
    _run(
        Xy,
        tmp_path,
        setups=["G*T*"],
        cv=["loso"],
        detectors=["logreg-summary"],
        tune_threshold="inner",
    )
    seen = _RecordingThreshold.seen
    assert len(seen) == 3
    held_out = set()
    for s in seen:
        (held,) = {1, 2, 3} - set(s["fit_supertrials"])
        held_out.add(held)
        # Inner folds: one per training supertrial, on training rows only.
        assert s["inner_test"] == [[t] for t in s["fit_supertrials"]]
        assert s["max_index"] < s["n_rows"]
    assert held_out == {1, 2, 3}
    for fold in (1, 2, 3):
        sidecar = tmp_path / "units" / f"loso__GxTx__logreg-summary__fold{fold}.json"
        info = json.loads(sidecar.read_text())
        assert info["threshold"] == 0.25
        assert str(fold) not in info["inner_groups"]
        assert info["inner_folds"] == [[g] for g in info["inner_groups"]]
        assert info["config"]["tune_threshold"] == "inner"
    pred = pd.read_csv(tmp_path / "predictions.csv")
    assert (pred["threshold"] == 0.25).all()


@pytest.mark.skipif(
    not hasattr(compose, "WindowThresholdClassifierCV"),
    reason="sksiam.compose.WindowThresholdClassifierCV not there yet",
)
def test_real_threshold_tuner(Xy, tmp_path):
    with pytest.raises(ValueError, match="trains on 1 surgeon"):
        # 2 surgeons: one left to train on, no inner LOUO.
        _run(Xy, tmp_path, cv=["louo"], detectors=CHEAP[2:], tune_threshold="inner")
    board = _run(
        Xy,
        tmp_path,
        setups=["G*T*"],
        cv=["loso"],
        detectors=["logreg-summary"],
        tune_threshold="inner",
    )
    pred = pd.read_csv(tmp_path / "predictions.csv")
    thresholds = pred.groupby("fold")["threshold"].first()
    assert thresholds.between(0, 1).all()
    assert board["window_f1_tuned"].notna().all()


def test_profile_decides_the_tuning():
    from sksiam.experiments import PROFILES

    quick = PROFILES["quick"]
    assert lb._tunes(quick, "hgb-summary", None)
    assert not lb._tunes(quick, "cnn", None)
    assert lb._tunes(quick, "cnn", "inner") and not lb._tunes(quick, "hgb", "none")
    assert not lb._tunes(quick, "all-erroneous", "inner")  # constant
    assert set(LEADERBOARD_DETECTORS) >= set(CHEAP)


def test_bad_arguments(Xy, tmp_path):
    with pytest.raises(ValueError, match="cv"):
        _run(Xy, tmp_path, cv=["kfold"], detectors=CHEAP[:1])
    with pytest.raises(ValueError, match="tune_threshold"):
        _run(Xy, tmp_path, detectors=CHEAP[:1], tune_threshold="outer")
    with pytest.raises(ValueError, match="Unknown detector"):
        _run(Xy, tmp_path, detectors=["oracle"])
    with pytest.raises(ValueError, match="lack column"):
        summarize_leaderboard(pd.DataFrame({"cv": ["loso"]}))
    with pytest.raises(ValueError, match="'confidence' parameter"):
        summarize_leaderboard(_hand_predictions(), confidence=1.0)
    with pytest.raises(ValueError, match="'n_bootstraps' parameter"):
        summarize_leaderboard(_hand_predictions(), n_bootstraps=0)


def test_own_detectors_run_on_the_same_folds(Xy, tmp_path):
    from sksiam.experiments import make_detector

    # One's own detector, given as an estimator, beside a built-in by name.
    mine = make_detector("logreg-summary", "demo")
    board = _run(
        Xy,
        tmp_path,
        setups=["G*T*"],
        cv=["loso"],
        detectors={"mine": mine, "logreg-summary": "logreg-summary"},
    )
    pred = pd.read_csv(tmp_path / "predictions.csv", dtype={"fold": str})
    ours, builtin = (pred[pred["detector"] == d] for d in ("mine", "logreg-summary"))
    assert sorted(board["detector"].unique()) == ["logreg-summary", "mine"]
    # Same folds and windows; a deterministic model gives the same scores.
    np.testing.assert_array_equal(ours["row"], builtin["row"])
    np.testing.assert_allclose(ours["proba"], builtin["proba"])
    # The given estimator is cloned, never fitted itself.
    assert not hasattr(mine, "classes_")
    assert (tmp_path / "units" / "loso__GxTx__mine__fold1.json").exists()
    again = _run(
        Xy,
        tmp_path,
        setups=["G*T*"],
        cv=["loso"],
        detectors={"mine": mine},
        resume=True,
    )
    assert again.attrs["n_run"] == 0
    with pytest.raises(ValueError, match="cannot name a unit's files"):
        _run(Xy, tmp_path / "a", detectors={"my/model": mine})
    with pytest.raises(ValueError, match="maps to the detector name 'context'"):
        _run(Xy, tmp_path / "b", detectors={"mine": "context"})
    with pytest.raises(TypeError, match="'mine' maps to int"):
        _run(Xy, tmp_path / "c", detectors={"mine": 3})
    with pytest.raises(ValueError, match="Unknown detector"):
        _run(Xy, tmp_path / "d", detectors={"oracle": "oracle"})
    # A built-in's name carries its rules (no threshold for all-erroneous).
    with pytest.raises(ValueError, match="'all-erroneous' is the name of a built-in"):
        _run(Xy, tmp_path / "e", detectors={"all-erroneous": mine})


def test_own_search_records_its_choice_per_fold(Xy, tmp_path):
    from sklearn.model_selection import GridSearchCV
    from sklearn.pipeline import Pipeline

    from sksiam.experiments import make_detector
    from sksiam.metrics import make_window_scorer
    from sksiam.model_selection import LeaveOneSupertrialOut

    names = ["all-erroneous", "logreg-summary"]
    candidates = [make_detector(n, "demo") for n in names]
    search = GridSearchCV(
        Pipeline([("detector", candidates[0])]),
        {"detector": candidates},
        cv=LeaveOneSupertrialOut(),
        scoring=make_window_scorer("roc_auc"),
    )
    _run(Xy, tmp_path, setups=["G*T*"], cv=["loso"], detectors={"select": search})
    for path in sorted((tmp_path / "units").glob("*.json")):
        info = json.loads(path.read_text())
        record = info["searches"]["None"]
        scores = record["mean_test_scores"]
        # One mean inner score per candidate, the best one chosen.
        assert len(scores) == 2 and record["best_score"] == max(scores)
        assert scores[record["best_index"]] == max(scores)
        # A constant detector has window ROC AUC 0.5 on every inner fold.
        assert scores[0] == 0.5


def test_figures(tmp_path):
    pytest.importorskip("matplotlib")
    paths = lb.write_leaderboard_figures(_hand_predictions(), tmp_path)
    assert [p.name for p in paths] == ["roc_pr_loso_GxTx.png"]


def test_cli_help_and_tiny_run(Xy, tmp_path, monkeypatch, capsys):
    assert cli.main(["benchmark", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--detectors", "--cv", "--tune-threshold", "--resume", "--n-jobs"):
        assert option in out
    X, y = Xy

    class Bunch:
        data, target = X, y

    seen = {}

    def fake_load(data_home, *, gestures):
        seen["data_home"] = data_home
        return Bunch

    monkeypatch.setattr(lb, "load_jigsaws", fake_load)
    out_dir = tmp_path / "o"
    argv = ["benchmark", "--data-home", "somewhere", "--out", str(out_dir)]
    argv += ["--detectors", "all-erroneous", "logreg-summary", "--setups", "G*T*"]
    argv += ["--profile", "demo", "--tune-threshold", "none", "--n-bootstraps", "20"]
    argv += ["--no-figures"]
    assert cli.main(argv) == 0
    printed = capsys.readouterr().out
    assert "logreg-summary" in printed and "LOUO, G*T*, both" in printed
    assert seen["data_home"] == "somewhere"
    md = (out_dir / "leaderboard.md").read_text()
    assert "sksiam benchmark --data-home somewhere" in md
    board = pd.read_csv(out_dir / "leaderboard.csv")
    assert set(board["cv"]) == {"loso", "louo"}
    assert cli.main(argv) == 2  # holds units: needs --resume
    assert "resume" in capsys.readouterr().err
    assert cli.main([*argv, "--resume", "--quiet"]) == 0


DATA_HOME = os.environ.get("SKSIAM_DATA_HOME")


@pytest.mark.skipif(not DATA_HOME, reason="SKSIAM_DATA_HOME not set")
def test_real_data_slice(tmp_path):
    X, y = load_jigsaws(DATA_HOME, gestures=["G1"], return_X_y=True)
    board = _run(
        (X, y),
        tmp_path,
        setups=["G*T*"],
        cv=["louo"],
        detectors=["all-erroneous", "logreg-summary"],
        gestures=["G1"],
    )
    assert set(board["task"]) == {"Suturing", "Needle_Passing", "both"}
    assert board.loc[board.detector == "all-erroneous", "window_roc_auc"].eq(0.5).all()


@pytest.mark.parametrize("n_folds", [None, 2, 3, 9])
def test_inner_splits_hold_out_whole_groups(n_folds):
    rows = pd.DataFrame({"supertrial": np.repeat([1, 2, 3, 4, 5], [3, 1, 2, 4, 2])})
    splits, groups, held = lb._inner_splits(rows, "loso", n_folds)
    expected = 5 if n_folds is None or n_folds >= 5 else n_folds
    assert len(splits) == expected
    # Every supertrial is held out exactly once, never on both sides.
    assert sorted(g for h in held for g in h) == ["1", "2", "3", "4", "5"]
    for (train, test), h in zip(splits, held, strict=True):
        assert set(groups[test]) & set(groups[train]) == set()
        assert sorted(str(g) for g in set(groups[test])) == h


def test_rocket_needs_sktime_only_when_asked_for(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "sktime" else real(name, *a),
    )
    with pytest.warns(UserWarning, match=r"'rocket' detector is left out"):
        default, _ = lb._leaderboard_detectors(None)
    assert "rocket" not in default and "recommended" in default
    with pytest.raises(ImportError, match=r"sksiam\[rocket\]"):
        lb._leaderboard_detectors(["context", "rocket"])
    assert lb._leaderboard_detectors(["context", "context"]) == (["context"], {})
    with pytest.raises(ImportError, match=r"sksiam\[rocket\]"):
        lb._leaderboard_detectors({"rocket": "rocket"})


def test_units_changed_by_another_run_are_refused_not_read(Xy, tmp_path, monkeypatch):
    real = lb._run_and_write

    def and_another_run(tasks, units_dir, configs, hashes, *args, **kwargs):
        real(tasks, units_dir, configs, hashes, *args, **kwargs)
        # Another run, other settings, writes a unit into the same folder.
        sidecar = sorted(units_dir.glob("*.json"))[0]
        record = json.loads(sidecar.read_text())
        record["config_hash"] = "another run's"
        sidecar.write_text(json.dumps(record))

    monkeypatch.setattr(lb, "_run_and_write", and_another_run)
    with pytest.raises(RuntimeError, match="changed while this run went on"):
        _run(Xy, tmp_path, setups=["G*T*"], cv=["loso"], detectors=CHEAP[:1])


def test_a_run_that_starts_units_removes_the_tables_it_will_rewrite(
    Xy, tmp_path, monkeypatch
):
    kwargs = dict(setups=["G*T*"], cv=["loso"], detectors=CHEAP[:2])
    _run(Xy, tmp_path, **kwargs)
    assert (tmp_path / "leaderboard.csv").exists()
    # Resumed as is: nothing to run, the tables stay and are rewritten.
    _run(Xy, tmp_path, resume=True, **kwargs)
    assert (tmp_path / "leaderboard.csv").exists()

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(lb, "_run_and_write", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _run(Xy, tmp_path, resume=True, random_state=1, **kwargs)
    # Another seed stopped half-way: the old tables no longer stand beside
    # the new units as if they were its results.
    for name in ("leaderboard.csv", "leaderboard.md", "paired.csv", "predictions.csv"):
        assert not (tmp_path / name).exists(), name
