"""evaluate_end_to_end and ``sksiam end-to-end``: folds in parallel, stored, resumed."""

import json

import numpy as np
import pandas as pd
import pytest
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.pipeline import make_pipeline

from sksiam import cli
from sksiam.classification import TrivialWindowClassifier, WindowClassifier
from sksiam.datasets import make_surgical_kinematics
from sksiam.experiments import _e2e_eval, evaluate_end_to_end
from sksiam.transformations import WindowContext

COMMON = ["G2", "G3", "G4", "G6"]


@pytest.fixture(scope="module")
def bunch():
    # Three supertrials, so threshold="recall" has its inner folds.
    return make_surgical_kinematics(
        n_surgeons=2, n_trials=3, tasks="Suturing", random_state=0
    )


def settings(**overrides):
    hgb = HistGradientBoostingClassifier(max_iter=10, random_state=0)
    params = dict(
        detector=make_pipeline(
            WindowContext(indicators=("task", "gesture")),
            WindowClassifier(hgb, features=None),
        ),
        gesture_classifier=TrivialWindowClassifier(strategy="majority"),
        gestures=COMMON,
        threshold="recall",
        alarm_recall=0.75,
    )
    return {**params, **overrides}


@pytest.fixture(scope="module")
def sequential(bunch):
    return evaluate_end_to_end(bunch, **settings())


def assert_same_result(a, b):
    for part in ("windows", "instances", "per_fold", "per_gesture"):
        pd.testing.assert_frame_equal(a[part], b[part])
    for part in ("inner_folds", "inner_instances"):
        pd.testing.assert_frame_equal(a[part], b[part])
    assert a.summary.keys() == b.summary.keys()
    for key, value in a.summary.items():
        assert value == b.summary[key] or (np.isnan(value) and np.isnan(b.summary[key]))
    assert a.params == b.params


@pytest.fixture
def count_fits(monkeypatch):
    """The folds that run (in this process: n_jobs=None) instead of being read."""
    ran = []
    real = _e2e_eval._fold_job

    def counting(run, fold, *args, **kwargs):
        ran.append(fold)
        return real(run, fold, *args, **kwargs)

    monkeypatch.setattr(_e2e_eval, "_fold_job", counting)
    return ran


def test_parallel_folds_give_the_sequential_result(bunch, sequential):
    parallel = evaluate_end_to_end(bunch, n_jobs=2, **settings())
    assert_same_result(sequential, parallel)


def test_a_stopped_run_resumes_from_its_stored_folds(
    bunch, sequential, tmp_path, count_fits
):
    out = tmp_path / "run"
    first = evaluate_end_to_end(bunch, out_dir=out, **settings())
    assert_same_result(sequential, first)
    files = sorted(p.name for p in (out / "folds").iterdir())
    assert files == ["fold1.json", "fold2.json", "fold3.json"]
    assert count_fits == [1, 2, 3]
    # As if the run had stopped during fold 2; fold 3's file is corrupt.
    (out / "folds" / "fold2.json").unlink()
    (out / "folds" / "fold3.json").write_text('{"fold": 3, "config_', "utf-8")
    count_fits.clear()
    resumed = evaluate_end_to_end(bunch, out_dir=out, resume=True, **settings())
    assert count_fits == [2, 3]
    assert_same_result(sequential, resumed)
    # Every fold stored: nothing runs, and the result is the same.
    count_fits.clear()
    again = evaluate_end_to_end(bunch, out_dir=out, resume=True, **settings())
    assert count_fits == []
    assert_same_result(sequential, again)


def test_a_fold_file_that_is_not_this_folds_whole_result_is_refitted(
    bunch, sequential, tmp_path, count_fits
):
    out = tmp_path / "run"
    evaluate_end_to_end(bunch, out_dir=out, **settings())
    folds = out / "folds"
    good = json.loads((folds / "fold2.json").read_text("utf-8"))
    other = json.loads((folds / "fold3.json").read_text("utf-8"))

    def edited(**changes):
        return {**good, **changes}

    damage = {
        "not a record": [1],
        "without its probabilities": {
            k: v for k, v in good.items() if k != "proba_oracle"
        },
        "probabilities cut short": edited(proba_oracle=good["proba_oracle"][:10]),
        "probabilities edited": edited(
            proba_oracle=[1.0 - p if p == p else p for p in good["proba_oracle"]]
        ),
        "another fold's content": {**other, "config_hash": good["config_hash"]},
    }
    for what, record in damage.items():
        (folds / "fold2.json").write_text(json.dumps(record), "utf-8")
        count_fits.clear()
        resumed = evaluate_end_to_end(bunch, out_dir=out, resume=True, **settings())
        assert count_fits == [2], what
        assert_same_result(sequential, resumed)


def test_each_fold_is_stored_as_it_finishes(bunch, sequential, tmp_path, monkeypatch):
    out = tmp_path / "run"
    real = _e2e_eval._fold_job

    def stops_at_fold_3(run, fold, *args, **kwargs):
        if fold == 3:
            raise KeyboardInterrupt  # the run is stopped during fold 3
        return real(run, fold, *args, **kwargs)

    monkeypatch.setattr(_e2e_eval, "_fold_job", stops_at_fold_3)
    with pytest.raises(KeyboardInterrupt):
        evaluate_end_to_end(bunch, out_dir=out, **settings())
    assert sorted(p.name for p in (out / "folds").iterdir()) == [
        "fold1.json",
        "fold2.json",
    ]
    ran = []

    def counting(run, fold, *args, **kwargs):
        ran.append(fold)
        return real(run, fold, *args, **kwargs)

    monkeypatch.setattr(_e2e_eval, "_fold_job", counting)
    resumed = evaluate_end_to_end(bunch, out_dir=out, resume=True, **settings())
    assert ran == [3]
    assert_same_result(sequential, resumed)


def test_stored_folds_of_another_configuration_rerun(bunch, tmp_path, count_fits):
    out = tmp_path / "run"
    evaluate_end_to_end(bunch, out_dir=out, **settings())
    count_fits.clear()
    other = evaluate_end_to_end(
        bunch, out_dir=out, resume=True, **settings(alarm_recall=0.5)
    )
    assert count_fits == [1, 2, 3]
    assert other.params["alarm_recall"] == 0.5
    record = json.loads((out / "folds" / "fold1.json").read_text("utf-8"))
    assert record["config"]["alarm_recall"] == 0.5
    # Another detector setting reruns too (its parameters are in the config).
    count_fits.clear()
    changed = settings(alarm_recall=0.5)
    changed["detector"].set_params(windowclassifier__estimator__max_iter=5)
    evaluate_end_to_end(bunch, out_dir=out, resume=True, **changed)
    assert count_fits == [1, 2, 3]


def test_stored_folds_need_resume_and_resume_needs_a_folder(bunch, tmp_path):
    out = tmp_path / "run"
    small = settings(threshold=0.5)
    evaluate_end_to_end(bunch, out_dir=out, **small)
    with pytest.raises(ValueError, match=r"already holds 3 finished fold\(s\)"):
        evaluate_end_to_end(bunch, out_dir=out, **small)
    with pytest.raises(ValueError, match="give out_dir"):
        evaluate_end_to_end(bunch, resume=True, **small)
    with pytest.raises(ValueError, match="return_models=True"):
        evaluate_end_to_end(
            bunch, out_dir=out, resume=True, return_models=True, **small
        )


def test_command_runs_folds_in_parallel_and_resumes(tmp_path, capsys):
    args = ["end-to-end", "--synthetic", "--profile", "demo", "--tasks", "Suturing"]
    args += ["--detector", "context", "--gesture-epochs", "1", "--setup", "G*T*"]
    first, second = tmp_path / "a", tmp_path / "b"
    assert cli.main([*args, "--out", str(first)]) == 0
    serial = capsys.readouterr()
    assert cli.main([*args, "--out", str(second), "--n-jobs", "2"]) == 0
    assert capsys.readouterr().out == serial.out
    (second / "folds" / "fold1.json").unlink()
    assert cli.main([*args, "--out", str(second), "--resume"]) == 0
    resumed = capsys.readouterr()
    assert resumed.out == serial.out
    assert "fold 2/5 (held out: supertrial 2) read from" in resumed.err
    assert "fold 1/5 (held out: supertrial 1) done in" in resumed.err
    for name in ("end_to_end_windows.csv", "end_to_end_per_fold.csv"):
        a = pd.read_csv(first / name)
        b = pd.read_csv(second / name)
        pd.testing.assert_frame_equal(a, b)
    # A folder that holds folds needs --resume; --resume needs --out.
    assert cli.main([*args, "--out", str(second)]) == 2
    assert "pass resume=True (--resume)" in capsys.readouterr().err
    assert cli.main([*args, "--resume"]) == 2
    err = capsys.readouterr().err
    assert "sksiam end-to-end: error: --resume continues a run in --out" in err


def test_one_folder_holds_one_kind_of_run(bunch, tmp_path):
    from sksiam.datasets import make_surgical_kinematics
    from sksiam.experiments import run_experiments

    evaluate_end_to_end(bunch, out_dir=tmp_path, **settings())
    X, y = make_surgical_kinematics(n_surgeons=2, n_trials=2, return_X_y=True)
    for resume in (False, True):
        with pytest.raises(ValueError, match="holds a run of sksiam end-to-end, not"):
            run_experiments(
                X,
                y,
                tmp_path,
                networks=["all-erroneous"],
                resume=resume,
                progress=False,
            )
    # The refused run left the folder as it was.
    assert not (tmp_path / "units").exists()


def test_a_failing_fold_is_named(bunch):
    class Failing(TrivialWindowClassifier):
        def fit(self, X, y):
            if 3 not in set(X["supertrial"]):
                raise ValueError("boom")
            return super().fit(X, y)

    with pytest.raises(ValueError, match=r"end-to-end fold 3: .*boom"):
        evaluate_end_to_end(bunch, **settings(detector=Failing(), threshold=0.5))


def test_a_splitter_that_cuts_trials_is_refused(bunch):
    from sklearn.model_selection import KFold

    cv = KFold(3, shuffle=True, random_state=0)
    with pytest.raises(ValueError, match=r"fold 1 of cv=KFold.* on both sides"):
        evaluate_end_to_end(bunch, cv=cv, **settings())
    with pytest.raises(ValueError, match="'n_jobs' parameter"):
        evaluate_end_to_end(bunch, n_jobs=0, **settings())
