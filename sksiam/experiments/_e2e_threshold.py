"""``threshold="recall"``: each fold's alarm threshold from its training trials.

An inner leave-one-supertrial-out over the fold's training trials scores the
erroneous instances of each inner validation part by their largest window
probability; the threshold is the largest value that the requested share of
them reach.
"""

import numpy as np
import pandas as pd

from ..metrics import predict_proba_windows
from ..model_selection import LeaveOneSupertrialOut
from ._e2e_models import (
    _estimator_for,
    _fit_monitor_model,
    _fit_window_router,
    _positive_proba,
    _routed_proba,
)


def _known(router, X):
    """Mask of the rows of `X` whose routing key has a detector."""
    return np.fromiter(
        (_estimator_for(router, k) is not None for k in router.route_keys(X)),
        dtype=bool,
        count=len(X),
    )


def _instance_maxima_monitor(preprocessing, detector, by, frame):
    """Inner scorer of monitor mode: batch windows of the instance rows."""

    def score(train_trials, val_trials):
        model = _fit_monitor_model(
            preprocessing, detector, by, frame[frame["trial"].isin(train_trials)]
        )
        val = frame[frame["trial"].isin(val_trials) & (frame["error"] == 1)]
        known = _known(model[-1], val) if len(val) else np.zeros(0, dtype=bool)
        scored = val[known]
        maxima = np.full(len(scored), -np.inf)
        if len(scored):
            proba, rows = predict_proba_windows(model, scored)
            np.maximum.at(maxima, rows, _positive_proba(model, proba))
        out = scored[["trial", "gesture"]].assign(
            instance=scored.index.to_numpy(), max_proba=maxima
        )
        return out, int((~known).sum())

    return score


def _instance_maxima_windows(windows, labelled, error, detector, by, gestures):
    """Inner scorer of the windows path: stream windows of the instances."""
    trials = windows["trial"].to_numpy(dtype=object)

    def score(train_trials, val_trials):
        train = np.flatnonzero(np.isin(trials, list(train_trials)))
        scaler, _, router = _fit_window_router(
            windows, train, labelled, error, detector, by, None, None
        )
        val = np.flatnonzero(
            np.isin(trials, list(val_trials)) & labelled & (error == 1)
        )
        X_val = scaler.transform(windows.iloc[val])
        p = _routed_proba(router, X_val, gestures[val])
        table = windows.iloc[val][["trial", "gesture", "instance"]].assign(proba=p)
        maxima = table.groupby("instance", sort=True).agg(
            trial=("trial", "first"),
            gesture=("gesture", "first"),
            max_proba=("proba", "max"),
        )
        # An instance whose windows all lack a detector cannot be alarmed.
        unscored = int(maxima["max_proba"].isna().sum())
        maxima = maxima.dropna(subset=["max_proba"]).reset_index()
        return maxima[["trial", "gesture", "instance", "max_proba"]], unscored

    return score


def _recall_threshold(train_windows, score, alarm_recall, fold):
    """A fold's alarm threshold, by leave-one-supertrial-out over its trials.

    `score(train_trials, val_trials)` fits on the first and returns each
    erroneous instance of the second with its largest window probability.
    The threshold is the largest value that at least `alarm_recall` of the
    pooled erroneous instances reach.
    """
    trial_table = train_windows.drop_duplicates("trial")[["trial", "supertrial"]]
    supertrials = sorted(set(trial_table["supertrial"]))
    if len(supertrials) < 2:
        raise ValueError(
            "threshold='recall' sets each fold's threshold by leave-one-supertrial-"
            "out over the fold's training trials, which needs two supertrials or "
            f"more; fold {fold} trains on supertrial(s) {supertrials} only."
        )
    folds, parts = [], []
    trials = trial_table["trial"].to_numpy(dtype=object)
    inner = LeaveOneSupertrialOut().split(trial_table.reset_index(drop=True))
    for j, (tr, va) in enumerate(inner, start=1):
        train_trials, val_trials = sorted(trials[tr]), sorted(trials[va])
        maxima, unscored = score(train_trials, val_trials)
        parts.append(maxima.assign(fold=fold, inner_fold=j))
        folds.append(
            {
                "fold": fold,
                "inner_fold": j,
                "held_out": ", ".join(
                    str(v)
                    for v in sorted(set(trial_table["supertrial"].to_numpy()[va]))
                ),
                "train_trials": tuple(train_trials),
                "validation_trials": tuple(val_trials),
                "erroneous": int(len(maxima)),
                "unscored": unscored,
            }
        )
    pooled = pd.concat(parts, ignore_index=True)
    m = np.sort(pooled["max_proba"].to_numpy(dtype=float))[::-1]
    if len(m) == 0:
        raise ValueError(
            f"threshold='recall': fold {fold}'s inner validation trials hold no "
            "erroneous instance that a detector scores; no threshold to set."
        )
    # The k-th largest maximum: k = ceil(alarm_recall * n) instances reach it.
    k = min(max(int(np.ceil(alarm_recall * len(m) - 1e-9)), 1), len(m))
    columns = ["fold", "inner_fold", "trial", "gesture", "instance", "max_proba"]
    return float(m[k - 1]), pd.DataFrame(folds), pooled[columns]
