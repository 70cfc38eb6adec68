"""The reproduction figures, on a synthetic results table."""

import importlib.resources

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("matplotlib")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from sksiam.experiments._figures import (  # noqa: E402
    _paper_micro,
    plot_f1_vs_error_rate,
    plot_kl_matrix,
    plot_setup_comparison,
    write_figures,
)

GESTURES = ["G1", "G2", "G3", "G4", "G6"]
NETWORKS = ["cnn", "lstm", "siamese-cnn", "siamese-lstm"]
BASELINES = ["all-erroneous", "majority"]
SETUP_TASKS = [
    ("GSTS", "Suturing"),
    ("GSTS", "Needle_Passing"),
    ("GST*", "both"),
    ("G*TS", "Suturing"),
    ("G*TS", "Needle_Passing"),
    ("G*T*", "both"),
]
METRICS = [
    "window_f1",
    "window_precision",
    "window_recall",
    "window_roc_auc",
    "window_balanced_accuracy",
    "window_mcc",
    "instance_f1",
]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def results():
    """Every column of the runner's results.csv, random values."""
    rng = np.random.default_rng(0)
    rows = []
    for protocol in ("leak-free", "carry-over"):
        for setup, task in SETUP_TASKS:
            for network in NETWORKS + BASELINES:
                for gesture in [*GESTURES, "all"]:
                    for fold in range(1, 6):
                        row = dict(
                            setup=setup,
                            task=task,
                            network=network,
                            gesture=gesture,
                            fold=fold,
                            protocol=protocol,
                        )
                        row.update({m: rng.uniform() for m in METRICS})
                        row.update(
                            n_windows=int(rng.integers(50, 500)),
                            n_instances=int(rng.integers(5, 50)),
                            n_erroneous_instances=int(rng.integers(1, 5)),
                            error_pct=rng.uniform(10, 60),
                            train_n_windows=int(rng.integers(200, 2000)),
                            train_error_pct=rng.uniform(10, 60),
                            seconds=rng.uniform(1, 10),
                        )
                        rows.append(row)
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def paper():
    """A table laid out like paper_table1.csv (network names as printed)."""
    printed = {"cnn": "CNN", "lstm": "LSTM"}
    printed.update({f"siamese-{n}": f"Siamese-{printed[n]}" for n in ("cnn", "lstm")})
    rng = np.random.default_rng(1)
    rows = [
        dict(setup=s, task=t, network=printed[n], micro_f1=round(rng.uniform(), 2))
        for s, t in SETUP_TASKS
        for n in NETWORKS
    ]
    table = pd.DataFrame(rows)
    for g in GESTURES:
        table[g] = np.where(table["setup"].isin(["GSTS", "GST*"]), 0.5, np.nan)
    # The paper has no G*T* CNN: a missing micro F1 gets no marker.
    table.loc[(table.setup == "G*T*") & (table.network == "CNN"), "micro_f1"] = np.nan
    return table


# --- Fig. 2a -----------------------------------------------------------------


def test_f1_vs_error_rate_points(results):
    ax = plot_f1_vs_error_rate(results)
    offsets = np.vstack([c.get_offsets() for c in ax.collections])
    assert len(offsets) == 2 * len(GESTURES) * len(NETWORKS)
    assert len(ax.texts) == len(offsets)
    rows = results[
        (results.protocol == "leak-free")
        & (results.setup == "GSTS")
        & (results.task == "Needle_Passing")
        & (results.network == "siamese-lstm")
        & (results.gesture == "G3")
    ]
    assert len(rows) == 5
    expected = [rows.train_error_pct.mean(), rows.window_f1.mean()]
    assert np.isclose(offsets, expected).all(axis=1).sum() == 1
    # The legend gives each network's correlation over its ten points.
    gsts = results[
        (results.protocol == "leak-free")
        & (results.setup == "GSTS")
        & (results.gesture != "all")
        & (results.network == "cnn")
    ]
    means = gsts.groupby(["task", "gesture"])[["train_error_pct", "window_f1"]].mean()
    r = np.corrcoef(means.train_error_pct, means.window_f1)[0, 1]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"cnn (r = {r:.2f})" in labels
    assert {"Suturing", "Needle_Passing"} <= set(labels)


def test_f1_vs_error_rate_ignores_pooled_rows(results):
    # GSTS rows pooling both tasks' models are not one model: no point.
    pooled = results[(results.setup == "GSTS") & (results.task == "Suturing")]
    more = pd.concat([results, pooled.assign(task="both", window_f1=2.0)])
    ax = plot_f1_vs_error_rate(more)
    offsets = np.vstack([c.get_offsets() for c in ax.collections])
    assert len(offsets) == 2 * len(GESTURES) * len(NETWORKS)
    assert offsets[:, 1].max() <= 1.0


def test_f1_vs_error_rate_options(results):
    ax = plot_f1_vs_error_rate(results, networks=["all-erroneous"])
    assert sum(len(c.get_offsets()) for c in ax.collections) == 2 * len(GESTURES)
    leak = plot_f1_vs_error_rate(results, networks="cnn")
    audit = plot_f1_vs_error_rate(results, networks="cnn", protocol="carry-over")
    a = np.vstack([c.get_offsets() for c in leak.collections])
    b = np.vstack([c.get_offsets() for c in audit.collections])
    assert a.shape == b.shape and not np.allclose(a, b)
    _, ax = plt.subplots()
    assert plot_f1_vs_error_rate(results, ax) is ax


def test_f1_vs_error_rate_errors(results):
    with pytest.raises(
        ValueError, match="no results for protocol='nested'.*carry-over"
    ):
        plot_f1_vs_error_rate(results, protocol="nested")
    with pytest.raises(ValueError, match="no GSTS rows .*networks \\['gru'\\]"):
        plot_f1_vs_error_rate(results, networks=["gru"])
    with pytest.raises(ValueError, match="lack column.*train_error_pct"):
        plot_f1_vs_error_rate(results.drop(columns="train_error_pct"))
    with pytest.raises(ValueError, match="no GSTS rows"):
        plot_f1_vs_error_rate(results[results.setup != "GSTS"])


# --- Fig. 2b -----------------------------------------------------------------


def test_kl_matrix_cells_and_outlines():
    rng = np.random.default_rng(2)
    kl = pd.DataFrame(
        rng.uniform(0, 2, (5, 5)),
        index=pd.Index(GESTURES, name="Suturing"),
        columns=pd.Index(GESTURES, name="Needle_Passing"),
    )
    kl.attrs.update(estimator="gaussian", per_feature=True, normal_only=True)
    ax = plot_kl_matrix(kl)
    assert [t.get_text() for t in ax.texts] == [
        f"{v:.2f}" for v in kl.to_numpy().ravel()
    ]
    outlines = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert sorted(p.get_xy() for p in outlines) == [
        (i - 0.5, i - 0.5) for i in range(5)
    ]
    assert (ax.get_ylabel(), ax.get_xlabel()) == ("Suturing", "Needle_Passing")
    assert "normal gestures\n(gaussian, mean over features" in ax.get_title()


def test_kl_matrix_outlines_only_shared_gestures():
    kl = pd.DataFrame(
        np.arange(6.0).reshape(2, 3), index=["G1", "G2"], columns=["G2", "G3", "G1"]
    )
    ax = plot_kl_matrix(kl, fmt=".1f")
    assert len(ax.texts) == 6 and ax.texts[1].get_text() == "1.0"
    # G1 is row 0 and column 2; G2 is row 1 and column 0.
    assert sorted(p.get_xy() for p in ax.patches) == [(-0.5, 0.5), (1.5, -0.5)]
    with pytest.raises(TypeError, match="'kl' parameter of plot_kl_matrix"):
        plot_kl_matrix(kl.to_numpy())


# --- Fig. 3 ------------------------------------------------------------------


def _bar_x(ax, label):
    """x of the bars of the setup `label`, one per network."""
    (container,) = [c for c in ax.containers if c.get_label() == label]
    return [bar.get_x() + bar.get_width() / 2 for bar in container]


def test_setup_comparison_bars_markers_baselines(results, paper):
    ax = plot_setup_comparison(results, paper)
    assert len(ax.patches) == len(NETWORKS) * len(SETUP_TASKS)
    labels = [c.get_label() for c in ax.containers if c.get_label()[0] != "_"]
    assert labels == ["GSTS-S", "GSTS-N", "GST*", "G*TS-S", "G*TS-N", "G*T*"]
    assert [t.get_text() for t in ax.get_xticklabels()] == [
        "cnn",
        "siamese-cnn",
        "lstm",
        "siamese-lstm",
    ]
    pooled = results[(results.protocol == "leak-free") & (results.gesture == "all")]
    gst = pooled[(pooled.setup == "GST*") & (pooled.network == "lstm")]
    (container,) = [c for c in ax.containers if c.get_label() == "GST*"]
    assert container[2].get_height() == pytest.approx(gst.window_f1.mean())

    (marks,) = [line for line in ax.lines if line.get_label() == "paper"]
    assert len(marks.get_xdata()) == len(paper.dropna(subset=["micro_f1"]))
    cnn_gst = paper[(paper.setup == "GST*") & (paper.network == "CNN")].micro_f1
    x_cnn_gst = _bar_x(ax, "GST*")[0]
    at = np.isclose(marks.get_xdata(), x_cnn_gst)
    assert marks.get_ydata()[at].tolist() == cnn_gst.tolist()

    lines = {c.get_label(): c for c in ax.collections if isinstance(c, LineCollection)}
    assert set(BASELINES) <= set(lines)
    segments = lines["majority"].get_segments()
    assert len(segments) == len(NETWORKS) * len(SETUP_TASKS)
    major = pooled[(pooled.network == "majority") & (pooled.setup == "G*T*")]
    # The G*T* segments sit on the G*T* bars at the baseline's mean.
    x_gtt = _bar_x(ax, "G*T*")
    on_gtt = [s for s in segments if np.isclose(s[:, 0].mean(), x_gtt).any()]
    assert len(on_gtt) == len(NETWORKS)
    assert all(np.allclose(s[:, 1], major.window_f1.mean()) for s in on_gtt)


def test_setup_comparison_options(results, paper):
    ax = plot_setup_comparison(results, False, networks=["lstm", "siamese-lstm"])
    assert not [line for line in ax.lines if line.get_label() == "paper"]
    assert len(ax.patches) == 2 * len(SETUP_TASKS)
    # cnn and siamese-cnn become baselines when not drawn as bars.
    lines = {c.get_label() for c in ax.collections if isinstance(c, LineCollection)}
    assert {"cnn", "siamese-cnn", *BASELINES} <= lines
    only_gtt = results[results.setup == "G*T*"]
    ax = plot_setup_comparison(only_gtt, paper, protocol="carry-over")
    assert len(ax.patches) == len(NETWORKS)
    assert "carry-over" in ax.get_title()


def test_setup_comparison_errors(results, paper):
    with pytest.raises(ValueError, match="no pooled rows"):
        plot_setup_comparison(results[results.gesture != "all"], paper)
    with pytest.raises(ValueError, match="paper lacks column.*micro_f1"):
        plot_setup_comparison(results, paper.drop(columns="micro_f1"))
    with pytest.raises(TypeError, match="'paper' parameter of plot_setup_comparison"):
        plot_setup_comparison(results, "paper_table1.csv")


def test_shipped_paper_table():
    resource = importlib.resources.files("sksiam.experiments") / "data"
    if (resource / "paper_table1.csv").is_file():
        micro = _paper_micro(None)
        assert len(micro) == 22
        assert micro[("GST*", "both", "siamese-lstm")] == 0.95
        assert micro[("G*TS", "Needle_Passing", "cnn")] == 0.56
    else:
        with pytest.raises(FileNotFoundError, match="paper=False"):
            _paper_micro(None)


# --- write_figures -----------------------------------------------------------


def _is_png(path):
    return path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_write_figures(results, paper, tmp_path):
    kl = pd.DataFrame(np.eye(3), index=GESTURES[:3], columns=GESTURES[:3])
    paths = write_figures(results, tmp_path / "figs", paper=paper, kl=kl)
    assert [p.name for p in paths] == [
        "fig2a_f1_vs_error.png",
        "fig2b_kl.png",
        "fig3_setups.png",
        "fig2a_f1_vs_error_carry-over.png",
        "fig3_setups_carry-over.png",
    ]
    assert all(p.parent == tmp_path / "figs" and _is_png(p) for p in paths)


def test_write_figures_from_csv_and_subsets(results, tmp_path):
    csv = tmp_path / "results.csv"
    results[results.protocol == "leak-free"].to_csv(csv, index=False)
    paths = write_figures(csv, tmp_path, paper=False)
    assert [p.name for p in paths] == ["fig2a_f1_vs_error.png", "fig3_setups.png"]
    assert all(_is_png(p) for p in paths)
    no_gsts = results[(results.setup != "GSTS") & (results.protocol == "leak-free")]
    paths = write_figures(no_gsts, tmp_path / "b", paper=False)
    assert [p.name for p in paths] == ["fig3_setups.png"]
    with pytest.raises(ValueError, match="results is empty"):
        write_figures(results.iloc[:0], tmp_path, paper=False)


def test_setup_comparison_draws_table1_blocks_only():
    pytest.importorskip("matplotlib")
    from sksiam.experiments._figures import plot_setup_comparison

    rows = [
        {
            "setup": s,
            "task": t,
            "network": "cnn",
            "gesture": "all",
            "fold": 1,
            "protocol": "leak-free",
            "window_f1": 0.5,
        }
        for s in ("GSTS", "GST*", "G*TS", "G*T*")
        for t in ("Suturing", "Needle_Passing", "both")
    ]
    ax = plot_setup_comparison(pd.DataFrame(rows), paper=False)
    # GSTS and G*TS per task (2 + 2 bars), GST* and G*T* on both tasks (1 + 1).
    assert len(ax.patches) == 6
