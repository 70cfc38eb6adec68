"""Table I: the paper's shipped values, the summary cells and their layout."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sksiam.experiments import (
    RESULT_COLUMNS,
    format_summary,
    load_paper_table,
    summarize_results,
)
from sksiam.experiments._table import overview_table

REFERENCE = Path(__file__).resolve().parents[3] / "shared" / "reference"


def test_paper_table_values():
    paper = load_paper_table().set_index(["setup", "task", "network", "gesture"])
    assert paper.loc[("GSTS", "Suturing", "cnn", "G1"), "paper_f1"] == 0.66
    assert paper.loc[("GSTS", "Suturing", "cnn", "micro"), "paper_f1"] == 0.78
    assert paper.loc[("GST*", "both", "siamese-lstm", "G6"), "paper_f1"] == 0.95
    assert (
        paper.loc[("G*TS", "Needle_Passing", "siamese-cnn", "micro"), "paper_f1"]
        == 0.74
    )
    # G*TS and G*T* have micro F1 only; G*T* only the two LSTM networks.
    gstar = paper.xs("G*T*", level="setup")
    assert set(gstar.index.get_level_values("gesture")) == {"micro"}
    assert set(gstar.index.get_level_values("network")) == {"lstm", "siamese-lstm"}
    assert len(paper) == 12 * 6 + 8 + 2
    assert paper["paper_f1"].between(0, 1).all()


@pytest.mark.skipif(
    not (REFERENCE / "paper_table1.csv").exists(), reason="reference folder absent"
)
def test_shipped_paper_table_is_the_reference_copy():
    shipped = Path(__file__).resolve().parents[2] / "sksiam/experiments/data"
    assert (shipped / "paper_table1.csv").read_text() == (
        REFERENCE / "paper_table1.csv"
    ).read_text()


def test_paper_data_rows():
    data = load_paper_table("data").set_index(["task", "gesture"])
    assert tuple(data.loc[("both", "all")]) == (1094, 456)
    assert tuple(data.loc[("Suturing", "G6")]) == (163, 121)
    for task in ("Suturing", "Needle_Passing", "both"):
        per_gesture = data.loc[task].drop(index="all")
        assert (per_gesture.sum() == data.loc[(task, "all")]).all()
    tasks = data.loc["Suturing"] + data.loc["Needle_Passing"]
    assert (tasks == data.loc["both"]).all().all()


def _row(**values):
    row = dict.fromkeys(RESULT_COLUMNS, 0)
    row.update(protocol="leak-free", seconds=1.0, train_error_pct=50.0)
    row.update(values)
    return row


def _window_row(network, gesture, fold, counts, **values):
    """A GST* row of both tasks with window counts (tp, fp, fn, tn) and their F1."""
    tp, fp, fn, tn = counts
    return _row(
        setup="GST*",
        task="both",
        network=network,
        gesture=gesture,
        fold=fold,
        window_tp=tp,
        window_fp=fp,
        window_fn=fn,
        window_tn=tn,
        window_f1=2 * tp / (2 * tp + fp + fn),
        n_windows=tp + fp + fn + tn,
        **values,
    )


def _fake_results():
    """GST*, both tasks: cnn and all-erroneous, gestures G1 and G3, two folds."""
    rows = []
    cells = {
        # (network, gesture, fold): (tp, fp, fn, tn)
        ("cnn", "G1", 1): (3, 1, 1, 5),
        ("cnn", "G1", 2): (1, 0, 3, 4),
        ("cnn", "G3", 1): (4, 4, 0, 2),
        ("cnn", "G3", 2): (2, 2, 2, 2),
        ("all-erroneous", "G1", 1): (4, 6, 0, 0),
        ("all-erroneous", "G1", 2): (4, 4, 0, 0),
        ("all-erroneous", "G3", 1): (4, 6, 0, 0),
        ("all-erroneous", "G3", 2): (4, 4, 0, 0),
    }
    for (network, gesture, fold), counts in cells.items():
        rows.append(
            _window_row(
                network,
                gesture,
                fold,
                counts,
                n_instances=fold + 2,
                n_erroneous_instances=fold,
            )
        )
    frame = pd.DataFrame(rows)
    # The pooled rows: each fold's windows of both gestures.
    pooled = []
    for (network, fold), group in frame.groupby(["network", "fold"]):
        counts = [group[f"window_{k}"].sum() for k in ("tp", "fp", "fn", "tn")]
        pooled.append(
            _window_row(
                network,
                "all",
                fold,
                counts,
                n_instances=group["n_instances"].sum(),
                n_erroneous_instances=group["n_erroneous_instances"].sum(),
            )
        )
    return pd.concat([frame, pd.DataFrame(pooled)], ignore_index=True)


def test_summary_cells():
    summary = summarize_results(_fake_results()).set_index(["network", "gesture"])
    g1 = summary.loc[("cnn", "G1")]
    f1s = [2 * 3 / (6 + 2), 2 * 1 / (2 + 3)]
    assert g1["folds"] == 2
    assert g1["f1_mean"] == pytest.approx(np.mean(f1s))
    assert g1["f1_std"] == pytest.approx(np.std(f1s, ddof=1))
    assert g1["f1_pooled"] == pytest.approx(2 * 4 / (8 + 1 + 4))
    assert g1["paper_f1"] == 0.74
    assert g1["n_instances"] == 3 + 4 and g1["n_erroneous_instances"] == 3
    assert g1["window_error_pct"] == pytest.approx(100 * 8 / 18)
    micro = summary.loc[("cnn", "micro")]
    # Pooled over folds and gestures: TP 10, FP 7, FN 6.
    assert micro["f1_pooled"] == pytest.approx(20 / (20 + 7 + 6))
    assert micro["paper_f1"] == 0.86
    assert np.isnan(summary.loc[("all-erroneous", "micro"), "paper_f1"])
    # Networks in Table I's order, baselines after them.
    assert list(summary.index.get_level_values("network").unique()) == [
        "cnn",
        "all-erroneous",
    ]


def test_summary_without_paper_values():
    summary = summarize_results(_fake_results(), paper=False)
    assert summary["paper_f1"].isna().all()
    text = format_summary(summary, paper=False)
    assert "[" not in text and "paper" not in text


def test_summary_needs_the_results_columns():
    with pytest.raises(ValueError, match="window_tp"):
        summarize_results(_fake_results().drop(columns="window_tp"))
    with pytest.raises(TypeError, match="DataFrame"):
        summarize_results([1, 2])


def _lines(text, title):
    block = text.split(title)[1].split("###")[0]
    return [line for line in block.strip().splitlines() if line.startswith("|")]


def test_markdown_layout_like_table_1():
    results = _fake_results()
    gsts = results.assign(setup="GSTS", task="Suturing")
    g_t = results[results["gesture"] == "all"].assign(setup="G*T*")
    carried = results.assign(protocol="carry-over")
    text = format_summary(
        summarize_results(pd.concat([results, gsts, g_t, carried], ignore_index=True))
    )
    # Blocks in Table I's order, protocols labelled, leak-free first.
    order = [
        "### GSTS, Suturing (leak-free)",
        "### GST*, both tasks (leak-free)",
        "### G*T*, both tasks (leak-free)",
        "## Protocol: carry-over",
        "### GST*, both tasks (carry-over)",
    ]
    positions = [text.index(t) for t in order]
    assert positions == sorted(positions)
    assert "Audit, not a result" in text
    lines = _lines(text, "### GST*, both tasks (leak-free)")
    assert lines[0] == (
        "| network | G1 | G3 | micro F1 pooled | micro F1 folds | paper micro F1 |"
    )
    cnn = lines[2].split(" | ")
    assert cnn[0] == "| CNN"
    f1s = [0.75, 0.4]  # G1, folds 1 and 2
    # mean ± std over folds [paper]
    assert cnn[1] == f"{np.mean(f1s):.2f} ± {np.std(f1s, ddof=1):.2f} [0.74]"
    assert cnn[3] == "0.61" and cnn[5].startswith("0.86")
    assert lines[3].startswith("| all-erroneous | ")
    # The Data rows: ours [the paper's label-file counts].
    data = [line for line in lines if line.startswith("| Data: instances")][0]
    assert "7 [59]" in data and "[1094]" in data
    # G*T* shows micro F1 only, as the paper does.
    assert _lines(text, "### G*T*, both tasks (leak-free)")[0] == (
        "| network | micro F1 pooled | micro F1 folds | paper micro F1 |"
    )


def test_overview_table():
    table = overview_table(summarize_results(_fake_results()))
    assert list(table.columns) == ["GST* both tasks"]
    assert table.loc["CNN", "GST* both tasks"] == "0.61 [0.86]"
    # TP 16, FP 20 over both folds: 32 / 52.
    assert table.loc["all-erroneous", "GST* both tasks"] == "0.62"


def test_the_paper_table_is_read_and_named_once():
    from sksiam.experiments._figures import _paper_micro

    long = load_paper_table()
    micro = long[long["gesture"] == "micro"]
    expected = {
        (s, t, n): v
        for s, t, n, v in micro[["setup", "task", "network", "paper_f1"]].to_numpy()
    }
    assert _paper_micro(None) == expected
    # A table in the shipped layout, names in any case, maps the same way.
    wide = pd.DataFrame(
        {
            "setup": ["GSTS"],
            "task": ["Suturing"],
            "network": ["SIAMESE-cnn"],
            "G1": [0.5],
            "micro_f1": [0.6],
        }
    )
    assert _paper_micro(wide) == {("GSTS", "Suturing", "siamese-cnn"): 0.6}


def test_without_the_paper_the_shipped_table_is_not_needed(monkeypatch):
    from sksiam.experiments import _table

    def missing(name):
        raise FileNotFoundError(name)

    monkeypatch.setattr(_table, "_read_data_csv", missing)
    summary = summarize_results(_fake_results(), paper=False)
    assert summary["paper_f1"].isna().all()
    assert "paper" not in format_summary(summary, paper=False)
    with pytest.raises(FileNotFoundError):
        summarize_results(_fake_results())


def test_table_arguments_are_validated():
    with pytest.raises(ValueError, match="'kind' parameter of load_paper_table"):
        load_paper_table("micro")
    with pytest.raises(ValueError, match="'paper' parameter of summarize_results"):
        summarize_results(_fake_results(), paper="no")
