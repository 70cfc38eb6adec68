"""The erroneous class is pos_label, for every window classifier (string labels)."""

import numpy as np
import pytest

from sksiam.classification import (
    CNNClassifier,
    SiameseVotingClassifier,
    TrivialWindowClassifier,
    WindowClassifier,
)

NAMES = np.array(["normal", "error"])  # sorted: classes_ == ["error", "normal"]


def _data(seed=0, n_rows=24):
    rng = np.random.RandomState(seed)
    y = np.arange(n_rows) % 2
    return [rng.normal(size=(2, 2, 12)) + 2 * yi for yi in y], y


DETECTORS = {
    "siamese": lambda **kw: SiameseVotingClassifier(
        conv_channels=(4,), kernel_size=3, head_hidden=(4,), n_pairs=64,
        max_epochs=2, random_state=0, **kw,
    ),
    "cnn": lambda **kw: CNNClassifier(
        conv_channels=(4,), kernel_size=3, head_hidden=(4,), max_epochs=2,
        random_state=0, **kw,
    ),
    "window": lambda **kw: WindowClassifier(aggregate="any", **kw),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(DETECTORS))
def test_string_labels_fit_as_their_integer_codes(name):
    # "error" sorts first: the erroneous class is classes_[0], and must still
    # be what the detector treats as erroneous.
    X, y = _data()
    ints = DETECTORS[name]().fit(X, y)
    strings = DETECTORS[name](pos_label="error").fit(X, NAMES[y])
    assert strings.classes_.tolist() == ["error", "normal"]
    # The torch detectors train the same network bit for bit; logistic
    # regression on swapped codes differs by float rounding only.
    atol = 1e-6 if name == "window" else 0
    np.testing.assert_allclose(
        strings.predict_proba_windows(X),
        ints.predict_proba_windows(X)[:, ::-1],
        rtol=0,
        atol=atol,
    )
    np.testing.assert_allclose(
        strings.predict_proba(X), ints.predict_proba(X)[:, ::-1], rtol=0, atol=atol
    )
    np.testing.assert_array_equal(strings.predict(X), NAMES[ints.predict(X)])


@pytest.mark.parametrize("name", sorted(DETECTORS))
def test_string_labels_without_pos_label_are_refused(name):
    X, y = _data()
    with pytest.raises(
        ValueError, match=r"pos_label=1 is not among the classes \['error', 'normal'\]"
    ):
        DETECTORS[name]().fit(X, NAMES[y])


def test_siamese_references_are_the_normal_windows_and_a_tie_is_normal():
    X, y = _data()
    clf = DETECTORS["siamese"](pos_label="error").fit(X, NAMES[y])
    windows_y = np.repeat(NAMES[y], [len(r) for r in X])
    assert (windows_y[clf.reference_indices_] == "normal").all()
    assert len(clf.reference_indices_) == (windows_y == "normal").sum()
    assert clf._labels(np.array([[0.5, 0.5]])).tolist() == ["normal"]


def test_network_without_loss_weights_needs_no_pos_label():
    X, y = _data()
    clf = DETECTORS["cnn"](pos_weight=None).fit(X, NAMES[y])
    assert set(clf.predict(X)) <= {"error", "normal"}


def test_window_classifier_reads_pos_label_only_for_any():
    X, y = _data()
    clf = WindowClassifier().fit(X, NAMES[y])  # aggregate="mean" reads none
    assert clf.predict(X[:2]).tolist() == ["normal", "error"]


def test_trivial_baseline_flags_pos_label():
    X, y = _data()
    clf = TrivialWindowClassifier("all_erroneous", pos_label="error")
    assert set(clf.fit(X, NAMES[y]).predict_windows(X)) == {"error"}
    with pytest.raises(ValueError, match="strategy='all_erroneous'.*pos_label=1"):
        TrivialWindowClassifier("all_erroneous").fit(X, NAMES[y])
