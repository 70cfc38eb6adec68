"""End-to-end evaluation: gesture recognition and error detection on whole trials.

The paper scores its detectors offline, on windows cut from each gesture
instance with the instance's gesture known (an oracle). A runtime monitor sees
something else: one stream per trial, cut into stride-spaced windows that
straddle gesture boundaries and cover unlabelled motion, routed to the
detector of the gesture a classifier predicts. :func:`evaluate_end_to_end`
scores that system, with leave-one-supertrial-out over whole trials.
"""

import os
import sys
import time
from itertools import chain
from numbers import Integral, Real

import numpy as np
import pandas as pd
from joblib import delayed
from sklearn.base import clone
from sklearn.pipeline import Pipeline
from sklearn.utils import Bunch
from sklearn.utils._param_validation import (
    HasMethods,
    Interval,
    StrOptions,
    validate_params,
)

from ..classification import CNNClassifier, GestureClassifier
from ..compose import SETUPS
from ..model_selection import LeaveOneSupertrialOut
from ..utils import KINEMATICS
from ._e2e_models import (
    _detector_name,
    _fit_monitor_model,
    _fit_window_router,
    _nested_side_steps,
    _replay_trials,
    _routed_proba,
    _side_steps,
)
from ._e2e_store import FoldStore, data_fingerprint, run_config
from ._e2e_summary import (
    _detection_delays,
    _overlap_counts,
    _per_gesture,
    _scores,
    _summarise,
)
from ._e2e_threshold import (
    _instance_maxima_monitor,
    _instance_maxima_windows,
    _recall_threshold,
)
from ._profiles import reads_gesture
from ._runner import _parallel_results, run_lock
from ._streams import _TRIAL_COLUMNS, _check_preprocessing, stream_windows

__all__ = ["evaluate_end_to_end"]


@validate_params(
    {
        "data": "no_validation",
        "detector": [HasMethods(["fit", "predict_proba"]), None],
        "gesture_classifier": [HasMethods(["fit", "predict"]), None],
        "setup": [StrOptions(set(SETUPS))],
        "preprocessing": [Pipeline, None],
        "cv": [HasMethods(["split"]), None],
        "threshold": [Interval(Real, 0, 1, closed="both"), StrOptions({"recall"})],
        "alarm_recall": [Interval(Real, 0, 1, closed="right")],
        "gestures": ["array-like", str, None],
        "other": [str],
        "frame_rate": [Interval(Real, 0, None, closed="neither")],
        "return_models": ["boolean"],
        "verbose": ["verbose"],
        "n_jobs": [
            Interval(Integral, None, -1, closed="right"),
            Interval(Integral, 1, None, closed="left"),
            None,
        ],
        "out_dir": [str, os.PathLike, None],
        "resume": ["boolean"],
    },
    prefer_skip_nested_validation=False,
)
def evaluate_end_to_end(
    data,
    *,
    detector=None,
    gesture_classifier=None,
    setup="GST*",
    preprocessing=None,
    cv=None,
    threshold=0.5,
    alarm_recall=0.8,
    gestures=None,
    other="other",
    frame_rate=30.0,
    return_models=False,
    verbose=0,
    n_jobs=None,
    out_dir=None,
    resume=False,
):
    """Score a runtime monitor end to end: gesture recognition, then detection.

    Whole trials are cut into the windows a
    :class:`~sksiam.runtime.RuntimeMonitor` sees (:func:`stream_windows`),
    each labelled by the instance covering most of it. In each fold of `cv`
    (by default leave one supertrial out, over whole trials), on the windows
    of the training trials:

    * a :class:`~sksiam.transformations.ChannelStandardScaler` is fitted on
      all of them;
    * `gesture_classifier` learns the gesture of every window, `other`
      included (only for setups that route by gesture, or a detector whose
      side features read the gesture);
    * a :class:`~sksiam.compose.GestureRouter` of `detector` clones, one per
      key of `setup`, learns the error label of the labelled windows.

    The test trials' windows are then routed twice: by their true gesture
    (the oracle of the paper's evaluation) and by the predicted one (the
    runtime system); a window predicted as a gesture without a detector (for
    instance `other`) raises no alarm. A window alarms when its error
    probability is at least `threshold`.

    *Monitor mode.* A detector that is a Pipeline of side-feature steps (steps
    with a ``stream()`` method: :class:`~sksiam.transformations.WindowContext`,
    :class:`~sksiam.transformations.InstanceHistory`,
    :class:`~sksiam.compose.CrossFitScores`, ...) and a final classifier reads
    the gesture instance's structure (windows since the instance began,
    running aggregates over it), which one-window rows do not have. It is
    scored as it runs: in each fold, ``preprocessing steps,
    ChannelStandardScaler, its side steps, GestureRouter(its final step)`` is
    fitted on the gesture instances (``data.frame`` rows, label ``error``) of
    the training trials, the gesture classifier on the training trials'
    windows (scaled by that pipeline's scaler), and every test trial is
    replayed in a :class:`~sksiam.runtime.RuntimeMonitor` of the fitted
    pipeline: once with the oracle gesture of every frame (the labelled
    instance covering it, `other` outside them, whose windows get no
    detector where windows are routed by gesture: NaN, no alarm; a G*T*
    detector scores them too), once with the gestures the router's classifier
    predicts. The monitor restarts the side features where the gesture
    changes. Its windows are the stream windows (checked), so every figure
    below is computed the same way in both modes.

    Parameters
    ----------
    data : Bunch
        What :func:`~sksiam.datasets.load_jigsaws` or
        :func:`~sksiam.datasets.make_surgical_kinematics` return.
    detector : window-protocol classifier, default=None
        The error detector cloned per key; None is the paper's
        :class:`~sksiam.classification.CNNClassifier`.
    gesture_classifier : classifier, default=None
        Predicts the gesture of a window (rows of one window, labels the
        window gestures, `other` included); None is
        :class:`~sksiam.classification.GestureClassifier` with its defaults.
        It must follow the window protocol for the fitted models to run in a
        :class:`~sksiam.runtime.RuntimeMonitor`.
    setup : {"GSTS", "GST*", "G*TS", "G*T*"}, default="GST*"
        The context setup (:data:`sksiam.compose.SETUPS`). The setups that
        do not route by gesture train no gesture classifier, and their
        predicted-gesture results equal the oracle ones, unless the
        detector's side features read the gesture (a G*T* detector with
        gesture indicators): then its predicted gestures feed them.
    preprocessing : Pipeline, default=None
        See :func:`stream_windows`.
    cv : cross-validation splitter, default=None
        Splits the windows table (a DataFrame with the trial columns,
        ``cv.split(table, y)``, no groups); None is
        :class:`~sksiam.model_selection.LeaveOneSupertrialOut`. Every split
        must keep each trial's windows on one side (an error names the first
        fold that does not), as it and
        :class:`~sksiam.model_selection.LeaveOneUserOut` do.
    threshold : float or "recall", default=0.5
        Alarm threshold on the error probability. ``"recall"`` sets one
        threshold per fold from its training trials only: by leave one
        supertrial out over them, a model fitted on the inner training trials
        (as the fold's model is: instance rows in monitor mode, stream
        windows otherwise, routed by the true gesture) scores the erroneous
        instances of the inner validation trials, each by its largest window
        probability (monitor mode: the batch windows of its instance row;
        otherwise the stream windows labelled with it); the threshold is the
        largest value that at least `alarm_recall` of these instances, pooled
        over the inner folds, reach. Instances without a detector for their
        gesture (not seen in the inner training trials) are left out.
    alarm_recall : float in (0, 1], default=0.8
        Share of the erroneous inner-validation instances that must alarm,
        with ``threshold="recall"``; ignored otherwise.
    gestures : sequence of str, default=None
        Gestures that count as labelled (see :func:`stream_windows`).
    other : str, default="other"
        Gesture of the windows outside the labelled instances.
    frame_rate : float, default=30.0
        Frames per second, for times, delays and rates.
    return_models : bool, default=False
        Also return each fold's fitted runtime pipeline (preprocessing,
        scaler, router with the frozen gesture classifier), ready for a
        :class:`~sksiam.runtime.RuntimeMonitor`.
    verbose : int, default=0
        Print one line per fold on stderr when positive.
    n_jobs : int, default=None
        Folds fitted in parallel (joblib; None is one at a time, -1 every
        core). Each fold's models are seeded as in a sequential run, so the
        results are the same to the bit wherever every job has the same
        number of torch threads: joblib's process workers get
        ``cpu_count // n_jobs`` threads each, a sequential run torch's
        default (every core), so set ``OMP_NUM_THREADS`` (e.g. to 1) to
        compare runs with different `n_jobs`; otherwise float rounding can
        change a few of a network's predictions.
    out_dir : str or path-like, default=None
        Store each finished fold (its window probabilities, predicted
        gestures and threshold) in ``<out_dir>/folds/foldK.json`` as soon as
        it is done, with the configuration that produced it, so that a
        stopped run continues with `resume`. A folder that already holds
        fold files is an error unless `resume`, and so is a folder another
        run is using (its lock, ``sksiam-run.lock``, held while the folds run).
    resume : bool, default=False
        With `out_dir`: read back the folds stored there with the same
        configuration (detector, gesture classifier, setup, preprocessing,
        splitter, threshold rule, data and fold) and fit only the others.
        Not with `return_models` (stored folds keep no models).

    Returns
    -------
    result : Bunch
        With:

        - ``summary``: dict of the headline figures: window counts, gesture
          accuracy (over labelled windows and over all windows), micro F1
          over the pooled test windows and mean F1 over folds, with oracle
          and with predicted gestures, the F1 of alarming on every labelled
          window (the baseline to beat), the misrouting rate (labelled windows
          routed to another gesture's detector or to none) and the F1 of
          misrouted and of correctly routed windows, detection delays of the
          erroneous instances (median, quartiles, share detected, share
          detected before the instance ends, and the smallest delay the
          windowing allows), false alarms per minute of normal motion
          (``false_alarms_per_minute_*``: alarmed normal windows;
          ``false_alarm_onsets_per_minute_*``: alarms raised in normal
          windows, a run of consecutive alarmed windows of a trial counted
          once, where it begins), and the alarm rate in `other` regions;
        - ``per_gesture``: DataFrame indexed by true gesture (`other`
          included): windows, gesture accuracy, error-detection F1 with
          oracle and predicted gestures, misrouting rate;
        - ``per_fold``: DataFrame, one row per fold; with
          ``threshold="recall"`` also its ``threshold``, the erroneous
          inner-validation instances it was set on (``inner_erroneous``) and
          the share of them reaching it (``inner_recall``);
        - ``windows``: the windows table (without kinematics) with ``fold``,
          ``predicted_gesture``, ``proba_oracle``, ``proba_predicted``,
          ``alarm_oracle`` and ``alarm_predicted``;
        - ``instances``: the labelled instances of the evaluated trials with
          ``fold``, ``n_windows`` (windows overlapping them),
          ``delay_oracle``, ``delay_predicted`` (seconds, NaN when no
          overlapping window alarms) and ``earliest_delay``;
        - ``params``: setup, window, stride, factor, frame_rate, threshold
          (a number or ``"recall"``), alarm_recall, window_period, detector,
          mode (``"monitor"`` or ``"windows"``);
        - ``inner_folds`` and ``inner_instances`` (``threshold="recall"``
          only): one row per inner fold (its training and validation trials)
          and per scored erroneous inner-validation instance (``max_proba``,
          ``reaches_threshold``);
        - ``models``: list of fitted pipelines, with ``return_models=True``
          (in monitor mode, the pipeline the monitor replayed).

    See Also
    --------
    stream_windows : The windows and their labels.
    format_end_to_end : The result as text.
    sksiam.runtime.RuntimeMonitor : Runs one fold's model on a stream.

    Notes
    -----
    Detectors and gesture classifier learn from the same kind of windows they
    are tested on: trial-level windows (EulerFeatures unwrapped over the
    trial, windows straddling instance boundaries), labelled by the
    majority rule; the paper's offline setting trains on instance-level
    windows instead. Monitor-mode detectors are the exception: they learn
    from instance rows, whose windows carry the instance structure their
    side features need; at test time the oracle replay routes a window by
    the gesture of its last frame (what a caller knows when it completes),
    which can differ from its majority label near a boundary.

    Timeliness: an erroneous instance counts as detected when a window
    overlapping it alarms; its delay runs from the instance's first frame to
    the last frame of the first such window (when the monitor raises the
    alarm), so it cannot be smaller than the ``earliest_delay`` the window
    length imposes. A false alarm is an alarmed window labelled normal; the
    minutes of normal motion are the normal windows times the window period.

    Examples
    --------
    >>> from sksiam.classification import GestureClassifier, WindowClassifier
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> from sksiam.experiments import evaluate_end_to_end
    >>> bunch = make_surgical_kinematics(n_surgeons=2, n_trials=2,
    ...                                  tasks="Suturing", random_state=0)
    >>> gc = GestureClassifier(conv_channels=(8,),
    ...                        head_hidden=(16,), max_epochs=3, random_state=0)
    >>> result = evaluate_end_to_end(bunch, detector=WindowClassifier(),
    ...                              gesture_classifier=gc)
    >>> result.per_fold[["fold", "held_out", "windows"]]
       fold held_out  windows
    0     1        1       70
    1     2        2       90
    >>> s = result.summary
    >>> s["labelled_windows"], s["erroneous_windows"], s["other_windows"]
    (159, 80, 1)
    >>> print(f"F1 {s['f1_oracle']:.2f} with oracle gestures; alarming on "
    ...       f"every window scores {s['f1_all_erroneous']:.2f}")
    F1 0.39 with oracle gestures; alarming on every window scores 0.67

    A three-epoch gesture network misroutes most windows, and the detection
    with predicted gestures pays for it:

    >>> bool(s["gesture_accuracy"] < 0.5 and s["f1_predicted"] < s["f1_oracle"])
    True
    """
    recall_mode = isinstance(threshold, str)
    by = SETUPS[setup]
    routes_by_gesture = by is not None and "gesture" in (
        (by,) if isinstance(by, str) else tuple(by)
    )
    detector = CNNClassifier() if detector is None else detector
    side_steps = _side_steps(detector)
    monitor_mode = side_steps is not None
    # Gestures are predicted where windows are routed by them, or where a
    # side-feature step reads them (G*T* with gesture indicators): the
    # "predicted" figures then use the gesture classifier's, not the oracle's.
    predicts_gesture = routes_by_gesture or (
        monitor_mode and reads_gesture(_nested_side_steps(detector))
    )
    if gesture_classifier is None:
        gesture_classifier = GestureClassifier()
    cv = LeaveOneSupertrialOut() if cv is None else cv
    windows = stream_windows(
        data,
        preprocessing=preprocessing,
        gestures=gestures,
        other=other,
        frame_rate=frame_rate,
    )
    frame = data.frame
    if gestures is not None:
        kept = [gestures] if isinstance(gestures, str) else list(gestures)
        frame = frame[frame["gesture"].isin(kept)]
    if monitor_mode and KINEMATICS not in frame.columns:
        raise ValueError(
            f"detector {_detector_name(detector)} has side-feature steps, which are "
            "trained on the gesture instances: data.frame needs their "
            f"{KINEMATICS!r} column."
        )
    run = Bunch(
        data=data,
        windows=windows,
        frame=frame,
        preprocessing=_check_preprocessing(preprocessing)[0],
        detector=detector,
        by=by,
        gesture_classifier=gesture_classifier if predicts_gesture else None,
        routes_by_gesture=routes_by_gesture,
        predicts_gesture=predicts_gesture,
        monitor_mode=monitor_mode,
        labelled=(windows["gesture"] != other).to_numpy(),
        error=windows["error"].fillna(0).to_numpy(dtype=int),
        true_gesture=windows["gesture"].to_numpy(dtype=object),
        other=other,
        frame_rate=frame_rate,
    )

    n = len(windows)
    fold_of = np.zeros(n, dtype=int)
    predicted = np.full(n, None, dtype=object)
    proba_oracle = np.full(n, np.nan)
    proba_predicted = np.full(n, np.nan)
    fold_threshold = {}
    inner_folds, inner_instances = {}, {}
    models, fold_rows = {}, []
    # Name what each fold holds out (the supertrial of LOSO, the surgeon of
    # LOUO) when the splitter reads a column.
    group_col = getattr(cv, "_column", None)
    splits = list(cv.split(windows.drop(columns=KINEMATICS), run.error))
    trials = windows["trial"].to_numpy()
    for fold, (train, test) in enumerate(splits, start=1):
        # The monitor replays whole trials, and "recall" thresholds come from
        # the training trials: a trial on both sides would leak into both.
        shared = np.intersect1d(trials[train], trials[test])
        if len(shared):
            raise ValueError(
                f"evaluate_end_to_end: fold {fold} of cv={cv!r} puts windows of "
                f"trial(s) {shared[:3].tolist()} on both sides; the evaluation "
                "needs whole trials on one side (LeaveOneSupertrialOut, "
                "LeaveOneUserOut)."
            )
    # The folder is held while fold files are read and written.
    with run_lock(out_dir, "end-to-end"):
        store = _fold_store(
            out_dir,
            resume,
            return_models,
            detector=detector,
            gesture_classifier=run.gesture_classifier,
            setup=setup,
            preprocessing=repr(run.preprocessing),
            cv=repr(cv),
            threshold="recall" if recall_mode else float(threshold),
            alarm_recall=float(alarm_recall) if recall_mode else None,
            gestures=None if gestures is None else sorted(kept),
            other=other,
            frame_rate=float(frame_rate),
            data=lambda: data_fingerprint(windows, frame),
        )
        done, todo = [], []
        for fold, (train, test) in enumerate(splits, start=1):
            stored = None if store is None else store.load(fold, test)
            if stored is None:
                todo.append((fold, train, test))
            else:
                done.append(stored)
        tasks = (
            delayed(_fold_job)(
                run,
                fold,
                train,
                test,
                return_models=return_models,
                alarm_recall=alarm_recall if recall_mode else None,
            )
            for fold, train, test in todo
        )
        finished = _parallel_results(tasks, n_jobs, None, None) if todo else ()
        # Lazily: each fold is stored (and reported) as soon as it finishes.
        every = chain(((r, True) for r in done), ((r, False) for r in finished))
        for result, loaded in every:
            fold, test = result["fold"], result["test"]
            if store is not None and not loaded:
                store.save(result)
            fold_of[test] = fold
            proba_oracle[test], proba_predicted[test] = (
                result["oracle"],
                result["routed"],
            )
            if predicts_gesture:
                predicted[test] = result["gestures"]
            models[fold] = result["model"]
            if recall_mode:
                fold_threshold[fold] = result["threshold"]
                inner_folds[fold] = result["inner_folds"]
                inner_instances[fold] = result["inner_instances"]
            held_out = ""
            if group_col is not None and group_col in windows.columns:
                held_out = ", ".join(
                    str(v) for v in sorted(windows[group_col].iloc[test].unique())
                )
            fold_rows.append((fold, held_out, test))
            if verbose:
                chosen = (
                    f"; threshold {fold_threshold[fold]:.4f}" if recall_mode else ""
                )
                how = (
                    f"read from {store.dir}"
                    if loaded
                    else f"done in {result['seconds']:.1f} s"
                )
                print(
                    f"end-to-end {setup}: fold {fold}/{len(splits)} (held out: "
                    f"{group_col} {held_out}) {how}" + chosen,
                    file=sys.stderr,
                )
    fold_rows.sort(key=lambda row: row[0])
    models = [models[fold] for fold, _, _ in fold_rows]
    inner_folds = [inner_folds[fold] for fold in sorted(inner_folds)]
    inner_instances = [inner_instances[fold] for fold in sorted(inner_instances)]

    if recall_mode:
        # Each window alarms at its own fold's threshold (inf: in no fold).
        cut = np.array([fold_threshold.get(f, np.inf) for f in fold_of])
    else:
        cut = threshold
    table = windows.drop(columns=KINEMATICS).assign(
        fold=fold_of,
        predicted_gesture=predicted if predicts_gesture else None,
        proba_oracle=proba_oracle,
        proba_predicted=proba_predicted,
        alarm_oracle=np.nan_to_num(proba_oracle, nan=-1.0) >= cut,
        alarm_predicted=np.nan_to_num(proba_predicted, nan=-1.0) >= cut,
    )
    instances = _instances_table(table, frame, frame_rate)
    period = windows.attrs["stride"] * windows.attrs["factor"] / float(frame_rate)
    labelled, error = run.labelled, run.error
    summary = _summarise(
        table, instances, labelled, error, predicts_gesture, period, frame_rate
    )
    per_fold = pd.DataFrame(
        [
            {
                "fold": fold,
                "held_out": held_out,
                "windows": len(test),
                **_scores(
                    table.iloc[test], labelled[test], error[test], predicts_gesture
                ),
            }
            for fold, held_out, test in fold_rows
        ]
    )
    if recall_mode:
        inner = pd.concat(inner_instances, ignore_index=True)
        inner["reaches_threshold"] = inner["max_proba"].to_numpy() >= inner["fold"].map(
            fold_threshold
        ).to_numpy(dtype=float)
        by_fold = inner.groupby("fold")["reaches_threshold"]
        per_fold["threshold"] = per_fold["fold"].map(fold_threshold)
        per_fold["inner_erroneous"] = (
            per_fold["fold"].map(by_fold.size()).fillna(0).astype(int)
        )
        per_fold["inner_recall"] = per_fold["fold"].map(by_fold.mean())
    for mode in ("oracle", "predicted"):
        summary[f"f1_{mode}_fold_mean"] = float(per_fold[f"f1_{mode}"].mean())
        # The sample standard deviation, as Table I's f1_std.
        summary[f"f1_{mode}_fold_std"] = float(per_fold[f"f1_{mode}"].std(ddof=1))
    result = Bunch(
        summary=summary,
        per_gesture=_per_gesture(table, error, predicts_gesture, other),
        per_fold=per_fold,
        windows=table,
        instances=instances.reset_index(drop=True),
        params={
            "setup": setup,
            **windows.attrs,
            "threshold": "recall" if recall_mode else float(threshold),
            "alarm_recall": float(alarm_recall) if recall_mode else None,
            "window_period": period,
            "detector": _detector_name(detector),
            "mode": "monitor" if monitor_mode else "windows",
            "gesture_classifier": type(gesture_classifier).__name__
            if predicts_gesture
            else None,
        },
    )
    if recall_mode:
        result.inner_folds = pd.concat(inner_folds, ignore_index=True)
        result.inner_instances = inner
    if return_models:
        result.models = models
    return result


def _run_fold(run, train, test, *, return_models):
    """Fit one fold's models on `train`, score the windows of `test`.

    Returns the error probabilities with oracle and with predicted gestures,
    the predicted gestures (None when the setup does not route by gesture)
    and the fold's runtime pipeline (None unless `return_models`).
    """
    windows, true_gesture = run.windows, run.true_gesture
    if run.monitor_mode:
        trials = windows["trial"].to_numpy(dtype=object)
        model = _fit_monitor_model(
            run.preprocessing,
            run.detector,
            run.by,
            run.frame[run.frame["trial"].isin(set(trials[train]))],
            gesture_classifier=run.gesture_classifier,
            gesture_windows=windows.iloc[train],
            gesture_labels=true_gesture[train],
        )
        oracle, routed, gestures = _replay_trials(
            model,
            run.data,
            windows.iloc[test],
            run.frame,
            other=run.other,
            predicts_gesture=run.predicts_gesture,
            frame_rate=run.frame_rate,
        )
        return oracle, routed, gestures if run.predicts_gesture else None, model
    scaler, gc, router = _fit_window_router(
        windows,
        train,
        run.labelled,
        run.error,
        run.detector,
        run.by,
        run.gesture_classifier,
        true_gesture,
    )
    X_test = scaler.transform(windows.iloc[test])
    gestures = None
    if run.routes_by_gesture:
        gestures = np.asarray(gc.predict(X_test), dtype=object)
    oracle = _routed_proba(router, X_test, true_gesture[test])
    routed = (
        _routed_proba(router, X_test, gestures) if run.routes_by_gesture else oracle
    )
    model = None
    if return_models:
        first_trial = run.data.trials[windows["trial"].iloc[0]]
        prep = clone(run.preprocessing).fit([first_trial])
        model = Pipeline([*prep.steps, ("scale", scaler), ("detect", router)])
    return oracle, routed, gestures, model


def _fold_job(run, fold, train, test, *, return_models, alarm_recall):
    """One fold, start to end: its models, test probabilities and threshold.

    `alarm_recall` is None unless the threshold is set by the recall rule.
    Returns a dict (what :class:`~sksiam.experiments._e2e_store.FoldStore`
    stores).
    """
    try:
        return _fold_result(run, fold, train, test, return_models, alarm_recall)
    except ValueError as exc:
        # Which fold failed (its threshold's inner folds included).
        raise ValueError(f"end-to-end fold {fold}: {exc}") from exc


def _fold_result(run, fold, train, test, return_models, alarm_recall):
    t0 = time.perf_counter()
    oracle, routed, gestures, model = _run_fold(
        run, train, test, return_models=return_models
    )
    result = {
        "fold": fold,
        "test": np.asarray(test),
        "oracle": oracle,
        "routed": routed,
        "gestures": gestures,
        "model": model,
        "threshold": None,
        "inner_folds": None,
        "inner_instances": None,
    }
    if alarm_recall is not None:
        threshold, inner, maxima = _fold_threshold(run, train, alarm_recall, fold)
        result.update(threshold=threshold, inner_folds=inner, inner_instances=maxima)
    result["seconds"] = time.perf_counter() - t0
    return result


def _fold_store(out_dir, resume, return_models, *, data, **config):
    """The run's :class:`FoldStore`, or None without `out_dir`.

    `data` gives the data's fingerprint, computed only where folds are stored.
    """
    if out_dir is None:
        if resume:
            raise ValueError(
                "resume=True continues a run stored in out_dir; give out_dir."
            )
        return None
    if resume and return_models:
        raise ValueError(
            "return_models=True needs every fold's fitted models, which stored "
            "folds do not keep; use resume=False (or a new out_dir) with it."
        )
    return FoldStore(out_dir, run_config(**config, data=data()), resume=resume)


def _fold_threshold(run, train, alarm_recall, fold):
    """``threshold="recall"``: the fold's threshold, its inner folds and maxima."""
    if run.monitor_mode:
        score = _instance_maxima_monitor(
            run.preprocessing, run.detector, run.by, run.frame
        )
    else:
        score = _instance_maxima_windows(
            run.windows, run.labelled, run.error, run.detector, run.by, run.true_gesture
        )
    return _recall_threshold(run.windows.iloc[train], score, alarm_recall, fold)


def _instances_table(table, frame, frame_rate):
    """The labelled instances of the evaluated trials, with their delays."""
    fold_by_trial = table.drop_duplicates("trial").set_index("trial")["fold"]
    columns = [
        c
        for c in (*_TRIAL_COLUMNS, "gesture", "start", "end", "error")
        if c in frame.columns
    ]
    instances = frame[columns].copy()
    # A trial too short for one window has no fold; its instances stay, with
    # no window, so that nothing drops out of the timeliness figures.
    instances["fold"] = instances["trial"].map(fold_by_trial).to_numpy(dtype=float)
    alarms = table["alarm_oracle"].to_numpy()
    delay_o, earliest = _detection_delays(table, instances, alarms, frame_rate)
    alarms = table["alarm_predicted"].to_numpy()
    delay_p, _ = _detection_delays(table, instances, alarms, frame_rate)
    return instances.assign(
        n_windows=_overlap_counts(table, instances),
        delay_oracle=delay_o,
        delay_predicted=delay_p,
        earliest_delay=earliest,
    )
