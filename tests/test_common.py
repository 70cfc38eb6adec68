"""scikit-learn's common estimator checks on every sksiam estimator (tiny settings).

sklearn's checks pass 2-D numeric arrays. Window consumers read them as one
single-channel window per row; transformers read them as one sequence whose rows
are frames (see each class's docstring).
"""

import pytest
from _settings import (
    CHECKS_CNN,
    CHECKS_GESTURE_ENCODERS,
    CHECKS_INCEPTION,
    CHECKS_LSTM,
    CHECKS_RESNET,
    CHECKS_SIAMESE,
    CHECKS_TRAINING,
    public_estimator_classes,
)
from sklearn.base import clone
from sklearn.utils.estimator_checks import (
    check_global_output_transform_pandas,
    check_set_output_transform,
    check_set_output_transform_pandas,
    parametrize_with_checks,
)

from sksiam.classification import (
    CNNClassifier,
    GestureClassifier,
    InceptionTimeClassifier,
    LSTMClassifier,
    ResNetClassifier,
    SiameseVotingClassifier,
    TrivialWindowClassifier,
    WindowClassifier,
)
from sksiam.compose import (
    CrossFitScores,
    GestureRouter,
    WindowStackingClassifier,
    WindowThresholdClassifierCV,
    WindowVotingClassifier,
)
from sksiam.transformations import (
    ChannelStandardScaler,
    Downsample,
    EulerFeatures,
    InstanceHistory,
    RocketFeatures,
    SlidingWindows,
    WindowContext,
    WindowStatistics,
)

TINY_CNN = CNNClassifier(**CHECKS_CNN)
TINY_LSTM = LSTMClassifier(**CHECKS_LSTM)
TINY_SIAMESE = SiameseVotingClassifier(**CHECKS_SIAMESE)
TINY_GESTURE_CNN = GestureClassifier(
    **CHECKS_GESTURE_ENCODERS["cnn"], **CHECKS_TRAINING
)
TINY_GESTURE_LSTM = GestureClassifier(
    network="lstm", **CHECKS_GESTURE_ENCODERS["lstm"], **CHECKS_TRAINING
)

ESTIMATORS = [
    WindowClassifier(),
    WindowClassifier(features="summary", aggregate="majority"),
    TrivialWindowClassifier(),
    TrivialWindowClassifier(strategy="majority"),
    TrivialWindowClassifier(strategy="all_erroneous"),
    TINY_CNN,
    TINY_LSTM,
    ResNetClassifier(**CHECKS_RESNET),
    InceptionTimeClassifier(**CHECKS_INCEPTION),
    TINY_SIAMESE,
    # The default sizes: the checks' narrow arrays meet the one short-window error.
    SiameseVotingClassifier(),
    TINY_GESTURE_CNN,
    TINY_GESTURE_LSTM,
    # by=None is the G*T* setup: one model, so plain arrays (what the checks pass) work.
    GestureRouter(WindowClassifier(), by=None),
    # The checks' arrays have no supertrial column: 3-fold instead of LOSO.
    WindowThresholdClassifierCV(WindowClassifier(), cv=3, thresholds=10),
    WindowVotingClassifier(
        [("lr", WindowClassifier()), ("prior", TrivialWindowClassifier())],
        weights=[2, 1],
    ),
    # cv=3: the checks' data has no supertrial column for the default cv.
    WindowStackingClassifier(
        [("lr", WindowClassifier()), ("summary", WindowClassifier(features="summary"))],
        cv=3,
    ),
    EulerFeatures(),
    Downsample(),
    SlidingWindows(window=3, stride=2),
    ChannelStandardScaler(),
    WindowContext(),
    WindowStatistics(),
    InstanceHistory(),
    RocketFeatures(num_kernels=84, random_state=0),
    # cv=3: the checks' data has no supertrial column for the default cv.
    CrossFitScores(WindowClassifier(), cv=3),
]

# A 2-D array is one sequence of frames for these transformers: fewer output rows
# (frames or windows) than input rows is their purpose, and frames of one sequence
# are not independent samples, so row-subset and row-order invariance do not hold.
_SEQUENCE_TRANSFORMER = {
    "check_transformer_general": "one sequence gives fewer frames/windows than rows",
    "check_transformer_data_not_an_array": "one sequence gives fewer frames/windows",
    "check_methods_subset_invariance": "frames of one sequence are not independent",
    "check_methods_sample_order_invariance": "frames of one sequence are ordered",
}

# Checks that fit on their own small random arrays: both EulerFeatures and the
# default Siamese classifier fail each of them (and a few more of their kind).
_FITTING_CHECKS = [
    "check_dict_unchanged",
    "check_dont_overwrite_parameters",
    "check_dtype_object",
    "check_estimators_dtypes",
    "check_estimators_fit_returns_self",
    "check_estimators_nan_inf",
    "check_estimators_overwrite_params",
    "check_estimators_pickle",
    "check_f_contiguous_array_estimator",
    "check_fit2d_predict1d",
    "check_fit_check_is_fitted",
    "check_fit_idempotent",
    "check_fit_score_takes_y",
    "check_methods_sample_order_invariance",
    "check_methods_subset_invariance",
    "check_n_features_in",
    "check_n_features_in_after_fitting",
    "check_pipeline_consistency",
    "check_positive_only_tag_during_fit",
    "check_readonly_memmap_input",
]

# EulerFeatures needs the 76 JIGSAWS columns (four 19-column manipulator blocks);
# the checks' random data has 1-10 columns, so every check that fits on it meets
# the column-count error first. tests/transformations/test_euler.py runs the core
# checks on properly shaped 76-column data instead.
_NEEDS_76_COLUMNS = "the checks' random data lacks the 76 JIGSAWS columns"
_EULER = {
    name: _NEEDS_76_COLUMNS
    for name in [
        *_FITTING_CHECKS,
        "check_fit2d_1sample",
        "check_transformer_data_not_an_array",
        "check_transformer_general",
        "check_transformer_preserve_dtypes",
    ]
}


# The detectors whose fit needs the erroneous class of a binary y (pos_weight, the
# Siamese normal references) refuse labels without pos_label, as TrivialWindow-
# Classifier(strategy="all_erroneous") does.
_NO_POS_LABEL = {
    "check_classifiers_classes": (
        "labels 'one'/'two' do not contain pos_label=1; fit refuses them with an "
        "error naming pos_label (pass pos_label='two')"
    )
}
_NEEDS_POS_LABEL = (
    "CNNClassifier",
    "LSTMClassifier",
    "ResNetClassifier",
    "InceptionTimeClassifier",
    "SiameseVotingClassifier",
)

# The default CNN encoder (two blocks, kernel_size=5, pool=2) needs windows of at
# least 16 samples; the checks' arrays have 1-10 columns (one window of 1-10
# samples per row), so every check that fits meets fit's one documented
# ValueError ("Windows of length 2 are too short ... at least 16 samples").
_SHORT_WINDOWS = "the checks' windows (1-10 samples) are shorter than 16"
_DEFAULT_SIAMESE = {
    name: _SHORT_WINDOWS
    for name in [
        *_FITTING_CHECKS,
        "check_classifier_data_not_an_array",
        "check_classifiers_train",
        "check_fit2d_1feature",
        "check_supervised_y_2d",
    ]
}


def _expected_failed_checks(estimator):
    name = type(estimator).__name__
    if name == "SiameseVotingClassifier" and estimator.kernel_size == 5:
        return {**_DEFAULT_SIAMESE, **_NO_POS_LABEL}
    if name in _NEEDS_POS_LABEL:
        return _NO_POS_LABEL
    if name == "EulerFeatures":
        return _EULER
    if name in ("Downsample", "SlidingWindows"):
        return _SEQUENCE_TRANSFORMER
    if name == "TrivialWindowClassifier" and estimator.strategy == "all_erroneous":
        return {
            "check_classifiers_classes": (
                "labels 'one'/'two' do not contain pos_label=1; fit refuses them on "
                "purpose, like DummyClassifier(strategy='constant')"
            )
        }
    if name == "WindowThresholdClassifierCV":
        return {
            "check_classifiers_train": (
                "predict applies the tuned threshold, not the argmax of "
                "predict_proba the check compares it with (as for sklearn's "
                "TunedThresholdClassifierCV)"
            ),
            "check_classifiers_classes": (
                "labels 'one'/'two' do not contain the window F1's pos_label=1; "
                "pass make_window_scorer('f1', pos_label=...) for such labels"
            ),
        }
    return {}


# Strict: an expected failure that starts to pass fails the run, so that its
# entry above is removed rather than left to hide a regression.
@parametrize_with_checks(
    ESTIMATORS, expected_failed_checks=_expected_failed_checks, xfail_strict=True
)
def test_sklearn_compatible(estimator, check):
    name = getattr(check, "func", check).__name__
    reason = _MAY_FAIL.get((type(estimator).__name__, name))
    if reason is None:
        check(estimator)
        return
    try:
        check(estimator)
    except AssertionError as exc:
        first = next((line for line in str(exc).splitlines() if line.strip()), "")
        pytest.xfail(f"{reason}: {first.strip()}")


# Failures that come and go between runs, so not strict expected failures:
# float32 round-off differs with the arrays' memory alignment.
_MAY_FAIL = {
    ("WindowThresholdClassifierCV", "check_methods_sample_order_invariance"): (
        "WindowClassifier's float32 probabilities move by ~1e-7 with row order "
        "in some runs; the check's binary y (this classifier is binary-only) "
        "shows it, its 3-class y for WindowClassifier alone does not"
    ),
}


def test_every_public_estimator_is_checked():
    public = public_estimator_classes()
    assert "WindowClassifier" in public and "SlidingWindows" in public
    checked = {type(est) for est in ESTIMATORS}
    missing = sorted(name for name, cls in public.items() if cls not in checked)
    assert not missing, (
        f"estimators exported by sksiam but absent from tests/test_common.py's "
        f"ESTIMATORS table: {missing}; add them (tiny settings from tests/_settings)"
    )


# sklearn runs its set_output checks outside parametrize_with_checks.
_SET_OUTPUT_CHECKS = [
    check_set_output_transform,
    check_set_output_transform_pandas,
    check_global_output_transform_pandas,
]
_SET_OUTPUT_XFAIL = {
    "EulerFeatures": _NEEDS_76_COLUMNS,
    "Downsample": "one sequence gives fewer frames than the input index has rows",
    "SlidingWindows": "one sequence gives a window stack, which is no table",
}


def _set_output_cases():
    for est in ESTIMATORS:
        if not hasattr(est, "transform"):
            continue
        name = type(est).__name__
        for check in _SET_OUTPUT_CHECKS:
            reason = _SET_OUTPUT_XFAIL.get(name)
            pandas = check is not check_set_output_transform
            marks = (
                [pytest.mark.xfail(reason=reason, strict=True)]
                if reason and (pandas or name == "EulerFeatures")
                else []
            )
            yield pytest.param(est, check, id=f"{name}-{check.__name__}", marks=marks)


@pytest.mark.parametrize("transformer, check", list(_set_output_cases()))
def test_set_output_checks(transformer, check):
    check(type(transformer).__name__, clone(transformer))
