"""Issue 11's fuzz acceptance: mutated inputs through modarm's loaders give nothing but
modarm's own one-line errors, naming the line where there is one.

At least 2,000 mutated paper-format and 1,000 TOML task files, and 500 each of mutated
path CSVs, points CSVs, robot specs and robot/design JSON files (the mutators and the
judge live in ``hardening_fuzz.py``; ``benchmarks/fuzz.py`` runs 50,000+ by hand).
Deterministic: case ``i`` of a kind is always the same file.
"""

from __future__ import annotations

import pytest
from hardening_fuzz import check_error, kinds, run_kind

from modarm.errors import TaskFileError

CASES = {"paper": 2000, "toml": 1000, "path": 500, "points": 500, "spec": 500, "json": 500}


@pytest.fixture(scope="module")
def all_kinds():
    return kinds()


@pytest.mark.parametrize("key, n", CASES.items(), ids=list(CASES))
def test_mutated_inputs_give_only_modarm_errors(all_kinds, tmp_path, key, n):
    tally = run_kind(all_kinds[key], n, tmp_path, seed=0)
    assert tally.cases == n
    assert not tally.findings, "\n".join(tally.findings[:20])
    # the mutations reach both sides: files that still load and files refused
    assert tally.accepted > 0 and tally.refused > n // 2
    if key in ("paper", "toml", "path", "points"):
        assert tally.with_line > 0.9 * tally.refused  # nearly every refusal names a line


def test_the_judge_catches_bad_errors(tmp_path):
    """The fuzz test can fail: a foreign exception, a two-line message, a line outside the
    file and a missing line are all findings."""
    path = tmp_path / "x.task"
    data = b"1\n2\n3\n"
    assert check_error(ValueError("boom"), path, data).startswith("not a modarm error")
    assert "more than one line" in check_error(
        TaskFileError(str(path), 1, "a\nb", "c"), path, data)
    assert "outside the file" in check_error(TaskFileError(str(path), 9, "a", "b"), path, data)
    assert "no line" in check_error(TaskFileError(str(path), None, "a number", "'x'"), path,
                                    data)
    assert check_error(TaskFileError(str(path), 2, "a number", "'x'"), path, data) is None
