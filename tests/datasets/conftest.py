"""Fixtures of the dataset tests."""

import pytest
from _jigsaws_tree import build_tree


@pytest.fixture
def tree(tmp_path):
    root = tmp_path / "JIGSAWS"
    kin = build_tree(root)
    return root, kin
