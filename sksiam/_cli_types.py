"""argparse ``type`` converters shared by the console commands.

:mod:`sksiam.cli` imports :mod:`sksiam.runtime._cli`, so the converters both
use live here, in a module that imports only the standard library (the
monitor command stays light).
"""

import argparse
import math

__all__ = ["number_type", "positive_int"]


def number_type(kind, accept, requirement):
    """An argparse ``type``: the text as `kind`, refused unless finite and accepted.

    Parameters
    ----------
    kind : {int, float}
        What the text converts to.
    accept : callable
        ``accept(value) -> bool``: whether a (finite) value is allowed.
    requirement : str
        What an allowed value is, for the error, e.g. ``"must be >= 1"``.

    Returns
    -------
    parse : callable
        Converts a command-line string, raising
        :class:`argparse.ArgumentTypeError` for text that is not a `kind`, a
        value that is not finite, or one `accept` refuses.

    Examples
    --------
    >>> from sksiam._cli_types import number_type
    >>> share = number_type(float, lambda v: 0 < v <= 1, "must be in (0, 1]")
    >>> share("0.25")
    0.25
    >>> share("nan")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be in (0, 1]; got nan
    >>> number_type(int, lambda v: v >= 1, "must be >= 1")("1.5")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: not an integer: '1.5'
    """

    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"not {'an integer' if kind is int else 'a number'}: {text!r}"
            ) from None
        if not (math.isfinite(value) and accept(value)):
            raise argparse.ArgumentTypeError(f"{requirement}; got {text}")
        return value

    return parse


#: An integer of at least 1 (``--batch``, ``--epochs``, ...).
positive_int = number_type(int, lambda v: v >= 1, "must be >= 1")
