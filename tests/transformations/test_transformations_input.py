"""What the transformers accept as input, and what they give back."""

import numpy as np
import pandas as pd
import pytest
import sklearn
from scipy import sparse

from sksiam.transformations import ChannelStandardScaler, Downsample, SlidingWindows


def test_list_of_1d_lists_is_a_2d_array():
    X = np.arange(12.0).reshape(6, 2)
    out = Downsample(2).fit_transform(X.tolist())
    assert isinstance(out, np.ndarray)
    np.testing.assert_array_equal(out, X[::2])


def test_object_array_of_rows_is_rows():
    rows = np.empty(2, dtype=object)
    rows[0], rows[1] = np.zeros((5, 2)), np.ones((3, 2))
    out = Downsample(2).fit_transform(rows)
    assert isinstance(out, list) and [o.shape for o in out] == [(3, 2), (2, 2)]


def test_to_numpy_of_the_rows_says_to_pass_the_dataframe():
    rows = pd.DataFrame(
        {"trial": ["a", "b"], "kinematics": [np.zeros((5, 2)), np.ones((3, 2))]}
    )
    for step in (Downsample(2), SlidingWindows(3, 2), ChannelStandardScaler()):
        with pytest.raises(TypeError, match=r"cell \[0, 0\] is 'a'.*DataFrame itself"):
            step.fit(rows.to_numpy())
    arrays = rows[["kinematics"]].to_numpy()
    with pytest.raises(TypeError, match=r"cell \[0, 0\] is an array of shape \(5, 2\)"):
        Downsample(2).fit(arrays)
    # A 2-D object array of numbers is still one numeric sequence.
    numbers = np.arange(6.0).reshape(3, 2).astype(object)
    np.testing.assert_array_equal(
        Downsample(2).fit_transform(numbers), [[0, 1], [4, 5]]
    )


def test_numeric_dataframe_is_one_sequence_with_named_channels():
    df = pd.DataFrame(np.arange(10.0).reshape(5, 2), columns=["a", "b"])
    sw = SlidingWindows(3, 2).fit(df)
    assert sw.feature_names_in_.tolist() == ["a", "b"]
    assert sw.transform(df).shape == (2, 2, 3)


def test_dataframe_without_kinematics_column_says_what_is_expected():
    df = pd.DataFrame({"kin": [np.zeros((3, 2))], "trial": ["a"]})
    with pytest.raises(ValueError, match="without a 'kinematics' column"):
        Downsample().fit(df)


def test_sparse_input_is_rejected_clearly():
    with pytest.raises(TypeError, match="[Ss]parse"):
        ChannelStandardScaler().fit(sparse.csr_matrix(np.eye(3)))


def test_global_pandas_output_leaves_rows_alone():
    df = pd.DataFrame({"kinematics": [np.arange(8.0).reshape(4, 2)], "g": ["G1"]})
    with sklearn.config_context(transform_output="pandas"):
        out = ChannelStandardScaler().fit_transform(df)
    assert list(out.columns) == ["kinematics", "g"]
    assert out["kinematics"].iloc[0].shape == (4, 2)
    assert hasattr(ChannelStandardScaler(), "set_output")


def test_row_arrays_of_wrong_dimension():
    with pytest.raises(ValueError, match=r"X row 1 holds an array of shape \(4,\)"):
        SlidingWindows(2, 1).fit([np.zeros((4, 2)), np.zeros(4)])
    with pytest.raises(ValueError, match="does not hold a numeric array"):
        Downsample().fit([np.zeros((4, 2)), "abc"])


def test_window_stacks_where_sequences_are_expected_get_a_hint():
    stacks = [np.zeros((2, 3, 4))]
    with pytest.raises(ValueError, match="Put Downsample before SlidingWindows"):
        Downsample().fit(stacks)
    with pytest.raises(ValueError, match="already hold windows"):
        SlidingWindows(2, 1).fit(stacks)


def test_complex_rows_are_refused_as_complex_arrays_are():
    rows = [np.zeros((5, 2)), np.ones((4, 2)) * (1 + 2j)]
    with pytest.raises(ValueError, match="row 1 holds complex numbers"):
        Downsample(2).fit(rows)
    with pytest.raises(ValueError, match="[Cc]omplex"):
        Downsample(2).fit(np.ones((5, 2)) * 1j)
