"""The leaderboard: every detector in the same LOSO and LOUO folds, with CIs.

:func:`run_leaderboard` (``sksiam benchmark`` on the command line) fits, per
cross-validation scheme, setup, detector and held-out fold (a *unit*), a fresh
``make_pipeline(ChannelStandardScaler(), GestureRouter(detector, by=...))``
on the training rows, as the Table I runner does, and stores the probability
of error of every test window, and the threshold tuned on the training rows
by an inner split. :func:`summarize_leaderboard` scores the stored
predictions: per window and per instance, averaged over folds and pooled,
with bootstrap confidence intervals over trials and paired comparisons of
every detector with reference detectors.
"""

import json
import os
import re
import time
import warnings
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, replace
from numbers import Integral, Real
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import delayed
from sklearn.base import clone
from sklearn.metrics import (
    average_precision_score,
    precision_recall_curve,
    roc_auc_score,
    roc_curve,
)
from sklearn.model_selection import GroupKFold
from sklearn.utils._param_validation import (
    Interval,
    StrOptions,
    validate_params,
)

from ..datasets import ERROR_MODES, MissingKinematicsWarning, load_jigsaws
from ..metrics import detection_scores, predict_proba_windows
from ..model_selection import LeaveOneSupertrialOut, LeaveOneUserOut
from ..utils import natural_sort_key
from ._constants import (
    ALL_TASKS,
    BASELINES,
    CV_NAMES,
    DETECTORS,
    LEADERBOARD_DETECTORS,
    LEADERBOARD_SETUPS,
    NETWORKS,
    SETUP_NAMES,
    TABLE1_GESTURES,
    setup_slug,
)
from ._profiles import Profile, get_profile, make_detector
from ._runner import (
    _COST,
    _RUN_CONSTRAINTS,
    _atomic_write,
    _check_names,
    _make_model,
    _prepare,
    _Progress,
    _run_and_write,
    _unit_config,
    _unit_paths,
    _units_to_run,
    read_units,
    run_lock,
    unit_seed,
)

__all__ = [
    "PREDICTION_COLUMNS",
    "benchmark",
    "error_mode_scores",
    "format_leaderboard",
    "run_leaderboard",
    "summarize_leaderboard",
    "write_leaderboard_figures",
]

#: Bumped when the meaning of a unit file changes, so resume reruns old units.
_FORMAT = 1

#: The splitters of the outer and the inner folds, by cross-validation scheme.
_SPLITTERS = {"loso": LeaveOneSupertrialOut, "louo": LeaveOneUserOut}

#: Columns of a unit's predictions: one line per test window.
PREDICTION_COLUMNS = (
    "cv",
    "setup",
    "detector",
    "fold",
    "row",
    "position",
    "trial",
    "task",
    "gesture",
    "supertrial",
    "surgeon",
    "label",
    "proba",
    "threshold",
)

#: References of the paired comparisons, when present.
REFERENCES = ("hgb-summary", "context", "context-skill")

_TASKS = ("Suturing", "Needle_Passing", ALL_TASKS)

#: Metrics of the summary, at both levels (window, instance).
METRICS = (
    "roc_auc",
    "average_precision",
    "f1",
    "f1_tuned",
    "f1_gain",
    "f1_tuned_gain",
    "balanced_accuracy",
    "balanced_accuracy_tuned",
    "mcc",
    "mcc_tuned",
)


# --------------------------------------------------------------------- units


@dataclass(frozen=True, order=True)
class _Unit:
    cv: str
    setup: str
    detector: str
    fold: str  # the held-out supertrial or surgeon, as text

    @property
    def name(self):
        return f"{self.cv}__{setup_slug(self.setup)}__{self.detector}__fold{self.fold}"

    @property
    def label(self):
        return f"{self.cv} {self.setup} {self.detector} fold {self.fold}"


def _cv_folds(meta, cv):
    """Held-out group (as text) -> (train positions, test positions)."""
    splitter = _SPLITTERS[cv]()
    groups = meta[splitter._column].to_numpy()
    folds = {}
    for train, test in splitter.split(meta):
        folds[str(groups[test[0]])] = (train, test)
    if len(folds) < 2:
        raise ValueError(
            f"cv={cv!r} needs at least 2 values of {splitter._column!r}; the rows "
            f"have {sorted(folds)}."
        )
    return folds


#: A name of one's own detector: it goes into the units' file names.
_DETECTOR_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9.-]*\Z")


def _own_detectors(detectors):
    """Split a dict of `detectors` into their names and the given estimators.

    A value is a :func:`make_detector` name or an unfitted estimator; the
    names become file names, so they are checked here, before any unit runs.
    """
    names, given = [], {}
    for name, value in detectors.items():
        if not isinstance(name, str) or not _DETECTOR_NAME.match(name):
            raise ValueError(
                f"detectors: the name {name!r} cannot name a unit's files; use "
                "letters, digits, '.' and '-' (starting with a letter or a "
                "digit)."
            )
        if not isinstance(value, str) and name in NETWORKS + BASELINES + DETECTORS:
            # A built-in's name carries its threshold tuning and cost rules.
            raise ValueError(
                f"detectors: {name!r} is the name of a built-in detector; give "
                "your own detector another name."
            )
        if isinstance(value, str):
            if value != name:
                raise ValueError(
                    f"detectors: {name!r} maps to the detector name {value!r}; "
                    "a name maps to itself or to an unfitted estimator."
                )
        elif not (hasattr(value, "fit") and hasattr(value, "get_params")):
            raise TypeError(
                f"detectors: {name!r} maps to {type(value).__name__}, neither a "
                "make_detector name nor an estimator (with fit and get_params)."
            )
        else:
            given[name] = value
        names.append(name)
    return names, given


def _leaderboard_detectors(detectors):
    """The detectors to run: `detectors`, or the default set (see run_leaderboard).

    Returns the names and, for a dict of `detectors`, the estimators it gives.
    """
    from importlib.util import find_spec

    given = {}
    if isinstance(detectors, Mapping):
        detectors, given = _own_detectors(detectors)
    has_sktime = find_spec("sktime") is not None
    if detectors is None:
        detectors = list(LEADERBOARD_DETECTORS)
        if not has_sktime:
            warnings.warn(
                "sksiam benchmark: the 'rocket' detector is left out: it needs "
                'sktime; install it with: pip install "sksiam[rocket]"',
                UserWarning,
                stacklevel=3,
            )
            detectors.remove("rocket")
    detectors = list(dict.fromkeys(detectors))
    if "rocket" in detectors and "rocket" not in given and not has_sktime:
        raise ImportError(
            "The 'rocket' detector needs sktime (and numba); install them with: "
            'pip install "sksiam[rocket]", or leave it out of the detectors.'
        )
    return detectors, given


def _inner_splits(X_train, cv, n_folds):
    """Inner folds of the training rows: the groups of `cv`'s column.

    ``n_folds=None`` holds one group (supertrial or surgeon) out at a time;
    an int splits the groups into that many folds (``GroupKFold``, every
    group in one test fold), fewer fits for the same rows. Returns the
    splits and the groups of each inner test fold.
    """
    splitter = _SPLITTERS[cv]()
    groups = X_train[splitter._column].to_numpy()
    if n_folds is None or n_folds >= len(np.unique(groups)):
        splits = list(splitter.split(X_train))
    else:
        splits = list(GroupKFold(n_splits=n_folds).split(X_train, groups=groups))
    held = [
        sorted({str(g) for g in groups[test]}, key=natural_sort_key)
        for _, test in splits
    ]
    return splits, groups, held


def _searches(fitted):
    """What a search (``GridSearchCV`` and the like) in the router chose, by key.

    For a detector of one's own that tunes itself on inner folds: the index
    of the chosen candidate in the search's ``cv_results_``, its inner score
    and every candidate's mean inner score.
    """
    router = fitted.steps[-1][1]
    out = {}
    for key, est in getattr(router, "estimators_", {}).items():
        if hasattr(est, "best_index_") and hasattr(est, "cv_results_"):
            # A multi-metric search keeps its refit metric's scores by name.
            refit = getattr(est, "refit", True)
            column = (
                f"mean_test_{refit}" if isinstance(refit, str) else "mean_test_score"
            )
            scores = np.asarray(est.cv_results_[column], dtype=float)
            out[str(key)] = {
                "best_index": int(est.best_index_),
                "best_score": float(est.best_score_),
                "mean_test_scores": [float(v) for v in scores],
            }
    return out


def _run_unit(unit, data, detector, tune, inner_folds=None):
    """Fit one unit and predict its test windows. Runs in a worker.

    With `tune`, the pipeline is wrapped in
    :class:`~sksiam.compose.WindowThresholdClassifierCV` whose inner folds
    (one per training supertrial for LOSO, per training surgeon for LOUO, or
    `inner_folds` groups of them) are computed here from the training rows
    only, and recorded.
    """
    X = data.frame()
    train, test = data.folds[unit.fold]
    X_train, y_train = X.iloc[train], data.y[train]
    info = {}
    start, cpu = time.perf_counter(), time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = _make_model(detector, unit.setup, None, False)
        if tune:
            from ..compose import WindowThresholdClassifierCV

            inner, groups, held = _inner_splits(X_train, unit.cv, inner_folds)
            # What the inner splitter saw: the groups of the training rows.
            info["inner_groups"] = sorted({str(g) for g in groups})
            info["inner_folds"] = held
            model = WindowThresholdClassifierCV(model, scoring="f1", cv=inner)
        try:
            model.fit(X_train, y_train)
            fitted = model.estimator_ if tune else model
            proba, rows = predict_proba_windows(fitted, X.iloc[test])
        except Exception as exc:
            raise RuntimeError(
                f"sksiam benchmark: unit {unit.label} failed: "
                f"{type(exc).__name__}: {exc}"
            ) from exc
    threshold = float(model.best_threshold_) if tune else np.nan
    info["searches"] = _searches(fitted)
    classes = np.asarray(fitted.classes_)
    pos = np.flatnonzero(classes == 1)
    p1 = proba[:, pos[0]] if len(pos) else np.zeros(len(proba))
    if not np.isfinite(p1).all():
        raise RuntimeError(
            f"sksiam benchmark: unit {unit.label} gave {int((~np.isfinite(p1)).sum())}"
            " non-finite error probabilities (NaN or infinity); no score is "
            "defined for them."
        )
    counts = data.counts[test]
    position = np.arange(len(rows)) - np.repeat(np.cumsum(counts) - counts, counts)
    meta = data.meta.iloc[test]
    frame = pd.DataFrame(
        {
            "cv": unit.cv,
            "setup": unit.setup,
            "detector": unit.detector,
            "fold": unit.fold,
            "row": test[rows],
            "position": position,
            **{
                c: meta[c].to_numpy()[rows]
                for c in ("trial", "task", "gesture", "supertrial", "surgeon")
            },
            "label": data.y[test][rows],
            "proba": p1,
            "threshold": threshold,
        },
        columns=list(PREDICTION_COLUMNS),
    )
    info["seconds"] = time.perf_counter() - start
    # Processor time of this worker: the unit's cost whatever else shares the
    # cores (the networks train on one thread with OMP_NUM_THREADS=1).
    info["cpu_seconds"] = time.process_time() - cpu
    info["threshold"] = None if np.isnan(threshold) else threshold
    messages = Counter(f"{w.category.__name__}: {w.message}" for w in caught)
    info["warnings"] = dict(messages.most_common(20))
    return unit, frame, info


#: Rough relative cost of one fit of a detector (the runner's, and the
#: detectors beyond the paper), to start the long units first.
_LEADERBOARD_COST = {
    **_COST,
    "recommended": 5.0,
    "stats-context": 4.0,
    "hgb-rich": 12.0,
    "stack": 7.0,
    "vote": 3.0,
    "rocket": 1.5,
    "resnet": 3.0,
    "inceptiontime": 3.0,
    "context": 0.4,
    "context-skill": 0.4,
}

#: Detectors whose probabilities are constant: no threshold to tune.
_CONSTANT = ("all-erroneous", "majority")


def _tunes(profile, detector, tune_threshold):
    if detector in _CONSTANT:
        return False
    choice = tune_threshold or profile.threshold_tuning.get(detector, "inner")
    if choice not in ("inner", "none"):
        raise ValueError(
            f"tune_threshold must be 'inner', 'none' or None; got {choice!r} "
            f"(for detector {detector!r})."
        )
    return choice == "inner"


@validate_params(
    {
        # X and y: checked by the runner's _prepare, naming their columns.
        "X": "no_validation",
        "y": "no_validation",
        "out_dir": [str, os.PathLike],
        "setups": ["array-like"],
        "detectors": ["array-like", dict, None],
        "cv": ["array-like"],
        "profile": [str, Profile],
        "tune_threshold": [StrOptions({"inner", "none"}), None],
        "gestures": ["array-like"],
        "n_bootstraps": [Interval(Integral, 1, None, closed="left")],
        **_RUN_CONSTRAINTS,
        "figures": ["boolean"],
        "command": [str, None],
    },
    prefer_skip_nested_validation=False,
)
def run_leaderboard(
    X,
    y,
    out_dir,
    *,
    setups=LEADERBOARD_SETUPS,
    detectors=None,
    cv=CV_NAMES,
    profile="leaderboard",
    tune_threshold=None,
    gestures=TABLE1_GESTURES,
    n_bootstraps=1000,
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
    """Run the leaderboard: every detector x setup x LOSO and LOUO fold.

    For each cross-validation scheme (``"loso"``: Leave-One-SuperTrial-Out,
    ``"louo"``: Leave-One-User-Out), setup, detector and held-out fold, a
    fresh ``make_pipeline(ChannelStandardScaler(), GestureRouter(detector,
    by=...))`` is fitted on the training rows, as in
    :func:`~sksiam.experiments.run_experiments` (same preprocessing, same
    seeds for LOSO), and the probability of error of every test window is
    stored under ``<out_dir>/units/`` with the decision threshold tuned on
    the training rows only (by
    :class:`~sksiam.compose.WindowThresholdClassifierCV` on window F1 over an
    inner LOSO or LOUO of the training rows). All detectors see the same
    folds. Then :func:`summarize_leaderboard` scores them and
    ``leaderboard.csv``, ``leaderboard.md``, ``paired.csv``,
    ``predictions.csv`` and (with matplotlib) ROC and precision-recall
    figures are written to `out_dir`.

    Parameters
    ----------
    X : DataFrame
        Gesture instances as :func:`~sksiam.datasets.load_jigsaws` returns
        them, with ``trial``, ``task``, ``gesture``, ``supertrial`` and
        ``surgeon`` columns.
    y : array-like of shape (n_rows,)
        0 (normal) or 1 (erroneous) per row.
    out_dir : str or path-like
        Where results go. While the run goes on it holds the folder's lock
        (``sksiam-run.lock``): a second run into a folder in use is an error at
        once, naming that run.
    setups : sequence of str, default=("GST*", "G*T*")
        Setups (keys of :data:`sksiam.compose.SETUPS`).
    detectors : sequence of str or dict, default=None
        Names :func:`~sksiam.experiments.make_detector` knows. None means
        :data:`~sksiam.experiments.LEADERBOARD_DETECTORS`, less ``"rocket"``
        (with a warning) when sktime is not installed; a ``"rocket"`` asked
        for by name then raises an ImportError before any unit runs. A dict
        runs detectors of one's own on the same folds: name -> an unfitted
        window-protocol classifier (as :func:`make_detector` returns, its
        side-feature steps first), or name -> that same name for a
        :func:`make_detector` detector. A given estimator is cloned for every
        unit and keeps its own ``random_state``; its name (letters, digits,
        ``.`` and ``-``) names its units' files.
    cv : sequence of {"loso", "louo"}, default=("loso", "louo")
        Cross-validation schemes.
    profile : str or Profile, default="leaderboard"
        Hyper-parameters (:data:`~sksiam.experiments.PROFILES`); its
        ``threshold_tuning`` says which detectors get a tuned threshold, its
        ``inner_folds`` over how many inner folds.
    tune_threshold : {"inner", "none"}, default=None
        Tune every detector's threshold (``"inner"``) or none (``"none"``);
        ``None`` follows the profile. The constant baselines
        (``"all-erroneous"``, ``"majority"``) have none to tune. Inner folds
        multiply a unit's cost by about the number of training supertrials
        (or surgeons) plus one.
    gestures : sequence of str, default=("G1", "G2", "G3", "G4", "G6")
        Rows of other gestures are left out.
    n_bootstraps : int, default=1000
        Bootstrap resamples of the trials for the confidence intervals.
    random_state : int, default=0
        Base seed of the units (as the runner derives them) and of the
        bootstrap.
    device : str, default="cpu"
        Where the networks train.
    n_jobs, backend, scheduler : int, str or None, str or None
        Parallel units, as in :func:`~sksiam.experiments.run_experiments`.
    resume : bool, default=False
        Skip the units already stored with the same configuration.
    progress : bool, default=True
        Show a progress bar on stderr.
    figures : bool, default=True
        Write ROC and precision-recall figures (needs matplotlib; skipped
        with a note in ``attrs["figures"]`` when it is missing).
    command : str, default=None
        The command line, written at the top of ``leaderboard.md``.

    Returns
    -------
    leaderboard : DataFrame
        The rows of ``leaderboard.csv`` (see :func:`summarize_leaderboard`);
        ``attrs["paired"]`` holds the paired comparisons, ``attrs`` also the
        wall time and unit counts.

    Examples
    --------
    >>> import tempfile
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> from sksiam.experiments import run_leaderboard
    >>> X, y = make_surgical_kinematics(n_surgeons=2, n_trials=2, signal=2.0,
    ...                                 random_state=0, return_X_y=True)
    >>> with tempfile.TemporaryDirectory() as out:
    ...     board = run_leaderboard(X, y, out, setups=["G*T*"], cv=["loso"],
    ...                             detectors=["all-erroneous", "logreg-summary"],
    ...                             tune_threshold="none", n_bootstraps=50,
    ...                             progress=False, figures=False)
    >>> board[["detector", "task", "window_f1"]].shape
    (6, 3)
    """
    started = time.perf_counter()
    profile = get_profile(profile)
    setups = _check_names("setup", setups, SETUP_NAMES)
    cvs = _check_names("cv", cv, CV_NAMES)
    detectors, given = _leaderboard_detectors(detectors)
    if not detectors:
        raise ValueError("No detector chosen (detectors=[]).")
    from ..classification._torch_utils import check_device

    check_device(device)

    data, preprocessing = _prepare(X, y, profile, tuple(gestures), None)
    missing = [c for c in ("trial", "surgeon") if c not in data.meta.columns]
    if missing:
        raise ValueError(f"X lacks the column(s) {missing} the leaderboard needs.")
    datas = {c: replace(data, folds=_cv_folds(data.meta, c)) for c in cvs}
    fingerprint = data.fingerprint()
    out_dir = Path(out_dir)
    units_dir = out_dir / "units"

    units = [
        _Unit(c, setup, det, fold)
        for c in cvs
        for setup in setups
        for det in detectors
        for fold in datas[c].folds
    ]

    def build(unit):
        # LOSO units get the runner's seeds: the same models as reproduce's.
        fold = unit.fold if unit.cv == "loso" else f"{unit.cv}-{unit.fold}"
        seed = unit_seed(random_state, unit.setup, unit.detector, fold)
        if unit.detector in given:
            det = clone(given[unit.detector])
        else:
            det = make_detector(
                unit.detector, profile, random_state=seed, device=device
            )
        tune = _tunes(profile, unit.detector, tune_threshold)
        config = _unit_config(
            _FORMAT,
            det,
            unit=unit.name,
            cv=unit.cv,
            fold=unit.fold,
            profile=profile.name,
            tune_threshold="inner" if tune else "none",
            inner_folds=profile.inner_folds if tune else None,
            preprocessing=preprocessing,
            gestures=list(gestures),
            seed=seed,
            device=str(device),
            data=fingerprint,
        )
        return det, tune, config

    plans = {u: build(u) for u in units}
    for c in {u.cv for u in units if plans[u][1]}:
        column = _SPLITTERS[c]._column
        for fold, (train, _) in datas[c].folds.items():
            n = data.meta[column].iloc[train].nunique()
            if n < 2:
                raise ValueError(
                    f"A tuned threshold needs inner {c.upper()} folds of the "
                    f"training rows, but {c} fold {fold} trains on {n} "
                    f"{column}; pass tune_threshold='none' (--tune-threshold "
                    "none) or use more data."
                )
    configs = {u: plans[u][2] for u in units}
    with run_lock(out_dir, "benchmark"):
        hashes, todo = _units_to_run(
            units, configs, units_dir, out_dir, resume, "benchmark"
        )
        # Long units first (better load balance); tuned ones fit several models.
        fits = 1 + (profile.inner_folds or 5)
        cost = _LEADERBOARD_COST
        todo.sort(
            key=lambda u: -cost.get(u.detector, 1.0) * (fits if plans[u][1] else 1)
        )
        bar = _Progress(len(units), len(units) - len(todo), progress, name="benchmark")
        tasks = (
            delayed(_run_unit)(u, datas[u.cv], *plans[u][:2], profile.inner_folds)
            for u in todo
        )
        _run_and_write(
            tasks,
            units_dir,
            configs,
            hashes,
            bar,
            lambda frame, info: info["seconds"],
            n_jobs=n_jobs,
            backend=backend,
            scheduler=scheduler,
            shared=list({id(d): d for d in datas.values()}.values()),
        )

        predictions = pd.concat(
            read_units(units_dir, units, hashes, dtype={"fold": str}), ignore_index=True
        )
        board, paired = summarize_leaderboard(
            predictions, n_bootstraps=n_bootstraps, random_state=random_state
        )
        _atomic_write(out_dir / "predictions.csv", predictions.to_csv(index=False))
        _atomic_write(out_dir / "leaderboard.csv", board.to_csv(index=False))
        _atomic_write(out_dir / "paired.csv", paired.to_csv(index=False))
        infos = [
            json.loads(_unit_paths(units_dir, u)[1].read_text(encoding="utf-8"))
            for u in units
        ]
        seconds = sum(i["seconds"] for i in infos)
        cpu = [i["cpu_seconds"] for i in infos if "cpu_seconds" in i]
        cpu_text = f", {sum(cpu):.0f} s of processor time in {len(cpu)}" if cpu else ""
        note = ""
        if figures:
            try:
                write_leaderboard_figures(predictions, out_dir)
            except ImportError as exc:
                note = f" Figures not drawn: {exc}."
        wall = time.perf_counter() - started
        _atomic_write(
            out_dir / "leaderboard.md",
            format_leaderboard(
                board,
                paired,
                command=command,
                footer=(
                    f"{len(units)} units ({len(todo)} run now; {seconds:.0f} s of unit "
                    f"time{cpu_text}; this call {wall:.0f} s wall); "
                    f"{len(data.y)} rows, {int(data.counts.sum())} windows; "
                    f"profile {profile.name}; {n_bootstraps} bootstrap resamples of "
                    f"the trials.{note}"
                ),
            ),
        )
    board.attrs.update(
        paired=paired,
        wall_seconds=wall,
        unit_seconds=float(seconds),
        cpu_seconds=float(sum(cpu)),
        n_units=len(units),
        n_run=len(todo),
        figures=note.strip(),
    )
    return board


def benchmark(data_home, out_dir, **kwargs):
    """Run :func:`run_leaderboard` on a JIGSAWS folder (``sksiam benchmark``).

    Loads Table I's gestures of every trial with kinematics (the instances
    without kinematics are left out) and passes `kwargs` on.

    Parameters
    ----------
    data_home : str or path-like or None
        The JIGSAWS folder (see :func:`sksiam.datasets.load_jigsaws`).
    out_dir : str or path-like
        Where results go.
    **kwargs
        Arguments of :func:`run_leaderboard`.

    Returns
    -------
    leaderboard : DataFrame
        As :func:`run_leaderboard` returns it.

    Examples
    --------
    On a JIGSAWS copy (not run here: it needs the data)::

        from sksiam.experiments import benchmark
        board = benchmark("/path/to/JIGSAWS", "leaderboard")
    """
    from ..classification._torch_utils import check_device

    check_device(kwargs.get("device", "cpu"))  # before loading, not after
    gestures = list(kwargs.get("gestures", TABLE1_GESTURES))
    # Held from before loading, so that a folder in use is refused at once.
    with run_lock(out_dir, "benchmark"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MissingKinematicsWarning)
            bunch = load_jigsaws(data_home, gestures=gestures)
        return run_leaderboard(bunch.data, bunch.target, out_dir, **kwargs)


# ------------------------------------------------------------------- summary


def _counts_scores(tp, fp, fn, tn):
    """F1, balanced accuracy and MCC from confusion counts (arrays).

    scikit-learn's conventions: F1 and MCC are 0 when undefined, balanced
    accuracy is the mean recall of the classes present.
    """
    tp, fp, fn, tn = (np.asarray(a, dtype=float) for a in (tp, fp, fn, tn))
    with np.errstate(divide="ignore", invalid="ignore"):
        f1 = np.where(2 * tp + fp + fn > 0, 2 * tp / (2 * tp + fp + fn), 0.0)
        rec_pos = tp / (tp + fn)
        rec_neg = tn / (tn + fp)
        ba = np.nanmean(np.stack([rec_pos, rec_neg]), axis=0)
        den = (tp + fp) * (tp + fn) * (tn + fp) * (tn + fn)
        mcc = np.where(den > 0, (tp * tn - fp * fn) / np.sqrt(den), 0.0)
    return f1, ba, mcc


def _point_scores(y, p, threshold):
    """Every metric of :data:`METRICS` on one set of predictions (sklearn)."""
    y = np.asarray(y).astype(int)
    tuned = not np.isnan(threshold).any()
    ranking = detection_scores(y, (p > 0.5).astype(int), p)
    out = {m: ranking[m] for m in ("roc_auc", "average_precision")}
    for suffix, pred in [("", p > 0.5), ("_tuned", p >= threshold if tuned else None)]:
        if pred is None:
            out.update(
                {f"{m}{suffix}": np.nan for m in ("f1", "balanced_accuracy", "mcc")}
            )
            out[f"f1{suffix}_gain"] = np.nan
            continue
        scores = detection_scores(y, pred.astype(int))
        for m in ("f1", "balanced_accuracy", "mcc"):
            out[f"{m}{suffix}"] = scores[m]
        out[f"f1{suffix}_gain"] = scores["f1"] - scores["f1_all_erroneous"]
    return {m: float(out[m]) for m in METRICS}


def _ranking_bootstrap(weights, y, p):
    """ROC AUC and average precision under each row of sample `weights`.

    Equal to :func:`sklearn.metrics.roc_auc_score` and
    :func:`~sklearn.metrics.average_precision_score` with
    ``sample_weight=weights[b]`` (ties get half credit, zero weights drop
    out), for all resamples at once.
    """
    order = np.argsort(-p, kind="mergesort")
    p_sorted, y_sorted = p[order], y[order].astype(bool)
    starts = np.flatnonzero(np.r_[True, p_sorted[1:] != p_sorted[:-1]])
    w = weights[:, order]
    pos = np.add.reduceat(w * y_sorted, starts, axis=1)  # per score level, desc
    neg = np.add.reduceat(w * ~y_sorted, starts, axis=1)
    tot_pos, tot_neg = pos.sum(1), neg.sum(1)
    # Negatives strictly below each level, then half of the tied ones.
    below = tot_neg[:, None] - np.cumsum(neg, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        auc = (pos * (below + 0.5 * neg)).sum(1) / (tot_pos * tot_neg)
        tps, fps = np.cumsum(pos, axis=1), np.cumsum(neg, axis=1)
        precision = np.divide(tps, tps + fps, out=np.zeros_like(tps), where=tps > 0)
        ap = (pos * precision).sum(1) / tot_pos
    undefined = (tot_pos == 0) | (tot_neg == 0)
    auc[undefined] = np.nan
    ap[undefined] = np.nan
    return auc, ap


def _bootstrap_scores(mult, trial_index, y, p, threshold, chunk=200):
    """Every metric of :data:`METRICS` on every resample (rows of `mult`).

    `mult` holds how many times each trial is drawn in each resample;
    `trial_index` the trial of each prediction.
    """
    y = np.asarray(y).astype(bool)
    n_trials = mult.shape[1]
    tuned = not np.isnan(threshold).any()

    def per_trial(pred):
        return np.stack(
            [
                np.bincount(trial_index, weights=c.astype(float), minlength=n_trials)
                for c in (y & pred, ~y & pred, y & ~pred, ~y & ~pred)
            ],
            axis=1,
        )

    out = {}
    flag_all = mult @ per_trial(np.ones_like(y))
    f1_all = _counts_scores(*flag_all.T)[0]
    for suffix, pred in [("", p > 0.5), ("_tuned", p >= threshold if tuned else None)]:
        if pred is None:
            for m in ("f1", "f1_gain", "balanced_accuracy", "mcc"):
                name = f"f1{suffix}_gain" if m == "f1_gain" else f"{m}{suffix}"
                out[name] = np.full(len(mult), np.nan)
            continue
        f1, ba, mcc = _counts_scores(*(mult @ per_trial(pred)).T)
        out[f"f1{suffix}"], out[f"balanced_accuracy{suffix}"] = f1, ba
        out[f"mcc{suffix}"], out[f"f1{suffix}_gain"] = mcc, f1 - f1_all
    aucs, aps = [], []
    for start in range(0, len(mult), chunk):
        auc, ap = _ranking_bootstrap(mult[start : start + chunk][:, trial_index], y, p)
        aucs.append(auc)
        aps.append(ap)
    out["roc_auc"], out["average_precision"] = np.concatenate(aucs), np.concatenate(aps)
    return {m: out[m] for m in METRICS}


def _resamples(n_trials, n_bootstraps, seed):
    """How many times each trial is drawn, per resample (with replacement)."""
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n_trials, size=(n_bootstraps, n_trials))
    mult = np.zeros((n_bootstraps, n_trials))
    np.add.at(mult, (np.repeat(np.arange(n_bootstraps), n_trials), draws.ravel()), 1)
    return mult


def _instances(windows):
    """One line per row: the mean probability of its windows."""
    return windows.groupby(["fold", "row"], sort=True, as_index=False).agg(
        trial=("trial", "first"),
        label=("label", "first"),
        proba=("proba", "mean"),
        threshold=("threshold", "first"),
    )


def _check_predictions(predictions):
    if not isinstance(predictions, pd.DataFrame):
        raise TypeError(
            "predictions must be a DataFrame (the units' predictions, "
            f"PREDICTION_COLUMNS); got {type(predictions).__name__}."
        )
    needed = ["cv", "setup", "detector", "fold", "row", "trial", "task"]
    needed += ["label", "proba", "threshold"]
    absent = [c for c in needed if c not in predictions.columns]
    if absent:
        raise ValueError(
            f"predictions lack column(s) {absent}; got {list(predictions.columns)}."
        )
    if predictions.empty:
        raise ValueError("predictions is empty; nothing to summarize.")
    proba = pd.to_numeric(predictions["proba"], errors="coerce").to_numpy(float)
    bad = ~np.isfinite(proba)
    if bad.any():
        first = predictions.iloc[int(np.flatnonzero(bad)[0])]
        unit = ", ".join(f"{c}={first[c]}" for c in ("cv", "setup", "detector", "fold"))
        raise ValueError(
            f"predictions hold {int(bad.sum())} non-finite or missing 'proba' "
            f"value(s), the first of unit {unit}; no score is defined for them."
        )


@validate_params(
    {
        "predictions": "no_validation",  # _check_predictions names its columns
        "n_bootstraps": [Interval(Integral, 1, None, closed="left")],
        "confidence": [Interval(Real, 0, 1, closed="neither")],
        "references": ["array-like"],
        "random_state": [Integral],
    },
    prefer_skip_nested_validation=True,
)
def summarize_leaderboard(
    predictions,
    *,
    n_bootstraps=1000,
    confidence=0.95,
    references=REFERENCES,
    random_state=0,
):
    """Score the stored window predictions: the leaderboard and paired tests.

    Per (cv, setup, detector) and per task (each task, and ``"both"``), at two
    levels, ``window`` (every window with its row's label) and ``instance``
    (a row's probability is the mean of its windows'), the metrics
    ``roc_auc``, ``average_precision``, ``f1`` (at 0.5: the probability above
    0.5, as ``predict`` does), ``f1_tuned`` (the probability at or above the
    fold's tuned threshold, as
    :class:`~sklearn.model_selection.TunedThresholdClassifierCV` predicts),
    ``f1_gain`` and ``f1_tuned_gain`` (minus the F1 of flagging every window,
    or every instance, as erroneous), ``balanced_accuracy(_tuned)`` and
    ``mcc(_tuned)``, each

    - pooled over the folds' predictions (``window_roc_auc``), with a
      bootstrap confidence interval (``window_roc_auc_ci_low``,
      ``..._ci_high``): the trials are resampled with replacement and the
      pooled metric recomputed, percentile interval;
    - averaged over the folds (``window_roc_auc_fold_mean``), as
      ``results.csv`` of ``sksiam reproduce`` does (folds where ROC AUC or
      average precision is undefined, with one class, left out; F1 and MCC
      follow scikit-learn's ``zero_division=0``, so a fold without positive
      windows or predictions counts 0 for them).

    The resamples depend on `random_state`, the cv, setup and task only, so
    every detector is scored on the same resamples: the paired comparison of
    a detector with a reference (each of `references` present) is the
    difference of their pooled window ROC AUC, its bootstrap interval and the
    fraction of resamples where the detector is better.

    Parameters
    ----------
    predictions : DataFrame
        One line per test window: ``read_csv`` of a leaderboard's
        ``predictions.csv``.
    n_bootstraps : int, default=1000
        Resamples of the trials.
    confidence : float, default=0.95
        Level of the intervals.
    references : sequence of str, default=("hgb-summary", "context", "context-skill")
        Detectors every other one is compared with, when present.
    random_state : int, default=0
        Seed of the resamples.

    Returns
    -------
    leaderboard : DataFrame
        One line per cv, setup, task and detector: the counts (``n_folds``,
        ``n_trials``, ``n_windows``, ``n_instances``, ``window_error_pct``,
        ``threshold_mean``) and the metrics above.
    paired : DataFrame
        One line per cv, setup, task, reference and other detector:
        ``detector_value``, ``reference_value``, ``difference``,
        ``ci_low``, ``ci_high``, ``fraction_better``.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.experiments import summarize_leaderboard
    >>> pred = pd.DataFrame({
    ...     "cv": "loso", "setup": "G*T*", "detector": "d", "fold": "1",
    ...     "row": [0, 0, 1, 2], "trial": ["a", "a", "b", "c"],
    ...     "task": "Suturing", "label": [1, 1, 0, 0],
    ...     "proba": [0.9, 0.6, 0.4, 0.7], "threshold": 0.65})
    >>> board, paired = summarize_leaderboard(pred, n_bootstraps=20)
    >>> board.loc[board["task"] == "both", ["window_roc_auc", "window_f1",
    ...                                     "window_f1_tuned"]]
       window_roc_auc  window_f1  window_f1_tuned
    1            0.75        0.8              0.5
    """
    _check_predictions(predictions)
    alpha = (1 - confidence) / 2
    pred = predictions.copy()
    pred["fold"] = pred["fold"].astype(str)
    lines, paired = [], []
    order = list(dict.fromkeys(pred["detector"]))
    for (cv, setup), block in pred.groupby(["cv", "setup"], sort=False):
        tasks = [t for t in _TASKS[:-1] if (block["task"] == t).any()]
        tasks += sorted(set(block["task"]) - set(_TASKS)) + [ALL_TASKS]
        for task in tasks:
            sub = block if task == ALL_TASKS else block[block["task"] == task]
            trials = np.array(sorted(pd.unique(sub["trial"].astype(str))))
            mult = _resamples(
                len(trials),
                n_bootstraps,
                unit_seed(random_state, f"{cv}|{setup}", "bootstrap", task),
            )
            boot_auc = {}
            for det in [d for d in order if (sub["detector"] == d).any()]:
                windows = sub[sub["detector"] == det]
                inst = _instances(windows)
                line = {
                    "cv": cv,
                    "setup": setup,
                    "task": task,
                    "detector": det,
                    "n_folds": windows["fold"].nunique(),
                    "n_trials": windows["trial"].nunique(),
                    "n_windows": len(windows),
                    "n_instances": len(inst),
                    "window_error_pct": 100.0 * float(windows["label"].mean()),
                    "threshold_mean": float(
                        windows.groupby("fold")["threshold"].first().mean()
                    ),
                }
                for level, frame in (("window", windows), ("instance", inst)):
                    y = frame["label"].to_numpy().astype(int)
                    p = frame["proba"].to_numpy(dtype=float)
                    thr = frame["threshold"].to_numpy(dtype=float)
                    pooled = _point_scores(y, p, thr)
                    # The folds' scores at once: one indicator "resample" each
                    # (the same numbers as sklearn's on each fold, many times
                    # faster than its validation of the many small inputs).
                    fold_codes, fold_names = pd.factorize(frame["fold"])
                    eye = np.eye(len(fold_names))
                    folds = _bootstrap_scores(eye, fold_codes, y, p, thr)
                    index = np.searchsorted(trials, frame["trial"].astype(str))
                    boot = _bootstrap_scores(mult, index, y, p, thr)
                    if level == "window":
                        boot_auc[det] = (pooled["roc_auc"], boot["roc_auc"])
                    for m in METRICS:
                        values = folds[m]
                        line[f"{level}_{m}"] = pooled[m]
                        line[f"{level}_{m}_fold_mean"] = (
                            float(np.nanmean(values))
                            if not np.isnan(values).all()
                            else np.nan
                        )
                        lo, hi = _interval(boot[m], alpha)
                        line[f"{level}_{m}_ci_low"] = lo
                        line[f"{level}_{m}_ci_high"] = hi
                lines.append(line)
            for ref in [r for r in references if r in boot_auc]:
                for det, (value, boot) in boot_auc.items():
                    if det == ref:
                        continue
                    ref_value, ref_boot = boot_auc[ref]
                    diff = boot - ref_boot
                    lo, hi = _interval(diff, alpha)
                    valid = ~np.isnan(diff)
                    paired.append(
                        {
                            "cv": cv,
                            "setup": setup,
                            "task": task,
                            "metric": "window_roc_auc",
                            "reference": ref,
                            "detector": det,
                            "detector_value": value,
                            "reference_value": ref_value,
                            "difference": value - ref_value,
                            "ci_low": lo,
                            "ci_high": hi,
                            "fraction_better": (
                                float((diff[valid] > 0).mean())
                                if valid.any()
                                else np.nan
                            ),
                            "n_bootstraps": n_bootstraps,
                        }
                    )
    paired_columns = [
        "cv",
        "setup",
        "task",
        "metric",
        "reference",
        "detector",
        "detector_value",
        "reference_value",
        "difference",
        "ci_low",
        "ci_high",
        "fraction_better",
        "n_bootstraps",
    ]
    return pd.DataFrame(lines), pd.DataFrame(paired, columns=paired_columns)


#: Columns of :func:`error_mode_scores`.
ERROR_MODE_COLUMNS = (
    "cv",
    "setup",
    "detector",
    "task",
    "mode",
    "roc_auc",
    "instance_roc_auc",
    "n_instances_positive",
    "n_windows_positive",
    "n_instances_negative",
    "n_windows_negative",
)


def _check_mode_frame(predictions, frame, modes):
    if not isinstance(frame, pd.DataFrame):
        raise TypeError(
            "frame must be the DataFrame of the rows the predictions index (the "
            "frame of load_jigsaws with the benchmark's gestures); got "
            f"{type(frame).__name__}."
        )
    absent = [c for c in ("task", "gesture", *modes) if c not in frame.columns]
    if absent:
        raise ValueError(
            f"frame lacks column(s) {absent}; it needs task, gesture and the "
            "error-mode columns of load_jigsaws."
        )
    rows = predictions["row"].to_numpy()
    if rows.min() < 0 or rows.max() >= len(frame):
        raise ValueError(
            f"predictions index rows up to {rows.max()}, but frame has "
            f"{len(frame)} rows: pass the frame of the rows the benchmark ran on "
            "(load_jigsaws with the same gestures)."
        )
    # The rows must be the ones the benchmark saw, not merely as many.
    for column in ("trial", "task", "gesture"):
        if column in predictions.columns and column in frame.columns:
            theirs = frame[column].to_numpy()[rows].astype(str)
            wrong = np.flatnonzero(theirs != predictions[column].to_numpy().astype(str))
            if len(wrong):
                i = wrong[0]
                raise ValueError(
                    f"predictions line {i} (row {rows[i]}) has {column} "
                    f"{predictions[column].iloc[i]!r} but frame row {rows[i]} has "
                    f"{theirs[i]!r}: frame is not the rows the benchmark ran on "
                    "(load_jigsaws with the same gestures)."
                )


@validate_params(
    # predictions and frame: checked with messages naming their columns.
    {"predictions": "no_validation", "frame": "no_validation", "modes": ["array-like"]},
    prefer_skip_nested_validation=True,
)
def error_mode_scores(predictions, frame, *, modes=ERROR_MODES):
    """Window ROC AUC of every detector per error mode.

    For every (cv, setup, detector), task (each task, and ``"both"``) and
    error mode, the ROC AUC of the windows of the erroneous instances that
    have that mode (positives: the mode is 1 and the label 1) against the
    windows of the normal instances (label 0) of the gestures of that task
    where the mode is labelled at all (negatives), pooled over the folds.
    Instances whose mode is 1 but whose label is 0 (a few Needle Passing
    needle-position rows in JIGSAWS) are on neither side. ``roc_auc`` is NaN
    where a side is empty.

    Parameters
    ----------
    predictions : DataFrame
        One line per test window (``read_csv`` of a leaderboard's
        ``predictions.csv``); ``row`` is a position in `frame`.
    frame : DataFrame
        The rows the benchmark ran on: ``load_jigsaws(home,
        gestures=...).frame`` (or ``.data``) with the same gestures, with the
        ``task``, ``gesture`` and error-mode columns (0, 1 or NA).
    modes : sequence of str, default=ERROR_MODES
        Error-mode columns of `frame`.

    Returns
    -------
    scores : DataFrame
        One line per cv, setup, detector, task and mode:
        ``roc_auc`` (windows), ``instance_roc_auc`` (an instance's
        probability is the mean of its windows'), and the instances and
        windows of each side (``n_instances_positive``,
        ``n_windows_positive``, ``n_instances_negative``,
        ``n_windows_negative``).

    Examples
    --------
    >>> import pandas as pd
    >>> from sksiam.experiments import error_mode_scores
    >>> frame = pd.DataFrame({"task": "Suturing", "gesture": ["G1", "G1", "G2"],
    ...                       "error_out_of_view": pd.array([1, 0, pd.NA],
    ...                                                     dtype="Int8")})
    >>> pred = pd.DataFrame({
    ...     "cv": "loso", "setup": "G*T*", "detector": "d", "fold": "1",
    ...     "row": [0, 0, 1, 2], "trial": "a", "task": "Suturing",
    ...     "label": [1, 1, 0, 0], "proba": [0.9, 0.3, 0.4, 0.9],
    ...     "threshold": 0.5})
    >>> scores = error_mode_scores(pred, frame, modes=["error_out_of_view"])
    >>> scores.loc[scores["task"] == "both", ["roc_auc", "n_windows_positive",
    ...                                       "n_windows_negative"]]
       roc_auc  n_windows_positive  n_windows_negative
    1      0.5                   2                   1
    """
    _check_predictions(predictions)
    modes = list(modes)
    _check_mode_frame(predictions, frame, modes)
    rows = predictions["row"].to_numpy()
    # A mode is labelled for a task's gesture when its file gave any value.
    where = frame["task"].astype(str) + " " + frame["gesture"].astype(str)
    label = predictions["label"].to_numpy().astype(int)
    sides = {}
    for mode in modes:
        values = frame[mode]
        in_scope = where.isin(set(where[values.notna()])).to_numpy()[rows]
        has_mode = values.eq(1).fillna(False).to_numpy(dtype=bool)[rows]
        # 1 positive, 0 negative, -1 on neither side.
        side = np.full(len(rows), -1)
        side[has_mode & (label == 1)] = 1
        side[in_scope & ~has_mode & (label == 0)] = 0
        sides[mode] = side
    pred = predictions.reset_index(drop=True)
    pred["fold"] = pred["fold"].astype(str)
    lines = []
    for (cv, setup, det), block in pred.groupby(
        ["cv", "setup", "detector"], sort=False
    ):
        tasks = [t for t in _TASKS[:-1] if (block["task"] == t).any()]
        tasks += sorted(set(block["task"]) - set(_TASKS)) + [ALL_TASKS]
        for task in tasks:
            sub = block if task == ALL_TASKS else block[block["task"] == task]
            for mode in modes:
                side = sides[mode][sub.index.to_numpy()]
                windows = sub.assign(label=side)[side >= 0]
                inst = _instances(windows)
                line = {"cv": cv, "setup": setup, "detector": det, "task": task}
                line["mode"] = mode
                for name, frame_ in (("roc_auc", windows), ("instance_roc_auc", inst)):
                    y = frame_["label"].to_numpy()
                    line[name] = (
                        float(roc_auc_score(y, frame_["proba"].to_numpy(float)))
                        if 0 < y.sum() < len(y)
                        else np.nan
                    )
                for value, name in ((1, "positive"), (0, "negative")):
                    line[f"n_instances_{name}"] = int((inst["label"] == value).sum())
                    line[f"n_windows_{name}"] = int((windows["label"] == value).sum())
                lines.append(line)
    return pd.DataFrame(lines, columns=list(ERROR_MODE_COLUMNS))


def _interval(values, alpha):
    values = values[~np.isnan(values)]
    if not len(values):
        return np.nan, np.nan
    lo, hi = np.quantile(values, [alpha, 1 - alpha])
    return float(lo), float(hi)


# ------------------------------------------------------------------- reports


def _cell(line, name, ci=False):
    value = line[name]
    if pd.isna(value):
        return "-"
    text = f"{value:.3f}"
    if ci and not pd.isna(line[f"{name}_ci_low"]):
        text += f" [{line[f'{name}_ci_low']:.3f}, {line[f'{name}_ci_high']:.3f}]"
    return text


_MD_COLUMNS = (
    ("window ROC AUC [95% CI]", "window_roc_auc", True),
    ("window AP", "window_average_precision", False),
    ("F1@0.5", "window_f1", False),
    ("F1 tuned", "window_f1_tuned", False),
    ("F1@0.5 - all-err", "window_f1_gain", False),
    ("MCC@0.5", "window_mcc", False),
    ("bal. acc.@0.5", "window_balanced_accuracy", False),
    ("instance ROC AUC", "instance_roc_auc", False),
    ("instance F1 tuned", "instance_f1_tuned", False),
)


@validate_params(
    {
        "board": [pd.DataFrame],
        "paired": [pd.DataFrame, None],
        "command": [str, None],
        "footer": [str, None],
    },
    prefer_skip_nested_validation=True,
)
def format_leaderboard(board, paired=None, *, command=None, footer=None):
    """Render the leaderboard as Markdown: one table per cv, setup and task.

    Detectors are sorted by pooled window ROC AUC (best first); metrics are
    pooled over the folds' predictions; the last column is the difference in
    pooled window ROC AUC with the first reference in `paired` (with its
    bootstrap interval).

    Parameters
    ----------
    board : DataFrame
        :func:`summarize_leaderboard`'s first table.
    paired : DataFrame, default=None
        Its second table.
    command : str, default=None
        The command line that made it.
    footer : str, default=None
        A closing line (the run's size and time).

    Returns
    -------
    text : str
    """
    out = ["# sksiam benchmark: error detectors on JIGSAWS", ""]
    if command:
        out += ["```", command, "```", ""]
    out += [
        "Pooled over the folds' test windows; 95% intervals by bootstrap over "
        "trials. F1@0.5 flags a window when its probability of error is above "
        "0.5, F1 tuned at the threshold tuned on the training rows (inner "
        "folds; '-' when not tuned). F1@0.5 - all-err: F1@0.5 minus the F1 of "
        "flagging every window. MCC and balanced accuracy at 0.5 too (their "
        "tuned values are in leaderboard.csv).",
        "",
    ]
    for (cv, setup, task), block in board.groupby(["cv", "setup", "task"], sort=False):
        ref, deltas = None, {}
        if paired is not None and len(paired):
            here = paired[
                (paired["cv"] == cv)
                & (paired["setup"] == setup)
                & (paired["task"] == task)
            ]
            if len(here):
                ref = here["reference"].iloc[0]
                for _, p in here[here["reference"] == ref].iterrows():
                    deltas[p["detector"]] = (
                        "-"  # undefined (a side without both classes), as _cell
                        if pd.isna(p["difference"])
                        else f"{p['difference']:+.3f} [{p['ci_low']:+.3f}, "
                        f"{p['ci_high']:+.3f}]"
                    )
        n = block.iloc[0]
        out.append(
            f"## {cv.upper()}, {setup}, {task} ({int(n['n_folds'])} folds, "
            f"{int(n['n_trials'])} trials, {int(n['n_windows'])} windows, "
            f"{n['window_error_pct']:.1f}% erroneous)"
        )
        out.append("")
        header = ["detector", *(h for h, _, _ in _MD_COLUMNS)]
        if ref is not None:
            header.append(f"AUC vs {ref}")
        out.append("| " + " | ".join(header) + " |")
        out.append("|" + "|".join(["---"] * len(header)) + "|")
        block = block.sort_values("window_roc_auc", ascending=False, na_position="last")
        for _, line in block.iterrows():
            cells = [
                line["detector"],
                *(_cell(line, c, ci) for _, c, ci in _MD_COLUMNS),
            ]
            if ref is not None:
                cells.append(deltas.get(line["detector"], "(reference)"))
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    if footer:
        out += [footer, ""]
    return "\n".join(out)


@validate_params(
    {"predictions": "no_validation", "out_dir": [str, os.PathLike]},
    prefer_skip_nested_validation=True,
)
def write_leaderboard_figures(predictions, out_dir):
    """ROC and precision-recall curves of every detector, per cv and setup.

    One PNG per cv and setup, ``roc_pr_<cv>_<setup>.png``, with the pooled
    window curves of both tasks together (needs matplotlib,
    ``pip install sksiam[plot]``).

    Parameters
    ----------
    predictions : DataFrame
        The stored window predictions (``predictions.csv``).
    out_dir : path-like
        Where to write.

    Returns
    -------
    paths : list of Path
    """
    from ._figures import _matplotlib

    _matplotlib()
    from matplotlib.figure import Figure

    _check_predictions(predictions)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for (cv, setup), block in predictions.groupby(["cv", "setup"], sort=False):
        fig = Figure(figsize=(10.0, 4.2), layout="constrained")
        ax_roc, ax_pr = fig.subplots(1, 2)
        groups = block.groupby("detector", sort=False)
        for i, (det, windows) in enumerate(groups):
            # Ten colours, then the same colours dashed: every curve told apart.
            style = {"color": f"C{i % 10}", "ls": ("-", "--", ":")[i // 10 % 3]}
            y = windows["label"].to_numpy().astype(int)
            p = windows["proba"].to_numpy(dtype=float)
            if not 0 < y.sum() < len(y):
                continue
            fpr, tpr, _ = roc_curve(y, p)
            precision, recall, _ = precision_recall_curve(y, p)
            auc, ap = roc_auc_score(y, p), average_precision_score(y, p)
            ax_roc.plot(fpr, tpr, label=f"{det} ({auc:.3f})", lw=1.2, **style)
            ax_pr.step(
                recall, precision, where="post", label=f"{det} ({ap:.3f})", **style
            )
        ax_roc.plot([0, 1], [0, 1], color="0.7", lw=0.8, ls="--")
        ax_roc.set(xlabel="false positive rate", ylabel="true positive rate")
        ax_roc.set_title(f"ROC, {cv.upper()} {setup} (window AUC)", fontsize=9)
        ax_pr.set(xlabel="recall", ylabel="precision", ylim=(0, 1.02))
        ax_pr.set_title(f"Precision-recall, {cv.upper()} {setup} (AP)", fontsize=9)
        for ax in (ax_roc, ax_pr):
            ax.legend(fontsize=7, loc="lower right" if ax is ax_roc else "lower left")
            ax.grid(alpha=0.3)
        path = out_dir / f"roc_pr_{cv}_{setup_slug(setup)}.png"
        fig.savefig(path, dpi=150, bbox_inches="tight")
        paths.append(path)
    return paths
