"""Writers of tiny hand-made JIGSAWS trees for the dataset and CLI tests, and
the frame layout the tests of both loaders expect."""

import csv
import gzip
from pathlib import Path

import numpy as np

from sksiam.datasets import ERROR_MODES
from sksiam.utils import KINEMATICS_FEATURE_NAMES

N_COLS = len(KINEMATICS_FEATURE_NAMES)
#: The columns of ``bunch.frame``, spelt out as documented.
FRAME_COLUMNS = [
    "trial",
    "task",
    "surgeon",
    "supertrial",
    "skill",
    "gesture",
    "start",
    "end",
    "error",
    *ERROR_MODES,
    "kinematics",
]


def assert_frame_layout(frame):
    """``bunch.frame`` has the documented columns, in order, and dtypes."""
    assert list(frame.columns) == FRAME_COLUMNS
    for col in ("supertrial", "start", "end", "error"):
        assert frame[col].dtype == np.int64
    for col in ERROR_MODES:
        assert frame[col].dtype == "Int8"


def _jigsaws_text(values):
    """Format like the official files: 8 decimals, right-aligned in 16 chars."""
    lines = ["".join(f"{v:16.8f}" for v in row)[1:] for row in values]
    return "\n".join(lines) + "\n"


def _write_kinematics(path, values, *, fmt="jigsaws"):
    text = _jigsaws_text(values) if fmt == "jigsaws" else fmt(values)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.name.endswith(".gz"):
        path.write_bytes(gzip.compress(text.encode()))
    else:
        path.write_text(text)


def _write_csv(path, header, rows, *, crlf=False):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\r\n" if crlf else "\n")
        writer.writerow(header)
        writer.writerows(rows)


def _suturing_rows(clips):
    """Suturing style: unnamed index, absolute 'files' paths."""
    return [
        [i, f"/home/student/Gesture_Clips/Suturing/G/{clip}.avi", label]
        for i, (clip, label) in enumerate(clips)
    ]


def build_tree(root, seed=0):
    """A tiny valid JIGSAWS tree; returns {trial: written kinematics}."""
    rng = np.random.default_rng(seed)
    root = Path(root)
    kin = {
        "Suturing_B001": rng.uniform(-1, 1, (60, N_COLS)).round(6),
        "Suturing_B002": rng.uniform(-1, 1, (50, N_COLS)).round(6),
        "Needle_Passing_B001": rng.uniform(-1, 1, (45, N_COLS)).round(6),
    }
    kdir = "kinematics/AllGestures"
    _write_kinematics(
        root / "Suturing" / kdir / "Suturing_B001.txt.gz", kin["Suturing_B001"]
    )
    _write_kinematics(
        root / "Suturing" / kdir / "Suturing_B002.txt", kin["Suturing_B002"]
    )
    _write_kinematics(
        root / "Needle_Passing" / kdir / "Needle_Passing_B001.txt",
        kin["Needle_Passing_B001"],
    )
    # Meta files: tab separated with empty fields and CRLF, as the official ones.
    (root / "Suturing" / "meta_file_Suturing.txt").write_bytes(
        b"Suturing_B001\t\tN\t13\t\t3\t2\t1\t2\t2\t3\r\n"
        b"Suturing_B002\t\tI\t17\t\t4\t2\t2\t3\t3\t3\r\n"
        b"Suturing_C001\t\tE\t20\t\t4\t2\t2\t3\t3\t3\r\n\r\n"
    )
    (root / "Needle_Passing" / "meta_file_Needle_Passing.txt").write_bytes(
        b"Needle_Passing_B001\t\tE\t8\t\t1\t1\t1\t2\t1\t2\r\n"
    )
    s = root / "error_labels" / "Consensus_error_labels_suturing"
    g1 = [
        ("Suturing_B001_1_10", 1),
        ("Suturing_B002_5_14", 0),
        ("Suturing_C001_3_9", 1),
    ]
    g2 = [
        ("Suturing_B001_11_30", 0),
        ("Suturing_B001_31_60", 1),
        ("Suturing_B002_15_50", 1),
        ("Suturing_C001_10_40", 0),
    ]
    header = ["", "files", "label_err1_nor0"]
    _write_csv(s / "error_S_G1.csv", header, _suturing_rows(g1))
    _write_csv(s / "error_S_G2.csv", header, _suturing_rows(g2))
    _write_csv(
        s / "Error_specific" / "error_S_G1_attempts.csv",
        header,
        _suturing_rows([("Suturing_B001_1_10", 1), ("Suturing_B002_5_14", 0)]),
    )
    _write_csv(
        s / "Error_specific" / "error_S_G2_outofview.csv",
        header,
        _suturing_rows([(c, 0) for c, _ in g2[:3]]),
    )
    # A draft with trailing empty columns and an empty label cell.
    _write_csv(
        s / "Error_specific" / "error_S_G2_curve_DRAFT.csv",
        [*header, "", ""],
        [
            [0, "/x/Suturing_B001_11_30.avi", "", "", ""],
            [1, "/x/Suturing_B001_31_60.avi", "1", "1", ""],
            [2, "/x/Suturing_B002_15_50.avi", "0", "", "0"],
        ],
    )
    n = root / "error_labels" / "Consensus_error_labels_needle_passing"
    _write_csv(
        n / "error_NP_G1.csv",
        ["name", "label_err1_nor0"],
        [["Needle_Passing_B001_2_20.avi", 1], ["NeedlePassing_B001_21_45.avi", 0]],
        crlf=True,
    )
    _write_csv(
        n / "Error_specific" / "G1_Needledrop.csv",
        ["name", "label_err1_nor0"],
        [["NeedlePassing_B001_2_20.avi", 0], ["NeedlePassing_B001_21_45.avi", 1]],
        crlf=True,
    )
    return kin
