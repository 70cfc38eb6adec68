"""Synthetic surgical kinematics with the layout of load_jigsaws."""

import string
from numbers import Integral, Real

import numpy as np
import pandas as pd
from scipy.ndimage import gaussian_filter1d
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval, validate_params

from ..utils import KINEMATICS, KINEMATICS_FEATURE_NAMES, block_slice
from ._common import ERROR_MODES, empty_missing_frame, make_bunch
from ._jigsaws import _check_tasks

__all__ = ["make_surgical_kinematics"]

_FS = 30.0  # frames per second, as JIGSAWS
_N_COLUMNS = len(KINEMATICS_FEATURE_NAMES)

# Mean duration in frames and relative error rate of each gesture.
_GESTURES = {
    "G1": (80, 0.8),
    "G2": (65, 0.7),
    "G3": (110, 1.1),
    "G4": (75, 1.2),
    "G5": (55, 0.5),
    "G6": (95, 1.3),
}
_TASK_SPEED = {"Suturing": 1.0, "Needle_Passing": 1.15}

# Which error modes are labelled for which gesture (the others stay <NA>),
# loosely after the Error_specific files of the consensus labels.
_MODES = {
    "G1": ("error_multiple_attempts", "error_out_of_view"),
    "G2": ("error_multiple_attempts", "error_out_of_view", "error_needle_position"),
    "G3": ("error_out_of_view", "error_needle_position"),
    "G4": ("error_out_of_view", "error_needle_position"),
    "G5": ("error_needle_drop", "error_out_of_view"),
    "G6": ("error_multiple_attempts", "error_needle_drop", "error_out_of_view"),
}

_SURGEONS = string.ascii_uppercase[1:]  # "B", "C", ...

_DESCR = """\
Synthetic surgical kinematics (sksiam.datasets.make_surgical_kinematics)
=======================================================================

Made-up data with exactly the layout of sksiam.datasets.load_jigsaws: the same
Bunch keys and frame columns (see its DESCR), 76 kinematics columns at 30 Hz.
Surgeons {surgeons}, supertrials 1..{n_trials}, tasks {tasks}; trial names such
as {example}. Each trial is a sequence of gestures G1..G6 (G1, maybe G5, then
cycles of G2 G3 G6 G4) whose instances are contiguous, non-overlapping frame
ranges, with unlabelled frames before the first and after the last.

Per manipulator: a smooth position path (the masters move 3x the patient-side
arms, as with da Vinci motion scaling), rotation matrices built from smooth
Euler-angle paths (orthonormal, determinant +1), linear and rotational
velocities differentiated from them, and a gripper angle following the
gesture. Erroneous instances (about {error_rate:.0%}, varying by gesture and at
most 95 % in any gesture, so fewer for high rates; every
task and gesture with two or more instances has both classes) carry a tremor
of 3-6 Hz in both arms' positions and orientations and an oscillating gripper,
scaled by signal={signal}, so that a model can learn to find them (signal=0
gives labels that cannot be learnt from the kinematics). Error-mode columns
are labelled for some gestures: an erroneous instance has one or two modes
set to 1. Deterministic given random_state.
"""


@validate_params(
    {
        "n_surgeons": [Interval(Integral, 1, len(_SURGEONS), closed="both")],
        "n_trials": [Interval(Integral, 1, 999, closed="both")],
        "tasks": [str, list, tuple],
        "error_rate": [Interval(Real, 0, 1, closed="neither")],
        "signal": [Interval(Real, 0, np.inf, closed="left")],
        "return_X_y": ["boolean"],
        "random_state": ["random_state"],
    },
    prefer_skip_nested_validation=True,
)
def make_surgical_kinematics(
    n_surgeons=4,
    n_trials=5,
    *,
    tasks=("Suturing", "Needle_Passing"),
    error_rate=0.4,
    signal=1.0,
    return_X_y=False,
    random_state=None,
):
    """Generate synthetic surgical kinematics laid out like :func:`load_jigsaws`.

    Fast (tens of milliseconds for the defaults), needs no download, and gives
    erroneous gestures a learnable kinematic signature: the data for tests,
    examples and demos.

    Parameters
    ----------
    n_surgeons : int, default=4
        Number of surgeons, lettered "B", "C", ... as in JIGSAWS (1 to 25).
    n_trials : int, default=5
        Trials per surgeon and task, numbered 1..n_trials (the supertrials;
        1 to 999).
    tasks : str or sequence of str, default=("Suturing", "Needle_Passing")
        Tasks to generate.
    error_rate : float, default=0.4
        Mean probability that a gesture instance is erroneous (in (0, 1)),
        before each gesture's probability (``error_rate`` times the
        gesture's relative rate) is capped at 0.95: above about 0.6 the
        actual share falls short of it (0.84 of the instances at 0.9).
    signal : float, default=1.0
        Strength of the error signature (tremor and gripper oscillation);
        0 makes errors invisible in the kinematics.
    return_X_y : bool, default=False
        If True, return ``(data, target)`` instead of the Bunch.
    random_state : int, RandomState instance or None, default=None
        Seed; the same seed gives the same data.

    Returns
    -------
    bunch : :class:`~sklearn.utils.Bunch`
        Same keys and ``frame`` columns as :func:`load_jigsaws` (``missing``
        is empty).
    (data, target) : tuple
        If `return_X_y` is True.

    Examples
    --------
    >>> from sksiam.datasets import make_surgical_kinematics
    >>> bunch = make_surgical_kinematics(n_surgeons=2, n_trials=2, random_state=0)
    >>> sorted(bunch.trials)[:2]
    ['Needle_Passing_B001', 'Needle_Passing_B002']
    >>> bunch.frame[["trial", "gesture", "start", "end", "error"]].head(3)
                     trial gesture  start  end  error
    0  Needle_Passing_B001      G1     31   67      0
    1  Needle_Passing_B001      G2     68  113      0
    2  Needle_Passing_B001      G3    114  225      0

    Each row holds its frames (``start`` to ``end``, inclusive) of the 76
    kinematics columns:

    >>> bunch.frame.kinematics[0].shape
    (37, 76)
    """
    tasks = _check_tasks(tasks)
    rng = check_random_state(random_state)

    surgeons = _SURGEONS[:n_surgeons]
    skills = dict(
        zip(surgeons, rng.choice(["N", "I", "E"], size=n_surgeons), strict=True)
    )
    rows = []
    for task in tasks:
        for surgeon in surgeons:
            for number in range(1, n_trials + 1):
                for inst in _gesture_sequence(task, rng):
                    p = min(0.95, error_rate * _GESTURES[inst["gesture"]][1])
                    rows.append(
                        dict(
                            trial=f"{task}_{surgeon}{number:03d}",
                            task=task,
                            surgeon=surgeon,
                            supertrial=number,
                            skill=skills[surgeon],
                            error=int(rng.uniform() < p),
                            **inst,
                        )
                    )
    frame = pd.DataFrame(rows)
    _ensure_both_classes(frame, rng)
    _add_error_modes(frame, rng)
    trials = {}
    for name, rows in frame.groupby("trial", sort=False):
        instances = rows[["gesture", "start", "end", "error"]].to_dict("records")
        kin = _trial_kinematics(instances, signal, rng)
        kin.setflags(write=False)
        trials[name] = kin
    frame[KINEMATICS] = [
        trials[t][s - 1 : e]
        for t, s, e in zip(frame.trial, frame.start, frame.end, strict=True)
    ]
    descr = _DESCR.format(
        surgeons=", ".join(surgeons),
        n_trials=n_trials,
        tasks=", ".join(tasks),
        example=f"{tasks[0]}_B001",
        error_rate=error_rate,
        signal=signal,
    )
    bunch = make_bunch(frame, trials, empty_missing_frame(), descr)
    if return_X_y:
        return bunch.data, bunch.target
    return bunch


def _gesture_sequence(task, rng):
    """Instances (gesture, start, end), 1-based inclusive, contiguous."""
    names = ["G1"]
    if rng.uniform() < 0.5:
        names.append("G5")
    for _ in range(rng.randint(3, 5)):
        names += ["G2", "G3", "G6", "G4"]
    speed = _TASK_SPEED.get(task, 1.0)
    frame = 1 + rng.randint(10, 40)  # unlabelled lead-in
    out = []
    for g in names:
        mean = _GESTURES[g][0] * speed
        length = max(12, int(round(mean * rng.lognormal(0.0, 0.45))))
        out.append({"gesture": g, "start": frame, "end": frame + length - 1})
        frame += length
    return out


def _smooth_walk(rng, n, dims, step, sigma):
    walk = np.cumsum(rng.standard_normal((n, dims)) * step, axis=0)
    return gaussian_filter1d(walk, sigma, axis=0, mode="nearest")


def _rotation(angles):
    """ZYX Euler angles (n, 3) -> rotation matrices (n, 3, 3)."""
    a, b, c = angles[:, 0], angles[:, 1], angles[:, 2]
    ca, sa, cb, sb, cc, sc = (
        np.cos(a),
        np.sin(a),
        np.cos(b),
        np.sin(b),
        np.cos(c),
        np.sin(c),
    )
    R = np.empty((len(angles), 3, 3))
    R[:, 0, 0] = ca * cb
    R[:, 0, 1] = ca * sb * sc - sa * cc
    R[:, 0, 2] = ca * sb * cc + sa * sc
    R[:, 1, 0] = sa * cb
    R[:, 1, 1] = sa * sb * sc + ca * cc
    R[:, 1, 2] = sa * sb * cc - ca * sc
    R[:, 2, 0] = -sb
    R[:, 2, 1] = cb * sc
    R[:, 2, 2] = cb * cc
    return R


def _angular_velocity(R):
    """Spatial angular velocity, the skew part of W = dR/dt R^T."""
    dR = np.gradient(R, axis=0) * _FS

    def w(i, j):  # W[:, i, j]
        return (dR[:, i, :] * R[:, j, :]).sum(axis=1)

    return 0.5 * np.stack(
        [w(2, 1) - w(1, 2), w(0, 2) - w(2, 0), w(1, 0) - w(0, 1)], axis=1
    )


def _error_envelope(n, instances, key="error"):
    """Per frame: 1 inside erroneous instances (tapered edges), else 0."""
    env = np.zeros(n)
    for inst in instances:
        if inst[key]:
            length = inst["end"] - inst["start"] + 1
            ramp = min(8, length // 4 + 1)
            w = np.ones(length)
            taper = np.sin(np.linspace(0, np.pi / 2, ramp)) ** 2
            w[:ramp] = taper
            w[length - ramp :] = np.minimum(w[length - ramp :], taper[::-1])
            env[inst["start"] - 1 : inst["end"]] = w
    return env


def _trial_kinematics(instances, signal, rng):
    n = instances[-1]["end"] + rng.randint(10, 30)  # unlabelled tail
    t = np.arange(n) / _FS
    env = _error_envelope(n, instances) * signal
    grip_level = np.full(n, 0.2)
    for inst in instances:
        # open to grasp at the start of reaching/positioning, closed otherwise
        level = 0.9 if inst["gesture"] in ("G1", "G4") else 0.15
        grip_level[inst["start"] - 1 : inst["end"]] = level + 0.1 * rng.uniform()
    out = np.empty((n, _N_COLUMNS))
    for side in ("L", "R"):
        freq = rng.uniform(3.0, 6.0)
        phase = rng.uniform(0, 2 * np.pi, size=4)
        tremor = env[:, None] * np.sin(2 * np.pi * freq * t[:, None] + phase[:3])
        psm_pos = (
            rng.uniform(-0.05, 0.05, size=3)
            + _smooth_walk(rng, n, 3, 0.0015, 8.0)
            + 0.0015 * tremor
        )
        psm_ang = (
            rng.uniform(-np.pi, np.pi, size=3) * [1.0, 0.3, 1.0]
            + _smooth_walk(rng, n, 3, 0.01, 8.0)
            + 0.05 * tremor
        )
        grip = (
            gaussian_filter1d(grip_level, 4.0)
            + 0.02 * _smooth_walk(rng, n, 1, 0.3, 5.0)[:, 0]
            + 0.15 * env * np.sin(2 * np.pi * (freq - 1.0) * t + phase[3])
        )
        mtm_offset = rng.uniform(-0.2, 0.2, size=3)
        mtm_pos = mtm_offset + 3.0 * psm_pos + _smooth_walk(rng, n, 3, 1e-4, 3.0)
        R_psm = _rotation(psm_ang)
        R_mtm = _rotation(rng.uniform(-0.5, 0.5, size=(1, 3)))[0] @ R_psm
        for prefix, pos, R, g in (
            ("MTM", mtm_pos, R_mtm, 2.0 * grip),
            ("PSM", psm_pos, R_psm, grip),
        ):
            block = out[:, block_slice(prefix + side)]
            block[:, 0:3] = pos
            block[:, 3:12] = R.reshape(n, 9)
            block[:, 12:15] = np.gradient(pos, axis=0) * _FS
            block[:, 15:18] = _angular_velocity(R)
            block[:, 18] = g
    return out


def _ensure_both_classes(frame, rng):
    """Flip one label where a (task, gesture) with 2+ instances has one class."""
    for _, idx in frame.groupby(["task", "gesture"]).groups.items():
        if len(idx) >= 2 and frame.loc[idx, "error"].nunique() == 1:
            i = rng.choice(np.asarray(idx))
            frame.loc[i, "error"] = 1 - frame.loc[i, "error"]


def _add_error_modes(frame, rng):
    values = {mode: np.full(len(frame), -1, dtype=np.int8) for mode in ERROR_MODES}
    for i, (gesture, error) in enumerate(zip(frame.gesture, frame.error, strict=True)):
        modes = _MODES.get(gesture, ())
        for mode in modes:
            values[mode][i] = 0
        if error and modes:
            k = 2 if len(modes) > 1 and rng.uniform() < 0.2 else 1
            for j in rng.choice(len(modes), size=k, replace=False):
                values[modes[j]][i] = 1
    for mode, v in values.items():
        frame[mode] = pd.array(np.where(v < 0, None, v), dtype="Int8")
