"""The Table I runner: fresh models per fold, resume, tuning, carry-over audit."""

import importlib.util
import json
import sys
import warnings

import numpy as np
import pandas as pd
import pytest

from sksiam.classification import WindowClassifier
from sksiam.compose import SETUPS
from sksiam.datasets import load_jigsaws
from sksiam.experiments import (
    BASELINES,
    NETWORKS,
    PROFILES,
    RESULT_COLUMNS,
    SETUP_NAMES,
    make_detector,
    run_demo,
    run_experiments,
)
from sksiam.experiments._runner import unit_seed

CHEAP = ["all-erroneous", "logreg-summary"]


def _run(Xy, out, **kwargs):
    kwargs.setdefault("progress", False)
    kwargs.setdefault("profile", "demo")
    return run_experiments(*Xy, out, **kwargs)


def _without_seconds(frame):
    return frame.drop(columns="seconds").reset_index(drop=True)


def test_names_match_the_rest_of_the_package():
    assert SETUP_NAMES == tuple(SETUPS)
    for profile in PROFILES.values():
        for name in NETWORKS + BASELINES:
            make_detector(name, profile)  # every detector builds in every profile
        assert set(profile.grids) <= set(NETWORKS + BASELINES)


def test_results_layout(Xy, tmp_path):
    X, y = Xy
    res = _run(Xy, tmp_path, setups=["GSTS", "G*T*"], networks=CHEAP)
    assert list(res.columns) == list(RESULT_COLUMNS)
    assert set(res["protocol"]) == {"leak-free"}
    assert sorted(res["fold"].unique()) == [1, 2, 3]
    # Every fold: tasks x gestures present, plus the pooled rows.
    gestures = {"G1", "G2", "G3", "G4", "G6"}  # G5 is not a Table I gesture
    one = res[(res["setup"] == "GSTS") & (res["network"] == "all-erroneous")]
    for _, fold in one.groupby("fold"):
        assert set(fold["task"]) == {"Suturing", "Needle_Passing", "both"}
        assert set(fold["gesture"]) == gestures | {"all"}
        assert len(fold) == 3 * 6
        both_all = fold[(fold["task"] == "both") & (fold["gesture"] == "all")].iloc[0]
        per_task = fold[(fold["task"] != "both") & (fold["gesture"] == "all")]
        assert both_all["n_instances"] == per_task["n_instances"].sum()
        assert both_all["n_windows"] == per_task["n_windows"].sum()
    # Each instance of the table gestures is tested exactly once.
    pooled = one[(one["task"] == "both") & (one["gesture"] == "all")]
    assert pooled["n_instances"].sum() == X["gesture"].isin(gestures).sum()
    # The all-erroneous detector: recall 1, precision = share of erroneous windows.
    allerr = res[res["network"] == "all-erroneous"]
    assert np.allclose(allerr["window_recall"][allerr["window_tp"] > 0], 1.0)
    assert np.allclose(allerr["window_precision"] * 100, allerr["error_pct"])
    on_disk = pd.read_csv(tmp_path / "results.csv")
    assert len(on_disk) == len(res)


def test_train_error_pct_is_that_of_the_scoring_model(Xy, tmp_path):
    X, y = Xy
    res = _run(Xy, tmp_path, setups=["GSTS", "G*T*"], networks=["all-erroneous"])
    fold = 2
    train = X["supertrial"].to_numpy() != fold
    keep = X["gesture"].isin(["G1", "G2", "G3", "G4", "G6"]).to_numpy()
    # Windows per row, as SlidingWindows makes them (a row shorter than a window
    # gives one): count them with the runner's own preprocessing.
    from sksiam.experiments._runner import _prepare

    data, _ = _prepare(X, y, PROFILES["demo"], ("G1", "G2", "G3", "G4", "G6"), None)
    meta, counts = data.meta, data.counts
    err = data.y
    tr = meta["supertrial"].to_numpy() != fold
    row = res.query(
        "setup == 'GSTS' and task == 'Suturing' and gesture == 'G3' and fold == @fold"
    ).iloc[0]
    sel = (
        tr
        & (meta["task"] == "Suturing").to_numpy()
        & (meta["gesture"] == "G3").to_numpy()
    )
    assert row["train_n_windows"] == counts[sel].sum()
    assert row["train_error_pct"] == pytest.approx(
        100 * counts[sel & (err == 1)].sum() / counts[sel].sum()
    )
    # G*T*: one model for all rows, whatever the subset.
    rows = res.query("setup == 'G*T*' and fold == @fold")
    assert (rows["train_n_windows"] == counts[tr].sum()).all()
    assert train[keep].sum() == tr.sum()


def test_same_seed_same_results(Xy, tmp_path):
    kwargs = {"setups": ["GST*"], "networks": ["cnn", "logreg-summary"]}
    a = _run(Xy, tmp_path / "a", **kwargs)
    b = _run(Xy, tmp_path / "b", **kwargs)
    text_a = pd.read_csv(tmp_path / "a" / "results.csv").drop(columns="seconds")
    text_b = pd.read_csv(tmp_path / "b" / "results.csv").drop(columns="seconds")
    pd.testing.assert_frame_equal(text_a, text_b)
    pd.testing.assert_frame_equal(_without_seconds(a), _without_seconds(b))
    c = _run(Xy, tmp_path / "c", random_state=1, **kwargs)
    assert not np.array_equal(
        a.loc[a["network"] == "cnn", "window_f1"],
        c.loc[c["network"] == "cnn", "window_f1"],
    )


def test_a_fold_alone_scores_as_within_all_folds(Xy, tmp_path):
    # Fresh, seeded models per fold: fold 2 run alone (or after other folds, or
    # in another order) gives the same rows.
    kwargs = {"setups": ["G*TS"], "networks": ["cnn", "siamese-cnn"]}
    full = _run(Xy, tmp_path / "all", **kwargs)
    alone = _run(Xy, tmp_path / "alone", folds=[2], **kwargs)
    pd.testing.assert_frame_equal(
        _without_seconds(full[full["fold"] == 2]), _without_seconds(alone)
    )


def test_unit_seeds_depend_on_the_unit_only():
    seeds = {
        unit_seed(0, s, n, f) for s in SETUP_NAMES for n in NETWORKS for f in range(5)
    }
    assert len(seeds) == len(SETUP_NAMES) * len(NETWORKS) * 5
    assert unit_seed(0, "GSTS", "cnn", 3) == unit_seed(0, "GSTS", "cnn", 3)
    assert unit_seed(0, "GSTS", "cnn", 3) != unit_seed(1, "GSTS", "cnn", 3)


def test_resume_after_a_partial_run_gives_the_full_run(Xy, tmp_path):
    kwargs = {"setups": ["GST*", "G*T*"], "networks": ["cnn", "all-erroneous"]}
    full = _run(Xy, tmp_path / "full", **kwargs)
    out = tmp_path / "partial"
    # "Killed" after fold 1, then continued: only the missing units run.
    first = _run(Xy, out, folds=[1], **kwargs)
    assert first.attrs["n_run"] == 4
    # A unit whose sidecar is missing was interrupted while being written.
    (out / "units" / "GSTx__cnn__fold1.json").unlink()
    resumed = _run(Xy, out, resume=True, **kwargs)
    assert resumed.attrs["n_run"] == 2 * 2 * 2 + 1
    pd.testing.assert_frame_equal(_without_seconds(full), _without_seconds(resumed))
    again = _run(Xy, out, resume=True, **kwargs)
    assert again.attrs["n_run"] == 0
    pd.testing.assert_frame_equal(_without_seconds(full), _without_seconds(again))


def test_resume_reruns_units_whose_configuration_changed(Xy, tmp_path):
    kwargs = {"setups": ["G*T*"], "networks": ["logreg-summary"]}
    _run(Xy, tmp_path, **kwargs)
    same = _run(Xy, tmp_path, resume=True, **kwargs)
    assert same.attrs["n_run"] == 0
    other = _run(Xy, tmp_path, resume=True, random_state=5, **kwargs)
    assert other.attrs["n_run"] == 3
    stored = json.loads(
        (tmp_path / "units" / "GxTx__logreg-summary__fold1.json").read_text()
    )
    assert stored["config"]["seed"] == unit_seed(5, "G*T*", "logreg-summary", 1)


def test_resume_refits_a_damaged_unit_instead_of_reading_it(Xy, tmp_path):
    kwargs = {"setups": ["G*T*"], "networks": ["all-erroneous", "logreg-summary"]}
    full = _run(Xy, tmp_path, **kwargs)
    units = tmp_path / "units"
    csv = units / "GxTx__logreg-summary__fold1.csv"
    text = csv.read_text()
    damage = {
        "truncated": text[:1000],
        "emptied": "",
        "header only": text.splitlines()[0] + "\n",
        "another unit's": (units / "GxTx__logreg-summary__fold2.csv").read_text(),
        "garbage": "\x00\xa8 not a table",
    }
    for what, damaged in damage.items():
        csv.write_text(damaged)
        resumed = _run(Xy, tmp_path, resume=True, **kwargs)
        assert resumed.attrs["n_run"] == 1, what
        pd.testing.assert_frame_equal(_without_seconds(full), _without_seconds(resumed))
    sidecar = units / "GxTx__logreg-summary__fold2.json"
    sidecar.write_text("[1, 2]")  # valid JSON, not a record
    assert _run(Xy, tmp_path, resume=True, **kwargs).attrs["n_run"] == 1


def test_output_folder_with_units_needs_resume(Xy, tmp_path):
    _run(Xy, tmp_path, setups=["G*T*"], networks=["all-erroneous"])
    with pytest.raises(ValueError, match="resume"):
        _run(Xy, tmp_path, setups=["G*T*"], networks=["all-erroneous"])


# -- what the estimators see ---------------------------------------------------

LOG = []


class RecordingClassifier(WindowClassifier):
    """Logs the supertrials of the rows it is fitted on and predicts for.

    With ``warm_start=True`` it remembers every supertrial it was ever fitted
    on, like a network that keeps training.
    """

    def __init__(self, C=1.0, warm_start=False):
        super().__init__(features="summary")
        self.C = C
        self.warm_start = warm_start

    def fit(self, X, y):
        seen = set(X["supertrial"])
        if self.warm_start and hasattr(self, "seen_"):
            seen |= self.seen_
        self.seen_ = seen
        LOG.append(("fit", frozenset(X["supertrial"]), frozenset(seen)))
        return super().fit(X, y)

    def predict_proba_windows(self, X):
        LOG.append(("predict", frozenset(X["supertrial"]), frozenset(self.seen_)))
        return super().predict_proba_windows(X)


def test_nested_tuning_never_sees_the_outer_test_fold(Xy, tmp_path):
    LOG.clear()
    res = _run(
        Xy,
        tmp_path,
        setups=["G*T*"],
        networks=["rec"],
        detectors={"rec": RecordingClassifier()},
        param_grids={"rec": {"C": [0.1, 1.0]}},
        tune=True,
        folds=[2],
    )
    fits = [e for e in LOG if e[0] == "fit"]
    # 2 candidates x 2 inner folds (supertrials 1 and 3) + the refit.
    assert len(fits) == 2 * 2 + 1
    assert all(2 not in seen for _, seen, _ in fits)
    assert fits[-1][1] == {1, 3}  # refitted on the whole training fold
    predicts = [e for e in LOG if e[0] == "predict"]
    outer = [p for p in predicts if 2 in p[1]]
    assert outer and all(p[2] == {1, 3} for p in outer)
    assert LOG.index(outer[0]) > LOG.index(fits[-1])  # only after the refit
    info = json.loads((tmp_path / "units" / "GxTx__rec__fold2.json").read_text())
    assert set(info["best_params"]["2"]) == {"C"}
    assert set(res["fold"]) == {2}


def test_leak_free_models_never_saw_their_test_fold(Xy, tmp_path):
    LOG.clear()
    _run(
        Xy,
        tmp_path,
        setups=["GST*"],
        networks=["rec"],
        detectors={"rec": RecordingClassifier(warm_start=True)},
    )
    predicts = [e for e in LOG if e[0] == "predict"]
    assert predicts
    for _, test, seen in predicts:
        assert not test & seen


def test_carry_over_audit_scores_later_folds_with_a_model_that_saw_them(Xy, tmp_path):
    LOG.clear()
    res = _run(
        Xy,
        tmp_path,
        setups=["G*T*"],
        networks=["rec"],
        detectors={"rec": RecordingClassifier()},
        protocols=["carry-over"],
    )
    assert set(res["protocol"]) == {"carry-over"}
    assert sorted(res["fold"].unique()) == [1, 2, 3]
    predicts = [e for e in LOG if e[0] == "predict"]
    tested = [(min(test), seen) for _, test, seen in predicts]
    assert tested[0] == (1, {2, 3})  # the first fold: nothing carried yet
    assert all(fold in seen for fold, seen in tested[1:])  # the leak
    assert (tmp_path / "units" / "GxTx__rec__carry-over.csv").exists()


def test_carry_over_of_baselines_equals_leak_free(Xy, tmp_path):
    # The baselines have no warm start: carried over, they refit from scratch.
    res = _run(
        Xy,
        tmp_path,
        setups=["GSTS"],
        networks=CHEAP,
        protocols=["leak-free", "carry-over"],
    )
    lf = res[res["protocol"] == "leak-free"].drop(columns=["protocol", "seconds"])
    co = res[res["protocol"] == "carry-over"].drop(columns=["protocol", "seconds"])
    pd.testing.assert_frame_equal(lf.reset_index(drop=True), co.reset_index(drop=True))


def test_carry_over_network_differs_from_leak_free(Xy, tmp_path):
    res = _run(
        Xy,
        tmp_path,
        setups=["G*T*"],
        networks=["cnn"],
        protocols=["leak-free", "carry-over"],
    )
    pooled = res[(res["task"] == "both") & (res["gesture"] == "all")]
    lf = pooled[pooled["protocol"] == "leak-free"].set_index("fold")["window_tp"]
    co = pooled[pooled["protocol"] == "carry-over"].set_index("fold")["window_tp"]
    assert not lf.equals(co)


# -- parallel backends ---------------------------------------------------------


@pytest.mark.parametrize("backend", ["loky", "threading", "multiprocessing"])
def test_parallel_backends_give_the_sequential_results(Xy, tmp_path, backend):
    # multiprocessing has no result generator: the runner falls back to batches.
    kwargs = {"setups": ["GST*", "G*T*"], "networks": CHEAP}
    seq = _run(Xy, tmp_path / "seq", **kwargs)
    par = _run(Xy, tmp_path / backend, n_jobs=2, backend=backend, **kwargs)
    pd.testing.assert_frame_equal(_without_seconds(seq), _without_seconds(par))


def _layout(data):
    return [s.strides for s in data.frame()["kinematics"].iloc[:3]]


def test_workers_see_the_windows_in_the_parents_memory_layout(Xy):
    # float32 reductions round by memory layout: the windowing's transposed
    # views in this process against the C-order copies joblib hands workers
    # moved logreg-summary's fits (26 of 36 cells on two real LOSO folds).
    from joblib import Parallel, delayed

    from sksiam.experiments._profiles import get_profile
    from sksiam.experiments._runner import TABLE1_GESTURES, _prepare

    data, _ = _prepare(*Xy, get_profile("demo"), TABLE1_GESTURES, None)
    assert data.windows.flags["C_CONTIGUOUS"]
    workers = Parallel(n_jobs=2)(delayed(_layout)(data) for _ in range(2))
    assert workers == [_layout(data)] * 2


@pytest.mark.skipif(
    importlib.util.find_spec("distributed") is None,
    reason="dask.distributed is not installed (pip install 'sksiam[dask]')",
)
def test_dask_local_cluster(Xy, tmp_path):
    from distributed import LocalCluster

    kwargs = {"setups": ["G*T*"], "networks": CHEAP}
    seq = _run(Xy, tmp_path / "seq", **kwargs)
    # On loopback only: a scheduler and one in-process worker talking over tcp.
    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        par = _run(
            Xy,
            tmp_path / "dask",
            backend="dask",
            scheduler=cluster.scheduler_address,
            **kwargs,
        )
    pd.testing.assert_frame_equal(_without_seconds(seq), _without_seconds(par))


# -- progress ------------------------------------------------------------------


def test_progress_line_printer_without_tqdm(Xy, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "tqdm", None)
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)
    _run(Xy, tmp_path, setups=["G*T*"], networks=["all-erroneous"], progress=True)
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 3
    assert lines[-1].startswith("reproduce: 3/3 units") and "ETA" in lines[-1]


def test_quiet_prints_nothing(Xy, tmp_path, capsys):
    _run(Xy, tmp_path, setups=["G*T*"], networks=["all-erroneous"], progress=False)
    captured = capsys.readouterr()
    assert captured.out == captured.err == ""


# -- bad input -----------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"setups": ["GSTX"]}, r"Unknown setup.*'GSTS', 'GST\*'"),
        ({"networks": ["cnnn"]}, r"Unknown network.*'cnn'"),
        ({"networks": []}, "No network"),
        ({"protocols": ["leaky"]}, "Unknown protocol"),
        ({"folds": [9]}, r"Unknown fold.*\[1, 2, 3\]"),
        ({"profile": "fast"}, "Unknown profile"),
        ({"gestures": ["G7"]}, "No row of X has one of the gestures"),
    ],
)
def test_bad_arguments(Xy, tmp_path, kwargs, match):
    kwargs = {"networks": ["all-erroneous"], **kwargs}
    with pytest.raises(ValueError, match=match):
        _run(Xy, tmp_path, **kwargs)


def test_bad_data(Xy, tmp_path):
    X, y = Xy
    with pytest.raises(ValueError, match="0 .normal. and 1"):
        run_experiments(X, np.asarray(y) + 1, tmp_path, progress=False)
    with pytest.raises(ValueError, match="supertrial"):
        run_experiments(X.drop(columns="supertrial"), y, tmp_path, progress=False)
    with pytest.raises(ValueError, match="one label per row"):
        run_experiments(X, np.asarray(y)[:-1], tmp_path, progress=False)
    with pytest.raises(TypeError, match="DataFrame"):
        run_experiments(list(X["kinematics"]), y, tmp_path, progress=False)


# -- demo and real data --------------------------------------------------------


def test_run_demo_table(tmp_path):
    table = run_demo(
        tmp_path,
        setups=["GST*"],
        networks=["cnn"],
        baselines=["all-erroneous"],
        progress=False,
    )
    assert list(table.index) == ["CNN", "all-erroneous"]
    assert list(table.columns) == ["GST*"]
    assert ((table >= 0) & (table <= 1)).all().all()
    for name in ("results.csv", "summary.md", "summary.csv", "report.md"):
        assert (tmp_path / name).exists()
    assert "[" not in (tmp_path / "summary.md").read_text()  # no paper values


def test_real_data_slice(data_home, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        X, y = load_jigsaws(data_home, gestures=["G1"], return_X_y=True)
    res = run_experiments(
        X,
        y,
        tmp_path,
        setups=["GSTS", "GST*"],
        networks=["cnn", "all-erroneous"],
        profile="demo",
        gestures=["G1"],
        progress=False,
    )
    assert sorted(res["fold"].unique()) == [1, 2, 3, 4, 5]
    allerr = res[(res["network"] == "all-erroneous") & (res["window_tp"] > 0)]
    p = allerr["error_pct"] / 100
    assert np.allclose(allerr["window_f1"], 2 * p / (1 + p))
    pooled = res.query("network == 'cnn' and task == 'both' and gesture == 'all'")
    assert pooled.groupby("setup")["n_instances"].sum().tolist() == [len(X)] * 2


def test_report_counts_the_units_of_this_run_only(Xy, tmp_path):
    from sksiam.experiments._report import write_report

    both = {"setups": ["G*T*"], "networks": ["logreg-summary", "all-erroneous"]}
    _run(Xy, tmp_path, **both)
    # The same folder, one network only: the other's units stay in units/.
    one = _run(Xy, tmp_path, resume=True, setups=["G*T*"], networks=["all-erroneous"])
    for path in (tmp_path / "units").glob("*__logreg-summary__*.json"):
        record = json.loads(path.read_text())
        path.write_text(json.dumps({**record, "seconds": 1000.0}))
    write_report(one, tmp_path, profile="demo", networks=["all-erroneous"])
    mine = [
        json.loads(p.read_text())["seconds"]
        for p in (tmp_path / "units").glob("*__all-erroneous__*.json")
    ]
    report = (tmp_path / "report.md").read_text()
    assert f"{one.attrs['n_units']} units, 0 run now" in report
    assert f"fit + predict time of all units {sum(mine):.0f} s." in report
    assert len(list((tmp_path / "units").glob("*.json"))) > len(mine)
