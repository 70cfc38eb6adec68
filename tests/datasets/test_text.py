"""The fixed-width fast path of the kinematics parser is exact or declines."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sksiam.datasets._text import parse_fixed_decimal


def _reference(text):
    return np.array([[float(v) for v in line.split()] for line in text.splitlines()])


@settings(max_examples=60, deadline=None)
@given(
    n_rows=st.integers(1, 6),
    n_cols=st.integers(1, 5),
    decimals=st.integers(1, 9),
    int_digits=st.integers(1, 6),
    pad=st.integers(1, 3),
    crlf=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_fixed_width_values_are_bit_exact(
    n_rows, n_cols, decimals, int_digits, pad, crlf, seed
):
    rng = np.random.default_rng(seed)
    values = rng.uniform(-(10**int_digits) + 1, 10**int_digits - 1, (n_rows, n_cols))
    values[rng.uniform(size=values.shape) < 0.2] = 0.0
    width = int_digits + decimals + 2 + pad
    end = "\r\n" if crlf else "\n"
    text = (
        end.join("".join(f"{v:{width}.{decimals}f}" for v in row) for row in values)
        + end
    )
    got = parse_fixed_decimal(text.encode(), n_cols)
    expected = _reference(text)
    assert got is not None
    assert got.shape == expected.shape
    # Bit for bit, signed zeros included.
    assert (got.view(np.int64) == expected.view(np.int64)).all()


def test_jigsaws_like_line_without_trailing_newline():
    text = "     0.10340200     -0.48897600\n    12.00000100      0.00000000"
    got = parse_fixed_decimal(text.encode(), 2)
    np.testing.assert_array_equal(got, [[0.103402, -0.488976], [12.000001, 0.0]])


@pytest.mark.parametrize(
    "text",
    [
        " 1.50  2.25\n 1.50 2.250\n",  # layout moves on line 2
        " 1.50  2.25\n 1.50  2.2x\n",  # not a digit
        " 1.50 --2.2\n 1.50  2.25\n",  # two signs
        " 1.50 2-.25\n 1.50  2.25\n",  # sign inside
        " 1.50 +2.25\n",  # plus sign: left to the general parser
        " 1.5e1 2.25\n",  # exponent
        " 1.50  2.25  7\n",  # something after the last value
        "1.2.3\n",  # two points in one field
        " 1.50  2.25\n 1.5\n",  # short line
        " 12345678.123456789  1.000000000\n",  # 17 digits: past 2**53
    ],
)
def test_other_layouts_decline(text):
    assert parse_fixed_decimal(text.encode(), 2) is None


def test_wrong_column_count_declines():
    assert parse_fixed_decimal(b" 1.50  2.25\n", 3) is None
