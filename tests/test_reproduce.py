"""``modarm reproduce``: every row computed now; a FAIL exits 1, a documented DEVIATES does not."""

import types

from modarm import reproduce
from modarm.reproduce import Claim


def _run(monkeypatch, capsys, claims):
    monkeypatch.setattr(reproduce, "collect", lambda modules=None: claims)
    code = reproduce.run(types.SimpleNamespace(match=None, markdown=False))
    return code, capsys.readouterr().out


def test_pass_fail_and_deviation_statuses(monkeypatch, capsys):
    ok = lambda: Claim("a", "1", "1", True)
    dev = lambda: Claim("b", "2", "3", False, deviation="measured otherwise")
    bad = lambda: Claim("c", "4", "5", False)
    boom = lambda: 1 / 0
    code, out = _run(monkeypatch, capsys, [ok, dev])
    assert code == 0 and "[PASS]" in out and "[DEVIATES]" in out and "measured otherwise" in out
    assert "1 passed, 0 failed, 1 deviate" in out
    code, out = _run(monkeypatch, capsys, [ok, bad])
    assert code == 1 and "[FAIL]" in out
    code, out = _run(monkeypatch, capsys, [boom])  # a crashing claim is a failure, not a skip
    assert code == 1 and "ZeroDivisionError" in out


def test_foundation_claims_pass():
    """Eq. 6 and Table 2 rows, computed by the real code."""
    from modarm.assembly.claims import CLAIMS

    rows = [fn() for fn in CLAIMS]
    assert [c.status for c in rows] == ["PASS", "PASS"]
    assert "4,398,046,511,104" in rows[0].measured


def test_k_filter_skips_claims_that_cannot_match(monkeypatch, capsys):
    calls = []

    def claim_table2():
        """Table 1 -> Table 2."""
        calls.append("t2")
        return Claim("Table 1 -> Table 2", "x", "x", True)

    def claim_slow():
        calls.append("slow")
        return Claim("Sec. 2.4 slow", "x", "x", True)

    monkeypatch.setattr(reproduce, "collect", lambda modules=None: [claim_table2, claim_slow])
    assert reproduce.run(types.SimpleNamespace(match="table 2")) == 0
    assert calls == ["t2"] and "Table 1 -> Table 2" in capsys.readouterr().out


def test_markdown_table(monkeypatch, capsys):
    monkeypatch.setattr(reproduce, "collect",
                        lambda modules=None: [lambda: Claim("a|b", "1", "1", True)])
    assert reproduce.run(types.SimpleNamespace(match=None, markdown=True)) == 0
    out = capsys.readouterr().out
    assert "| claim | paper |" in out and "| a\\|b | 1 | 1 | PASS |" in out


def test_shipped_example_tasks_equal_the_examples_folder():
    """The package data copies (used by claims when installed) are the examples' files."""
    from pathlib import Path

    from modarm.data import ft_task_path, paper_fig4_path

    ex = Path(__file__).resolve().parents[1] / "examples"
    assert paper_fig4_path().read_text() == (ex / "paper-fig4.task").read_text()
    assert ft_task_path().read_text() == (ex / "ft-task.toml").read_text()
