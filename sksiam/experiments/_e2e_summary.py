"""The figures of an end-to-end evaluation: F1, routing, timeliness, alarms.

Computed from the table of scored windows and the labelled instances that
:func:`sksiam.experiments.evaluate_end_to_end` assembles.
"""

import numpy as np
import pandas as pd

from ..metrics import detection_scores
from ..utils import natural_sort_key


def _f1(y_true, alarm):
    """Window F1 of some alarms: 0 when undefined, NaN for no window."""
    return detection_scores(y_true, alarm)["f1"]


def _overlapping_windows(windows, instances):
    """Per instance with windows in its trial: its position, its first frame
    (0-based), its trial's windows and the mask of those overlapping it."""
    groups = {t: g for t, g in windows.groupby("trial", sort=False)}
    for i, (trial, start, end) in enumerate(
        zip(instances["trial"], instances["start"], instances["end"], strict=True)
    ):
        g = groups.get(trial)
        if g is None:
            continue
        s0, e0 = start - 1, end - 1
        overlap = (g["start_frame"].to_numpy() <= e0) & (
            g["end_frame"].to_numpy() >= s0
        )
        yield i, s0, g, overlap


def _detection_delays(windows, instances, alarm, frame_rate):
    """First alarm of the windows overlapping each instance, per instance.

    Returns the delay (seconds from the instance's first frame to the
    completion of the first alarmed overlapping window, NaN when none), and
    the smallest possible delay (to the completion of the first overlapping
    window at all).
    """
    delay = np.full(len(instances), np.nan)
    earliest = np.full(len(instances), np.nan)
    for i, s0, g, overlap in _overlapping_windows(windows, instances):
        if not overlap.any():
            continue
        ends = g["end_frame"].to_numpy()[overlap]
        earliest[i] = (ends[0] - s0) / frame_rate
        fired = alarm[g.index.to_numpy()[overlap]]
        if fired.any():
            delay[i] = (ends[np.argmax(fired)] - s0) / frame_rate
    return delay, earliest


def _alarm_onsets(table, alarm):
    """Where an alarm is raised: a window alarms and the trial's previous one did not.

    A monitor's alarm stays raised while consecutive windows alarm, so a run
    of alarmed windows is one alarm for the surgeon, raised at its first
    window.
    """
    order = np.lexsort((table["window"].to_numpy(), table["trial"].to_numpy()))
    a = np.asarray(alarm, dtype=bool)[order]
    trial = table["trial"].to_numpy()[order]
    first = np.r_[True, trial[1:] != trial[:-1]]
    onset = np.empty_like(a)
    onset[order] = a & (first | ~np.r_[False, a[:-1]])
    return onset


def _overlap_counts(table, instances):
    counts = np.zeros(len(instances), dtype=int)
    for i, _, _, overlap in _overlapping_windows(table, instances):
        counts[i] = int(overlap.sum())
    return counts


def _scores(table, labelled, error, routes_by_gesture):
    """Gesture accuracy, F1 oracle / predicted and misrouting of some windows."""
    lab = table[labelled]
    y = error[labelled]
    out = {
        "f1_oracle": _f1(y, lab["alarm_oracle"].to_numpy()),
        "f1_predicted": _f1(y, lab["alarm_predicted"].to_numpy()),
    }
    if routes_by_gesture:
        right = (table["predicted_gesture"] == table["gesture"]).to_numpy()
        out["gesture_accuracy"] = (
            float(right[labelled].mean()) if labelled.any() else np.nan
        )
        out["gesture_accuracy_all"] = float(right.mean()) if len(right) else np.nan
        out["misrouting"] = 1.0 - out["gesture_accuracy"]
    else:
        out["gesture_accuracy"] = out["gesture_accuracy_all"] = np.nan
        out["misrouting"] = 0.0
    return out


def _summarise(
    table, instances, labelled, error, routes_by_gesture, period, frame_rate
):
    s = {
        "windows": int(len(table)),
        "labelled_windows": int(labelled.sum()),
        "other_windows": int((~labelled).sum()),
        "erroneous_windows": int(error[labelled].sum()),
        "normal_windows": int((error[labelled] == 0).sum()),
    }
    s.update(_scores(table, labelled, error, routes_by_gesture))
    # The baseline any detector must beat: every labelled window alarms.
    alarms = table["alarm_oracle"].to_numpy()[labelled]
    s["f1_all_erroneous"] = detection_scores(error[labelled], alarms)[
        "f1_all_erroneous"
    ]
    if routes_by_gesture:
        right = (table["predicted_gesture"] == table["gesture"]).to_numpy()
        wrong = labelled & ~right
        ok = labelled & right
        s["misrouted_windows"] = int(wrong.sum())
        s["misrouted_to_no_detector"] = int(
            (wrong & np.isnan(table["proba_predicted"].to_numpy())).sum()
        )
        alarms = table["alarm_predicted"].to_numpy()
        s["f1_misrouted"] = _f1(error[wrong], alarms[wrong])
        s["f1_correctly_routed"] = _f1(error[ok], alarms[ok])
    s["misrouting_cost_f1"] = s["f1_oracle"] - s["f1_predicted"]

    erroneous = instances[instances["error"] == 1]
    s["erroneous_instances"] = int(len(erroneous))
    s["instances_without_window"] = int((instances["n_windows"] == 0).sum())
    duration = (erroneous["end"] - erroneous["start"]).to_numpy() / frame_rate
    for mode in ("oracle", "predicted"):
        d = erroneous[f"delay_{mode}"].to_numpy()
        seen = ~np.isnan(d)
        s[f"detected_{mode}"] = float(seen.mean()) if len(d) else np.nan
        # The alarm came from a window ending inside the instance.
        s[f"detected_within_{mode}"] = (
            float((seen & (d <= duration)).mean()) if len(d) else np.nan
        )
        q = np.percentile(d[seen], [25, 50, 75]) if seen.any() else [np.nan] * 3
        s[f"delay_{mode}_q25"] = float(q[0])
        s[f"delay_{mode}_median"] = float(q[1])
        s[f"delay_{mode}_q75"] = float(q[2])
    earliest = erroneous["earliest_delay"].to_numpy()
    s["earliest_delay_median"] = (
        float(np.nanmedian(earliest)) if np.isfinite(earliest).any() else np.nan
    )

    normal = labelled & (error == 0)
    minutes = normal.sum() * period / 60.0
    for mode in ("oracle", "predicted"):
        alarms = table[f"alarm_{mode}"].to_numpy()
        s[f"false_alarms_per_minute_{mode}"] = (
            float(alarms[normal].sum() / minutes) if minutes else np.nan
        )
        # Alarms raised during normal motion (runs of alarmed windows counted
        # once, where they begin), beside the alarmed windows above.
        raised = _alarm_onsets(table, alarms)
        s[f"false_alarm_onsets_per_minute_{mode}"] = (
            float(raised[normal].sum() / minutes) if minutes else np.nan
        )
    other_minutes = (~labelled).sum() * period / 60.0
    alarms = table["alarm_predicted"].to_numpy()
    s["other_alarms_per_minute"] = (
        float(alarms[~labelled].sum() / other_minutes) if other_minutes else np.nan
    )
    s["other_alarm_share"] = (
        float(alarms[~labelled].mean()) if (~labelled).any() else np.nan
    )
    return s


def _per_gesture(table, error, routes_by_gesture, other):
    rows = []
    gestures = sorted(set(table["gesture"]) - {other}, key=natural_sort_key) + [other]
    for g in gestures:
        mask = (table["gesture"] == g).to_numpy()
        if not mask.any():
            continue
        sub = table[mask]
        row = {"gesture": g, "windows": int(mask.sum())}
        if g != other:
            row["erroneous"] = int(error[mask].sum())
            row["f1_oracle"] = _f1(error[mask], sub["alarm_oracle"].to_numpy())
            row["f1_predicted"] = _f1(error[mask], sub["alarm_predicted"].to_numpy())
        else:
            row["erroneous"] = np.nan
            row["f1_oracle"] = row["f1_predicted"] = np.nan
        if routes_by_gesture:
            acc = float((sub["predicted_gesture"] == g).mean())
            row["gesture_accuracy"] = acc
            row["misrouting"] = 1.0 - acc
        row["alarm_share"] = float(sub["alarm_predicted"].mean())
        rows.append(row)
    return pd.DataFrame(rows).set_index("gesture")
