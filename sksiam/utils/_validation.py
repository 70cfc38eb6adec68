"""Argument checks of public functions (estimators use _parameter_constraints)."""

import numbers


class InvalidParameterError(ValueError, TypeError):
    """A function argument of the wrong type or value.

    Both a ``ValueError`` and a ``TypeError``, as scikit-learn's own parameter
    errors are, so callers may catch either.
    """


def check_int(value, name, *, low=1, high=None, allow_none=False):
    """Return `value` as an ``int`` in ``[low, high]``, or raise naming `name`.

    Booleans are refused although Python counts them as integers; None passes
    through when `allow_none` is true.
    """
    if value is None and allow_none:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Integral)
        or value < low
        or (high is not None and value > high)
    ):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        none = "None or " if allow_none else ""
        raise InvalidParameterError(
            f"{name} must be {none}an int {bound}; got {value!r}."
        )
    return int(value)
