"""The reproduction figures: Fig. 2a, 2b and 3 of Li et al. (2022).

matplotlib is an optional dependency (``pip install sksiam[plot]``), imported
only when a function here draws. The ``plot_*`` functions draw on a given
Axes (or a new pyplot figure); :func:`write_figures` builds its figures
without pyplot, so it neither needs a display nor changes the user's backend,
and never shows anything.
"""

import os
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.utils._param_validation import Options, validate_params

from ..compose import SETUPS
from ..utils import natural_sort_key
from ._table import MICRO, PAPER_NAMES, _paper_long, load_paper_table

__all__ = [
    "plot_f1_vs_error_rate",
    "plot_kl_matrix",
    "plot_setup_comparison",
    "write_figures",
]

#: The paper's four networks, in its Table I order; other networks are baselines.
PAPER_NETWORKS = tuple(PAPER_NAMES)
_TASK_SHORT = {"Suturing": "S", "Needle_Passing": "N"}
_TASK_MARKERS = {"Suturing": "o", "Needle_Passing": "^"}
_PAPER_COLUMNS = ("setup", "task", "network", "micro_f1")


def _matplotlib():
    try:
        import matplotlib
    except ImportError as exc:
        raise ImportError(
            "sksiam's figures need matplotlib, an optional dependency: "
            "pip install sksiam[plot]"
        ) from exc
    return matplotlib


def _new_axes(ax, figsize):
    """`ax`, or the Axes of a new pyplot figure."""
    _matplotlib()
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=figsize)[1]


_PAPER = [pd.DataFrame, None, Options(bool, {False})]


def _check_results(results, columns, what):
    absent = [c for c in columns if c not in results.columns]
    if absent:
        raise ValueError(
            f"{what}: results lack column(s) {absent}; got columns "
            f"{list(results.columns)}."
        )


def _select(results, what, *, protocol, **equal):
    rows = results[results["protocol"] == protocol]
    if rows.empty:
        raise ValueError(
            f"{what}: no results for protocol={protocol!r}; results hold protocols "
            f"{sorted(results['protocol'].astype(str).unique())}."
        )
    return rows


def _order(values, preferred):
    """`preferred` values present first, in order, then the others sorted."""
    present = list(dict.fromkeys(values))
    head = [v for v in preferred if v in present]
    return head + sorted((v for v in present if v not in head), key=natural_sort_key)


def _setup_label(setup, task):
    if task == "both":
        return setup
    return f"{setup}-{_TASK_SHORT.get(task, task)}"


@validate_params(
    {
        "results": [pd.DataFrame],
        "ax": "no_validation",
        "protocol": [str],
        "networks": ["array-like", str, None],
        "metric": [str],
    },
    prefer_skip_nested_validation=True,
)
def plot_f1_vs_error_rate(
    results, ax=None, *, protocol="leak-free", networks=None, metric="window_f1"
):
    """F1 against the training error percentage of each GSTS model (Fig. 2a).

    One point per gesture and task specific (GSTS) model, that is per task,
    gesture and network: x is its training error percentage and y its
    `metric`, both averaged over the folds. The legend gives each network's
    Pearson correlation over its points; the paper reports a positive
    correlation for every network.

    Parameters
    ----------
    results : DataFrame
        The runner's per-fold results (``results.csv``), with at least the
        columns ``setup``, ``task``, ``network``, ``gesture``, ``protocol``,
        ``train_error_pct`` and `metric`. Only the rows of setup ``"GSTS"``
        with a gesture and a task are drawn, not the pooled ones (gesture
        ``"all"`` or task ``"both"``).
    ax : matplotlib Axes, default=None
        Where to draw; None makes a new figure.
    protocol : str, default="leak-free"
        Which evaluation protocol's rows to draw.
    networks : sequence of str, default=None
        Networks to draw, in legend order; None draws those of the paper
        (cnn, siamese-cnn, lstm, siamese-lstm) that `results` holds, or every
        network when it holds none of them.
    metric : str, default="window_f1"
        Column plotted on the y axis.

    Returns
    -------
    ax : matplotlib Axes
        One scatter per network and task; each point is labelled with its
        gesture.

    Raises
    ------
    ValueError
        If `results` lacks a column or holds no GSTS gesture rows for
        `protocol` and `networks`.

    See Also
    --------
    write_figures : Writes this figure and the others to PNG files.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.experiments._figures import plot_f1_vs_error_rate
    >>> results = pd.DataFrame({
    ...     "setup": "GSTS", "task": "Suturing", "network": "cnn",
    ...     "gesture": ["G1", "G1", "G2", "G2", "G3", "G3"], "fold": [1, 2] * 3,
    ...     "protocol": "leak-free", "train_error_pct": [30, 32, 50, 52, 20, 22],
    ...     "window_f1": [0.5, 0.6, 0.8, 0.7, 0.3, 0.4]})
    >>> ax = plot_f1_vs_error_rate(results)
    >>> ax.collections[0].get_offsets().tolist()
    [[31.0, 0.55], [51.0, 0.75], [21.0, 0.35]]
    """
    what = "plot_f1_vs_error_rate"
    _check_results(
        results,
        ["setup", "task", "network", "gesture", "protocol", "train_error_pct", metric],
        what,
    )
    rows = _select(results, what, protocol=protocol)
    # Pooled rows (all gestures, or both tasks' models together) are no model.
    rows = rows[
        (rows["setup"] == "GSTS")
        & (rows["gesture"] != "all")
        & (rows["task"] != "both")
    ]
    present = list(dict.fromkeys(rows["network"]))
    if networks is None:
        networks = [n for n in PAPER_NETWORKS if n in present] or sorted(present)
    else:
        networks = [networks] if isinstance(networks, str) else list(networks)
    rows = rows[rows["network"].isin(networks)]
    if rows.empty:
        raise ValueError(
            f"{what}: no GSTS rows with a gesture for protocol={protocol!r} and "
            f"networks {networks}; the GSTS rows hold networks {sorted(present)}."
        )
    means = (
        rows.groupby(["network", "task", "gesture"], sort=False)[
            ["train_error_pct", metric]
        ]
        .mean()
        .reset_index()
    )
    ax = _new_axes(ax, (5.5, 4.0))
    from matplotlib.lines import Line2D

    colors = {net: f"C{i}" for i, net in enumerate(networks)}
    tasks = _order(means["task"], list(_TASK_MARKERS))
    markers = {t: _TASK_MARKERS.get(t, "s") for t in tasks}
    handles = []
    for net in networks:
        sub = means[means["network"] == net]
        if sub.empty:
            continue
        for task in tasks:
            pts = sub[sub["task"] == task]
            if pts.empty:
                continue
            ax.scatter(
                pts["train_error_pct"],
                pts[metric],
                color=colors[net],
                marker=markers[task],
                s=36,
                zorder=3,
            )
            for x, y, g in zip(
                pts["train_error_pct"], pts[metric], pts["gesture"], strict=True
            ):
                ax.annotate(
                    g, (x, y), xytext=(3, 3), textcoords="offset points", fontsize=7
                )
        x, y = sub["train_error_pct"].to_numpy(), sub[metric].to_numpy()
        ok = len(sub) >= 3 and np.std(x) > 0 and np.std(y) > 0
        r = f"r = {np.corrcoef(x, y)[0, 1]:.2f}" if ok else "r n/a"
        handles.append(
            Line2D([], [], color=colors[net], marker="o", ls="", label=f"{net} ({r})")
        )
    for task in tasks:
        handles.append(
            Line2D([], [], color="0.4", marker=markers[task], ls="", label=task)
        )
    ax.legend(handles=handles, fontsize=7, loc="best")
    ax.set_xlabel("errors in the training data (%)")
    ax.set_ylabel(f"{metric} (mean over folds)")
    ax.set_title(f"GSTS models: F1 vs training error rate ({protocol})", fontsize=9)
    ax.grid(alpha=0.3)
    return ax


@validate_params(
    {
        "kl": [pd.DataFrame],
        "ax": "no_validation",
        "cmap": "no_validation",
        "fmt": [str],
    },
    prefer_skip_nested_validation=True,
)
def plot_kl_matrix(kl, ax=None, *, cmap="viridis", fmt=".2f"):
    """Heatmap of a gesture-by-gesture KL divergence matrix (Fig. 2b).

    Every cell is annotated with its value; the cells whose row and column
    name the same gesture (the same gesture in the two tasks) are outlined in
    black, as in the paper.

    Parameters
    ----------
    kl : DataFrame
        A square or rectangular matrix of divergences, e.g. the result of
        :func:`sksiam.analysis.gesture_kl_matrix`; its index and column names
        label the axes.
    ax : matplotlib Axes, default=None
        Where to draw; None makes a new figure.
    cmap : str or Colormap, default="viridis"
        Colour map of the cells.
    fmt : str, default=".2f"
        Format of the annotations.

    Returns
    -------
    ax : matplotlib Axes
        With one text per cell and one outline per gesture shared by rows
        and columns.

    See Also
    --------
    sksiam.analysis.gesture_kl_matrix : Computes the matrix.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.experiments._figures import plot_kl_matrix
    >>> kl = pd.DataFrame([[0.2, 1.0], [0.9, 0.3]], index=["G1", "G2"],
    ...                   columns=["G1", "G2"])
    >>> ax = plot_kl_matrix(kl)
    >>> [t.get_text() for t in ax.texts]
    ['0.20', '1.00', '0.90', '0.30']
    >>> len(ax.patches)  # the two diagonal outlines
    2
    """
    values = kl.to_numpy(dtype=float)
    if values.size == 0:
        raise ValueError("kl is empty; nothing to plot.")
    ax = _new_axes(ax, (5.0, 4.2))
    from matplotlib.patches import Rectangle

    image = ax.imshow(values, cmap=cmap)
    ax.figure.colorbar(image, ax=ax, label="KL divergence (nats)")
    finite = values[np.isfinite(values)]
    middle = 0.5 * (finite.min() + finite.max()) if finite.size else 0.0
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            v = values[i, j]
            ax.text(
                j,
                i,
                format(v, fmt),
                ha="center",
                va="center",
                fontsize=8,
                # Light text on the dark end of viridis, dark on the light end.
                color="white" if np.isfinite(v) and v < middle else "black",
            )
    columns = list(kl.columns)
    for i, label in enumerate(kl.index):
        if label in columns:
            j = columns.index(label)
            ax.add_patch(
                Rectangle(
                    (j - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="black", lw=2.5
                )
            )
    ax.set_xticks(range(len(columns)), [str(c) for c in columns])
    ax.set_yticks(range(len(kl.index)), [str(r) for r in kl.index])
    ax.set_xlabel(kl.columns.name or "")
    ax.set_ylabel(kl.index.name or "")
    attrs = kl.attrs
    details = [
        attrs.get("estimator"),
        "mean over features" if attrs.get("per_feature") else None,
        attrs.get("direction"),
    ]
    details = ", ".join(d for d in details if d)
    normal = "normal " if attrs.get("normal_only") else ""
    title = f"KL divergence between {normal}gestures"
    ax.set_title(f"{title}\n({details})" if details else title, fontsize=9)
    return ax


def _paper_micro(paper):
    """{(setup, task, network): micro F1} from a Table I-shaped DataFrame."""
    if paper is False:
        return {}
    if paper is None:
        long = load_paper_table()
    else:
        absent = [c for c in _PAPER_COLUMNS if c not in paper.columns]
        if absent:
            raise ValueError(
                f"paper lacks column(s) {absent} (expected the layout of "
                f"paper_table1.csv: {list(_PAPER_COLUMNS)}); got "
                f"{list(paper.columns)}."
            )
        long = _paper_long(paper)
    micro = long[long["gesture"] == MICRO]
    return {
        (s, t, n): float(v)
        for s, t, n, v in zip(
            micro["setup"],
            micro["task"],
            micro["network"],
            micro["paper_f1"],
            strict=True,
        )
    }


@validate_params(
    {
        "results": [pd.DataFrame],
        "paper": _PAPER,
        "ax": "no_validation",
        "protocol": [str],
        "networks": ["array-like", str, None],
        "metric": [str],
    },
    prefer_skip_nested_validation=True,
)
def plot_setup_comparison(
    results,
    paper=None,
    ax=None,
    *,
    protocol="leak-free",
    networks=None,
    metric="window_f1",
):
    """Pooled F1 of every setup and network, beside the paper's (Fig. 3).

    For each network, one bar per setup (and task, for the task specific
    setups GSTS and G*TS): the mean over folds of the pooled (micro) `metric`
    of the rows whose gesture is ``"all"``, with the standard deviation over
    folds as error bar. The paper's micro F1 of Table I is marked in black
    on the matching bars. The other networks of `results` (trivial and
    feature baselines such as ``all-erroneous``, ``majority``) are drawn as
    short horizontal lines across the bars of the same setup, so that each
    network is seen beside what a detector that cannot be fooled achieves.

    Parameters
    ----------
    results : DataFrame
        The runner's per-fold results, with at least the columns ``setup``,
        ``task``, ``network``, ``gesture``, ``protocol`` and `metric`; only
        the pooled rows (``gesture == "all"``) are used.
    paper : DataFrame, None or False, default=None
        The paper's Table I in the layout of ``paper_table1.csv`` (columns
        ``setup, task, network, micro_f1``; network names are matched case
        insensitively, so CNN is cnn). None uses the copy shipped with
        sksiam; False draws no paper values.
    ax : matplotlib Axes, default=None
        Where to draw; None makes a new figure.
    protocol : str, default="leak-free"
        Which evaluation protocol's rows to draw.
    networks : sequence of str, default=None
        Networks drawn as bars, in order; None: the paper's four that
        `results` holds (or every network, if none of them). Every other
        network of `results` is drawn as a baseline line.
    metric : str, default="window_f1"
        Column plotted.

    Returns
    -------
    ax : matplotlib Axes
        One bar container per setup; the paper's values are one line of
        markers (label ``"paper"``); each baseline is one collection of
        segments labelled with its name.

    Raises
    ------
    ValueError
        If `results` lacks a column or has no pooled rows for `protocol`.
    FileNotFoundError
        If `paper` is None and the shipped table is missing.

    See Also
    --------
    write_figures : Writes this figure and the others to PNG files.

    Notes
    -----
    The paper's printed micro F1 column is doubtful: several values equal
    one of the row's per-gesture values (every GST* row's equals its G6
    cell), see ``paper_table1.csv``'s README. Its values are marked as
    printed.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.experiments._figures import plot_setup_comparison
    >>> results = pd.DataFrame({
    ...     "setup": ["GST*", "GST*", "G*T*", "G*T*"], "task": "both",
    ...     "network": ["lstm", "majority", "lstm", "majority"], "gesture": "all",
    ...     "fold": 1, "protocol": "leak-free", "window_f1": [0.7, 0.0, 0.6, 0.0]})
    >>> paper = pd.DataFrame({"setup": ["GST*", "G*T*"], "task": "both",
    ...                       "network": "LSTM", "micro_f1": [0.87, 0.67]})
    >>> ax = plot_setup_comparison(results, paper)
    >>> [round(float(bar.get_height()), 2) for bar in ax.patches]
    [0.7, 0.6]
    >>> [line.get_ydata().tolist() for line in ax.lines if line.get_label() == "paper"]
    [[0.87, 0.67]]
    """
    what = "plot_setup_comparison"
    _check_results(
        results, ["setup", "task", "network", "gesture", "protocol", metric], what
    )
    rows = _select(results, what, protocol=protocol)
    rows = rows[rows["gesture"] == "all"]
    # Table I's blocks only: the task-specific setups per task, the others on both.
    task_specific = rows["setup"].isin(["GSTS", "G*TS"])
    rows = rows[task_specific != (rows["task"] == "both")]
    if rows.empty:
        raise ValueError(
            f"{what}: no pooled rows (gesture == 'all') for protocol={protocol!r}."
        )
    present = list(dict.fromkeys(rows["network"]))
    if networks is None:
        networks = [n for n in PAPER_NETWORKS if n in present] or sorted(present)
    else:
        networks = [networks] if isinstance(networks, str) else list(networks)
    baselines = [n for n in present if n not in networks]
    stats = rows.groupby(["setup", "task", "network"], sort=False)[metric].agg(
        ["mean", "std"]
    )
    keys = rows[["setup", "task"]].drop_duplicates()
    setups = _order(keys["setup"], list(SETUPS))
    tasks = _order(keys["task"], [*_TASK_SHORT, "both"])
    combos = [
        (s, t)
        for s in setups
        for t in tasks
        if ((keys["setup"] == s) & (keys["task"] == t)).any()
    ]
    micro = _paper_micro(paper)

    ax = _new_axes(ax, (max(6.0, 1.6 * len(networks) + 2), 4.0))
    width = 0.8 / len(combos)
    centres = np.arange(len(networks))
    paper_x, paper_y = [], []
    for c, (setup, task) in enumerate(combos):
        x = centres - 0.4 + (c + 0.5) * width
        mean = [stats["mean"].get((setup, task, n), np.nan) for n in networks]
        std = [stats["std"].get((setup, task, n), np.nan) for n in networks]
        ax.bar(
            x,
            mean,
            width * 0.92,
            yerr=np.nan_to_num(std),
            capsize=2,
            color=f"C{c}",
            label=_setup_label(setup, task),
            error_kw={"lw": 0.8},
        )
        for xi, net in zip(x, networks, strict=True):
            if (setup, task, net) in micro:
                paper_x.append(xi)
                paper_y.append(micro[(setup, task, net)])
    if paper_x:
        ax.plot(
            paper_x,
            paper_y,
            ls="",
            marker="D",
            ms=4,
            color="black",
            label="paper",
            zorder=4,
        )
    styles = ["--", ":", "-.", (0, (5, 1, 1, 1))]
    for b, base in enumerate(baselines):
        ys, x0, x1 = [], [], []
        for c, (setup, task) in enumerate(combos):
            value = stats["mean"].get((setup, task, base), np.nan)
            if np.isnan(value):
                continue
            x = centres - 0.4 + (c + 0.5) * width
            ys += [value] * len(networks)
            x0 += list(x - width / 2)
            x1 += list(x + width / 2)
        if ys:
            ax.hlines(
                ys,
                x0,
                x1,
                colors="0.15",
                linestyles=styles[b % len(styles)],
                lw=1.2,
                label=base,
                zorder=5,
            )
    ax.set_xticks(centres, networks)
    ax.set_ylabel(f"pooled {metric} (mean over folds)")
    ax.set_ylim(0, 1.05)
    ax.set_title(f"Setups and networks ({protocol})", fontsize=9)
    ax.legend(fontsize=7, ncol=2, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.grid(axis="y", alpha=0.3)
    return ax


@validate_params(
    {
        "results": [pd.DataFrame, str, os.PathLike],
        "out_dir": [str, os.PathLike],
        "paper": _PAPER,
        "kl": [pd.DataFrame, None],
        "protocol": [str],
    },
    prefer_skip_nested_validation=True,
)
def write_figures(results, out_dir, *, paper=None, kl=None, protocol="leak-free"):
    """Write the reproduction figures as PNG files.

    - ``fig2a_f1_vs_error.png``: :func:`plot_f1_vs_error_rate`, when
      `results` holds GSTS rows with a gesture;
    - ``fig2b_kl.png``: :func:`plot_kl_matrix`, when `kl` is given;
    - ``fig3_setups.png``: :func:`plot_setup_comparison`, when `results`
      holds pooled rows (``gesture == "all"``).

    Figures 2a and 3 are drawn for `protocol`; for each other protocol in
    `results` (e.g. the ``carry-over`` audit) they are also written with the
    protocol appended to the name (``fig3_setups_carry-over.png``).

    Parameters
    ----------
    results : DataFrame or path-like
        The runner's per-fold results, or the path of its ``results.csv``.
    out_dir : path-like
        Folder to write to (created if needed).
    paper : DataFrame, None or False, default=None
        The paper's Table I for figure 3 (see :func:`plot_setup_comparison`);
        None uses the shipped copy, False leaves the paper's values out.
    kl : DataFrame, default=None
        A matrix of :func:`sksiam.analysis.gesture_kl_matrix`, for figure 2b.
    protocol : str, default="leak-free"
        The main protocol, whose figures carry no suffix.

    Returns
    -------
    paths : list of Path
        The files written, in the order above.

    Examples
    --------
    >>> import tempfile
    >>> import pandas as pd
    >>> from sksiam.experiments._figures import write_figures
    >>> results = pd.DataFrame({
    ...     "setup": "G*T*", "task": "both", "network": ["lstm", "majority"],
    ...     "gesture": "all", "fold": 1, "protocol": "leak-free",
    ...     "train_error_pct": 40.0, "window_f1": [0.6, 0.0]})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     [p.name for p in write_figures(results, tmp, paper=False)]
    ['fig3_setups.png']
    """
    _matplotlib()
    from matplotlib.figure import Figure

    if not isinstance(results, pd.DataFrame):
        results = pd.read_csv(results)
    _check_results(
        results, ["setup", "task", "network", "gesture", "protocol"], "write_figures"
    )
    if results.empty:
        raise ValueError("write_figures: results is empty; nothing to plot.")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []

    def save(fig, name):
        path = out_dir / name
        fig.savefig(path, dpi=150, bbox_inches="tight")
        paths.append(path)

    protocols = _order(results["protocol"], [protocol])
    micro = _paper_micro(paper)
    # Only the paper's micro F1 is needed: pass it on in that layout.
    paper_frame = (
        pd.DataFrame(
            [(*key, value) for key, value in micro.items()], columns=_PAPER_COLUMNS
        )
        if micro
        else False
    )
    for i, proto in enumerate(protocols):
        rows = results[results["protocol"] == proto]
        suffix = "" if proto == protocol else f"_{proto}"
        if ((rows["setup"] == "GSTS") & (rows["gesture"] != "all")).any():
            fig = Figure(figsize=(5.5, 4.0), layout="constrained")
            plot_f1_vs_error_rate(rows, fig.subplots(), protocol=proto)
            save(fig, f"fig2a_f1_vs_error{suffix}.png")
        if i == 0 and kl is not None:
            fig = Figure(figsize=(5.0, 4.2), layout="constrained")
            plot_kl_matrix(kl, fig.subplots())
            save(fig, "fig2b_kl.png")
        if (rows["gesture"] == "all").any():
            fig = Figure(figsize=(8.0, 4.0), layout="constrained")
            plot_setup_comparison(rows, paper_frame, fig.subplots(), protocol=proto)
            save(fig, f"fig3_setups{suffix}.png")
    return paths
