"""natural_sort_key: the one order of gestures, router keys and other labels."""

import pandas as pd

from sksiam.utils import natural_sort_key


def test_gestures_in_natural_order():
    gestures = ["G10", "G2", "G1", "G15", "G9", "G11"]
    assert sorted(gestures, key=natural_sort_key) == [
        "G1",
        "G2",
        "G9",
        "G10",
        "G11",
        "G15",
    ]


def test_mixed_labels_sort_without_error():
    labels = ["all", "G10", 3, "G2", ("G1", "Suturing"), "micro", "10"]
    assert sorted(labels, key=natural_sort_key) == [
        3,
        "10",
        "G2",
        "G10",
        "all",
        "micro",
        ("G1", "Suturing"),
    ]


def test_router_keys_compare_item_by_item():
    keys = [("G10", "Suturing"), ("G2", "Suturing"), ("G2", "Knot_Tying")]
    assert sorted(keys, key=natural_sort_key) == [
        ("G2", "Knot_Tying"),
        ("G2", "Suturing"),
        ("G10", "Suturing"),
    ]


def test_same_order_as_pandas_unique_sorted_by_length_then_text():
    # The order the runner's results.csv used for gesture names.
    gestures = pd.unique(pd.Series([f"G{i}" for i in (6, 1, 15, 3, 11, 2)]))
    assert sorted(gestures, key=natural_sort_key) == sorted(
        gestures, key=lambda g: (len(g), g)
    )
