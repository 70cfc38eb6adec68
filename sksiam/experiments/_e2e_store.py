"""Finished folds of an end-to-end evaluation, stored so that a run resumes.

:func:`~sksiam.experiments.evaluate_end_to_end` with ``out_dir`` writes each
fold's results, as soon as the fold is done, to ``<out_dir>/folds/foldK.json``
beside the configuration that produced them (as ``sksiam reproduce`` writes
its units, with the same atomic writes and configuration hashes). With
``resume=True`` a fold whose stored configuration hash matches is read back
instead of refitted; any change of detector, gesture classifier, setup,
preprocessing, splitter, threshold rule, data or fold reruns it.

The files are JSON (no pickles): the fold's test window positions, its
window probabilities and predicted gestures, and with ``threshold="recall"``
its threshold and inner-fold tables. Floats are written as Python's repr,
so they read back to the bit.
"""

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd

from ..utils import KINEMATICS
from ._runner import (
    _atomic_write,
    _config_hash,
    _unit_config,
    check_resume,
    plain_params,
)

__all__ = []

#: Bumped when the meaning of a fold file changes, so resume reruns old folds.
_FORMAT = "end-to-end-1"

# Inner-fold columns holding tuples of trial names (JSON lists on disk).
_TUPLE_COLUMNS = ("train_trials", "validation_trials")


def _digest(*parts):
    h = hashlib.sha256()
    for part in parts:
        h.update(part)
    return h.hexdigest()[:16]


def data_fingerprint(windows, frame):
    """Digest of the stream windows and the labelled instances a run reads."""
    parts = [
        windows.drop(columns=KINEMATICS).to_csv(index=False).encode(),
        frame.drop(columns=KINEMATICS, errors="ignore").to_csv(index=False).encode(),
    ]
    for table in (windows, frame):
        if KINEMATICS in table.columns:
            parts += [
                np.ascontiguousarray(k, dtype=np.float64).tobytes()
                for k in table[KINEMATICS]
            ]
    return _digest(*parts)


def run_config(detector, gesture_classifier, **fields):
    """What decides every fold's results (the fold itself is added per fold)."""
    extra = {}
    if gesture_classifier is not None:
        extra = {
            "gesture_classifier": repr(gesture_classifier),
            "gesture_classifier_params": plain_params(gesture_classifier),
        }
    return _unit_config(_FORMAT, detector, **extra, **fields)


class FoldStore:
    """The fold files of one run under ``<out_dir>/folds``.

    Parameters
    ----------
    out_dir : path-like
        The run's output folder.
    config : dict
        :func:`run_config` of the run.
    resume : bool
        Read back the folds stored with the same configuration; without it,
        a folder that already holds fold files is an error.
    """

    def __init__(self, out_dir, config, *, resume):
        self.out_dir = Path(out_dir)
        self.dir = self.out_dir / "folds"
        self.config = config
        stored = list(self.dir.glob("fold*.json")) if self.dir.is_dir() else []
        check_resume(self.out_dir, len(stored), "fold", resume, "end-to-end")

    def _path(self, fold):
        return self.dir / f"fold{fold}.json"

    def fold_config(self, fold, test):
        positions = np.asarray(test, dtype=np.int64).tobytes()
        return {**self.config, "fold": int(fold), "test": _digest(positions)}

    def load(self, fold, test):
        """The stored result of `fold`, or None where it must run (again).

        A file that does not hold this fold's whole result as :meth:`save`
        wrote it (another configuration, another fold's content, an edited
        or damaged file) is None.
        """
        path = self._path(fold)
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
            return self._result(record, fold, test)
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return None

    def _result(self, record, fold, test):
        if record.get("config_hash") != _config_hash(self.fold_config(fold, test)):
            return None
        # A file written before the digest was recorded is taken at its word.
        stored = record.pop("content_sha256", None)
        if stored is not None and stored != _content_digest(record):
            return None
        n = len(test)
        if (
            record["fold"] != fold
            or not np.array_equal(record["test"], test)
            or len(record["proba_oracle"]) != n
            or len(record["proba_predicted"]) != n
            or not (
                record["predicted_gesture"] is None
                or len(record["predicted_gesture"]) == n
            )
        ):
            return None
        predicted = record["predicted_gesture"]
        result = {
            "fold": record["fold"],
            "test": np.asarray(record["test"], dtype=np.int64),
            "oracle": np.asarray(record["proba_oracle"], dtype=float),
            "routed": np.asarray(record["proba_predicted"], dtype=float),
            "gestures": None if predicted is None else np.asarray(predicted, object),
            "model": None,
            "threshold": record["threshold"],
            "seconds": record["seconds"],
            "inner_folds": None,
            "inner_instances": None,
        }
        if record["inner_folds"] is not None:
            inner = pd.DataFrame(record["inner_folds"])
            for column in _TUPLE_COLUMNS:
                inner[column] = [tuple(v) for v in inner[column]]
            result["inner_folds"] = inner
            result["inner_instances"] = pd.DataFrame(record["inner_instances"])
        return result

    def save(self, result):
        """Write a finished fold's `result` (the dict the fold job returns)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        fold, test = result["fold"], result["test"]
        config = self.fold_config(fold, test)
        gestures = result["gestures"]
        inner = result["inner_folds"]
        record = {
            "fold": int(fold),
            "config_hash": _config_hash(config),
            "config": config,
            "seconds": float(result["seconds"]),
            "test": np.asarray(test).tolist(),
            "proba_oracle": np.asarray(result["oracle"], dtype=float).tolist(),
            "proba_predicted": np.asarray(result["routed"], dtype=float).tolist(),
            "predicted_gesture": None if gestures is None else list(gestures),
            "threshold": result["threshold"],
            "inner_folds": None if inner is None else inner.to_dict(orient="list"),
            "inner_instances": None
            if inner is None
            else result["inner_instances"].to_dict(orient="list"),
        }
        # Read back as written: the record through JSON, then its digest.
        record = json.loads(json.dumps(record, default=_plain))
        record["content_sha256"] = _content_digest(record)
        _atomic_write(self._path(fold), json.dumps(record, indent=1))


def _content_digest(record):
    """Digest of a fold record (without its digest), as JSON text."""
    return _digest(json.dumps(record, sort_keys=True).encode())


def _plain(value):
    """numpy scalars and tuples as JSON values."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return list(value)
    return repr(value)
