"""The model of ``data/legacy_model.skm``, and how that file was written.

``python tests/io/legacy_model.py`` wrote ``data/legacy_model.skm`` and
``data/legacy_proba_windows.npy`` with the sksiam of commit bd5dfea (the
one-module sksiam.io, before classifiers gained ``pos_label`` and flat
architecture parameters); ``test_safe.py::test_reads_files_of_earlier_code``
checks that the file still loads and predicts the same. Do not regenerate
them to make a test pass: they stand for the files users already hold.
"""

from pathlib import Path

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier, RandomForestClassifier

from sksiam.classification import (
    CNNClassifier,
    SiameseVotingClassifier,
    WindowClassifier,
)
from sksiam.compose import WindowVotingClassifier
from sksiam.io import save


def legacy_inputs():
    """The windows the model was fitted on and predicts (one stack per row)."""
    rng = np.random.RandomState(0)
    X = [rng.normal(size=(3, 2, 8)) + (i % 2) for i in range(16)]
    return X, np.arange(16) % 2


def legacy_model():
    """HistGradientBoosting, forest, skorch and Siamese state in one file."""
    return WindowVotingClassifier(
        [
            (
                "hgb",
                WindowClassifier(
                    HistGradientBoostingClassifier(max_iter=3, random_state=0),
                    features="summary",
                ),
            ),
            (
                "forest",
                WindowClassifier(
                    RandomForestClassifier(n_estimators=2, max_depth=3, random_state=0),
                    features="summary",
                ),
            ),
            (
                "cnn",
                CNNClassifier(
                    conv_channels=(2,),
                    kernel_size=3,
                    head_hidden=(4,),
                    max_epochs=1,
                    random_state=0,
                ),
            ),
            (
                "siamese",
                SiameseVotingClassifier(
                    encoder_params={"conv_channels": (2,), "kernel_size": 3},
                    head_hidden=(4,),
                    n_pairs=16,
                    max_epochs=1,
                    random_state=0,
                ),
            ),
        ]
    )


if __name__ == "__main__":
    here = Path(__file__).parent / "data"
    X, y = legacy_inputs()
    model = legacy_model().fit(X, y)
    save(model, here / "legacy_model.skm")
    np.save(here / "legacy_proba_windows.npy", model.predict_proba_windows(X))
