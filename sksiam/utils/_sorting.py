"""The one sort order of gesture names, router keys and other labels."""

import re

_DIGITS = re.compile(r"(\d+)")


def natural_sort_key(label):
    """Sort key ordering labels naturally: ``"G2"`` before ``"G10"``.

    Runs of digits compare as numbers, the text between them as text; a
    tuple (a router key such as ``("G1", "Suturing")``) compares item by
    item. Any label sorts against any other: the key compares its text form,
    so a mix of numbers and strings sorts too.

    Parameters
    ----------
    label : object
        A gesture name such as ``"G10"``, a tuple of labels, or anything with
        a text form.

    Returns
    -------
    key : tuple
        Keys of two labels compare as the labels should sort.

    Examples
    --------
    >>> from sksiam.utils import natural_sort_key
    >>> sorted(["G10", "G2", "G1"], key=natural_sort_key)
    ['G1', 'G2', 'G10']
    >>> sorted([("G10", "Suturing"), ("G9", "Suturing"), ("G9", "Knot_Tying")],
    ...        key=natural_sort_key)
    [('G9', 'Knot_Tying'), ('G9', 'Suturing'), ('G10', 'Suturing')]
    """
    if isinstance(label, tuple):
        return (1, tuple(natural_sort_key(item) for item in label))
    # re.split with a group puts the digit runs at the odd positions.
    parts = _DIGITS.split(str(label))
    return (
        0,
        tuple((0, int(p), "") if i % 2 else (1, 0, p) for i, p in enumerate(parts)),
    )
