"""The result of :func:`sksiam.experiments.evaluate_end_to_end` as text."""

import numpy as np

from ..compose import SETUPS

__all__ = ["format_end_to_end"]


def _fmt(value, spec=".3f"):
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "-"
    return format(value, spec)


def _threshold_text(result):
    p = result.params
    if p["threshold"] != "recall":
        return f"alarm at p >= {p['threshold']:g}"
    t = result.per_fold["threshold"]
    return (
        f"alarm at the threshold each fold's training trials set for recall "
        f"{p['alarm_recall']:g} of their erroneous instances (median "
        f"{_fmt(float(t.median()), '.3g')}, range {_fmt(float(t.min()), '.3g')}-"
        f"{_fmt(float(t.max()), '.3g')})"
    )


def format_end_to_end(result):
    """The result of :func:`evaluate_end_to_end` as a plain-text report.

    Parameters
    ----------
    result : Bunch
        What :func:`evaluate_end_to_end` returned.

    Returns
    -------
    text : str
        Headline figures, per-gesture table and per-fold table.

    Examples
    --------
    >>> from sksiam.classification import GestureClassifier, WindowClassifier
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> from sksiam.experiments import evaluate_end_to_end, format_end_to_end
    >>> bunch = make_surgical_kinematics(n_surgeons=2, n_trials=2,
    ...                                  tasks="Suturing", random_state=0)
    >>> gc = GestureClassifier(conv_channels=(8,),
    ...                        head_hidden=(16,), max_epochs=3, random_state=0)
    >>> result = evaluate_end_to_end(bunch, detector=WindowClassifier(),
    ...                              gesture_classifier=gc)
    >>> print(format_end_to_end(result))  # doctest: +ELLIPSIS
    End-to-end evaluation, setup GST*: WindowClassifier detectors, ...
    """
    s, p = result.summary, result.params
    routed = p["gesture_classifier"] is not None
    # G*T* with gesture features predicts gestures but routes nothing by them.
    by = SETUPS[p["setup"]]
    by_gesture = by is not None and "gesture" in ((by,) if isinstance(by, str) else by)
    wrong = "misrouted" if by_gesture else "wrongly predicted"
    mode = p.get("mode", "windows")
    lines = [
        f"End-to-end evaluation, setup {p['setup']}: {p['detector']} detectors"
        + (
            " (monitor mode: trained on instances, trials replayed)"
            if mode == "monitor"
            else ""
        )
        + ", "
        + (f"{p['gesture_classifier']} gestures" if routed else "no gesture routing")
        + f"; windows of {p['window']} samples every {p['stride']} "
        f"(x{p['factor']} downsampling, one every {p['window_period']:.2f} s), "
        + _threshold_text(result)
        + ".",
        f"Windows: {s['windows']} ({s['labelled_windows']} in labelled instances, "
        f"{s['erroneous_windows']} erroneous; {s['other_windows']} other), "
        f"{len(result.per_fold)} folds.",
        "",
    ]
    if routed:
        lines += [
            f"Gesture accuracy: {_fmt(s['gesture_accuracy'])} over labelled windows, "
            f"{_fmt(s['gesture_accuracy_all'])} over all windows.",
            (
                f"Misrouting: {_fmt(s['misrouting'])} of labelled windows go to "
                f"another gesture's detector ({s['misrouted_to_no_detector']} of "
                f"{s['misrouted_windows']} to none)."
                if by_gesture
                else f"Gesture errors: {_fmt(s['misrouting'])} of labelled windows "
                "get another gesture (one detector for all; the predicted gesture "
                "feeds its gesture features and instance boundaries)."
            ),
        ]
    lines += [
        f"Error-detection F1 (pooled windows): oracle gestures "
        f"{_fmt(s['f1_oracle'])}, predicted gestures {_fmt(s['f1_predicted'])} "
        f"(cost of the predicted gestures {_fmt(s['misrouting_cost_f1'], '+.3f')}; "
        "alarming "
        f"on every window scores {_fmt(s['f1_all_erroneous'])}).",
        f"Error-detection F1 (mean over folds): oracle "
        f"{_fmt(s['f1_oracle_fold_mean'])} +- {_fmt(s['f1_oracle_fold_std'])}, "
        f"predicted {_fmt(s['f1_predicted_fold_mean'])} +- "
        f"{_fmt(s['f1_predicted_fold_std'])}.",
    ]
    if routed:
        lines.append(
            f"F1 of {wrong} windows {_fmt(s['f1_misrouted'])}, of the others "
            f"{_fmt(s['f1_correctly_routed'])}."
        )
    lines += [
        "",
        f"Timeliness over {s['erroneous_instances']} erroneous instances "
        "(delay from the instance's first frame to the first alarm):",
    ]
    for mode in ("oracle", "predicted"):
        lines.append(
            f"  {mode:9s} detected {_fmt(s[f'detected_{mode}'], '.1%')} "
            f"(within the instance {_fmt(s[f'detected_within_{mode}'], '.1%')}); "
            f"delay median {_fmt(s[f'delay_{mode}_median'], '.2f')} s, quartiles "
            f"{_fmt(s[f'delay_{mode}_q25'], '.2f')}-"
            f"{_fmt(s[f'delay_{mode}_q75'], '.2f')} s; false alarms "
            f"{_fmt(s[f'false_alarms_per_minute_{mode}'], '.2f')} alarmed windows "
            "per minute of normal motion, "
            f"{_fmt(s[f'false_alarm_onsets_per_minute_{mode}'], '.2f')} alarms "
            "raised (runs of alarmed windows counted once)."
        )
    lines += [
        f"  smallest possible delay (first window overlapping the instance): "
        f"median {_fmt(s['earliest_delay_median'], '.2f')} s.",
        f"Other motion: {_fmt(s['other_alarm_share'], '.1%')} of its windows alarm "
        f"with predicted gestures ({_fmt(s['other_alarms_per_minute'], '.2f')} per "
        "minute), not scored.",
        "",
        "Per gesture:",
        result.per_gesture.to_string(float_format=lambda v: f"{v:.3f}"),
        "",
        "Per fold:",
        result.per_fold.to_string(index=False, float_format=lambda v: f"{v:.3f}"),
    ]
    return "\n".join(lines)
