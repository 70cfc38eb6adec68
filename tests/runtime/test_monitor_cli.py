"""Tests of ``sksiam monitor``: the command's JSON lines equal RuntimeMonitor.replay."""

import io
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import joblib
import numpy as np
import pytest
from sklearn.model_selection import FixedThresholdClassifier
from sklearn.pipeline import make_pipeline

from sksiam.classification import WindowClassifier
from sksiam.cli import main
from sksiam.compose import GestureRouter, WindowThresholdClassifierCV
from sksiam.datasets._jigsaws import _parse_kinematics
from sksiam.io import save
from sksiam.runtime import RuntimeMonitor
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    SlidingWindows,
)
from sksiam.utils import KINEMATICS_FEATURE_NAMES

COLUMNS = list(KINEMATICS_FEATURE_NAMES)


def pipeline(final):
    return make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        ChannelStandardScaler(),
        final,
    )


@pytest.fixture(scope="module")
def fitted(synthetic):
    return pipeline(WindowClassifier()).fit(synthetic.frame, synthetic.frame["error"])


@pytest.fixture(scope="module")
def model_file(fitted, tmp_path_factory):
    return save(fitted, tmp_path_factory.mktemp("model") / "detector.skm")


@pytest.fixture(scope="module")
def trial(synthetic):
    return np.array(synthetic.trials["Suturing_B001"][:400])


def text_lines(frames):
    # %.17g round-trips every float64, so the command reads the same frames.
    return "".join(" ".join(f"{v:.17g}" for v in row) + "\n" for row in frames)


def run(monkeypatch, capsys, argv, stdin=""):
    """``sksiam monitor ARGV`` in-process: (exit code, JSON records, stderr)."""
    monkeypatch.setattr(sys, "stdin", io.StringIO(stdin))
    code = main(["monitor", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, [json.loads(line) for line in out.splitlines()], err


def assert_same_events(records, events):
    assert len(records) == len(events) > 0
    for r, e in zip(records, events, strict=True):
        assert (r["window"], r["frame"], r["alarm"]) == (e.window, e.end_frame, e.alarm)
        assert r["time"] == pytest.approx(e.time, abs=1e-6)
        if math.isnan(e.probability):
            assert r["probability"] is None
        else:
            assert r["probability"] == pytest.approx(e.probability, abs=1e-6)
        assert r["gesture"] == e.gesture and r["latency_ms"] >= 0


# ----------------------------------------------------------- equals replay


def test_stdin_lines_equal_replay(monkeypatch, capsys, fitted, model_file, trial):
    code, records, err = run(
        monkeypatch, capsys, ["--model", model_file, "-"], text_lines(trial)
    )
    assert code == 0 and err == ""
    assert_same_events(records, list(RuntimeMonitor(fitted).replay(trial)))
    assert [r["line"] for r in records] == [r["frame"] + 1 for r in records]
    assert set(records[0]) == {
        "window",
        "time",
        "frame",
        "line",
        "gesture",
        "probability",
        "alarm",
        "latency_ms",
        "held_frames",
    }


def test_batches_threshold_and_joblib_give_the_same_events(
    monkeypatch, capsys, fitted, trial, tmp_path
):
    path = tmp_path / "detector.joblib"
    joblib.dump(fitted, path)
    argv = ["--model", path, "--batch", 7, "--threshold", 0.3]
    code, records, _ = run(monkeypatch, capsys, argv, text_lines(trial))
    assert code == 0
    events = list(RuntimeMonitor(fitted, threshold=0.3).replay(trial))
    assert_same_events(records, events)
    assert any(r["alarm"] for r in records)


@pytest.mark.filterwarnings("ignore:GestureRouter. the training rows of key")
def test_csv_file_with_gesture_column_routes_like_replay(
    monkeypatch, capsys, synthetic, trial, tmp_path
):
    router = pipeline(GestureRouter(WindowClassifier(), by=("task", "gesture")))
    router.fit(synthetic.frame, synthetic.frame["error"])
    model = save(router, tmp_path / "router.skm")
    gestures = np.where(np.arange(len(trial)) < 200, "G2", "G3")
    order = COLUMNS[::-1]  # any column order; the header says which is which
    header = ",".join(["gesture", *order]) + "\n"
    rows = [
        ",".join([g, *(f"{row[COLUMNS.index(c)]:.17g}" for c in order)]) + "\n"
        for g, row in zip(gestures, trial, strict=True)
    ]
    path = tmp_path / "trial.csv"
    path.write_text(header + "".join(rows))
    argv = ["--model", model, "--task", "Suturing", path]
    code, records, err = run(monkeypatch, capsys, argv)
    assert code == 0, err
    monitor = RuntimeMonitor(router, context={"task": "Suturing"})
    assert_same_events(records, list(monitor.replay(trial, gestures=gestures)))
    assert {r["gesture"] for r in records} == {"G2", "G3"}
    # On stdin, a comma in the first line says CSV.
    argv = ["--model", model, "--task", "Suturing", "--batch", 5]
    code, piped, _ = run(monkeypatch, capsys, argv, path.read_text())
    assert code == 0 and [r["probability"] for r in piped] == [
        r["probability"] for r in records
    ]
    # A fixed --gesture routes JIGSAWS lines on stdin.
    argv = ["--model", model, "--task", "Suturing", "--gesture", "G3"]
    code, records, _ = run(monkeypatch, capsys, argv, text_lines(trial))
    assert code == 0
    events = list(monitor.replay(trial, gestures=["G3"] * len(trial)))
    assert_same_events(records, events)
    # Without the routing values the command says which option gives them.
    code, _, err = run(monkeypatch, capsys, ["--model", model, "-"], "1 2\n")
    assert code == 2 and "'task'" in err
    argv = ["--model", model, "--task", "Suturing", "-"]
    code, _, err = run(monkeypatch, capsys, argv, text_lines(trial[:3]))
    assert code == 2 and "--gesture" in err


def test_the_model_threshold_is_the_default(
    monkeypatch, capsys, fitted, synthetic, trial, tmp_path
):
    wrapped = FixedThresholdClassifier(pipeline(WindowClassifier()), threshold=0.2)
    wrapped.fit(synthetic.frame, synthetic.frame["error"])
    path = tmp_path / "fixed.joblib"
    joblib.dump(wrapped, path)
    code, records, _ = run(monkeypatch, capsys, ["--model", path], text_lines(trial))
    assert code == 0
    events = list(RuntimeMonitor(wrapped.estimator_, threshold=0.2).replay(trial))
    assert_same_events(records, events)
    assert [r["alarm"] for r in records] != [
        e.alarm for e in RuntimeMonitor(fitted).replay(trial)
    ]
    # A tuned threshold as the pipeline's last step.
    tuned = pipeline(WindowThresholdClassifierCV(WindowClassifier(), thresholds=5))
    tuned.fit(synthetic.frame, synthetic.frame["error"])
    path = save(tuned, tmp_path / "tuned.skm")
    code, records, _ = run(monkeypatch, capsys, ["--model", path], text_lines(trial))
    threshold = tuned[-1].best_threshold_
    assert_same_events(
        records, list(RuntimeMonitor(tuned, threshold=threshold).replay(trial))
    )
    # scikit-learn's threshold classifier inside the pipeline has no windows.
    inside = pipeline(FixedThresholdClassifier(WindowClassifier(), threshold=0.2))
    inside.fit(synthetic.frame, synthetic.frame["error"])
    joblib.dump(inside, path := tmp_path / "inside.joblib")
    code, _, err = run(monkeypatch, capsys, ["--model", path], text_lines(trial))
    assert code == 2 and "--model" in err and "window protocol" in err


def test_the_python_monitor_takes_the_model_threshold_too(synthetic, trial):
    from sklearn.model_selection import TunedThresholdClassifierCV

    X, y = synthetic.frame, synthetic.frame["error"]
    # A tuned threshold as the pipeline's last step: the default is its own.
    tuned = pipeline(WindowThresholdClassifierCV(WindowClassifier(), thresholds=5))
    tuned.fit(X, y)
    best = float(tuned[-1].best_threshold_)
    assert best != 0.5
    monitor = RuntimeMonitor(tuned)
    assert monitor.threshold == best and monitor.pipeline is tuned
    events = list(monitor.replay(trial))
    assert [e.alarm for e in events] == [e.probability >= best for e in events]
    # A threshold given wins.
    assert RuntimeMonitor(tuned, threshold=0.5).threshold == 0.5
    # A threshold classifier around the whole pipeline: its inner pipeline
    # streams, at its threshold, as sksiam monitor does with such a file.
    fixed = FixedThresholdClassifier(pipeline(WindowClassifier()), threshold=0.2)
    fixed.fit(X, y)
    around = RuntimeMonitor(fixed)
    assert around.threshold == 0.2 and around.pipeline is fixed.estimator_
    streamed = [e.probability for e in around.replay(trial)]
    inner = [e.probability for e in RuntimeMonitor(fixed.estimator_).replay(trial)]
    np.testing.assert_array_equal(streamed, inner)
    # Tuned on decision scores, the threshold is not on the alarms' scale.
    scores = TunedThresholdClassifierCV(
        pipeline(WindowClassifier()), response_method="decision_function", cv=2
    )
    scores.estimator_ = fixed.estimator_
    scores.best_threshold_ = 0.0
    with pytest.raises(ValueError, match="response_method='decision_function'"):
        RuntimeMonitor(scores)
    assert RuntimeMonitor(pipeline(WindowClassifier()).fit(X, y)).threshold == 0.5


def test_a_model_that_encodes_the_gesture_needs_one(
    monkeypatch, capsys, synthetic, trial, tmp_path
):
    from sksiam.transformations import WindowContext

    model = make_pipeline(
        EulerFeatures(),
        Downsample(2),
        SlidingWindows(30, 20),
        WindowContext(indicators=("gesture",)),
        WindowClassifier(features=None),
    ).fit(synthetic.frame, synthetic.frame["error"])
    joblib.dump(model, path := tmp_path / "context.joblib")
    code, _, err = run(monkeypatch, capsys, ["--model", path], text_lines(trial))
    assert code == 2 and "needs the gesture of every window" in err
    assert "--gesture" in err
    argv = ["--model", path, "--gesture", "G3"]
    code, records, _ = run(monkeypatch, capsys, argv, text_lines(trial))
    events = list(RuntimeMonitor(model).replay(trial, gestures=["G3"] * len(trial)))
    assert code == 0
    assert_same_events(records, events)


def test_nothing_monitored_is_said_and_no_frame_is_an_error(
    monkeypatch, capsys, model_file, trial
):
    code, records, err = run(monkeypatch, capsys, ["--model", model_file, "-"], "")
    assert code == 2 and records == [] and "no frame was read" in err
    code, records, err = run(
        monkeypatch, capsys, ["--model", model_file, "-"], text_lines(trial[:20])
    )
    assert code == 0 and records == []
    assert "20 frame(s), fewer than one window (59 frames)" in err
    bad = "".join("x y z\n" for _ in range(5))
    code, _, err = run(monkeypatch, capsys, ["--model", model_file, "-"], bad)
    assert code == 2 and "skipped 5 bad line(s)" in err and "no frame" in err


def test_a_pickle_named_skm_is_never_unpickled(monkeypatch, capsys, tmp_path):
    marker = tmp_path / "ran"
    path = tmp_path / "evil.skm"
    joblib.dump(_Marker(str(marker)), path)
    code, _, err = run(monkeypatch, capsys, ["--model", path, "-"], "")
    assert code == 2 and "sksiam model file" in err
    assert not marker.exists()


class _Marker:
    """Unpickling it creates the file `path`: a stand-in for a hostile pickle."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


@pytest.mark.filterwarnings("ignore:GestureRouter. the training rows of key")
def test_fixed_values_the_model_cannot_use_are_refused_at_start(
    monkeypatch, capsys, synthetic, trial, tmp_path
):
    router = pipeline(GestureRouter(WindowClassifier(), by="gesture"))
    router.fit(synthetic.frame, synthetic.frame["error"])
    model = save(router, tmp_path / "router.skm")
    lines = text_lines(trial)
    code, _, err = run(
        monkeypatch, capsys, ["--model", model, "--gesture", "g3"], lines
    )
    assert code == 2 and "--gesture 'g3': the model has no detector for it" in err
    argv = ["--model", model, "--gesture", "G3", "--task", "Suturing"]
    code, _, err = run(monkeypatch, capsys, argv, lines)
    assert code == 2 and "reads no ['task']" in err and "--task" in err
    argv = ["--model", model, "--gesture", "G3", "--context", "skill=N"]
    code, _, err = run(monkeypatch, capsys, argv, lines)
    assert code == 2 and "--context skill=... would do nothing" in err
    code, records, err = run(
        monkeypatch, capsys, ["--model", model, "--gesture", "G3"], lines
    )
    assert code == 0 and records and "reads no gesture" not in err


def test_a_gesture_the_model_does_not_read_is_said_once(
    monkeypatch, capsys, fitted, model_file, trial
):
    # Labelling the events is a use, so not an error; but it changes nothing.
    lines = text_lines(trial)
    code, labelled, err = run(
        monkeypatch, capsys, ["--model", model_file, "--gesture", "G3"], lines
    )
    assert code == 0
    warning = (
        f"sksiam monitor: warning: --model {model_file} reads no gesture (it reads "
        "no routing or context column): --gesture 'G3' only labels the events."
    )
    assert err.splitlines() == [warning]
    assert {r["gesture"] for r in labelled} == {"G3"}
    code, plain, err = run(monkeypatch, capsys, ["--model", model_file], lines)
    assert code == 0 and err == ""
    assert [r["probability"] for r in labelled] == [r["probability"] for r in plain]


def test_csv_columns_that_are_not_read_are_named(
    monkeypatch, capsys, model_file, trial, tmp_path
):
    header = ",".join(["Gesture", *COLUMNS]) + "\n"
    rows = ["G3," + ",".join(f"{v:.17g}" for v in row) + "\n" for row in trial]
    path = tmp_path / "trial.csv"
    path.write_text(header + "".join(rows))
    code, records, err = run(monkeypatch, capsys, ["--model", model_file, path])
    assert code == 0 and records
    assert "line 1: the CSV columns ['Gesture'] are neither kinematics" in err


# ------------------------------------------------------------- bad lines


def test_bad_lines_are_skipped_with_their_line_number(
    monkeypatch, capsys, fitted, model_file, trial
):
    lines = text_lines(trial).splitlines(keepends=True)
    bad = {4: "1 2 3\n", 9: lines[9].replace(" ", " x", 1), 20: "\n", 30: "1,2,3\n"}
    damaged = [bad.get(i, line) for i, line in enumerate(lines)]
    argv = ["--model", model_file, "--batch", 4]
    code, records, err = run(monkeypatch, capsys, argv, "".join(damaged))
    assert code == 0
    assert "line 5: expected 76 whitespace-separated values" in err
    assert "line 10: column 2: 'x" in err and "Line skipped." in err
    assert "line 31: expected 76" in err and "CSV input needs --format csv" in err
    assert "skipped 3 bad line(s)" in err  # the blank line is not bad
    kept = np.delete(trial, [4, 9, 20, 30], axis=0)
    assert_same_events(records, list(RuntimeMonitor(fitted).replay(kept)))
    # --on-error stop: exit code 2 after the events before the bad line.
    late = lines[:150] + ["oops\n"] + lines[150:]
    argv = ["--model", model_file, "--on-error", "stop"]
    code, records, err = run(monkeypatch, capsys, argv, "".join(late))
    assert code == 2 and "line 151:" in err and "--on-error stop" in err
    assert [r["frame"] for r in records] == [58, 98, 138]
    # The windows before the bad line do not depend on --batch.
    for batch in (4, 64):
        code, got, _ = run(
            monkeypatch, capsys, [*argv, "--batch", batch], "".join(late)
        )
        assert code == 2 and got == [
            {**r, "latency_ms": g["latency_ms"]}
            for r, g in zip(records, got, strict=True)
        ]


def test_values_only_python_reads_are_bad_lines(
    monkeypatch, capsys, fitted, model_file, trial
):
    """float() reads '1_000.5' as 1000.5, other scripts' digits as digits, and
    str.split() splits at a no-break space: the loader refuses all three, and
    so does the command (they were read as frames, without a word)."""
    x = COLUMNS.index("PSML_pos_x") + 1  # a column EulerFeatures reads
    lines = text_lines(trial).splitlines(keepends=True)

    def edit(line, value):
        fields = line.split()
        fields[x - 1] = value(fields[x - 1])
        return " ".join(fields) + "\n"

    damaged = list(lines)
    damaged[9] = edit(lines[9], lambda v: "1_000.5")
    damaged[19] = lines[19].replace(" ", "\u00a0", 1)
    damaged[29] = edit(lines[29], lambda v: "\u0661.5")
    damaged[39] = edit(lines[39], lambda v: v.replace(".", ","))
    damaged[49] = " ".join(lines[49].split()).replace(" ", "\x0c", 1) + "\n"
    code, records, err = run(
        monkeypatch, capsys, ["--model", model_file], "".join(damaged)
    )
    assert code == 0
    first = lines[19].split(" ", 2)
    expected = [
        f"line 10: column {x}: '1_000.5' is not a number: it holds an underscore",
        f"line 20: column 1: {first[0] + chr(0xA0) + first[1]!r} is not a number: "
        "it holds U+00A0 (NO-BREAK SPACE)",
        f"line 30: column {x}: '\u0661.5' is not a number: it holds U+0661 "
        "(ARABIC-INDIC DIGIT ONE)",
        f"line 40: column {x}: "
        f"{lines[39].split()[x - 1].replace('.', ',')!r} is not a number: it "
        "holds a decimal comma",
        f"line 50: column 1: {damaged[49].split(' ')[0]!r} is not a number: it "
        "holds U+000C (a control character)",
    ]
    for message in expected:
        assert message in err
    assert "skipped 5 bad line(s)" in err
    kept = np.delete(trial, [9, 19, 29, 39, 49], axis=0)
    assert_same_events(records, list(RuntimeMonitor(fitted).replay(kept)))
    # In CSV cells too; ASCII spaces around a value are fine.
    cells = [[f" {v:.17g}" for v in row] for row in trial]
    cells[9][x - 1] = "1_000.5"
    text = "".join(",".join(row) + "\n" for row in [COLUMNS, *cells])
    code, records, err = run(
        monkeypatch, capsys, ["--model", model_file, "--format", "csv"], text
    )
    assert code == 0
    assert f"line 11: {COLUMNS[x - 1]}: '1_000.5' is not a number" in err
    kept = np.delete(trial, [9], axis=0)
    assert_same_events(records, list(RuntimeMonitor(fitted).replay(kept)))


def test_frames_the_monitor_refuses_are_bad_lines(
    monkeypatch, capsys, fitted, model_file, trial
):
    # Not a rotation (PSML block scaled), inside a batch: only that line goes.
    broken = trial.copy()
    broken[70, COLUMNS.index("PSML_rot_R11")] = 5.0
    argv = ["--model", model_file, "--batch", 8]
    code, records, err = run(monkeypatch, capsys, argv, text_lines(broken))
    assert code == 0
    assert "line 71: " in err and "rotation" in err and err.count("Line skipped") == 1
    kept = np.delete(trial, 70, axis=0)
    assert_same_events(records, list(RuntimeMonitor(fitted).replay(kept)))
    # NaN is held (the monitor's policy) and reported with its line.
    held = trial.copy()
    held[65, 40] = np.nan
    code, records, err = run(monkeypatch, capsys, argv, text_lines(held))
    assert code == 0 and "line 66: frame 65" in err and "held" in err
    assert records[1]["held_frames"] == 1
    # Two of them in one batch: each is named with its line.
    held[68, 41] = np.nan
    code, records, err = run(monkeypatch, capsys, argv, text_lines(held))
    assert code == 0 and "line 66: frame 65" in err and "line 69: frame 68" in err
    assert records[1]["held_frames"] == 2


def test_pace_feeds_frames_no_faster_than_asked(monkeypatch, capsys, model_file, trial):
    start = time.perf_counter()
    argv = ["--model", model_file, "--pace", 500]
    code, records, _ = run(monkeypatch, capsys, argv, text_lines(trial[:120]))
    assert code == 0 and len(records) == 2
    assert time.perf_counter() - start >= 119 / 500


def test_usage_errors_name_the_file_or_option(
    monkeypatch, capsys, fitted, model_file, tmp_path
):
    code, _, err = run(monkeypatch, capsys, ["--model", tmp_path / "none.skm"])
    assert code == 2 and "--model" in err and "none.skm" in err
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"not a model")
    code, _, err = run(monkeypatch, capsys, ["--model", junk])
    assert code == 2 and "neither a sksiam.io model file nor a joblib file" in err
    step = tmp_path / "step.skm"
    save(fitted[-1], step)
    code, _, err = run(monkeypatch, capsys, ["--model", step])
    assert code == 2 and "not a fitted sklearn Pipeline" in err
    code, _, err = run(monkeypatch, capsys, ["--model", model_file, tmp_path / "x"])
    assert code == 2 and "no such input file" in err
    code, _, err = run(monkeypatch, capsys, ["--model", model_file, "--batch", 0])
    assert code == 2 and "--batch" in err
    csv = "1.0,2.0\n3.0,4.0\n"
    argv = ["--model", model_file, "--format", "csv"]
    code, _, err = run(monkeypatch, capsys, argv, csv)
    assert code == 2 and "line 1: CSV input needs a header" in err


def csv_text(header, frames, order):
    return (
        ",".join(header)
        + "\n"
        + "".join(",".join(f"{row[i]:.17g}" for i in order) + "\n" for row in frames)
    )


@pytest.mark.parametrize("on_error", ["skip", "stop"])
def test_a_csv_header_that_does_not_name_every_column_stops_the_run(
    monkeypatch, capsys, fitted, model_file, trial, on_error
):
    # The two patient-side blocks swapped: by name, the frames are the same.
    order = [*range(38), *range(57, 76), *range(38, 57)]
    header = [COLUMNS[i] for i in order]
    argv = ["--model", model_file, "--format", "csv", "--on-error", on_error, "-"]
    code, records, _ = run(monkeypatch, capsys, argv, csv_text(header, trial, order))
    assert code == 0
    assert_same_events(records, list(RuntimeMonitor(fitted).replay(trial)))
    # One misspelt name must not make the columns be read by position.
    typo = ["mtml_pos_x", *header[1:]]
    code, records, err = run(monkeypatch, capsys, argv, csv_text(typo, trial, order))
    assert code == 2 and records == []
    assert "line 1: the CSV header lacks 1 of the model's 76" in err
    assert "MTML_pos_x" in err and "mtml_pos_x" in err
    # Nor a name given twice: which column would hold its values?
    twice = [*header, "PSML_pos_x"]
    code, records, err = run(
        monkeypatch, capsys, argv, csv_text(twice, trial, [*order, 0])
    )
    assert code == 2 and records == []
    assert "line 1: the CSV header names ['PSML_pos_x'] more than once" in err
    # Nor may a missing one, whatever --on-error says (every line depends on it).
    short = list(range(75))
    text = csv_text(COLUMNS[:75], trial, short)
    code, records, err = run(monkeypatch, capsys, argv, text)
    assert code == 2 and records == [] and "PSMR_gripper" in err


@pytest.mark.parametrize("form", ["csv", "jigsaws"])
def test_a_byte_order_mark_at_the_start_is_read_past(
    monkeypatch, capsys, fitted, model_file, trial, tmp_path, form
):
    # A CSV header was refused ("lacks ... ['MTML_pos_x']", its first name
    # read as '\ufeffMTML_pos_x') and a JIGSAWS first line skipped as bad.
    text = csv_text(COLUMNS, trial, range(76)) if form == "csv" else text_lines(trial)
    path = tmp_path / f"trial.{'csv' if form == 'csv' else 'txt'}"
    path.write_text(text, encoding="utf-8-sig")
    events = list(RuntimeMonitor(fitted).replay(trial))
    for source, stdin in [(path, ""), ("-", "\ufeff" + text)]:
        argv = ["--model", model_file, "--format", form, source]
        code, records, err = run(monkeypatch, capsys, argv, stdin)
        assert code == 0 and err == ""
        assert_same_events(records, events)
    # Only at the start: on another line it is a character of a value.
    first, second, rest = text.split("\n", 2)
    later = "\n".join([first, "\ufeff" + second, rest])
    argv = ["--model", model_file, "--format", form, "-"]
    code, records, err = run(monkeypatch, capsys, argv, later)
    assert code == 0 and records
    assert "line 2: " in err and "U+FEFF (ZERO WIDTH NO-BREAK SPACE)" in err


# ---------------------------------------------------------------- real data


def test_real_trial_through_a_pipe_equals_replay(data_home, fitted, model_file):
    folder = data_home / "Needle_Passing" / "kinematics" / "AllGestures"
    files = sorted(folder.glob("*.txt*"), key=lambda p: p.stat().st_size)
    if not files:
        pytest.skip(f"no kinematics file in {folder}")
    path = files[0]
    frames = _parse_kinematics(path)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    root = Path(__file__).parents[2]
    proc = subprocess.run(
        [sys.executable, "-m", "sksiam", "monitor", "--model", model_file, path],
        capture_output=True,
        text=True,
        env=env,
        cwd=root,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    records = [json.loads(line) for line in proc.stdout.splitlines()]
    assert_same_events(records, list(RuntimeMonitor(fitted).replay(frames)))


def test_real_trial_lines_on_stdin_equal_replay(
    monkeypatch, capsys, data_home, fitted, model_file
):
    path = data_home / "Suturing" / "kinematics" / "AllGestures"
    files = sorted(path.glob("Suturing_B001.txt*"))
    if not files:
        pytest.skip(f"no Suturing_B001 kinematics in {path}")
    import gzip

    raw = files[0].read_bytes()
    text = gzip.decompress(raw) if files[0].name.endswith(".gz") else raw
    lines = text.decode().splitlines(keepends=True)[:600]
    frames = _parse_kinematics(files[0])[:600]
    code, records, _ = run(monkeypatch, capsys, ["--model", model_file], "".join(lines))
    assert code == 0
    assert_same_events(records, list(RuntimeMonitor(fitted).replay(frames)))


def test_a_threshold_set_for_the_other_class_is_refused(synthetic, trial):
    X, y = synthetic.frame, synthetic.frame["error"]
    other = FixedThresholdClassifier(
        pipeline(WindowClassifier()), threshold=0.3, pos_label=0
    ).fit(X, y)
    with pytest.raises(ValueError, match=r"pos_label=0, but the monitor alarms"):
        RuntimeMonitor(other)
    # A threshold of one's own, or the monitor told the class, is fine.
    assert RuntimeMonitor(other, threshold=0.6).threshold == 0.6
    assert RuntimeMonitor(other, pos_label=0).threshold == 0.3
