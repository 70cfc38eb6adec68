"""The fixed-width fast path of the kinematics parser is exact or declines; the
line helpers read numbers as strictly as the parsers."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sksiam.datasets._text import (
    NumberError,
    parse_fixed_decimal,
    plain_floats,
    split_fields,
)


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


@pytest.mark.parametrize(
    "field, why",
    [
        ("1_000.5", "an underscore"),
        ("1.5\u00a0", "U+00A0 (NO-BREAK SPACE)"),
        ("\u0661.5", "U+0661 (ARABIC-INDIC DIGIT ONE)"),
        ("\uff11.5", "U+FF11 (FULLWIDTH DIGIT ONE)"),
        ("1.5\u2009", "U+2009 (THIN SPACE)"),
        ("-0,25", "a decimal comma"),
        ("0x10", None),
        ("1,2,3", None),
    ],
)
def test_plain_floats_refuse_what_only_python_reads(field, why):
    # None is a number to the parsers; those with a reason but the decimal
    # comma are numbers to float().
    with pytest.raises(NumberError) as info:
        plain_floats(["2.5", field])
    assert info.value.index == 1
    assert str(info.value).startswith(f"{field!r} is not a number")
    assert why is None or f": it holds {why}" in str(info.value)
    with pytest.raises(NumberError, match="^is empty$"):
        plain_floats(["1", " "])


@pytest.mark.parametrize(
    "line, why",
    [
        ("1.5 \x0c 2.5", "U+000C (a control character)"),
        ("1.5 \x0b 2.5", "U+000B (a control character)"),
        ("1.5 \u00a0 2.5", "U+00A0 (NO-BREAK SPACE)"),
    ],
)
def test_a_field_of_one_odd_space_is_named_not_empty(line, why):
    # str.strip() took such a field for an empty one: "column 2: is empty".
    with pytest.raises(NumberError) as info:
        plain_floats(split_fields(line))
    assert info.value.index == 1
    assert str(info.value) == f"{line.split(' ')[1]!r} is not a number: it holds {why}"


def test_plain_floats_read_what_the_parsers_read():
    fields = ["1", "-2.5", "+.5", "5.", "1e3", "-1.5E-2", " 7 ", "nan", "-inf"]
    expected = [float(f) for f in fields]
    np.testing.assert_array_equal(plain_floats(fields), expected)
    # The same through the checked path (a non-ASCII field later on).
    with pytest.raises(NumberError):
        plain_floats([*fields, "\u00a0"])


def test_split_fields_splits_at_ascii_whitespace_only():
    assert split_fields(" 1.5\t-2 \r\n") == ["1.5", "-2"]
    assert split_fields("1.5\u00a02.5 3\n") == ["1.5\u00a02.5", "3"]
    assert split_fields(" \t\r\n") == []
    # str.split() also splits at these ASCII controls, where the file parsers
    # do not: the monitor read such a line as a frame that load_jigsaws refuses.
    for control in "\x0b\x0c\x1c\x1d\x1e\x1f":
        assert split_fields(f"1.5{control}2.5 3\n") == [f"1.5{control}2.5", "3"]
    with pytest.raises(NumberError, match=r"it holds U\+000C \(a control character\)"):
        plain_floats(split_fields("1.5\x0c2.5 3"))
