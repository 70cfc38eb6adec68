"""Tests of sksiam.datasets.load_jigsaws: tiny hand-made trees and the real copy."""

import csv
import gzip
import os
import re
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _jigsaws_tree import (
    FRAME_COLUMNS,
    N_COLS,
    _write_csv,
    _write_kinematics,
    assert_frame_layout,
)
from sklearn.utils._param_validation import InvalidParameterError

from sksiam.datasets import (
    MissingKinematicsWarning,
    get_data_home,
    load_jigsaws,
    summarize,
)
from sksiam.utils import KINEMATICS_FEATURE_NAMES


def _load(root, **kwargs):
    kwargs.setdefault("cache", False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MissingKinematicsWarning)
        return load_jigsaws(root, **kwargs)


# The `tree` fixture (conftest.py, from _jigsaws_tree.py) writes a tiny JIGSAWS tree:
# Suturing_B001 (60 frames, .txt.gz), Suturing_B002 (50, .txt),
# Needle_Passing_B001 (45), and labels for Suturing_C001, which has none.

# ------------------------------------------------------------- fake: success


def test_fake_tree_rows_columns_and_kinematics(tree):
    root, kin = tree
    with pytest.warns(MissingKinematicsWarning) as record:
        bunch = load_jigsaws(root, cache=False)
    frame = bunch.frame
    assert list(frame.columns) == FRAME_COLUMNS
    # 2 + 3 Suturing instances with kinematics (C001 has none), 2 Needle Passing.
    assert len(frame) == 7
    assert frame[["task", "trial", "start"]].equals(
        frame[["task", "trial", "start"]]
        .sort_values(["task", "trial", "start"])
        .reset_index(drop=True)
    )
    assert frame.index.equals(pd.RangeIndex(len(frame)))
    for row in frame.itertuples():
        expected = kin[row.trial][row.start - 1 : row.end]
        assert row.kinematics.dtype == np.float64
        assert row.kinematics.shape == (row.end - row.start + 1, N_COLS)
        np.testing.assert_array_equal(row.kinematics, expected)
        assert not row.kinematics.flags.writeable
    assert set(bunch.trials) == set(kin)
    for name, values in kin.items():
        np.testing.assert_array_equal(bunch.trials[name], values)
    b001 = frame[frame.trial == "Suturing_B001"]
    assert b001[["gesture", "start", "end", "error"]].values.tolist() == [
        ["G1", 1, 10, 1],
        ["G2", 11, 30, 0],
        ["G2", 31, 60, 1],
    ]
    assert set(frame.skill) == {"N", "I", "E"}
    assert frame.loc[frame.trial == "Suturing_B002", "skill"].unique().tolist() == ["I"]
    # Needle_Passing_B001 (2 rows), Suturing_B001 (3), Suturing_B002 (2).
    assert frame.supertrial.tolist() == [1] * 5 + [2] * 2
    assert bunch.feature_names == list(KINEMATICS_FEATURE_NAMES)
    assert bunch.target.equals(frame.error)
    assert "error" not in bunch.data.columns
    assert isinstance(bunch.DESCR, str) and "Suturing_G001" in bunch.DESCR
    # The missing trial: exactly one warning naming it and the count left out.
    assert len(record) == 1
    message = str(record[0].message)
    assert "Suturing_C001" in message and "2 labelled gesture instances" in message
    assert bunch.missing.trial.tolist() == ["Suturing_C001"] * 2
    assert bunch.missing.skill.tolist() == ["E", "E"]
    assert list(bunch.missing.columns) == FRAME_COLUMNS[:-1]


def test_fake_tree_error_modes(tree):
    root, _ = tree
    frame = _load(root).frame.set_index(["trial", "start"])
    attempts = frame["error_multiple_attempts"]
    assert attempts.dtype == "Int8"
    assert attempts.loc[("Suturing_B001", 1)] == 1
    assert attempts.loc[("Suturing_B002", 5)] == 0
    assert attempts.loc[("Suturing_B001", 11)] is pd.NA  # G2 has no attempts file
    out_of_view = frame["error_out_of_view"]
    assert out_of_view.loc[("Suturing_B001", 11)] == 0
    # Needle Passing mode file written with "NeedlePassing_" clip names.
    drop = frame["error_needle_drop"]
    assert drop.loc[("Needle_Passing_B001", 2)] == 0
    assert drop.loc[("Needle_Passing_B001", 21)] == 1
    # The draft is skipped by default...
    assert frame["error_needle_curve"].isna().all()
    # ... and read, blank cells as <NA>, trailing columns ignored, when asked.
    curve = _load(root, include_drafts=True).frame.set_index(["trial", "start"])[
        "error_needle_curve"
    ]
    assert curve.loc[("Suturing_B001", 11)] is pd.NA
    assert curve.loc[("Suturing_B001", 31)] == 1
    assert curve.loc[("Suturing_B002", 15)] == 0


def test_fake_tree_return_X_y_and_filters(tree):
    root, _ = tree
    X, y = _load(root, return_X_y=True)
    assert "error" not in X.columns and "kinematics" in X.columns
    assert len(X) == len(y) == 7
    only_g1 = _load(root, gestures=["G1"])
    assert set(only_g1.frame.gesture) == {"G1"}
    assert only_g1.missing.gesture.tolist() == ["G1"]
    assert len(only_g1.trials) == 3  # whole trials stay
    np_only = _load(root, tasks="Needle_Passing")
    assert set(np_only.frame.task) == {"Needle_Passing"}
    assert set(np_only.trials) == {"Needle_Passing_B001"}
    assert np_only.missing.empty


def test_unknown_task_or_gesture(tree):
    root, _ = tree
    with pytest.raises(ValueError, match=r"Unknown task.*Knot_Tying.*Needle_Passing"):
        _load(root, tasks=["Knot_Tying"])
    with pytest.raises(ValueError, match=r"G7.*valid gestures: \['G1', 'G2'\]"):
        _load(root, gestures=["G1", "G7"])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"tasks": 3}, "'tasks' parameter of load_jigsaws"),
        ({"gestures": 1}, "'gestures' parameter of load_jigsaws"),
        ({"include_drafts": "yes"}, "'include_drafts' parameter of load_jigsaws"),
        ({"cache": 1.5}, "'cache' parameter of load_jigsaws"),
        ({"data_home": 7}, "'data_home' parameter of load_jigsaws"),
    ],
)
def test_parameter_types_are_validated(tree, kwargs, match):
    root, _ = tree
    kwargs = {"data_home": root, **kwargs}
    with pytest.raises(InvalidParameterError, match=match):
        load_jigsaws(**kwargs)


def test_summarize_validates_include_missing(tree):
    root, _ = tree
    with pytest.raises(InvalidParameterError, match="'include_missing' parameter"):
        summarize(_load(root), include_missing=None)


def test_summarize_counts_missing_rows(tree):
    root, _ = tree
    bunch = _load(root)
    table = summarize(bunch)
    assert table.loc[("Suturing", "G2"), "instances"] == 4
    assert table.loc[("Suturing", "G2"), "erroneous"] == 2
    assert table.loc[("Suturing", "G2"), "without_kinematics"] == 1
    assert table.loc[("Suturing", "G1"), "percent_erroneous"] == pytest.approx(200 / 3)
    without = summarize(bunch, include_missing=False)
    assert without.loc[("Suturing", "G2"), "instances"] == 3
    assert summarize(bunch.frame).equals(without)
    with pytest.raises(ValueError, match="lacks"):
        summarize(bunch.frame.drop(columns="gesture"))


# --------------------------------------------------------- fake: bad layout


def test_missing_data_home(tmp_path):
    where = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError, match=r"nowhere.*not a folder.*AllGestures"):
        load_jigsaws(where)


def test_data_home_from_environment(tree, monkeypatch):
    root, _ = tree
    monkeypatch.setenv("SKSIAM_DATA_HOME", str(root))
    assert get_data_home() == root
    assert len(_load(None).frame) == 7
    monkeypatch.delenv("SKSIAM_DATA_HOME")
    assert get_data_home() == Path("~/sksiam_data/JIGSAWS").expanduser()


@pytest.mark.parametrize(
    "remove",
    [
        "Suturing/meta_file_Suturing.txt",
        "Suturing/kinematics/AllGestures",
        "error_labels/Consensus_error_labels_suturing",
    ],
)
def test_wrong_layout_says_what_is_missing(tree, remove):
    root, _ = tree
    target = root / remove
    if target.is_dir():
        for p in sorted(target.rglob("*"), reverse=True):
            p.unlink() if p.is_file() else p.rmdir()
        target.rmdir()
    else:
        target.unlink()
    with pytest.raises(FileNotFoundError, match=re.escape(str(target))):
        _load(root)


# ------------------------------------------------------ fake: bad kinematics


def test_kinematics_wrong_column_count(tree):
    root, kin = tree
    path = root / "Suturing/kinematics/AllGestures/Suturing_B002.txt"
    lines = path.read_text().splitlines()
    lines[6] = lines[6].rsplit(None, 1)[0]  # line 7 loses a value
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        ValueError, match=r"Suturing_B002.txt, line 7: expected 76.*got 75"
    ):
        _load(root)


@pytest.mark.parametrize("where", [0, 6])
def test_kinematics_empty_line_before_the_end_is_an_error(tree, where):
    # Skipped, it would move every later frame up one, and the labels' frame
    # ranges with them; at the end of the file it is harmless.
    root, kin = tree
    path = root / "Suturing/kinematics/AllGestures/Suturing_B002.txt"
    lines = path.read_text().splitlines()
    path.write_text("\n".join([*lines, "", "  "]) + "\n")
    bunch = _load(root)
    np.testing.assert_array_equal(bunch.trials["Suturing_B002"], kin["Suturing_B002"])
    lines.insert(where, "   ")
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        ValueError, match=rf"Suturing_B002.txt, line {where + 1}: an empty line"
    ):
        _load(root)


def test_kinematics_non_numeric_field(tree):
    root, kin = tree
    path = root / "Suturing/kinematics/AllGestures/Suturing_B001.txt.gz"
    lines = gzip.decompress(path.read_bytes()).decode().splitlines()
    fields = lines[2].split()
    fields[4] = "abc"
    lines[2] = " ".join(fields)
    path.write_bytes(gzip.compress(("\n".join(lines) + "\n").encode()))
    with pytest.raises(
        ValueError, match=r"B001.txt.gz, line 3, column 5: 'abc' is not"
    ):
        _load(root)


def test_kinematics_other_text_layout_parsed_the_same(tree):
    # Not fixed-width (varying separators and decimals): the general parser.
    root, kin = tree
    path = root / "Suturing/kinematics/AllGestures/Suturing_B002.txt"
    _write_kinematics(
        path,
        kin["Suturing_B002"],
        fmt=lambda v: "\n".join("\t ".join(repr(float(x)) for x in r) for r in v),
    )
    bunch = _load(root)
    np.testing.assert_array_equal(bunch.trials["Suturing_B002"], kin["Suturing_B002"])


def test_kinematics_both_txt_and_gz(tree):
    root, kin = tree
    _write_kinematics(
        root / "Suturing/kinematics/AllGestures/Suturing_B002.txt.gz",
        kin["Suturing_B002"],
    )
    with pytest.raises(ValueError, match="two kinematics files"):
        _load(root)


def test_label_past_end_of_kinematics(tree):
    root, _ = tree
    path = root / "error_labels/Consensus_error_labels_needle_passing/error_NP_G1.csv"
    text = path.read_text().replace("_21_45.avi", "_21_46.avi")
    path.write_text(text)
    (path.parent / "Error_specific" / "G1_Needledrop.csv").unlink()
    with pytest.raises(
        ValueError, match=r"error_NP_G1.csv, line 3: .*21..46 runs past.*45 frames"
    ):
        _load(root)


# ---------------------------------------------------------- fake: bad labels

S_G1 = "error_labels/Consensus_error_labels_suturing/error_S_G1.csv"
S_G2 = "error_labels/Consensus_error_labels_suturing/error_S_G2.csv"
S_SPECIFIC = "error_labels/Consensus_error_labels_suturing/Error_specific"


def _append_row(root, rel, row):
    with open(root / rel, "a", newline="") as fh:
        csv.writer(fh).writerow(row)


def test_label_unparseable_clip_name(tree):
    root, _ = tree
    _append_row(root, S_G1, [9, "/x/Suturing_B001-70-80.avi", 0])
    with pytest.raises(
        ValueError, match=r"error_S_G1.csv, line 5: cannot parse the clip"
    ):
        _load(root)


@pytest.mark.parametrize("label", ["2", "yes", ""])
def test_label_not_zero_or_one(tree, label):
    root, _ = tree
    path = root / S_G1
    path.write_text(
        path.read_text().replace(
            "Suturing_B002_5_14.avi,0", f"Suturing_B002_5_14.avi,{label}"
        )
    )
    with pytest.raises(ValueError, match=r"error_S_G1.csv, line 3: label_err1_nor0 is"):
        _load(root)


def test_label_duplicate_instance(tree):
    root, _ = tree
    _append_row(root, S_G2, [9, "/x/Suturing_B001_1_10.avi", 0])  # also in G1
    with pytest.raises(
        ValueError, match=r"Duplicate .*Suturing_B001 frames 1..10.*G1.*G2"
    ):
        _load(root)


def test_label_overlapping_instances(tree):
    root, _ = tree
    _append_row(root, S_G2, [9, "/x/Suturing_B001_8_10.avi", 0])
    with pytest.raises(ValueError, match=r"Overlapping .*Suturing_B001.*1..10.*8..10"):
        _load(root)


def test_label_instances_sharing_a_frame_overlap(tree):
    # Frames are 1-based inclusive: 50..50 shares frame 50 with 15..50.
    root, _ = tree
    _append_row(root, S_G1, [9, "/x/Suturing_B002_50_50.avi", 0])
    match = r"Overlapping .*Suturing_B002: frames 15\.\.50 .* and 50\.\.50"
    with pytest.raises(ValueError, match=match):
        _load(root)


def test_label_task_mismatch(tree):
    root, _ = tree
    _append_row(root, S_G2, [9, "/x/Needle_Passing_B001_50_55.avi", 0])
    with pytest.raises(ValueError, match=r"line 6: .*names task 'Needle_Passing'"):
        _load(root)


def test_label_row_with_more_cells_than_the_header(tree):
    root, _ = tree
    path = root / S_G2
    rows = list(csv.reader(path.open(newline="")))
    before = _load(root).frame
    # Empty cells past the header are harmless; a value there is a shifted row.
    rows[1] += ["", " "]
    _write_csv(path, rows[0], rows[1:])
    pd.testing.assert_frame_equal(_load(root).frame, before)
    rows[2] += ["1"]
    _write_csv(path, rows[0], rows[1:])
    with pytest.raises(ValueError, match=r"line 3: 4 cells, but the header has 3"):
        _load(root)


def test_label_file_without_expected_columns(tree):
    root, _ = tree
    _write_csv(root / S_G1, ["clip", "label"], [["Suturing_B001_1_10.avi", 1]])
    with pytest.raises(
        ValueError, match=r"error_S_G1.csv: expected a header .*'files'"
    ):
        _load(root)


def test_mode_file_instance_not_in_consensus(tree):
    root, _ = tree
    rel = f"{S_SPECIFIC}/error_S_G1_attempts.csv"
    _append_row(root, rel, [9, "/x/Suturing_B002_15_50.avi", 1])  # a G2 instance
    with pytest.raises(
        ValueError, match=r"attempts.csv, line 4: .*not in the consensus"
    ):
        _load(root)


def test_mode_file_unknown_mode(tree):
    root, _ = tree
    rel = f"{S_SPECIFIC}/error_S_G1_wobble.csv"
    _write_csv(root / rel, ["name", "label_err1_nor0"], [["Suturing_B001_1_10.avi", 1]])
    with pytest.raises(ValueError, match=r"unknown error mode 'wobble'"):
        _load(root)


def test_meta_file_bad_skill(tree):
    root, _ = tree
    meta = root / "Suturing" / "meta_file_Suturing.txt"
    meta.write_bytes(meta.read_bytes().replace(b"\tI\t", b"\tX\t"))
    with pytest.raises(ValueError, match=r"meta_file_Suturing.txt, line 2"):
        _load(root)


def test_meta_file_without_a_trial_names_the_file(tree):
    root, _ = tree
    meta = root / "Suturing" / "meta_file_Suturing.txt"
    lines = meta.read_text().splitlines(keepends=True)
    meta.write_text("".join(line for line in lines if "Suturing_B002" not in line))
    with pytest.raises(ValueError, match=r"1 labelled trial\(s\) have no line") as e:
        _load(root)
    assert str(meta) in str(e.value) and "Suturing_B002" in str(e.value)


def test_a_windows_saved_meta_file_and_hidden_files_read_as_the_release(tree):
    root, _ = tree
    expected = _load(root).frame
    meta = root / "Suturing" / "meta_file_Suturing.txt"
    meta.write_bytes(b"\xef\xbb\xbf" + meta.read_bytes())  # Notepad's UTF-8
    folder = root / "Suturing/kinematics/AllGestures"
    (folder / "._Suturing_B001.txt").write_bytes(b"\x00\x05\x16\x07")  # macOS
    pd.testing.assert_frame_equal(_load(root).frame, expected)


def test_upper_case_suffixes_and_label_resource_forks_read_as_the_release(tree):
    root, _ = tree
    expected = _load(root)
    labels = root / "error_labels" / "Consensus_error_labels_suturing"
    # A copy made on Windows: ".CSV" and ".TXT" suffixes.
    (labels / "error_S_G2.csv").rename(labels / "error_S_G2.CSV")
    modes = labels / "Error_specific"
    (modes / "error_S_G1_attempts.csv").rename(modes / "error_S_G1_attempts.Csv")
    folder = root / "Suturing/kinematics/AllGestures"
    (folder / "Suturing_B002.txt").rename(folder / "Suturing_B002.TXT")
    (folder / "Suturing_B001.txt.gz").rename(folder / "Suturing_B001.TXT.GZ")
    # macOS resource forks beside the label files are not labels.
    (labels / "._error_S_G1.csv").write_bytes(b"\x00\x05\x16\x07\xff")
    (modes / "._error_S_G1_attempts.csv").write_bytes(b"\x00\x05\x16\x07")
    got = _load(root)
    pd.testing.assert_frame_equal(got.frame, expected.frame)
    assert got.frame["gesture"].eq("G2").sum() == 3


def test_a_meta_line_of_another_tasks_trial_is_refused(tree):
    root, _ = tree
    meta = root / "Needle_Passing" / "meta_file_Needle_Passing.txt"
    # Merged over the tasks, it would have replaced Suturing_B001's own level.
    meta.write_bytes(
        meta.read_bytes() + b"Suturing_B001\t\tE\t8\t\t1\t1\t1\t2\t1\t2\r\n"
    )
    with pytest.raises(ValueError, match=r"line 2: trial 'Suturing_B001' is not a "):
        _load(root)


def test_a_label_file_with_only_a_header_is_refused(tree):
    root, _ = tree
    labels = root / "error_labels" / "Consensus_error_labels_needle_passing"
    (labels / "error_NP_G1.csv").write_text("name,label_err1_nor0\r\n")
    for path in (labels / "Error_specific").glob("G1_*"):
        path.unlink()
    with pytest.raises(ValueError, match=r"error_NP_G1.csv: .*no label row"):
        _load(root)


def test_a_label_header_with_both_clip_columns_is_refused(tree):
    root, _ = tree
    path = root / "error_labels" / "Consensus_error_labels_suturing" / "error_S_G1.csv"
    rows = path.read_text().splitlines()
    rows[0] += ",name"
    rows[1:] = [row + ",Suturing_B001_1_2.avi" for row in rows[1:]]
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(ValueError, match=r"both clip columns \['files', 'name'\]"):
        _load(root)


def test_the_missing_kinematics_warning_points_at_the_caller(tree):
    root, _ = tree
    with pytest.warns(MissingKinematicsWarning) as record:
        load_jigsaws(root, cache=False)
    assert record[0].filename == __file__


def test_a_misnamed_kinematics_file_is_named_in_the_warning(tree):
    root, _ = tree
    folder = root / "Suturing/kinematics/AllGestures"
    (folder / "Suturing_B001.txt.gz").rename(folder / "Suturing_B001.gz")
    with pytest.warns(MissingKinematicsWarning, match=r"Suturing_B001 \(") as record:
        load_jigsaws(root, cache=False)
    message = str(record[0].message)
    assert "holds ['Suturing_B001.gz'], not read" in message


# --------------------------------------------------------------------- cache


def test_cache_is_used_and_invalidated(tree, tmp_path):
    root, kin = tree
    cache = tmp_path / "cache"
    first = _load(root, cache=cache)
    entries = sorted(cache.glob("*.npy"))
    assert len(entries) == 3
    second = _load(root, cache=cache)
    for name in kin:
        np.testing.assert_array_equal(first.trials[name], second.trials[name])
    # Change a file (size and mtime move): its entry must not be reused.
    path = root / "Suturing/kinematics/AllGestures/Suturing_B002.txt"
    changed = kin["Suturing_B002"].copy()
    changed[0, 0] = 0.5
    _write_kinematics(path, changed)
    os.utime(path, ns=(1, 1))
    third = _load(root, cache=cache)
    np.testing.assert_array_equal(third.trials["Suturing_B002"], changed)


def test_cache_default_location_from_environment(tree, tmp_path, monkeypatch):
    root, _ = tree
    monkeypatch.setenv("SKSIAM_CACHE", str(tmp_path / "c"))
    _load(root, cache=True)
    assert len(list((tmp_path / "c").rglob("*.npy"))) == 3


def test_unwritable_cache_is_ignored(tree, tmp_path):
    root, kin = tree
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("a file where the cache folder would be")
    bunch = _load(root, cache=blocker / "cache")
    np.testing.assert_array_equal(bunch.trials["Suturing_B001"], kin["Suturing_B001"])


def test_damaged_cache_entry_is_ignored(tree, tmp_path):
    root, kin = tree
    cache = tmp_path / "cache"
    _load(root, cache=cache)
    for entry in cache.glob("*.npy"):
        entry.write_bytes(b"garbage")
    bunch = _load(root, cache=cache)
    np.testing.assert_array_equal(bunch.trials["Suturing_B001"], kin["Suturing_B001"])


# ------------------------------------------------------------ the real copy

# Table I of Li et al. (2022), "Data" rows (README of the data copy):
# instances / erroneous per task and gesture, counting Suturing_G001.
TABLE_I = {
    ("Suturing", "G1"): (29, 8),
    ("Suturing", "G2"): (166, 22),
    ("Suturing", "G3"): (164, 82),
    ("Suturing", "G4"): (119, 71),
    ("Suturing", "G6"): (163, 121),
    ("Needle_Passing", "G1"): (30, 11),
    ("Needle_Passing", "G2"): (117, 55),
    ("Needle_Passing", "G3"): (111, 17),
    ("Needle_Passing", "G4"): (83, 23),
    ("Needle_Passing", "G6"): (112, 46),
}


@pytest.fixture(scope="module")
def real(data_home):
    # One load for all tests (about 1.5 s). With the draft: drafts only fill
    # error_needle_curve (the fake-tree tests check they are off by default).
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        bunch = load_jigsaws(data_home, include_drafts=True, cache=False)
    return bunch, record


def test_real_counts_equal_table_i(real):
    bunch, _ = real
    table = summarize(bunch)
    for key, (n, n_err) in TABLE_I.items():
        assert tuple(table.loc[key, ["instances", "erroneous"]]) == (n, n_err), key
    totals = {
        task: tuple(
            table.loc[[k for k in TABLE_I if k[0] == task]].sum()[
                ["instances", "erroneous"]
            ]
        )
        for task in ("Suturing", "Needle_Passing")
    }
    assert totals == {"Suturing": (641, 304), "Needle_Passing": (453, 152)}
    # The frame holds those minus the rows of the trial without kinematics.
    in_table = bunch.frame.set_index(["task", "gesture"]).index.isin(list(TABLE_I))
    n_missing = (
        bunch.missing.set_index(["task", "gesture"]).index.isin(list(TABLE_I)).sum()
    )
    assert in_table.sum() + n_missing == 1094


def test_real_missing_trial_warning(real):
    bunch, record = real
    ours = [w for w in record if issubclass(w.category, MissingKinematicsWarning)]
    assert len(ours) == 1
    assert "Suturing_G001" in str(ours[0].message)
    n = len(bunch.missing)
    assert n > 0 and f"{n} labelled gesture instances" in str(ours[0].message)
    assert set(bunch.missing.trial) == {"Suturing_G001"}
    assert "Suturing_G001" not in bunch.trials
    assert len(bunch.trials) == 66


def test_real_columns_dtypes_and_shapes(real, data_home):
    bunch, _ = real
    frame = bunch.frame
    assert_frame_layout(frame)
    assert set(frame.supertrial) == {1, 2, 3, 4, 5}
    assert set(frame.error) == {0, 1}
    assert set(frame.skill) == {"N", "I", "E"}
    assert set(frame.task) == {"Suturing", "Needle_Passing"}
    lengths = frame.kinematics.map(len)
    assert (lengths == frame.end - frame.start + 1).all()
    assert frame.kinematics.map(
        lambda a: a.shape[1] == N_COLS and a.dtype == np.float64
    ).all()
    keys = list(zip(frame.task, frame.trial, frame.start, strict=True))
    assert keys == sorted(keys)
    # Skill levels as in the meta files.
    meta = {}
    for task in ("Suturing", "Needle_Passing"):
        for line in (
            (data_home / task / f"meta_file_{task}.txt").read_text().splitlines()
        ):
            if line.split():
                meta[line.split()[0]] = line.split()[1]
    assert (frame.skill == frame.trial.map(meta)).all()


def test_real_kinematics_equal_an_independent_parse(real, data_home):
    bunch, _ = real
    frame = bunch.frame
    for trial in ("Suturing_B001", "Needle_Passing_I005", "Suturing_H003"):
        task = trial.rsplit("_", 1)[0]
        path = data_home / task / "kinematics" / "AllGestures" / f"{trial}.txt.gz"
        expected = np.loadtxt(path, dtype=np.float64)
        np.testing.assert_array_equal(bunch.trials[trial], expected)
        for row in frame[frame.trial == trial].itertuples():
            np.testing.assert_array_equal(
                row.kinematics, expected[row.start - 1 : row.end]
            )


def _independent_labels(path):
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    style = "files" if "files" in table else "name"
    clip = table[style]
    m = clip.str.extract(r"(Suturing|Needle_?Passing)_(\w\d{3})_(\d+)_(\d+)\.avi$")
    trial = m[0].str.replace("NeedlePassing", "Needle_Passing") + "_" + m[1]
    labels = pd.DataFrame(
        {"trial": trial, "start": m[2].astype(int), "label": table["label_err1_nor0"]}
    )
    return labels, style


MODE_OF_FILE = {
    "attempts": "error_multiple_attempts",
    "outofview": "error_out_of_view",
    "needledrop": "error_needle_drop",
    "position": "error_needle_position",
    "needle_position": "error_needle_position",
}


def test_real_every_label_file_is_reflected(real, data_home):
    """Each consensus and Error_specific file (both column styles, both Needle
    Passing spellings) agrees row for row with the frame."""
    bunch, _ = real
    rows = pd.concat([bunch.frame.drop(columns="kinematics"), bunch.missing])
    rows = rows.set_index(["trial", "start"])
    seen_styles = set()
    for path in sorted((data_home / "error_labels").rglob("*.csv")):
        if path.stem.endswith("_DRAFT"):
            continue
        gesture = re.search(r"G\d+", path.stem)[0]
        labels, style = _independent_labels(path)
        seen_styles.add(style)
        got = rows.loc[list(zip(labels.trial, labels.start, strict=True))]
        assert (got.gesture == gesture).all(), path
        if path.parent.name == "Error_specific":
            mode = MODE_OF_FILE[path.stem.split(gesture + "_", 1)[1].lower()]
            assert (
                got[mode].astype(int).to_numpy() == labels.label.astype(int)
            ).all(), path
            # Instances the file omits are <NA>.
            same_g = rows[(rows.gesture == gesture) & (rows.task == got.task.iloc[0])]
            absent = ~same_g.index.isin(got.index)
            assert same_g.loc[absent, mode].isna().all(), path
        else:
            assert (got.error.to_numpy() == labels.label.astype(int)).all(), path
    assert seen_styles == {"files", "name"}
    # Modes are NA only where no file speaks: e.g. Suturing has no needle drop
    # labels for G1, Needle Passing no multiple-attempts labels at all.
    np_rows = rows[rows.task == "Needle_Passing"]
    assert np_rows.error_multiple_attempts.isna().all()
    assert rows.error_needle_curve[rows.gesture != "G3"].isna().all()


def test_real_draft_file(real, data_home):
    bunch, _ = real
    path = data_home / "error_labels/Consensus_error_labels_suturing/Error_specific"
    labels, _ = _independent_labels(path / "error_S_G3_curve_DRAFT.csv")
    labels = labels[labels.trial != "Suturing_G001"]
    got = bunch.frame.set_index(["trial", "start"]).loc[
        list(zip(labels.trial, labels.start, strict=True)), "error_needle_curve"
    ]
    expected = pd.to_numeric(labels.label.where(labels.label != "")).astype("Int8")
    assert got.isna().sum() == expected.isna().sum() > 0
    assert (got.fillna(-1).to_numpy() == expected.fillna(-1).to_numpy()).all()
    assert "drafts included" in bunch.DESCR


def test_summarize_orders_gestures_naturally():
    frame = pd.DataFrame(
        {
            "task": ["T", "T", "T", "A"],
            "gesture": ["G10", "G2", "G2", "G1"],
            "error": [1, 0, 1, 0],
        }
    )
    table = summarize(frame)
    assert table.index.tolist() == [("A", "G1"), ("T", "G2"), ("T", "G10")]
    assert table["instances"].tolist() == [1, 2, 1]
    assert table["erroneous"].tolist() == [0, 1, 1]
