"""The bad-input matrix: cases not already covered by the per-module tests.

docs/bad_input.rst lists every case with the test that proves its behaviour;
the cases already tested next to their module (the JIGSAWS label files, the
rotation check, the router's key policies, model files, ...) are referenced
there, and the remaining ones are here. Each asserts a clear error (what,
where, what was expected) or a documented, warned fallback.
"""

import gzip
import importlib.util
import re
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _settings import CNN_ENCODER, TINY_CNN, TINY_LSTM, TINY_SIAMESE, short_windows
from sklearn.base import clone
from sklearn.exceptions import FitFailedWarning, InconsistentVersionWarning
from sklearn.model_selection import cross_val_score
from sklearn.pipeline import make_pipeline

from sksiam.classification import (
    CNNClassifier,
    LSTMClassifier,
    SiameseVotingClassifier,
    TrivialWindowClassifier,
    WindowClassifier,
)
from sksiam.compose import GestureRouter, UnknownKeyWarning
from sksiam.datasets import MissingKinematicsWarning, load_jigsaws
from sksiam.model_selection import LeaveOneSupertrialOut
from sksiam.transformations import (
    Downsample,
    EulerFeatures,
    SlidingWindows,
)


def _import_tree_writer():
    # tests/datasets/_jigsaws_tree.py writes tiny JIGSAWS trees; load it by path
    # (tests/ is not a package).
    path = Path(__file__).parent / "datasets" / "_jigsaws_tree.py"
    spec = importlib.util.spec_from_file_location("_bad_input_jigsaws_tree", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


build_tree = _import_tree_writer().build_tree

KINEMATICS_FILE = "Suturing/kinematics/AllGestures/Suturing_B002.txt"

DETECTORS = {
    "window": WindowClassifier(),
    "trivial": TrivialWindowClassifier(),
    "cnn": CNNClassifier(**TINY_CNN),
    "lstm": LSTMClassifier(**TINY_LSTM),
    "siamese": SiameseVotingClassifier(**CNN_ENCODER, **TINY_SIAMESE),
    "router": GestureRouter(WindowClassifier(), by="gesture"),
}


def _load(root, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MissingKinematicsWarning)
        return load_jigsaws(root, cache=False, **kwargs)


@pytest.fixture
def tree(tmp_path):
    root = tmp_path / "JIGSAWS"
    build_tree(root)
    return root


@pytest.fixture(scope="module")
def fitted(synthetic_windows):
    """Every detector, fitted on the same window stacks."""
    Xw, y = synthetic_windows
    return {name: clone(est).fit(Xw, y) for name, est in DETECTORS.items()}


def _with_row(X, i, array):
    X = X.copy()
    X["kinematics"] = X["kinematics"].astype(object)
    X.at[X.index[i], "kinematics"] = array
    return X


# --------------------------------------------------------------- loading


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "NaN"])
def test_load_non_finite_kinematics_names_file_line_and_column(tree, value):
    path = tree / KINEMATICS_FILE
    lines = path.read_text().splitlines()
    fields = lines[3].split()
    fields[4] = value
    lines[3] = " ".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        ValueError,
        match=rf"Suturing_B002.txt, line 4, column 5: non-finite value '{value}'",
    ):
        _load(tree)


# Values that Python's float() or str.split() would read and the file parsers
# do not: (the bad value from columns 5 and 6, how many columns it takes, why).
NOT_PLAIN = {
    "underscore": (lambda a, b: "1_000.5", 1, "it holds an underscore"),
    "no-break space after a value": (
        lambda a, b: f"{a}\u00a0",
        1,
        "it holds U+00A0 (NO-BREAK SPACE)",
    ),
    "no-break space as the separator": (
        lambda a, b: f"{a}\u00a0{b}",
        2,
        "it holds U+00A0 (NO-BREAK SPACE)",
    ),
    "form feed as the separator": (
        lambda a, b: f"{a}\x0c{b}",
        2,
        "it holds U+000C (a control character)",
    ),
    "other digits": (
        lambda a, b: "\u0661.5",
        1,
        "it holds U+0661 (ARABIC-INDIC DIGIT ONE)",
    ),
    # Not a number to float() either, but a locale's habit worth naming.
    "decimal comma": (
        lambda a, b: a.replace(".", ","),
        1,
        "it holds a decimal comma (numbers are read with a decimal point, as 1.5)",
    ),
}


@pytest.mark.parametrize("case", sorted(NOT_PLAIN))
def test_load_value_only_python_reads_names_file_line_and_column(tree, case):
    # They were "could not be parsed as kinematics", without the line.
    make, taken, why = NOT_PLAIN[case]
    path = tree / "Suturing/kinematics/AllGestures/Suturing_B001.txt.gz"
    lines = gzip.decompress(path.read_bytes()).decode().splitlines()
    fields = lines[3].split()
    bad = make(fields[4], fields[5])
    fields[4 : 4 + taken] = [bad]
    lines[3] = " ".join(fields)
    path.write_bytes(gzip.compress(("\n".join(lines) + "\n").encode()))
    message = f"Suturing_B001.txt.gz, line 4, column 5: {bad!r} is not a number: {why}"
    with pytest.raises(ValueError, match=re.escape(message)):
        _load(tree)


def test_load_bad_value_after_a_byte_order_mark_is_named_on_its_line(tree):
    # A file that starts with a UTF-8 byte-order mark loads; a bad value
    # further down was blamed on the mark: "line 1, column 1: '\ufeff' ...".
    path = tree / "Suturing/kinematics/AllGestures/Suturing_B001.txt.gz"
    lines = gzip.decompress(path.read_bytes()).decode().splitlines()
    plain = _load(tree).frame

    def write(lines):
        text = "\ufeff" + "\n".join(lines) + "\n"
        path.write_bytes(gzip.compress(text.encode()))

    write(lines)
    pd.testing.assert_frame_equal(_load(tree).frame, plain)
    fields = lines[3].split()
    fields[4] = "abc"
    lines[3] = " ".join(fields)
    write(lines)
    message = "Suturing_B001.txt.gz, line 4, column 5: 'abc' is not a number."
    with pytest.raises(ValueError, match=re.escape(message)):
        _load(tree)


def test_load_empty_kinematics_file(tree):
    (tree / KINEMATICS_FILE).write_text("")
    with pytest.raises(ValueError, match=r"Suturing_B002.txt: .*holds no data line"):
        _load(tree)


def test_load_gesture_without_data_in_the_requested_task(tree):
    # G2 exists in Suturing only; the tiny Needle_Passing trial has G1 only.
    with pytest.raises(
        ValueError,
        match=r"No labelled instance of gesture\(s\) \['G2'\] in tasks "
        r"\['Needle_Passing'\]; valid gestures: \['G1'\]",
    ):
        _load(tree, tasks="Needle_Passing", gestures=["G2"])


def test_load_keeps_every_labelled_instance(tree):
    """Nothing is dropped silently: the rows, plus bunch.missing, are the labels."""
    bunch = _load(tree)
    # build_tree labels 3 + 4 Suturing and 2 Needle_Passing instances, 2 of them
    # on a trial without kinematics (reported in bunch.missing and a warning).
    assert len(bunch.frame) + len(bunch.missing) == 9
    assert len(bunch.missing) == 2
    with pytest.warns(MissingKinematicsWarning, match="Suturing_C001"):
        load_jigsaws(tree, cache=False)


# ------------------------------------------------------ pipeline: rows in


@pytest.mark.parametrize("stage", ["fit", "predict"])
def test_pipeline_empty_input(stage, synthetic_Xy):
    X, y = synthetic_Xy
    pipe = make_pipeline(*short_windows(), WindowClassifier())
    if stage == "predict":
        pipe.fit(X, y)
        with pytest.raises(ValueError, match="EulerFeatures: X holds no rows"):
            pipe.predict(X.iloc[:0])
    else:
        with pytest.raises(ValueError, match="EulerFeatures: X holds no rows"):
            pipe.fit(X.iloc[:0], y[:0])


@pytest.mark.parametrize("stage", ["fit", "predict"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_pipeline_non_finite_kinematics_names_row_and_frame(stage, value, synthetic_Xy):
    X, y = synthetic_Xy
    k = X["kinematics"].iloc[3].copy()
    k[5, 40] = value  # a PSML column, which EulerFeatures uses
    bad = _with_row(X, 3, k)
    pipe = make_pipeline(*short_windows(), WindowClassifier())
    match = r"EulerFeatures: X row 3 contains NaN or infinity \(first at frame 5\)"
    with pytest.raises(ValueError, match=match):
        if stage == "fit":
            pipe.fit(bad, y)
        else:
            pipe.fit(X, y).predict(bad)


def test_pipeline_non_numeric_row(synthetic_Xy):
    X, y = synthetic_Xy
    bad = _with_row(X, 2, np.full((10, 76), "abc"))
    pipe = make_pipeline(*short_windows(), WindowClassifier()).fit(X, y)
    with pytest.raises(ValueError, match="X: row 2 does not hold a numeric array"):
        pipe.predict(bad)


def test_pipeline_row_without_frames(synthetic_Xy):
    X, y = synthetic_Xy
    bad = _with_row(X, 1, np.zeros((0, 76)))
    pipe = make_pipeline(*short_windows(), WindowClassifier()).fit(X, y)
    with pytest.raises(ValueError, match=r"X row 1 holds no frame \(shape \(0, 76\)\)"):
        pipe.predict(bad)


def test_pipeline_label_count_and_missing_labels(synthetic_Xy):
    X, y = synthetic_Xy
    pipe = make_pipeline(*short_windows(), WindowClassifier())
    with pytest.raises(ValueError, match=f"X has {len(y)} rows but y has {len(y) - 1}"):
        pipe.fit(X, y[:-1])
    y_nan = y.astype(float)
    y_nan[0] = np.nan
    with warnings.catch_warnings():
        # scikit-learn's own check casts the NaN on its way to the error.
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(ValueError, match="Input y contains NaN"):
            pipe.fit(X, y_nan)


# ------------------------------------------------------ detectors: windows in


@pytest.mark.parametrize("name", sorted(DETECTORS))
def test_detector_empty_input(name, fitted, synthetic_windows):
    Xw, y = synthetic_windows
    with pytest.raises(ValueError, match="holds no rows|0 sample"):
        clone(DETECTORS[name]).fit(Xw.iloc[:0], y[:0])
    with pytest.raises(ValueError, match="holds no rows"):
        fitted[name].predict(Xw.iloc[:0])


@pytest.mark.parametrize("name", sorted(DETECTORS))
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_detector_non_finite_windows_name_the_row(
    name, value, fitted, synthetic_windows
):
    Xw, y = synthetic_windows
    stack = Xw["kinematics"].iloc[4].copy()
    stack[0, 2, 3] = value
    bad = _with_row(Xw, 4, stack)
    match = r"contains NaN or infinity \(first in row \d+\)"
    with pytest.raises(ValueError, match=match):
        clone(DETECTORS[name]).fit(bad, y)
    with pytest.raises(ValueError, match=match):
        fitted[name].predict(bad)


@pytest.mark.parametrize("name", sorted(DETECTORS))
def test_detector_windows_of_the_wrong_shape(name, fitted, synthetic_Xy):
    X, _ = synthetic_Xy
    model = fitted[name]
    longer = make_pipeline(
        EulerFeatures(), Downsample(2), SlidingWindows(12, 5)
    ).fit_transform(X)
    with pytest.raises(
        ValueError,
        match="windows of length 12, but this model was fitted on windows of length 10",
    ):
        model.predict(longer)
    raw_channels = SlidingWindows(10, 5).fit_transform(X)  # 76 channels, not 26
    with pytest.raises(
        ValueError,
        match="windows with 76 channels, but this model was fitted on "
        "windows with 26 channels",
    ):
        model.predict_proba(raw_channels)
    with pytest.raises(ValueError, match="Put sksiam.transformations.SlidingWindows"):
        model.predict(X)  # sequences, not windows


def test_detector_rows_of_different_window_shapes():
    X = [np.zeros((2, 3, 5)), np.zeros((2, 4, 5))]
    with pytest.raises(ValueError, match=r"different shapes \[\(3, 5\), \(4, 5\)\]"):
        WindowClassifier().fit(X, [0, 1])


@pytest.mark.parametrize("name", ["window", "cnn", "lstm", "siamese"])
def test_detector_one_class_is_a_clear_error(name, synthetic_windows):
    Xw, y = synthetic_windows
    with pytest.raises(ValueError, match=r"(2|two) classes|only one class"):
        clone(DETECTORS[name]).fit(Xw, np.zeros_like(y))


def test_trivial_detector_and_router_fall_back_on_one_class(synthetic_windows):
    """The documented fallbacks: a constant model, with a warning in the router."""
    Xw, y = synthetic_windows
    zeros = np.zeros_like(y)
    trivial = clone(DETECTORS["trivial"]).fit(Xw, zeros)
    assert set(trivial.predict(Xw)) == {0}
    with pytest.warns(UnknownKeyWarning, match="one class only"):
        router = GestureRouter(CNNClassifier(max_epochs=1), by="gesture").fit(Xw, zeros)
    assert set(router.predict(Xw)) == {0}
    with pytest.raises(ValueError, match=r"key 'G1' hold one class only"):
        GestureRouter(WindowClassifier(), single_class="error").fit(Xw, zeros)


def test_cross_validation_fold_with_one_class(synthetic_Xy):
    """A training fold with one class: an error (or NaN with sklearn's warning)."""
    X, y = synthetic_Xy
    y_fold = np.where(X["supertrial"].to_numpy() == 1, 0, y)  # fold 2 trains on 1
    pipe = make_pipeline(*short_windows(), WindowClassifier())
    with pytest.raises(ValueError, match="only one class"):
        cross_val_score(
            pipe, X, y_fold, cv=LeaveOneSupertrialOut(), error_score="raise"
        )
    with pytest.warns(FitFailedWarning):
        scores = cross_val_score(pipe, X, y_fold, cv=LeaveOneSupertrialOut())
    assert np.isnan(scores).sum() == 1
    # The router's documented fallback trains a constant model for that fold.
    routed = make_pipeline(*short_windows(), GestureRouter(WindowClassifier(), by=None))
    with pytest.warns(UnknownKeyWarning, match="one class only"):
        scores = cross_val_score(routed, X, y_fold, cv=LeaveOneSupertrialOut())
    assert np.isfinite(scores).all()


def test_unknown_gesture_at_predict_through_a_pipeline(synthetic_Xy):
    X, y = synthetic_Xy
    seen = (X["gesture"] != "G3").to_numpy()
    pipe = make_pipeline(*short_windows(), GestureRouter(WindowClassifier()))
    pipe.fit(X[seen], y[seen])
    with pytest.raises(ValueError, match=r"key\(s\) \['G3'\] were not seen in fit"):
        pipe.predict(X)
    pipe.set_params(gesturerouter__unknown_key="fallback").fit(X[seen], y[seen])
    with pytest.warns(UnknownKeyWarning, match=r"\['G3'\].*fallback"):
        y_pred = pipe.predict(X)
    assert len(y_pred) == len(X)


def test_pickle_from_another_scikit_learn_version_warns(synthetic_windows):
    """joblib/pickle files: the scikit-learn estimators inside a sksiam model
    warn when unpickled by another scikit-learn version (nothing checks the
    sksiam version of a joblib file; sksiam.io files are checked)."""
    Xw, y = synthetic_windows
    inner = WindowClassifier().fit(Xw, y).estimator_
    state = inner.__getstate__()
    state["_sklearn_version"] = "0.1"
    restored = type(inner).__new__(type(inner))
    with pytest.warns(InconsistentVersionWarning, match="from version 0.1"):
        restored.__setstate__(state)


def test_unfitted_models_say_so(synthetic_Xy):
    X, _ = synthetic_Xy
    from sklearn.exceptions import NotFittedError

    for est in [*DETECTORS.values(), *short_windows()]:
        method = est.transform if hasattr(est, "transform") else est.predict
        with pytest.raises(NotFittedError):
            method(X)


def test_dataframe_without_kinematics(synthetic_Xy):
    X, y = synthetic_Xy
    pipe = make_pipeline(*short_windows(), WindowClassifier()).fit(X, y)
    with pytest.raises(ValueError, match="without a 'kinematics' column"):
        pipe.predict(pd.DataFrame({"gesture": ["G1"], "kin": [np.zeros((5, 76))]}))


def test_bad_input_table_names_existing_tests():
    """Every ``file::test`` on docs/bad_input.rst is a test that exists."""
    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "bad_input.rst").read_text(encoding="utf-8")
    refs = re.findall(r"``(tests/[\w/]+\.py)::(\w+)``", text)
    assert len(refs) > 50
    missing = [
        f"{path}::{name}"
        for path, name in refs
        if not (root / path).is_file()
        or not re.search(
            rf"^def {name}\(", (root / path).read_text(encoding="utf-8"), re.M
        )
    ]
    assert not missing, f"docs/bad_input.rst names tests that do not exist: {missing}"
