"""``sksiam reproduce`` and ``sksiam demo``: load, run, summarise, report."""

import os
import platform
import tempfile
import time
import warnings
from collections import Counter
from numbers import Integral
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.utils._param_validation import StrOptions, validate_params

from .. import __version__
from ..compose import SETUPS
from ..datasets import MissingKinematicsWarning, load_jigsaws, make_surgical_kinematics
from ._constants import (
    ALL_GESTURES,
    ALL_TASKS,
    BASELINES,
    NETWORKS,
    SETUP_NAMES,
    TABLE1_GESTURES,
)
from ._profiles import Profile, get_profile, make_detector
from ._runner import (
    _RUN_CONSTRAINTS,
    _atomic_write,
    read_unit_info,
    run_experiments,
    run_lock,
)
from ._table import (
    TABLE1_BLOCKS,
    _display,
    _md_table,
    _pooled_f1,
    _task_label,
    format_summary,
    overview_table,
    summarize_results,
)

__all__ = ["reproduce", "run_demo"]

# From ../shared/reference/README.md: later work by the same group, leak-free.
_LATER_WORK = (
    "Later work by the same group re-ran the paper's Siamese-LSTM (gesture- and "
    "task-nonspecific) under leak-free 5-fold LOSO on pooled Suturing + Needle "
    "Passing and reported window F1 0.700 ± 0.010, where a detector that calls "
    "every window erroneous scores 0.757."
)


def _machine(device):
    import sklearn
    import skorch
    import torch

    lines = {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "CPU cores": str(os.cpu_count()),
        "torch": f"{torch.__version__} ({torch.get_num_threads()} threads)",
        "scikit-learn": sklearn.__version__,
        "skorch": skorch.__version__,
        "numpy": np.__version__,
        "pandas": pd.__version__,
        "sksiam": __version__,
        "device": str(device),
    }
    if str(device).startswith("cuda") and torch.cuda.is_available():
        lines["device"] += f" ({torch.cuda.get_device_name(torch.device(device))})"
    return lines


def _hyper_parameters(networks, profile, tune, grids, device):
    lines = []
    for name in networks:
        if name not in NETWORKS + BASELINES:
            lines.append(f"- `{name}`: user-given estimator")
            continue
        est = make_detector(name, profile, random_state=0, device=device)
        params = {
            k: v
            for k, v in est.get_params(deep=False).items()
            if k not in ("random_state", "device", "verbose", "warm_start")
        }
        text = " ".join(", ".join(f"{k}={v!r}" for k, v in params.items()).split())
        line = f"- `{name}`: `{type(est).__name__}({text})`"
        if tune and grids.get(name):
            line += f"; tuned over `{grids[name]}`"
        lines.append(line)
    return "\n".join(lines)


def _comparison(summary, protocols):
    """The comparison with the paper, in plain words, from the numbers."""
    out = []
    lf = summary[(summary["protocol"] == "leak-free") & (summary["gesture"] == "micro")]
    for setup, task, _ in TABLE1_BLOCKS:
        block = lf[(lf["setup"] == setup) & (lf["task"] == task)].set_index("network")
        if block.empty:
            continue
        nets = [n for n in NETWORKS if n in block.index]
        if not nets:
            continue
        best = max(nets, key=lambda n: block.loc[n, "f1_pooled"])
        parts = [
            f"**{setup}, {_task_label(task)}**: best network {_display(best)} "
            f"{block.loc[best, 'f1_pooled']:.2f} pooled micro F1"
        ]
        paper = block.loc[nets, "paper_f1"].dropna()
        if len(paper):
            diff = (block.loc[paper.index, "f1_pooled"] - paper).mean()
            parts.append(
                f"the paper's best {paper.max():.2f}; ours minus the paper's, "
                f"mean over its {len(paper)} network(s): {diff:+.2f}"
            )
        if "all-erroneous" in block.index:
            floor = block.loc["all-erroneous", "f1_pooled"]
            beat = [_display(n) for n in nets if block.loc[n, "f1_pooled"] > floor]
            parts.append(
                f"all-erroneous scores {floor:.2f}, beaten by "
                + (", ".join(beat) if beat else "no network")
            )
        for base in ("hgb-summary", "logreg-summary"):
            if base in block.index:
                parts.append(f"{base} {block.loc[base, 'f1_pooled']:.2f}")
        out.append("- " + "; ".join(parts) + ".")
    if "carry-over" in protocols:
        micro = summary[summary["gesture"] == "micro"]
        pivot = micro.pivot_table(
            index=["setup", "task", "network"],
            columns="protocol",
            values="f1_pooled",
        )
        if "carry-over" in pivot and "leak-free" in pivot:
            pivot = pivot.dropna(subset=["carry-over", "leak-free"])
            for (setup, task, network), line in pivot.iterrows():
                if network not in NETWORKS:
                    continue
                gain = line["carry-over"] - line["leak-free"]
                out.append(
                    f"- Carry-over audit, {setup} {_task_label(task)} "
                    f"{_display(network)}: pooled micro F1 {line['leak-free']:.2f} "
                    f"leak-free, {line['carry-over']:.2f} with the model carried "
                    f"from fold to fold ({gain:+.2f})."
                )
    return "\n".join(out)


_WHY = """\
Why our numbers may differ from, and mostly fall below, the paper's:

1. **Protocol.** Here every fold trains a fresh model on its training
   supertrials only. The original code kept one model object training from fold
   to fold, so each later fold was scored by a model that had already trained on
   it; the carry-over audit (`--audit carry-over`) reproduces that. A quick
   calibration of the paper's CNN on GST* gave a pooled window F1 of about 0.65
   leak-free and about 0.80 carried over, close to the paper's 0.74-0.86.
2. **The floor is high.** Window F1 rewards flagging everything: erroneous
   gestures last longer than normal ones, so more windows than instances are
   erroneous, and the all-erroneous detector reaches 2p / (1 + p) for a share p
   of erroneous windows (about 0.73 on the pooled table gestures). A score is
   only as good as its margin over that row.
3. **Later work agrees.** {later}
4. **Hyper-parameters.** The `quick` profile shrinks the LSTMs and the Siamese
   training pairs and references (see above); the paper tuned learning rate,
   batch size and epochs by nested cross-validation (`--tune`).
5. **The paper's micro F1** may be a transcription error: several printed
   values equal one of the row's gesture cells (every GST* row's equals its G6
   cell).
6. **Data.** Our counts are of the instances with kinematics; the paper's come
   from the label files, which include Suturing_G001, whose kinematics are
   missing from JIGSAWS.
"""


def _warnings_section(info):
    counts = Counter()
    single = Counter()
    for record in info.values():
        for message, n in record.get("warnings", {}).items():
            counts[message.split("\n")[0][:160]] += n
        for keys in record.get("single_class_keys", {}).values():
            single.update(keys)
    lines = []
    if single:
        lines.append(
            "Keys whose training rows held one class only (their model predicts "
            "that class), with the number of units: "
            + ", ".join(f"{k} ({n})" for k, n in sorted(single.items()))
            + "."
        )
    if counts:
        lines.append("Warnings raised inside the units (message: count):\n")
        lines += [f"- {m}: {n}" for m, n in counts.most_common(15)]
    return "\n".join(lines) if lines else "No warning was raised inside the units."


def write_report(
    results,
    out_dir,
    *,
    profile,
    networks,
    tune=False,
    protocols=("leak-free",),
    device="cpu",
    data_description="",
    command=None,
    wall_seconds=None,
    figures_note="",
    paper=True,
):
    """Write ``summary.csv``, ``summary.md`` and ``report.md`` under `out_dir`.

    Returns
    -------
    summary : DataFrame
        The :func:`summarize_results` table written to ``summary.csv``.
    """
    out_dir = Path(out_dir)
    profile = get_profile(profile)
    summary = summarize_results(results, paper=paper)
    _atomic_write(out_dir / "summary.csv", summary.to_csv(index=False))
    table = format_summary(summary, paper=paper)
    _atomic_write(out_dir / "summary.md", "# Table I, reproduced\n\n" + table)

    info = read_unit_info(out_dir)
    names = results.attrs.get("unit_names")
    if names is not None:
        # This run's units only: a resumed folder may keep other settings' too.
        info = {k: v for k, v in info.items() if k in set(names)}
    unit_seconds = sum(r.get("seconds", 0.0) for r in info.values())
    best = {
        name: record["best_params"]
        for name, record in info.items()
        if record.get("best_params")
    }
    attrs = results.attrs
    grids = profile.grids if tune else {}
    overview = overview_table(summary)
    carried = (
        overview_table(summary, protocol="carry-over")
        if "carry-over" in set(summary["protocol"])
        else None
    )
    sections = [
        "# sksiam reproduce: Table I of Li, Hutchinson & Alemzadeh (ICRA 2022)",
        f"Command: `{command}`" if command else "",
        "## Protocol",
        "\n".join(
            [
                f"- Data: {data_description}",
                "- Preprocessing, applied once to every row (row-wise, no fitted "
                "statistics, so the same as inside each fold): "
                + ", ".join(
                    f"`{k}({', '.join(f'{a}={v!r}' for a, v in p.items())})`"
                    for k, p in attrs.get("preprocessing", {}).items()
                ),
                "- Per fold, fitted on the training rows only: "
                "`make_pipeline(ChannelStandardScaler(), GestureRouter(detector, "
                "by=...))`, a fresh clone per (setup, detector, fold) seeded from "
                "(random state, setup, detector, fold).",
                "- Setups: "
                + "; ".join(f"{k} = `by={v!r}`" for k, v in SETUPS.items()),
                "- Cross-validation: Leave-One-SuperTrial-Out, folds = held-out "
                f"supertrials {attrs.get('folds', '?')}.",
                "- Scores: per window (every window carries its instance's label); "
                "per gesture, mean ± std over the folds; micro F1 pooled over all "
                "test windows and as mean over folds (see summary.md).",
                (
                    "- Tuning: `GridSearchCV` over each detector's grid (below), "
                    "inner LOSO on the training supertrials, scored by window F1, "
                    "refitted on the whole training fold; the outer test fold never "
                    "reaches it. Chosen values per unit: `units/*.json` "
                    "(`best_params`)."
                    if tune
                    else "- Tuning: none; the fixed hyper-parameters below."
                ),
                "- Protocols: "
                + ", ".join(protocols)
                + (
                    " (the carry-over audit trains one model per setup and "
                    "detector on fold after fold, never tuned)"
                    if "carry-over" in protocols
                    else ""
                ),
            ]
        ),
        f"## Hyper-parameters (profile `{profile.name}`)",
        profile.description,
        _hyper_parameters(networks, profile, tune, grids, device),
        "## Machine and time",
        _md_table(["", ""], [[k, v] for k, v in _machine(device).items()]),
        (
            f"Wall time of this run: {wall_seconds:.0f} s"
            if wall_seconds is not None
            else ""
        )
        + (
            f"; {attrs.get('n_units', '?')} units, {attrs.get('n_run', '?')} run now"
            + (
                " (the others resumed from an earlier run)"
                if attrs.get("n_run") != attrs.get("n_units")
                else ""
            )
            + f"; fit + predict time of all units {unit_seconds:.0f} s."
        ),
        "## Results: pooled micro F1 [paper]" if paper else "## Results",
        _md_table(
            ["detector", *overview.columns],
            [[i, *row] for i, row in zip(overview.index, overview.values, strict=True)],
        ),
        *(
            [
                "Carry-over audit (not a result: later folds are scored by a model "
                "that trained on them):",
                _md_table(
                    ["detector", *carried.columns],
                    [
                        [i, *row]
                        for i, row in zip(carried.index, carried.values, strict=True)
                    ],
                ),
            ]
            if carried is not None
            else []
        ),
        "Per gesture, with std over folds and the Data rows: `summary.md` "
        "(`summary.csv`); per fold and per task: `results.csv`.",
    ]
    if paper:
        sections += [
            "## Comparison with the paper",
            _comparison(summary, protocols),
            _WHY.format(later=_LATER_WORK),
        ]
    if best:
        sections += [
            "## Tuned hyper-parameters",
            "\n".join(f"- {k}: {v}" for k, v in sorted(best.items())),
        ]
    sections += ["## Warnings", _warnings_section(info)]
    if figures_note:
        sections += ["## Figures", figures_note]
    text = "\n\n".join(s for s in sections if s) + "\n"
    _atomic_write(out_dir / "report.md", text)
    return summary


def _write_figures(results, out_dir, frame):
    """Call the figures module when it and matplotlib are there; say what happened."""
    try:
        from ._figures import write_figures
    except ImportError as exc:
        return f"Figures skipped: {exc}."
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return (
            "Figures skipped: matplotlib is not installed (pip install sksiam[plot])."
        )
    kl = None
    if frame is not None and {"Suturing", "Needle_Passing"} <= set(frame["task"]):
        try:
            from ..analysis import gesture_kl_matrix

            kl = gesture_kl_matrix(frame)
        except Exception as exc:  # the table must not be lost to a figure
            warnings.warn(f"KL divergence matrix (Fig. 2b) failed: {exc}", stacklevel=2)
    try:
        paths = write_figures(results, out_dir, kl=kl)
    except Exception as exc:
        warnings.warn(f"Writing the figures failed: {exc}", stacklevel=2)
        return f"Figures failed: {type(exc).__name__}: {exc}"
    return "\n".join(f"- `{Path(p).name}`" for p in paths) or "No figure applied."


@validate_params(
    {
        "data_home": [str, os.PathLike, None],
        "out_dir": [str, os.PathLike],
        "setups": ["array-like"],
        "networks": ["array-like"],
        "baselines": ["array-like"],
        "profile": [str, Profile],
        "tune": ["boolean"],
        "audit": [StrOptions({"carry-over"}), None],
        "folds": ["array-like", None],
        **_RUN_CONSTRAINTS,
        "figures": ["boolean"],
        "command": [str, None],
    },
    prefer_skip_nested_validation=False,
)
def reproduce(
    data_home=None,
    out_dir="sksiam_results",
    *,
    setups=SETUP_NAMES,
    networks=NETWORKS,
    baselines=BASELINES,
    profile="quick",
    tune=False,
    audit=None,
    folds=None,
    random_state=0,
    device="cpu",
    n_jobs=1,
    backend=None,
    scheduler=None,
    resume=False,
    progress=True,
    figures=True,
    command=None,
):
    """Reproduce Table I of Li et al. (2022) from a JIGSAWS folder.

    Loads Suturing and Needle Passing, gestures G1, G2, G3, G4 and G6, runs
    :func:`run_experiments` (a fresh model per LOSO fold) for every setup and
    detector, then writes under `out_dir`:

    - ``results.csv``: one row per setup, task, network, gesture, fold and
      protocol (:data:`RESULT_COLUMNS`);
    - ``summary.csv`` and ``summary.md``: Table I's cells, ours beside the
      paper's (:func:`summarize_results`, :func:`format_summary`);
    - ``report.md``: protocol, hyper-parameters, machine, wall time and the
      comparison with the paper in plain words;
    - figures (when matplotlib is installed);
    - ``units/``: the finished units, for ``resume``.

    Parameters
    ----------
    data_home : str or path-like, default=None
        The JIGSAWS folder (see :func:`sksiam.datasets.load_jigsaws`).
    out_dir : str or path-like, default="sksiam_results"
        Output folder.
    setups : sequence of str, default=all four
        Setups to run.
    networks : sequence of str, default=NETWORKS
        The paper's networks to run.
    baselines : sequence of str, default=BASELINES
        Baselines to run in the same folds.
    profile : {"quick", "paper"} or Profile, default="quick"
        Hyper-parameters.
    tune : bool, default=False
        Nested tuning (see :func:`run_experiments`).
    audit : {None, "carry-over"}, default=None
        ``"carry-over"`` also runs the original code's protocol, labelled as
        such, beside the leak-free results.
    folds, random_state, device, n_jobs, backend, scheduler, resume, progress
        As in :func:`run_experiments`.
    figures : bool, default=True
        Write the figures when possible.
    command : str, default=None
        The command line, quoted in the report.

    Returns
    -------
    results : DataFrame
        The rows of ``results.csv``.

    Examples
    --------
    On a JIGSAWS copy (not run here: it needs the data, and minutes)::

        from sksiam.experiments import reproduce
        results = reproduce("/path/to/JIGSAWS", "results", profile="quick")

    :func:`run_demo` runs the same pipeline on synthetic data.
    """
    started = time.perf_counter()
    protocols = ("leak-free",) if audit is None else ("leak-free", "carry-over")
    from ..classification._torch_utils import check_device

    check_device(device)  # before minutes of loading, not after
    # Held from before loading, so that a folder in use is refused at once.
    with run_lock(out_dir, "reproduce"):
        with warnings.catch_warnings():
            # Said in the report: the instances without kinematics are counted there.
            warnings.simplefilter("ignore", MissingKinematicsWarning)
            bunch = load_jigsaws(data_home, gestures=list(TABLE1_GESTURES))
        frame = bunch.frame
        n_missing = len(bunch.missing)
        description = (
            f"{len(frame)} gesture instances with kinematics "
            f"({', '.join(sorted(pd.unique(frame['task'])))}; gestures "
            f"{', '.join(TABLE1_GESTURES)}) from {frame['trial'].nunique()} trials"
        )
        if n_missing:
            trials = sorted(pd.unique(bunch.missing["trial"]))
            description += (
                f"; {n_missing} labelled instances without kinematics left out "
                f"({', '.join(trials)})"
            )
        detectors = [*networks, *(baselines or ())]
        results = run_experiments(
            bunch.data,
            bunch.target,
            out_dir,
            setups=setups,
            networks=detectors,
            profile=profile,
            tune=tune,
            protocols=protocols,
            folds=folds,
            random_state=random_state,
            device=device,
            n_jobs=n_jobs,
            backend=backend,
            scheduler=scheduler,
            resume=resume,
            progress=progress,
        )
        description += (
            f"; {results.attrs['n_windows']} windows"
            if "n_windows" in results.attrs
            else ""
        )
        note = _write_figures(results, out_dir, frame) if figures else ""
        write_report(
            results,
            out_dir,
            profile=profile,
            networks=detectors,
            tune=tune,
            protocols=protocols,
            device=device,
            data_description=description + ".",
            command=command,
            wall_seconds=time.perf_counter() - started,
            figures_note=note,
        )
        return results


@validate_params(
    {
        "out_dir": [str, os.PathLike, None],
        "setups": ["array-like"],
        "networks": ["array-like"],
        "baselines": ["array-like"],
        "n_jobs": [Integral, None],
        "random_state": [Integral],
        "progress": ["boolean"],
    },
    prefer_skip_nested_validation=False,
)
def run_demo(
    out_dir=None,
    *,
    setups=SETUP_NAMES,
    networks=NETWORKS,
    baselines=("all-erroneous", "hgb-summary"),
    n_jobs=1,
    random_state=0,
    progress=True,
):
    """The whole Table I pipeline on synthetic data, in about a minute.

    Runs :func:`run_experiments` with the tiny ``demo`` profile on
    :func:`~sksiam.datasets.make_surgical_kinematics` (no download: 3
    surgeons x 3 trials per task, so 3 LOSO folds), and returns the pooled
    window F1 of every detector in every setup.

    Parameters
    ----------
    out_dir : str or path-like, default=None
        Where to write results (``results.csv``, ``summary.md``,
        ``report.md``); ``None`` uses a temporary folder, removed afterwards.
    setups, networks, baselines : sequence of str
        What to run.
    n_jobs : int, default=1
        Units in parallel.
    random_state : int, default=0
        Seed of the data and of the models.
    progress : bool, default=True
        Progress bar on stderr.

    Returns
    -------
    table : DataFrame
        Pooled window F1 (all tasks, all gestures, all folds), one line per
        detector and one column per setup.

    Examples
    --------
    >>> from sksiam.experiments import run_demo
    >>> table = run_demo(setups=["G*T*"], networks=["cnn"], progress=False)
    >>> list(table.columns), list(table.index)
    (['G*T*'], ['CNN', 'all-erroneous', 'hgb-summary'])
    """
    X, y = make_surgical_kinematics(
        n_surgeons=3,
        n_trials=3,
        signal=0.5,
        random_state=random_state,
        return_X_y=True,
    )
    detectors = [*networks, *(baselines or ())]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp if out_dir is None else out_dir)
        with run_lock(out, "demo"):
            results = run_experiments(
                X,
                y,
                out,
                setups=setups,
                networks=detectors,
                profile="demo",
                random_state=random_state,
                n_jobs=n_jobs,
                progress="demo" if progress else False,
            )
            if out_dir is not None:
                write_report(
                    results,
                    out,
                    profile="demo",
                    networks=detectors,
                    data_description="synthetic (make_surgical_kinematics)",
                    paper=False,
                )
    pooled = results[
        (results["task"] == ALL_TASKS) & (results["gesture"] == ALL_GESTURES)
    ]
    table = {}
    for (setup, network), group in pooled.groupby(["setup", "network"], sort=False):
        table.setdefault(setup, {})[_display(network)] = _pooled_f1(group)
    order = [_display(n) for n in detectors]
    return pd.DataFrame(table)[list(setups)].reindex(order)
