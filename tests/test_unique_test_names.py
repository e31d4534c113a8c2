"""pytest imports test files by basename (rootdir, no packages): two test files of one name
in different folders shadow each other, and which one runs depends on collection order."""

from collections import Counter
from pathlib import Path


def test_test_file_names_are_unique():
    names = Counter(p.name for p in Path(__file__).parent.rglob("test_*.py"))
    assert [n for n, c in names.items() if c > 1] == []
