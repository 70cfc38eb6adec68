"""The Table I runner: every setup x detector x LOSO fold, resumable and parallel.

A *unit* of work is one (setup, detector, held-out supertrial) under the
leak-free protocol, or one (setup, detector) chain over all folds under the
carry-over audit. Each finished unit is written under ``<out>/units/`` as
soon as it completes (a CSV of its results rows and a JSON sidecar with its
configuration), so that a killed run continues with ``resume=True``.
"""

import hashlib
import io
import json
import os
import shlex
import socket
import sys
import threading
import time
import uuid
import warnings
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime
from numbers import Integral
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import Parallel, delayed, effective_n_jobs, parallel_config
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline
from sklearn.utils._param_validation import validate_params

from .. import __version__
from ..compose import SETUPS, GestureRouter
from ..metrics import (
    make_window_scorer,
    predict_proba_windows,
    window_instance_scores,
)
from ..model_selection import LeaveOneSupertrialOut
from ..transformations import (
    ChannelStandardScaler,
)
from ..utils import KINEMATICS, get_sequences, natural_sort_key
from ._constants import (
    ALL_GESTURES,
    ALL_TASKS,
    BASELINES,
    NETWORKS,
    PROTOCOLS,
    RESULT_COLUMNS,
    SETUP_NAMES,
    TABLE1_GESTURES,
    setup_slug,
)
from ._profiles import (
    Profile,
    clone_detector,
    get_profile,
    make_detector,
    preprocessing_steps,
    split_side_steps,
)

__all__ = ["run_experiments"]

#: Bumped when the meaning of a unit file changes, so resume reruns old units.
_FORMAT = 1

# Rough relative cost of one leak-free unit, to start the long ones first
# (better load balance; the results do not depend on the order).
_COST = {
    "siamese-lstm": 6.0,
    "siamese-cnn": 4.0,
    "lstm": 4.0,
    "cnn": 3.0,
    "hgb-summary": 1.0,
    "logreg-summary": 0.3,
}


# --------------------------------------------------------------------- units


@dataclass(frozen=True, order=True)
class _Unit:
    setup: str
    network: str
    protocol: str
    fold: int  # held-out supertrial; 0 for a carry-over chain over all folds

    @property
    def name(self):
        where = "carry-over" if self.protocol == "carry-over" else f"fold{self.fold}"
        return f"{setup_slug(self.setup)}__{self.network}__{where}"

    @property
    def label(self):
        where = "all folds" if self.protocol == "carry-over" else f"fold {self.fold}"
        return f"{self.setup} {self.network} {where} ({self.protocol})"


def unit_seed(random_state, setup, network, fold):
    """Seed of one unit, from its identity only (not from the execution order).

    Examples
    --------
    The seed of a unit is fixed by its base seed, setup, network and fold;
    another fold or base seed gives another:

    >>> from sksiam.experiments._runner import unit_seed
    >>> unit_seed(0, "GST*", "cnn", 1), unit_seed(0, "GST*", "cnn", 2)
    (874111932, 298352430)
    >>> unit_seed(1, "GST*", "cnn", 1)
    663711986
    """
    text = f"{random_state}|{setup}|{network}|{fold}".encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:4], "little") % (2**31 - 1)


# ---------------------------------------------------------------------- data


@dataclass
class _Data:
    """Windowed rows in a form that pickles cheaply to joblib workers.

    ``windows`` is one array (joblib memory-maps it for process workers);
    the DataFrame of window stacks is rebuilt in the worker.
    """

    meta: pd.DataFrame  # every column but the kinematics
    windows: np.ndarray  # (n_windows, n_channels, window)
    counts: np.ndarray  # windows per row
    y: np.ndarray
    folds: dict  # held-out supertrial -> (train positions, test positions)

    def frame(self):
        stacks = np.split(self.windows, np.cumsum(self.counts)[:-1])
        X = self.meta.copy()
        X[KINEMATICS] = pd.Series(stacks, index=X.index, dtype=object)
        return X

    def fingerprint(self):
        """Digest of the data: a resumed unit must have seen the same data."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.windows, dtype=np.float64).tobytes())
        h.update(np.asarray(self.counts, dtype=np.int64).tobytes())
        h.update(np.asarray(self.y, dtype=np.int64).tobytes())
        h.update(self.meta.to_csv(index=False).encode())
        return h.hexdigest()[:16]


def _prepare(X, y, profile, gestures, folds):
    """Stateless preprocessing of every row once, and the LOSO folds."""
    if not isinstance(X, pd.DataFrame):
        raise TypeError(
            "run_experiments needs X as a DataFrame of gesture instances (as "
            f"sksiam.datasets.load_jigsaws returns); got {type(X).__name__}."
        )
    missing = [
        c for c in ("task", "gesture", "supertrial", KINEMATICS) if c not in X.columns
    ]
    if missing:
        raise ValueError(
            f"X lacks the column(s) {missing}; it needs task, gesture, supertrial "
            f"and kinematics (got {list(X.columns)[:12]})."
        )
    y = np.asarray(y)
    if y.shape != (len(X),):
        raise ValueError(
            f"y must hold one label per row of X ({len(X)}); got {y.shape}."
        )
    labels = set(pd.unique(y).tolist())
    if not labels <= {0, 1}:
        raise ValueError(
            f"y must hold 0 (normal) and 1 (erroneous) labels; got {sorted(labels)}."
        )
    keep = X["gesture"].isin(gestures).to_numpy()
    if not keep.any():
        raise ValueError(
            f"No row of X has one of the gestures {list(gestures)}; X has "
            f"{sorted(pd.unique(X['gesture']).tolist())}."
        )
    X, y = X[keep].reset_index(drop=True), y[keep].astype(np.int64)
    steps = preprocessing_steps(profile)
    Xt = make_pipeline(*steps).fit_transform(X)
    stacks = get_sequences(Xt)
    counts = np.array([len(s) for s in stacks])
    meta = Xt.drop(columns=KINEMATICS)
    splits = {}
    for train, test in LeaveOneSupertrialOut().split(meta):
        held = pd.unique(meta["supertrial"].to_numpy()[test])
        splits[int(held[0])] = (train, test)
    if folds is not None:
        unknown = sorted(set(folds) - set(splits))
        if unknown:
            raise ValueError(
                f"Unknown fold(s) {unknown}: folds are the held-out supertrials "
                f"{sorted(splits)}."
            )
        splits = {k: splits[k] for k in sorted(folds)}
    if len(splits) < 2 and folds is None:
        raise ValueError(
            "Leave-One-SuperTrial-Out needs at least 2 supertrials; X has "
            f"{sorted(splits)}."
        )
    # C order, as a joblib worker gets it (pickled or memory-mapped): the
    # windowing's transposed views would otherwise make float32 reductions
    # (window statistics) round differently in this process than in workers.
    windows = np.ascontiguousarray(np.concatenate(stacks))
    data = _Data(meta, windows, counts, y, splits)
    preprocessing = {type(s).__name__: s.get_params() for s in steps}
    return data, preprocessing


# ------------------------------------------------------------------- scoring


def _route_keys(frame, setup):
    """The router key of every row, as one string (all rows alike for G*T*)."""
    by = SETUPS[setup]
    if by is None:
        return np.full(len(frame), "", dtype=object)
    cols = [by] if isinstance(by, str) else list(by)
    return frame[cols].astype(str).agg("\x1f".join, axis=1).to_numpy()


def _score_fold(model, data, X, fold, setup):
    """Results rows of one fitted model on the test rows of `fold`."""
    train, test = data.folds[fold]
    X_test, y_test = X.iloc[test], data.y[test]
    proba, rows = predict_proba_windows(model, X_test)
    yw = y_test[rows]

    meta_test = data.meta.iloc[test]
    meta_train = data.meta.iloc[train]
    keys_test = _route_keys(meta_test, setup)
    keys_train = _route_keys(meta_train, setup)
    counts_train = data.counts[train]
    err_train = data.y[train]

    tasks = sorted(pd.unique(meta_test["task"]).tolist())
    gestures = sorted(pd.unique(meta_test["gesture"]).tolist(), key=natural_sort_key)
    task_col = meta_test["task"].to_numpy()
    gesture_col = meta_test["gesture"].to_numpy()
    everything = np.ones(len(test), bool)
    masks = {}
    for task in [*tasks, ALL_TASKS]:
        in_task = everything if task == ALL_TASKS else task_col == task
        for gesture in [*gestures, ALL_GESTURES]:
            in_gesture = (
                everything if gesture == ALL_GESTURES else gesture_col == gesture
            )
            if (in_task & in_gesture).any():
                masks[task, gesture] = in_task & in_gesture
    scores = window_instance_scores(
        y_test, proba, rows, model.classes_, row_masks=masks
    )
    out = []
    for (task, gesture), mask in masks.items():
        cell, wmask = scores[task, gesture], mask[rows]
        used = np.isin(keys_train, np.unique(keys_test[mask]))
        train_windows = int(counts_train[used].sum())
        train_err = int(counts_train[used][err_train[used] == 1].sum())
        row = {
            "setup": setup,
            "task": task,
            "gesture": gesture,
            "fold": fold,
            **{k: cell[k] for k in _SCORE_COLUMNS},
            "n_windows": int(wmask.sum()),
            "n_instances": int(mask.sum()),
            "n_erroneous_instances": int(y_test[mask].sum()),
            "error_pct": 100.0 * float(yw[wmask].mean()),
            "train_n_windows": train_windows,
            "train_error_pct": (
                100.0 * train_err / train_windows if train_windows else np.nan
            ),
            **{f"window_{k}": cell[f"window_{k}"] for k in _COUNTS},
        }
        out.append(row)
    return out


_SCORE_NAMES = ("f1", "precision", "recall", "roc_auc", "balanced_accuracy", "mcc")
_SCORE_COLUMNS = [
    f"{kind}_{k}" for kind in ("window", "instance") for k in _SCORE_NAMES
]
_COUNTS = ("tp", "fp", "fn", "tn")


# --------------------------------------------------------------------- a unit


def _make_model(detector, setup, grid, warm_start):
    # Side-feature steps run before the router, on all rows, as at runtime.
    side, final = split_side_steps(detector)
    router = GestureRouter(final, by=SETUPS[setup], warm_start=warm_start)
    pipe = make_pipeline(ChannelStandardScaler(), *side, router)
    if not grid:
        return pipe
    return GridSearchCV(
        pipe,
        {f"gesturerouter__estimator__{k}": list(v) for k, v in grid.items()},
        # The inner LOSO reads the supertrial column of the training rows: the
        # held-out supertrial of the outer fold is not among them.
        cv=LeaveOneSupertrialOut(),
        scoring=make_window_scorer("f1", zero_division=0.0),
        refit=True,
        error_score="raise",
        n_jobs=1,
    )


def _run_unit(unit, data, detector, grid):
    """Fit and score one unit; return (unit, rows, info). Runs in a worker."""
    X = data.frame()
    rows, info = [], {"best_params": {}, "single_class_keys": {}}
    carry = unit.protocol == "carry-over"
    folds = sorted(data.folds) if carry else [unit.fold]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # One model object for a carry-over chain: it keeps training.
        model = _make_model(detector, unit.setup, None if carry else grid, carry)
        for fold in folds:
            if not carry:
                model = clone(model)
            train = data.folds[fold][0]
            start = time.perf_counter()
            try:
                model.fit(X.iloc[train], data.y[train])
                fold_rows = _score_fold(model, data, X, fold, unit.setup)
            except Exception as exc:
                raise RuntimeError(
                    f"sksiam reproduce: unit {unit.label} failed on fold {fold}: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            seconds = time.perf_counter() - start
            for row in fold_rows:
                row.update(
                    network=unit.network, protocol=unit.protocol, seconds=seconds
                )
            rows += fold_rows
            fitted = getattr(model, "best_estimator_", model)
            router = fitted[-1]
            if hasattr(model, "best_params_"):
                info["best_params"][str(fold)] = {
                    k.removeprefix("gesturerouter__estimator__"): v
                    for k, v in model.best_params_.items()
                }
            if router.single_class_keys_:
                info["single_class_keys"][str(fold)] = [
                    str(k) for k in router.single_class_keys_
                ]
    messages = Counter(f"{w.category.__name__}: {w.message}" for w in caught)
    info["warnings"] = dict(messages.most_common(20))
    frame = pd.DataFrame(rows, columns=list(RESULT_COLUMNS))
    return unit, frame, info


# ------------------------------------------------------------------- storage


def _atomic_write(path, text):
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _config_hash(config):
    text = json.dumps(config, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _unit_paths(units_dir, unit):
    return units_dir / f"{unit.name}.csv", units_dir / f"{unit.name}.json"


def _text_digest(data):
    return hashlib.sha256(data).hexdigest()[:16]


def _is_done(units_dir, unit, config_hash):
    """Whether `unit` is stored whole with `config_hash`.

    The sidecar records the digest of its CSV: a truncated, emptied or
    swapped CSV is fitted again, not read (a sidecar written before the
    digest was recorded is taken at its word).
    """
    return _stored_csv(units_dir, unit, config_hash) is not None


def _stored_csv(units_dir, unit, config_hash):
    """The bytes of `unit`'s CSV if it is stored whole with `config_hash`, else None."""
    csv, sidecar = _unit_paths(units_dir, unit)
    if not (csv.exists() and sidecar.exists()):
        return None
    try:
        stored = json.loads(sidecar.read_text(encoding="utf-8"))
        data = csv.read_bytes()
    except (OSError, ValueError):
        return None
    digest = _text_digest(data)
    whole = (
        isinstance(stored, dict)
        and stored.get("config_hash") == config_hash
        and stored.get("unit") == unit.name
        and stored.get("csv_sha256", digest) == digest
    )
    return data if whole else None


def read_units(units_dir, units, hashes, **read_csv):
    """The stored results of `units`, each checked to be this run's own.

    A unit whose files no longer hold this run's configuration (another run
    wrote into the same folder meanwhile) is an error, never read.
    """
    # Each CSV read once: its digest checked, then parsed from the same bytes.
    stored = {u: _stored_csv(units_dir, u, hashes[u]) for u in units}
    changed = [u for u in units if stored[u] is None]
    if changed:
        raise RuntimeError(
            f"{len(changed)} unit(s) in {units_dir} changed while this run went "
            f"on (first: {changed[0].name}): another run with other settings "
            "wrote into the same folder. Run one command per output folder at a "
            "time; rerun this one with --resume (resume=True)."
        )
    return [pd.read_csv(io.BytesIO(stored[u]), **_READ_CSV, **read_csv) for u in units]


def _run_and_write(tasks, units_dir, configs, hashes, bar, seconds, **parallel):
    """Run `tasks` (delayed unit runs), store each finished unit with its config,
    hash and ``seconds(frame, info)``, and tick `bar` by those seconds; `bar`
    closes at the end.

    `parallel` goes to :func:`_parallel_results`.
    """
    try:
        for unit, frame, info in _parallel_results(tasks, **parallel):
            took = seconds(frame, info)
            info = {"seconds": took, **info}
            _write_unit(units_dir, unit, frame, info, configs[unit], hashes[unit])
            bar.update(unit, took)
    finally:
        bar.close()


def _unit_config(fmt, detector, **fields):
    """What decides a unit's results, stored beside them: `fields`, the file
    format `fmt`, the package version, the detector and its plain parameters.

    Round-tripped through JSON so that the stored and the fresh config compare.
    """
    config = {
        "format": fmt,
        "sksiam": __version__,
        "detector": repr(detector),
        "detector_params": plain_params(detector),
        **fields,
    }
    return json.loads(json.dumps(config, sort_keys=True, default=repr))


def plain_params(estimator):
    """`estimator`'s deep parameters that are not estimators themselves.

    With its repr, what a stored result records of the estimator that made it.
    """
    return {
        k: v
        for k, v in estimator.get_params(deep=True).items()
        if not hasattr(v, "get_params")
    }


#: The file naming the kind of run an output folder holds.
RUN_MARKER = "sksiam-run.json"


def check_resume(out_dir, n_stored, what, resume, kind):
    """Refuse to write over `n_stored` finished `what`s in `out_dir` unless
    `resume`, and a folder that holds another `kind` of run in any case.

    `kind` (``"reproduce"``, ``"benchmark"``, ``"end-to-end"``) is recorded
    in the folder, so that one command never mixes its files with another's.
    """
    out_dir = Path(out_dir)
    marker = out_dir / RUN_MARKER
    try:
        held = json.loads(marker.read_text(encoding="utf-8")).get("run")
    except (OSError, ValueError, AttributeError):
        held = None
    if held is not None and held != kind:
        raise ValueError(
            f"{str(out_dir)!r} holds a run of sksiam {held}, not of {kind}; "
            "choose another output folder."
        )
    if n_stored and not resume:
        raise ValueError(
            f"{str(out_dir)!r} already holds {n_stored} finished {what}(s) of an "
            f"earlier {kind} run; pass resume=True (--resume) to continue it, or "
            "choose another output folder."
        )
    if held is None:
        out_dir.mkdir(parents=True, exist_ok=True)
        _atomic_write(marker, json.dumps({"run": kind}))


#: The file that marks an output folder as in use by a run.
RUN_LOCK = "sksiam-run.lock"

# The folders this process holds: resolved path -> ((pid, thread), record);
# changed under the guard, so that its threads never take each other's lock for
# a stale one of their own pid.
_HELD = {}
_HELD_GUARD = threading.Lock()


@contextmanager
def run_lock(out_dir, kind):
    """Hold `out_dir` for one run of sksiam `kind`, or refuse it at once.

    Every command that writes into an output folder (``reproduce``,
    ``benchmark``, ``demo``, ``end-to-end``) holds it from its first look at
    the folder to its last file: the lock file :data:`RUN_LOCK` is created
    there atomically, with its content, holding the process id, host
    name, command line and start time as JSON, and removed when the block
    ends, by an exception or Ctrl-C too. A folder whose lock another live
    run holds is a ``ValueError`` naming that run, raised before anything in
    the folder is touched. A lock left by a run that no longer runs (same
    host, no such process) or an unreadable one is taken over with a
    warning; one from another host is never taken over, as sksiam cannot
    tell there whether its run still goes on.

    The same thread taking the lock again (``reproduce`` calling
    :func:`run_experiments`) holds it on; joblib or dask workers never take
    it. ``out_dir=None`` holds nothing. Folders the lock had to create are
    removed again if the run leaves them empty.
    """
    if out_dir is None:
        yield
        return
    out_dir = Path(out_dir)
    key = os.path.realpath(out_dir)
    owner = (os.getpid(), threading.get_ident())
    held = _HELD.get(key)
    if held is not None and held[0] == owner:
        yield  # the outer block releases it
        return
    lock = out_dir / RUN_LOCK
    record = {
        "run": kind,
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "command": shlex.join(sys.argv),
        "started": datetime.now().astimezone().isoformat(timespec="seconds"),
        "token": uuid.uuid4().hex,
    }
    with _HELD_GUARD:
        held = _HELD.get(key)
        if held is not None:  # another thread of this process, or a forked parent
            raise ValueError(_in_use_message(str(out_dir), lock, held[1]))
        created = [p for p in (out_dir, *out_dir.parents) if not p.exists()]
        out_dir.mkdir(parents=True, exist_ok=True)
        try:
            _take_lock(lock, record)
        except BaseException:
            _remove_empty(created)
            raise
        _HELD[key] = (owner, record)
    try:
        yield
    finally:
        with _HELD_GUARD:
            try:
                still_ours = json.loads(lock.read_text(encoding="utf-8")) == record
            except (OSError, ValueError):
                still_ours = False
            if still_ours:  # never another run's lock that replaced a removed one
                lock.unlink(missing_ok=True)
            del _HELD[key]
            _remove_empty(created)


def _remove_empty(folders):
    for folder in folders:  # the deepest first
        try:
            folder.rmdir()
        except OSError:
            return


def _take_lock(lock, record):
    """Create `lock` holding `record`; refuse a live holder, take over a stale one."""
    text = json.dumps(record, indent=1)
    for _ in range(5):
        if _create_exclusive(lock, text, record["token"]):
            return
        try:
            seen = lock.read_bytes()
        except FileNotFoundError:
            continue  # released meanwhile: try again
        except OSError as exc:
            seen, held, stale = None, None, f"which cannot be read ({exc})"
        else:
            held, stale = _lock_holder(seen)
        folder = str(lock.parent)
        if stale is None:
            raise ValueError(_in_use_message(folder, lock, held))
        warnings.warn(
            f"{folder!r}: took over its lock {lock}, {stale}.",
            UserWarning,
            stacklevel=4,
        )
        aside = lock.with_name(f".{lock.name}.{os.getpid()}.stale")
        try:
            os.replace(lock, aside)
        except FileNotFoundError:
            continue
        if seen is not None and aside.read_bytes() != seen:
            # Another run took the lock over between the read and the move.
            os.replace(aside, lock)
            continue
        aside.unlink(missing_ok=True)
    raise ValueError(
        f"{str(lock.parent)!r}: could not take its lock {lock}: other runs keep "
        "taking it. Run one command per output folder at a time."
    )


def _create_exclusive(path, text, token):
    """Create `path` holding `text` unless it exists (then False).

    The file appears with its content at once (a hard link of a finished
    temporary file), so another run never reads a half-written lock and
    takes it for a corrupt one; where the file system has no hard links,
    ``O_EXCL`` creation, then the write.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{token[:8]}.tmp")
    tmp.write_text(text, encoding="utf-8")
    try:
        os.link(tmp, path)
        return True
    except FileExistsError:
        return False
    except OSError:
        pass
    finally:
        tmp.unlink(missing_ok=True)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except FileExistsError:
        return False
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
    return True


def _lock_holder(text):
    """The record of a lock file's `text`, and why it is stale (None: it is not)."""
    try:
        held = json.loads(text)
        pid, host = held["pid"], held["host"]
        if type(pid) is not int or pid <= 0 or not isinstance(host, str):
            raise TypeError
    except (ValueError, KeyError, TypeError):
        return None, (
            "which is unreadable or not a lock sksiam writes (a run stopped while "
            "writing it, or another program's file)"
        )
    if host != socket.gethostname():
        return held, None
    if pid == os.getpid() or not _pid_alive(pid):
        # Our own pid without holding it: an earlier process's, reused.
        return held, (
            f"left by a run that no longer runs (sksiam {held.get('run', '?')}, "
            f"pid {pid} on host {host}, started {held.get('started', '?')}): it "
            "was stopped without releasing it"
        )
    return held, None


def _pid_alive(pid):
    if os.name == "nt":
        # os.kill would end the process there; take it to be running.
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    except OverflowError:
        return False
    return True


def _in_use_message(folder, lock, held):
    who = (
        f"sksiam {held.get('run', '?')} (pid {held['pid']} on host "
        f"{held['host']}, started {held.get('started', '?')}, command: "
        f"{held.get('command', '?')})"
    )
    if held["host"] != socket.gethostname():
        return (
            f"{folder!r} is in use by a run on another host: {who}. sksiam "
            "cannot tell from here whether it still runs; wait for it to end or "
            "choose another output folder. If you are sure no run uses the "
            f"folder any more, delete {lock} and run the command again."
        )
    return (
        f"{folder!r} is in use by another run: {who}. Wait for it to end or "
        "choose another output folder (if you are sure that process is no "
        f"sksiam run, its pid reused, delete {lock})."
    )


def _units_to_run(units, configs, units_dir, out_dir, resume, kind):
    """The config hash of every unit, and the units not yet finished with it.

    Finished units in `out_dir` are an error unless `resume`.
    """
    hashes = {u: _config_hash(configs[u]) for u in units}
    check_resume(out_dir, len(list(units_dir.glob("*.json"))), "unit", resume, kind)
    # Only now: a refused folder is left as it was.
    units_dir.mkdir(parents=True, exist_ok=True)
    todo = [u for u in units if not _is_done(units_dir, u, hashes[u])]
    if todo:
        # The tables of an earlier run are rewritten at the end; until then an
        # interrupted run with other settings must not leave them behind.
        for name in _OUTPUTS[kind]:
            for path in Path(out_dir).glob(name):
                path.unlink(missing_ok=True)
    return hashes, todo


#: The files a command writes at the end of a run, beside its units.
_OUTPUTS = {
    "reproduce": (
        "results.csv",
        "summary.csv",
        "summary.md",
        "report.md",
        "fig2a_f1_vs_error*.png",
        "fig2b_kl.png",
        "fig3_setups*.png",
    ),
    "benchmark": (
        "leaderboard.csv",
        "leaderboard.md",
        "paired.csv",
        "predictions.csv",
        "roc_pr_*.png",
    ),
}


def _write_unit(units_dir, unit, frame, info, config, config_hash):
    csv, sidecar = _unit_paths(units_dir, unit)
    # The CSV first, the sidecar (which marks the unit done) last.
    text = frame.to_csv(index=False)
    _atomic_write(csv, text)
    record = {
        "unit": unit.name,
        "config_hash": config_hash,
        "csv_sha256": _text_digest(text.encode("utf-8")),
        "config": config,
        **info,
    }
    _atomic_write(sidecar, json.dumps(record, indent=1, sort_keys=True, default=repr))


# Floats read back exactly as written: pandas 3's default; pandas 2 needs asking.
_READ_CSV = (
    {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
)


def _unit_seconds(frame):
    """Fit and predict time of a unit (its folds' times; rows share them)."""
    return float(frame.groupby("fold")["seconds"].first().sum())


def read_unit_info(out_dir):
    """The JSON sidecars of the finished units under ``<out_dir>/units``."""
    units_dir = Path(out_dir) / "units"
    return {
        p.stem: json.loads(p.read_text(encoding="utf-8"))
        for p in sorted(units_dir.glob("*.json"))
    }


# ------------------------------------------------------------------ progress


class _Progress:
    """A tqdm bar when tqdm is installed, else one stderr line per unit."""

    def __init__(self, total, done, enabled, name="reproduce"):
        self.total, self.done, self.enabled = total, done, enabled
        self.name = name
        self.start = time.perf_counter()
        self.bar = None
        self.new = 0
        if not enabled:
            return
        try:
            from tqdm.auto import tqdm
        except ImportError:
            tqdm = None
        if tqdm is not None:
            self.bar = tqdm(
                total=total,
                initial=done,
                desc=name,
                unit="unit",
                file=sys.stderr,
                dynamic_ncols=True,
            )
        elif done:
            print(f"{name}: {done}/{total} units already done", file=sys.stderr)

    def update(self, unit, seconds):
        self.done += 1
        self.new += 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix_str(f"{unit.label} {seconds:.1f}s", refresh=False)
            self.bar.update(1)
            return
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.new * (self.total - self.done)
        print(
            f"{self.name}: {self.done}/{self.total} units, {unit.label} in "
            f"{seconds:.1f} s; elapsed {_clock(elapsed)}, ETA {_clock(eta)}",
            file=sys.stderr,
            flush=True,
        )

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _clock(seconds):
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


# -------------------------------------------------------------------- runner


def _check_names(kind, names, valid):
    names = list(names)
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise ValueError(f"Unknown {kind}(s) {unknown}; valid {kind}s: {list(valid)}.")
    if not names:
        raise ValueError(f"No {kind} chosen; valid {kind}s: {list(valid)}.")
    return list(dict.fromkeys(names))


def _results_in_order(frame):
    """Rows in a canonical order, whatever order the units ran in."""
    order = {
        "setup": {s: i for i, s in enumerate(SETUP_NAMES)},
        "protocol": {p: i for i, p in enumerate(PROTOCOLS)},
    }
    keys = pd.DataFrame(
        {
            "p": frame["protocol"].map(order["protocol"]),
            "s": frame["setup"].map(order["setup"]),
            "n": frame["network"],
            "f": frame["fold"],
            "t": frame["task"].map(lambda t: (t == ALL_TASKS, t)),
            "g": frame["gesture"].map(
                lambda g: (g == ALL_GESTURES, natural_sort_key(g))
            ),
        }
    )
    idx = sorted(range(len(frame)), key=lambda i: tuple(keys.iloc[i]))
    return frame.iloc[idx].reset_index(drop=True)


def _parallel_results(tasks, n_jobs, backend, scheduler, shared=()):
    """Yield the results of `tasks` (delayed calls) as they finish.

    `shared` lists the large objects the tasks take as arguments (the
    prepared data). With the dask backend they go to every worker once
    (joblib's ``scatter``) and the tasks carry references to them; without
    it, dask sizes such an object by its Python header, does not scatter it,
    and pickles it into the graph of every submitted batch.
    """
    tasks = list(tasks)
    client = None
    if backend == "dask":
        try:
            from distributed import Client
        except ImportError as exc:
            raise ImportError(
                "backend='dask' needs dask.distributed: pip install 'sksiam[dask]'."
            ) from exc
        if scheduler is not None:
            client = Client(scheduler)
        else:
            from distributed import get_client

            try:
                get_client()  # a client the caller made: joblib uses it
            except ValueError:
                # None: a local cluster, one single-threaded worker per job.
                client = Client(
                    n_workers=max(1, effective_n_jobs(n_jobs)),
                    threads_per_worker=1,
                    dashboard_address=None,
                )
    elif scheduler is not None:
        raise ValueError(
            "scheduler= is the address of a dask scheduler; use backend='dask'."
        )
    try:
        config = {"n_jobs": n_jobs}
        if backend is not None:
            config["backend"] = backend
        if backend == "dask" and shared:
            config["scatter"] = list(shared)
        with parallel_config(**config), warnings.catch_warnings():
            # On Ctrl-C joblib warns that it cancelled the running tasks; the
            # command says so itself, with what to do next.
            warnings.filterwarnings(
                "ignore", message=r".*tasks which were still being processed"
            )
            try:
                parallel = Parallel(return_as="generator_unordered", batch_size=1)
            except ValueError as exc:
                if "does not support return_as" not in str(exc):
                    raise
                parallel = None
            if parallel is not None:
                yield from parallel(tasks)
                return
            # A backend without generators: batches of as many units as
            # workers, each written as soon as its batch is done.
            plain = Parallel(batch_size=1)
            step = max(1, effective_n_jobs(n_jobs))
            for start in range(0, len(tasks), step):
                yield from plain(tasks[start : start + step])
    finally:
        if client is not None:
            client.close()


#: validate_params constraints of the arguments every experiment runner takes.
_RUN_CONSTRAINTS = {
    "random_state": [Integral],
    "device": "no_validation",
    "n_jobs": [Integral, None],
    "backend": [str, None],
    "scheduler": [str, None],
    "resume": ["boolean"],
    "progress": ["boolean", str],
}


@validate_params(
    {
        # X and y: checked by _prepare, with messages about their columns.
        "X": "no_validation",
        "y": "no_validation",
        "out_dir": [str, os.PathLike],
        "setups": ["array-like"],
        "networks": ["array-like"],
        "profile": [str, Profile],
        "tune": ["boolean"],
        "protocols": ["array-like"],
        "gestures": ["array-like"],
        "folds": ["array-like", None],
        "detectors": [dict, None],
        "param_grids": [dict, None],
        **_RUN_CONSTRAINTS,
    },
    prefer_skip_nested_validation=False,
)
def run_experiments(
    X,
    y,
    out_dir,
    *,
    setups=SETUP_NAMES,
    networks=NETWORKS + BASELINES,
    profile="quick",
    tune=False,
    protocols=("leak-free",),
    gestures=TABLE1_GESTURES,
    folds=None,
    detectors=None,
    param_grids=None,
    random_state=0,
    device="cpu",
    n_jobs=1,
    backend=None,
    scheduler=None,
    resume=False,
    progress=True,
):
    """Run Table I's evaluation: every setup x detector x LOSO fold.

    For each setup (a value of :class:`~sksiam.compose.GestureRouter`'s
    ``by``), detector and held-out supertrial, a fresh
    ``make_pipeline(ChannelStandardScaler(), GestureRouter(detector, by=...))``
    is fitted on the training rows only and scored per window and per
    instance on the test rows, per task and gesture and pooled
    (``"both"`` tasks, ``"all"`` gestures).

    The stateless steps (:class:`~sksiam.transformations.EulerFeatures`,
    :class:`~sksiam.transformations.Downsample`,
    :class:`~sksiam.transformations.SlidingWindows`) are applied once to all
    rows before the folds: they transform each row on its own, with no
    statistics, so this is the same as applying them inside each fold.
    Everything with fitted state (the scaler, the detectors, the tuning) is
    fitted inside each fold on its training rows.

    Parameters
    ----------
    X : DataFrame
        Gesture instances as :func:`~sksiam.datasets.load_jigsaws` returns
        them (``kinematics`` holds ``(n_frames, 76)`` sequences; ``task``,
        ``gesture`` and ``supertrial`` columns).
    y : array-like of shape (n_rows,)
        0 (normal) or 1 (erroneous) per row.
    out_dir : str or path-like
        Where results go: ``units/`` (one CSV and JSON per finished unit) and
        ``results.csv``. While the run goes on it holds the folder's lock
        (``sksiam-run.lock``): a second run into a folder in use is an error at
        once, naming that run.
    setups : sequence of str, default=("GSTS", "GST*", "G*TS", "G*T*")
        Setups to run (keys of :data:`sksiam.compose.SETUPS`).
    networks : sequence of str, default=NETWORKS + BASELINES
        Detectors to run: names of :func:`make_detector` and of `detectors`.
    profile : str or Profile, default="quick"
        Hyper-parameters (:data:`PROFILES`).
    tune : bool, default=False
        Tune each detector that has a grid in the profile (or in
        `param_grids`) with a ``GridSearchCV`` over the pipeline, scored by
        window F1 with an inner Leave-One-SuperTrial-Out on the training
        supertrials of each outer fold, refitted on the whole training fold;
        one set of hyper-parameters per (setup, detector, fold). The outer
        test fold never reaches the search.
    protocols : sequence of {"leak-free", "carry-over"}, default=("leak-free",)
        ``"carry-over"`` (an audit) adds, per (setup, detector), one chain in
        which a single model (``warm_start=True`` router and networks) is
        trained on fold after fold in order of the held-out supertrial and
        scored after each: every later fold is scored by a model that has
        trained on it. Never tuned.
    gestures : sequence of str, default=("G1", "G2", "G3", "G4", "G6")
        Rows of other gestures are left out (Table I's gestures).
    folds : sequence of int, default=None
        Held-out supertrials to run; ``None`` runs them all.
    detectors : dict, default=None
        Extra detectors, name -> unfitted window-protocol estimator (cloned
        for each unit; its ``random_state`` and ``device`` are set when it has
        them).
    param_grids : dict, default=None
        Name -> grid over the detector's parameters, overriding the
        profile's grids when `tune` is True.
    random_state : int, default=0
        Base seed. Each unit's seed is derived from ``(random_state, setup,
        network, fold)``, so results do not depend on the order in which the
        units run, on `n_jobs`, or on resuming.
    device : str, default="cpu"
        Where the networks train (``"cuda"`` needs a GPU).
    n_jobs : int, default=1
        Units run in parallel through joblib.
    backend : str, default=None
        joblib backend (``"loky"``, ``"threading"``, ``"dask"``, ...);
        ``None`` uses the active :func:`joblib.parallel_config`. With
        ``"dask"``, `scheduler` is the address of a ``dask.distributed``
        scheduler (``None``: the current client, or else a local cluster of
        `n_jobs` single-threaded worker processes, closed at the end).
    scheduler : str, default=None
        Address of the dask scheduler, e.g. ``"tcp://10.0.0.5:8786"``. To use
        a cluster set up elsewhere, ``with joblib.parallel_config("dask"):``
        around the call (with a ``distributed.Client`` connected) works too.
        The ``"threading"`` backend is fine for the baselines, but threads
        share torch's global random generator, which the networks seed per
        fit, so networks trained in parallel threads may not repeat bit for
        bit; the process-based backends (loky, dask workers) do.
    resume : bool, default=False
        Skip units already stored under `out_dir` with the same
        configuration (others run again). Without it, an `out_dir` holding
        units is an error.
    progress : bool or str, default=True
        Show a progress bar with ETA on stderr (tqdm when installed); a str
        labels it (True: ``"reproduce"``).

    Returns
    -------
    results : DataFrame
        The rows of ``results.csv``, columns :data:`RESULT_COLUMNS`: one per
        setup, task, network, gesture, fold and protocol.

    Examples
    --------
    >>> import tempfile
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> from sksiam.experiments import run_experiments
    >>> X, y = make_surgical_kinematics(n_surgeons=2, n_trials=2, signal=2.0,
    ...                                 random_state=0, return_X_y=True)
    >>> with tempfile.TemporaryDirectory() as out:
    ...     res = run_experiments(X, y, out, setups=["G*T*"],
    ...                           networks=["all-erroneous", "logreg-summary"],
    ...                           progress=False)
    >>> sorted(res["fold"].unique().tolist()), sorted(res["network"].unique())
    ([1, 2], ['all-erroneous', 'logreg-summary'])
    """
    started = time.perf_counter()
    profile = get_profile(profile)
    setups = _check_names("setup", setups, SETUP_NAMES)
    detectors = dict(detectors or {})
    valid = list(NETWORKS + BASELINES) + [
        d for d in detectors if d not in NETWORKS + BASELINES
    ]
    networks = _check_names("network", networks, valid)
    protocols = _check_names("protocol", protocols, PROTOCOLS)
    grids = {**profile.grids, **(param_grids or {})} if tune else {}
    from ..classification._torch_utils import check_device

    check_device(device)

    data, preprocessing = _prepare(X, y, profile, tuple(gestures), folds)
    fingerprint = data.fingerprint()
    out_dir = Path(out_dir)
    units_dir = out_dir / "units"

    units = []
    for protocol in protocols:
        for setup in setups:
            for network in networks:
                if protocol == "carry-over":
                    units.append(_Unit(setup, network, protocol, 0))
                else:
                    units += [_Unit(setup, network, protocol, f) for f in data.folds]

    def build(unit):
        seed = unit_seed(random_state, unit.setup, unit.network, unit.fold or "chain")
        carry = unit.protocol == "carry-over"
        if unit.network in detectors:
            det = clone_detector(detectors[unit.network], seed, device)
            if carry and "warm_start" in det.get_params():
                det.set_params(warm_start=True)
        else:
            det = make_detector(
                unit.network,
                profile,
                random_state=seed,
                device=device,
                warm_start=carry,
            )
        grid = None if carry else grids.get(unit.network)
        config = _unit_config(
            _FORMAT,
            det,
            unit=unit.name,
            protocol=unit.protocol,
            folds=sorted(data.folds) if carry else [unit.fold],
            profile=profile.name,
            grid=grid,
            preprocessing=preprocessing,
            gestures=list(gestures),
            seed=seed,
            device=str(device),
            data=fingerprint,
        )
        return det, grid, config

    plans = {u: build(u) for u in units}
    configs = {u: plans[u][2] for u in units}
    with run_lock(out_dir, "reproduce"):
        hashes, todo = _units_to_run(
            units, configs, units_dir, out_dir, resume, "reproduce"
        )
        todo.sort(
            key=lambda u: (
                -_COST.get(u.network, 0.1)
                * (len(data.folds) if u.protocol == "carry-over" else 1)
            )
        )
        label = progress if isinstance(progress, str) else "reproduce"
        bar = _Progress(len(units), len(units) - len(todo), bool(progress), name=label)
        tasks = (delayed(_run_unit)(u, data, plans[u][0], plans[u][1]) for u in todo)
        _run_and_write(
            tasks,
            units_dir,
            configs,
            hashes,
            bar,
            lambda frame, info: _unit_seconds(frame),
            n_jobs=n_jobs,
            backend=backend,
            scheduler=scheduler,
            shared=[data],
        )

        frames = read_units(units_dir, units, hashes)
        results = _results_in_order(pd.concat(frames, ignore_index=True))
        _atomic_write(out_dir / "results.csv", results.to_csv(index=False))
    results.attrs.update(
        wall_seconds=time.perf_counter() - started,
        unit_names=[u.name for u in units],
        n_units=len(units),
        n_run=len(todo),
        preprocessing=preprocessing,
        folds=sorted(data.folds),
        n_rows=len(data.y),
        n_windows=int(data.counts.sum()),
    )
    return results
