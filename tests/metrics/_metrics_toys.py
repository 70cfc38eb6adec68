"""Small window-protocol stand-ins shared by the metrics tests."""

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin

from sksiam.utils import get_sequences, replace_sequences

# The hand example: four rows, erroneous / normal / erroneous / normal, with
# 3, 2, 1 and 2 windows; every window's positive probability is set by hand.
Y_ROWS = np.array([1, 0, 1, 0])
N_WINDOWS = [3, 2, 1, 2]
SCORES = np.array([0.9, 0.4, 0.8, 0.7, 0.2, 0.3, 0.1, 0.6])
GESTURES = ["G1", "G1", "G2", "G2"]
SUPERTRIALS = [1, 1, 2, 2]
ROWS_OF_HAND = np.repeat(np.arange(4), N_WINDOWS)


class ToyWindows(TransformerMixin, BaseEstimator):
    """Cut every (n_frames, n_channels) sequence into windows of `window` frames."""

    def __init__(self, window=2):
        self.window = window

    def fit(self, X, y=None):
        self.fitted_ = True
        return self

    def transform(self, X):
        w = self.window
        stacks = [
            np.stack([s[i : i + w].T for i in range(0, len(s) - w + 1, w)])
            for s in get_sequences(X)
        ]
        return replace_sequences(X, stacks)


def hand_frame(raw=False):
    """The hand example as a DataFrame: window stacks, or raw sequences that
    ToyWindows(2) cuts into the same stacks."""
    starts = np.cumsum([0] + N_WINDOWS)
    kin = []
    for r, n in enumerate(N_WINDOWS):
        scores = SCORES[starts[r] : starts[r + 1]]
        windows = np.zeros((n, 1, 2))
        windows[:, 0, 0] = scores
        kin.append(windows.transpose(0, 2, 1).reshape(-1, 1) if raw else windows)
    return pd.DataFrame(
        {
            "gesture": GESTURES,
            "supertrial": SUPERTRIALS,
            "error": Y_ROWS,
            "kinematics": kin,
        }
    )


def learnable_frame(n=36, seed=0, raw=False):
    """Rows over 3 supertrials and 2 gestures, erroneous ones shifted upwards."""
    rng = np.random.RandomState(seed)
    y = (np.arange(n) // 2) % 2
    kin = []
    for i in range(n):
        frames = 2 * (1 + i % 3)
        seq = rng.normal(size=(frames, 2)) + 1.5 * y[i]
        kin.append(seq if raw else seq.reshape(-1, 2, 2).transpose(0, 2, 1))
    return pd.DataFrame(
        {
            "gesture": np.array(["G1", "G2"])[np.arange(n) % 2],
            "supertrial": 1 + np.arange(n) % 3,
            "error": y,
            "kinematics": kin,
        }
    )
