"""Table I: per-fold results summarised and laid out as in the paper, beside it."""

import importlib.resources
import io

import numpy as np
import pandas as pd
from sklearn.utils._param_validation import StrOptions, validate_params

from ..utils import natural_sort_key
from ._constants import (
    ALL_GESTURES,
    ALL_TASKS,
    BASELINES,
    PROTOCOLS,
    RESULT_COLUMNS,
    SETUP_NAMES,
)

__all__ = ["format_summary", "load_paper_table", "summarize_results"]

#: The (setup, task) blocks of Table I, in its order, and whether the paper
#: shows per-gesture cells for them (G*TS and G*T* show micro F1 only).
TABLE1_BLOCKS = (
    ("GSTS", "Suturing", True),
    ("GSTS", "Needle_Passing", True),
    ("GST*", ALL_TASKS, True),
    ("G*TS", "Suturing", False),
    ("G*TS", "Needle_Passing", False),
    ("G*T*", ALL_TASKS, False),
)

#: How the paper's table names our networks.
PAPER_NAMES = {
    "cnn": "CNN",
    "siamese-cnn": "Siamese-CNN",
    "lstm": "LSTM",
    "siamese-lstm": "Siamese-LSTM",
}

MICRO = "micro"

SUMMARY_COLUMNS = (
    "protocol",
    "setup",
    "task",
    "network",
    "gesture",
    "folds",
    "f1_mean",
    "f1_std",
    "f1_pooled",
    "paper_f1",
    "n_instances",
    "n_erroneous_instances",
    "instance_error_pct",
    "n_windows",
    "window_error_pct",
    "train_error_pct",
)


def _read_data_csv(name):
    """A table shipped in sksiam/experiments/data/."""
    try:
        text = (
            importlib.resources.files("sksiam.experiments")
            .joinpath("data", name)
            .read_text(encoding="utf-8")
        )
    except (FileNotFoundError, ModuleNotFoundError, NotADirectoryError) as exc:
        raise FileNotFoundError(
            f"the paper's Table I (sksiam/experiments/data/{name}) is not "
            "installed with this copy of sksiam; pass paper=False to go without "
            "the paper's values (or paper=<DataFrame> where a function takes one)."
        ) from exc
    return pd.read_csv(io.StringIO(text))


def _paper_network(name):
    """Our name of a network as the paper writes it (CNN -> cnn), any case."""
    ours = {paper.lower(): network for network, paper in PAPER_NAMES.items()}
    return ours.get(str(name).lower(), str(name).lower())


def _paper_long(wide):
    """Table I's F1 cells in the layout of paper_table1.csv, in long form."""
    wide = wide.assign(network=wide["network"].map(_paper_network))
    long = wide.rename(columns={"micro_f1": MICRO}).melt(
        id_vars=["setup", "task", "network"], var_name="gesture", value_name="paper_f1"
    )
    return long.dropna(subset=["paper_f1"]).reset_index(drop=True)


@validate_params(
    {"kind": [StrOptions({"f1", "data"})]}, prefer_skip_nested_validation=True
)
def load_paper_table(kind="f1"):
    """The paper's Table I, shipped with sksiam, in long form.

    Parameters
    ----------
    kind : {"f1", "data"}, default="f1"
        ``"f1"``: the F1 cells (transcribed from the paper; per-gesture cells
        are the mean F1 over the five LOSO folds, ``micro`` is the printed
        micro F1, which may be a transcription error in the paper itself:
        several printed micro values equal one of the row's gesture cells,
        e.g. every GST* row's equals its G6 cell). ``"data"``: the "Data"
        rows, instances and erroneous instances per task and gesture
        (``"all"`` is G1-G6 without G5), counted from the label files.

    Returns
    -------
    table : DataFrame
        ``"f1"``: columns ``setup, task, network, gesture, paper_f1`` with
        our network names (``cnn``, ``siamese-cnn``, ...) and gesture
        ``"micro"`` for the micro F1; ``"data"``: columns ``task, gesture,
        instances, erroneous``.

    Examples
    --------
    >>> from sksiam.experiments import load_paper_table
    >>> paper = load_paper_table()
    >>> paper.query("setup == 'GST*' and network == 'cnn' and gesture == 'G1'")
      setup  task network gesture  paper_f1
    8  GST*  both     cnn      G1      0.74
    >>> load_paper_table("data").query("task == 'both' and gesture == 'all'")
        task gesture  instances  erroneous
    17  both     all       1094        456
    """
    if kind == "data":
        return _read_data_csv("paper_table1_data.csv")
    return _paper_long(_read_data_csv("paper_table1.csv"))


def _check_results(results):
    missing = [c for c in RESULT_COLUMNS if c not in results.columns]
    if missing:
        raise ValueError(
            f"results lacks the column(s) {missing} of results.csv (see "
            "sksiam.experiments.RESULT_COLUMNS)."
        )


def _pooled_f1(group):
    tp, fp, fn = (group[f"window_{k}"].sum() for k in ("tp", "fp", "fn"))
    return 2 * tp / (2 * tp + fp + fn) if tp + fp + fn else 0.0


@validate_params(
    {
        "results": [pd.DataFrame],
        "blocks": ["array-like"],
        "paper": ["boolean"],
    },
    prefer_skip_nested_validation=True,
)
def summarize_results(results, *, blocks=TABLE1_BLOCKS, paper=True):
    """Summarise per-fold results as the cells of Table I, with the paper's.

    Parameters
    ----------
    results : DataFrame
        The rows of ``results.csv`` (see :func:`run_experiments`).
    blocks : sequence of (setup, task, per_gesture), default=TABLE1_BLOCKS
        The (setup, task) blocks to summarise, Table I's by default; every
        block gets per-gesture lines and a ``"micro"`` line (the third item
        only says whether :func:`format_summary` shows the gestures).
    paper : bool, default=True
        Whether to add the paper's values (``paper_f1``); False for data other
        than JIGSAWS (e.g. synthetic), where they mean nothing.

    Returns
    -------
    summary : DataFrame
        One line per protocol, block, network and gesture (``"micro"`` for
        all of the block's gestures), with columns ``folds`` (folds with
        rows), ``f1_mean`` and ``f1_std`` (mean and sample standard deviation
        over the folds of the fold's window F1; for ``"micro"``, of the F1
        over all the fold's windows), ``f1_pooled`` (window F1 of all test
        windows of all folds at once), ``paper_f1`` (Table I's value, NaN
        where it has none), ``n_instances`` and ``n_erroneous_instances``
        (over all folds: each instance is tested once), ``instance_error_pct``,
        ``n_windows``, ``window_error_pct`` (erroneous share of the test
        windows) and ``train_error_pct`` (erroneous share of the training
        windows of the model(s) that scored them, mean over folds).

    Examples
    --------
    >>> import tempfile
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> from sksiam.experiments import run_experiments, summarize_results
    >>> X, y = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0,
    ...                                 return_X_y=True)
    >>> with tempfile.TemporaryDirectory() as out:
    ...     res = run_experiments(X, y, out, setups=["GST*"],
    ...                           networks=["all-erroneous"], progress=False)
    >>> summary = summarize_results(res)
    >>> summary[["setup", "task", "gesture", "folds", "paper_f1"]].tail(2)
      setup  task gesture  folds  paper_f1
    4  GST*  both      G6      2       NaN
    5  GST*  both   micro      2       NaN
    """
    _check_results(results)
    # Without the paper, the shipped table is not even read.
    paper_f1 = (
        load_paper_table().set_index(["setup", "task", "network", "gesture"])[
            "paper_f1"
        ]
        if paper
        else pd.Series(dtype=float)
    )
    lines = []
    for protocol in [p for p in PROTOCOLS if p in set(results["protocol"])]:
        by_protocol = results[results["protocol"] == protocol]
        for setup, task, _ in blocks:
            block = by_protocol[
                (by_protocol["setup"] == setup) & (by_protocol["task"] == task)
            ]
            if block.empty:
                continue
            gestures = sorted(
                set(block["gesture"]) - {ALL_GESTURES}, key=natural_sort_key
            )
            for network in _network_order(block["network"]):
                rows = block[block["network"] == network]
                for gesture in [*gestures, ALL_GESTURES]:
                    cell = rows[rows["gesture"] == gesture]
                    if cell.empty:
                        continue
                    name = MICRO if gesture == ALL_GESTURES else gesture
                    key = (setup, task, network, name)
                    n_windows = int(cell["n_windows"].sum())
                    n_inst = int(cell["n_instances"].sum())
                    n_err = int(cell["n_erroneous_instances"].sum())
                    positives = cell["window_tp"].sum() + cell["window_fn"].sum()
                    lines.append(
                        {
                            "protocol": protocol,
                            "setup": setup,
                            "task": task,
                            "network": network,
                            "gesture": name,
                            "folds": int(cell["fold"].nunique()),
                            "f1_mean": cell["window_f1"].mean(),
                            "f1_std": cell["window_f1"].std(ddof=1),
                            "f1_pooled": _pooled_f1(cell),
                            "paper_f1": paper_f1.get(key, np.nan),
                            "n_instances": n_inst,
                            "n_erroneous_instances": n_err,
                            "instance_error_pct": 100.0 * n_err / n_inst,
                            "n_windows": n_windows,
                            "window_error_pct": 100.0 * positives / n_windows,
                            "train_error_pct": cell["train_error_pct"].mean(),
                        }
                    )
    return pd.DataFrame(lines, columns=list(SUMMARY_COLUMNS))


def _network_order(names):
    """Networks in Table I's order, then the baselines, then anything else."""
    preferred = [*PAPER_NAMES, *BASELINES]
    names = set(names)
    rest = sorted(names - set(preferred))
    return [n for n in preferred if n in names] + rest


def _display(network):
    return PAPER_NAMES.get(network, network)


def _fmt(value, digits=2):
    return "-" if pd.isna(value) else f"{value:.{digits}f}"


def _cell(line):
    """'0.61 ± 0.08 [0.66]': mean ± std over folds [paper]."""
    text = _fmt(line["f1_mean"])
    if not pd.isna(line["f1_std"]):
        text += f" ± {_fmt(line['f1_std'])}"
    if not pd.isna(line["paper_f1"]):
        text += f" [{_fmt(line['paper_f1'])}]"
    return text


def _md_table(header, rows):
    out = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---" for _ in header) + "|",
    ]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def _task_label(task):
    return "both tasks" if task == ALL_TASKS else task.replace("_", " ")


def _data_rows(block, paper_data, task, gestures):
    """The "Data" rows: instances and erroneous instances, ours [paper's]."""
    first = block[block["network"] == block["network"].iloc[0]].set_index("gesture")
    paper = paper_data[paper_data["task"] == task].set_index("gesture")
    inst, err, win = (
        ["Data: instances"],
        ["Data: erroneous"],
        ["Data: erroneous windows"],
    )
    for g in [*gestures, MICRO]:
        pg = "all" if g == MICRO else g
        if g not in first.index:
            inst.append("-")
            err.append("-")
            win.append("-")
            continue
        line = first.loc[g]
        i_text = f"{line['n_instances']}"
        e_text = f"{line['n_erroneous_instances']} ({line['instance_error_pct']:.0f}%)"
        if pg in paper.index:
            p = paper.loc[pg]
            i_text += f" [{p['instances']}]"
            e_text += (
                f" [{p['erroneous']} ({100 * p['erroneous'] / p['instances']:.0f}%)]"
            )
        inst.append(i_text)
        err.append(e_text)
        win.append(f"{line['window_error_pct']:.0f}%")
    return [inst, err, win]


@validate_params(
    {
        "summary": [pd.DataFrame],
        "blocks": ["array-like"],
        "paper": ["boolean"],
    },
    prefer_skip_nested_validation=True,
)
def format_summary(summary, *, blocks=TABLE1_BLOCKS, paper=True):
    """Render a :func:`summarize_results` table as Markdown, laid out like Table I.

    Each block (setup and task) is a table: one line per network (the
    paper's four first, then the baselines), one column per gesture with
    ``mean ± std`` of the window F1 over the folds and the paper's value in
    brackets, the micro F1 both pooled and as mean ± std of the folds, the
    paper's printed micro F1, and the "Data" rows. Blocks for which the paper
    shows micro F1 only (G*TS, G*T*) show micro F1 only. The protocols come
    one after the other, each labelled.

    Parameters
    ----------
    summary : DataFrame
        From :func:`summarize_results`.
    blocks : sequence of (setup, task, per_gesture), default=TABLE1_BLOCKS
        Blocks to show, in order.
    paper : bool, default=True
        Whether to show the paper's columns and counts (False for data other
        than JIGSAWS).

    Returns
    -------
    text : str
        Markdown.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.experiments import format_summary
    >>> summary = pd.DataFrame([{
    ...     "protocol": "leak-free", "setup": "G*T*", "task": "both",
    ...     "network": "lstm", "gesture": "micro", "folds": 5, "f1_mean": 0.61,
    ...     "f1_std": 0.04, "f1_pooled": 0.62, "paper_f1": 0.67,
    ...     "n_instances": 1068, "n_erroneous_instances": 445,
    ...     "instance_error_pct": 41.7, "n_windows": 3375,
    ...     "window_error_pct": 57.4, "train_error_pct": 57.4}])
    >>> print(format_summary(summary).splitlines()[-4])
    | LSTM | 0.62 | 0.61 ± 0.04 | 0.67 |
    """
    paper_data = (
        load_paper_table("data")
        if paper
        else pd.DataFrame(columns=["task", "gesture", "instances", "erroneous"])
    )
    parts = []
    for protocol in [p for p in PROTOCOLS if p in set(summary["protocol"])]:
        text = _PROTOCOL_TEXT[protocol]
        if not paper:
            text = text.split(" The paper does not say")[0].replace(
                " [the paper's value]", ""
            )
        parts.append(f"## Protocol: {protocol}\n\n{text}")
        by_protocol = summary[summary["protocol"] == protocol]
        for setup, task, per_gesture in blocks:
            block = by_protocol[
                (by_protocol["setup"] == setup) & (by_protocol["task"] == task)
            ]
            if block.empty:
                continue
            gestures = (
                sorted(set(block["gesture"]) - {MICRO}, key=natural_sort_key)
                if per_gesture
                else []
            )
            header = ["network", *gestures, "micro F1 pooled", "micro F1 folds"]
            header += ["paper micro F1"] if paper else []
            rows = []
            for network in _network_order(block["network"]):
                lines = block[block["network"] == network].set_index("gesture")
                row = [_display(network)]
                for g in gestures:
                    row.append(_cell(lines.loc[g]) if g in lines.index else "-")
                micro = lines.loc[MICRO] if MICRO in lines.index else None
                if micro is None:
                    row += ["-", "-"]
                else:
                    folds = _fmt(micro["f1_mean"])
                    if not pd.isna(micro["f1_std"]):
                        folds += f" ± {_fmt(micro['f1_std'])}"
                    row += [_fmt(micro["f1_pooled"]), folds]
                if paper:
                    row.append("-" if micro is None else _fmt(micro["paper_f1"]))
                rows.append(row)
            data = _data_rows(block, paper_data, task, gestures)
            rows += [r + [""] * (len(header) - len(r)) for r in data]
            title = f"### {setup}, {_task_label(task)} ({protocol})"
            parts.append(f"{title}\n\n{_md_table(header, rows)}")
    return "\n\n".join(parts) + "\n"


_PROTOCOL_TEXT = {
    "leak-free": (
        "A fresh model per fold, fitted on the training supertrials only. Cells: "
        "window F1, mean ± sample std over the LOSO folds [the paper's value]. "
        "*micro F1 pooled*: window F1 over all test windows of all folds at "
        "once; *micro F1 folds*: mean ± std over the folds of each fold's F1 "
        "over all its windows. The paper does not say which of the two its "
        "micro F1 is, and its printed micro column may be a transcription "
        "error (several values equal one of the row's gesture cells). Data "
        "rows: our instances with kinematics [the paper's label-file counts]; "
        "erroneous windows is the share that an all-erroneous detector's F1, "
        "2p / (1 + p), depends on."
    ),
    "carry-over": (
        "**Audit, not a result**: the original code's protocol, one model per "
        "setup and detector trained on fold after fold (held-out supertrials in "
        "order) and scored after each, so that every fold after the first is "
        "scored by a model that has trained on its test data. Cells as above."
    ),
}


def overview_table(summary, *, protocol="leak-free", blocks=TABLE1_BLOCKS):
    """Pooled micro F1 of every detector in every block [paper], one protocol.

    Returns
    -------
    table : DataFrame
        Index: detectors; columns: blocks (``"GSTS Suturing"``, ...); cells
        as text.
    """
    sub = summary[(summary["protocol"] == protocol) & (summary["gesture"] == MICRO)]
    columns = {}
    for setup, task, _ in blocks:
        block = sub[(sub["setup"] == setup) & (sub["task"] == task)]
        if block.empty:
            continue
        col = {}
        for _, line in block.iterrows():
            text = _fmt(line["f1_pooled"])
            if not pd.isna(line["paper_f1"]):
                text += f" [{_fmt(line['paper_f1'])}]"
            col[_display(line["network"])] = text
        columns[f"{setup} {_task_label(task)}"] = col
    order = [_display(n) for n in _network_order(sub["network"])]
    return pd.DataFrame(columns).reindex(order).fillna("-")


def setups_in(results):
    """Setups present in `results`, in Table I's order."""
    return [s for s in SETUP_NAMES if s in set(results["setup"])]


def networks_in(results):
    """Detectors present in `results`: networks first, then baselines."""
    return _network_order(results["network"])
