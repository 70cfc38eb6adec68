import numpy as np
import pytest

from sksiam.utils._validation import InvalidParameterError, check_int


def test_check_int_accepts_integers_in_range():
    assert check_int(np.int64(3), "n") == 3
    assert type(check_int(np.int64(3), "n")) is int
    assert check_int(5, "n", low=5, high=5) == 5
    assert check_int(None, "n", allow_none=True) is None


@pytest.mark.parametrize(
    "value, kwargs, match",
    [
        (0, {}, r"n must be an int >= 1; got 0\."),
        (True, {}, r"n must be an int >= 1; got True\."),
        (2.0, {}, r"got 2\.0"),
        ("3", {}, r"got '3'"),
        (None, {}, r"got None"),
        (7, {"high": 6}, r"n must be an int in \[1, 6\]; got 7\."),
        (1, {"low": 2, "allow_none": True}, r"n must be None or an int >= 2"),
    ],
)
def test_check_int_refuses_naming_the_argument(value, kwargs, match):
    with pytest.raises(InvalidParameterError, match=match) as info:
        check_int(value, "n", **kwargs)
    # Caught as either, like scikit-learn's parameter errors.
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, TypeError)
