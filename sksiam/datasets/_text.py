"""Fast, exact parsing of whitespace-separated decimal tables (JIGSAWS kinematics).

The JIGSAWS kinematics files are fixed-width: every line has the same length
and every value the same number of decimals, at the same columns. For such a
file :func:`parse_fixed_decimal` reads all values with a few vectorised numpy
passes, several times faster than a text parser, and gives bit-for-bit the
values that ``float()`` (and pandas) give: each value is computed as the exact
integer of its digits divided by ``10**n_decimals``, and IEEE division is
correctly rounded, like ``strtod``. Any file that does not match the layout of
its first line exactly returns None, and the caller uses a general parser.

:func:`split_fields` and :func:`plain_floats` read one line the way the
parsers read a file (the loader's diagnosis of a bad line and ``sksiam
monitor`` use them): Python's ``str.split`` and ``float`` accept more than a
plain number, a no-break space as a separator, ``1_000.5`` (underscores as
digit separators) and other scripts' digits, that the fast parsers refuse.
"""

import re
import unicodedata

import numpy as np

__all__ = ["NumberError", "parse_fixed_decimal", "plain_floats", "split_fields"]

_SPACE, _SIGN, _DIGIT, _OTHER = 0, 1, 2, 3
_CLASS = np.full(256, _OTHER, dtype=np.uint8)
_CLASS[[ord(c) for c in " \t\r"]] = _SPACE
_CLASS[ord("-")] = _SIGN
_CLASS[ord("0") : ord("9") + 1] = _DIGIT


def parse_fixed_decimal(raw, n_columns):
    """Parse a fixed-width table of decimals, or return None if it is not one.

    Parameters
    ----------
    raw : bytes
        The file content, lines ending in ``\\n`` (``\\r\\n`` accepted).
    n_columns : int
        Expected number of values per line.

    Returns
    -------
    values : ndarray of shape (n_lines, n_columns) or None
        float64 values, or None when the text is not a fixed-width table of
        plain decimals (``-?digits.digits``) with `n_columns` values a line.

    Examples
    --------
    >>> from sksiam.datasets._text import parse_fixed_decimal
    >>> parse_fixed_decimal(b"  1.50 -0.25\\n -2.00  3.75\\n", 2)
    array([[ 1.5 , -0.25],
           [-2.  ,  3.75]])
    >>> parse_fixed_decimal(b"1.5 2\\n", 2) is None
    True
    """
    if not raw.endswith(b"\n"):
        raw += b"\n"
    width = raw.find(b"\n") + 1
    if width <= 1 or len(raw) % width:
        return None
    lines = np.frombuffer(raw, dtype=np.uint8).reshape(-1, width)
    if not (lines[:, -1] == ord("\n")).all():
        return None
    first = lines[0, :-1]
    points = np.flatnonzero(first == ord("."))
    if len(points) != n_columns:
        return None
    cls = _CLASS[first]
    # Decimals after each point: the digits up to the next non-digit.
    is_digit = np.append(cls == _DIGIT, False)
    ends = np.array([p + 1 + np.argmin(is_digit[p + 1 :]) for p in points])
    n_dec = ends - points - 1
    if n_dec.min() < 1 or n_dec.min() != n_dec.max():
        return None
    n_dec = int(n_dec[0])
    # Field k spans from the end of field k-1 to its last decimal; its integer
    # part (spaces, an optional sign, digits) is right-aligned on the point.
    starts = np.concatenate([[0], ends[:-1]])
    n_int = points - starts
    width_int = int(n_int.max())
    if width_int + n_dec > 22:  # 10**22 is the largest exact power of ten
        return None
    pad = width - 1  # index of the "\n" column, standing in for a space
    offsets = np.concatenate([np.arange(-width_int, 0), np.arange(1, n_dec + 1)])
    index = points[:, None] + offsets[None, :]
    index[index < starts[:, None]] = pad
    chars = lines[:, index]  # (n_lines, n_columns, width_int + n_dec), no points
    code = chars - np.uint8(ord("0"))  # digits become 0..9, the rest wraps past 9
    is_digit = code < 10
    head = chars[..., :width_int]
    is_sign = head == ord("-")
    is_space = (head == ord(" ")) | (head == ord("\n")) | (head == ord("\t"))
    # spaces, then at most one sign, then digits: this rank never decreases
    rank = is_digit[..., :width_int].view(np.uint8) * np.uint8(2) + is_sign
    ok = (
        (lines[:, points] == ord(".")).all()
        and is_digit[..., width_int:].all()
        and is_digit[..., width_int - 1].all()
        and (is_digit[..., :width_int] | is_sign | is_space).all()
        and (rank[..., 1:] >= rank[..., :-1]).all()
        and (is_sign.sum(axis=-1) <= 1).all()
        # values are separated by whitespace, and nothing follows the last
        and (_CLASS[lines[:, starts[1:]]] == _SPACE).all()
        and (_CLASS[lines[:, ends[-1] : -1]] == _SPACE).all()
    )
    if not ok:
        return None
    code *= is_digit
    # Horner's rule over the digit slots; integers below 2**53 are exact in
    # float64, and the check below gives up past that.
    mantissas = np.zeros(code.shape[:2])
    for j in range(code.shape[-1]):
        mantissas *= 10.0
        mantissas += code[..., j]
    if mantissas.max(initial=0.0) >= 2.0**53:
        return None
    values = mantissas / 10.0**n_dec
    negative = is_sign.any(axis=-1)
    return np.where(negative, -values, values)


# A plain number as C strtod and pandas read it: ASCII digits, an optional sign,
# point and exponent; nan and inf(inity) too (refused later as non-finite).
_PLAIN_NUMBER = re.compile(
    r"\s*[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan)\s*",
    re.ASCII | re.IGNORECASE,
)
_SEPARATORS = re.compile(r"[ \t\r\n]+")
# ASCII controls that str.split() takes for whitespace and the file parsers do
# not; looked for with `in`, as a regular expression costs more than the split.
_ASCII_CONTROL_SPACES = ("\x0b", "\x0c", "\x1c", "\x1d", "\x1e", "\x1f")
# A number written with a decimal comma, as some locales write it: 1,5.
_DECIMAL_COMMA = re.compile(r"\s*[+-]?\d*,\d+\s*", re.ASCII)


class NumberError(ValueError):
    """A field that is not a plain number; ``index`` is its position (from 0)."""

    def __init__(self, index, message):
        super().__init__(message)
        self.index = index


def split_fields(line):
    r"""The values of a whitespace-separated line, split at ASCII whitespace only.

    Parameters
    ----------
    line : str
        One line, with or without its line end.

    Returns
    -------
    fields : list of str
        Empty for a blank line. A no-break space (U+00A0), another Unicode
        space or an ASCII control that ``str.split`` takes for whitespace (a
        form feed, a vertical tab, U+001C-U+001F) stays inside its field, as
        the file parsers leave it, where :func:`plain_floats` refuses it;
        ``str.split`` would take it for a separator.

    Examples
    --------
    >>> from sksiam.datasets._text import split_fields
    >>> split_fields(" 1.5\t-2 \n")
    ['1.5', '-2']
    >>> split_fields("1.5\u00a02.5 3")
    ['1.5\xa02.5', '3']
    """
    if line.isascii() and not any(c in line for c in _ASCII_CONTROL_SPACES):
        return line.split()  # the fast case
    line = line.strip(" \t\r\n")
    return _SEPARATORS.split(line) if line else []


def plain_floats(fields):
    r"""Parse text fields as float64, refusing what is not a plain number.

    Parameters
    ----------
    fields : sequence of str
        The values, optionally padded with ASCII whitespace.

    Returns
    -------
    values : ndarray of shape (len(fields),)
        The values (``nan`` and ``inf`` included: finiteness is the caller's
        check).

    Raises
    ------
    NumberError
        For the first field that is empty or not a plain number (ASCII
        digits, an optional sign, decimal point and exponent), naming the
        character at fault: ``float()`` alone would read ``'1_000.5'`` as
        1000.5 and ``'\u0661.5'`` as 1.5.

    Examples
    --------
    >>> from sksiam.datasets._text import plain_floats
    >>> plain_floats(["1.5", " -2e3", "nan"])
    array([ 1.5e+00, -2.0e+03,      nan])
    >>> plain_floats(["1.5", "1_000.5"])
    Traceback (most recent call last):
    ...
    sksiam.datasets._text.NumberError: '1_000.5' is not a number: it holds an ...
    """
    joined = "".join(fields)
    # Fast case: on ASCII text without underscores, float() reads plain
    # numbers only (whitespace padding aside).
    if joined.isascii() and "_" not in joined:
        try:
            return np.array(fields, dtype=np.float64)
        except ValueError:
            pass
    for i, field in enumerate(fields):
        if not _PLAIN_NUMBER.fullmatch(field):
            raise NumberError(i, _not_a_number(field))
    return np.array(fields, dtype=np.float64)


def _not_a_number(field):
    """Why `field` is not a plain number, for an error message."""
    # ASCII padding only: str.strip() would also take a lone form feed or
    # no-break space for nothing, where the parsers refuse the character.
    if not field.strip(" \t\r\n"):
        return "is empty"
    odd = next(
        (c for c in field if c not in " \t" and not (c.isascii() and c.isprintable())),
        None,
    )
    if odd is not None:
        name = unicodedata.name(odd, "a control character")
        return f"{field!r} is not a number: it holds U+{ord(odd):04X} ({name})"
    if "_" in field:
        return (
            f"{field!r} is not a number: it holds an underscore (numbers are read "
            "without digit separators)"
        )
    if _DECIMAL_COMMA.fullmatch(field):
        return (
            f"{field!r} is not a number: it holds a decimal comma (numbers are "
            "read with a decimal point, as 1.5)"
        )
    return f"{field!r} is not a number"
