"""``modarm reproduce``: every row computed now; a FAIL exits 1, a documented DEVIATES does not.

The runner is tested on the real fast claims (Eq. 6, Table 2, the planar annuli); the only
claim functions written here are the ones that must fail or deviate, which no real claim
does, passed to :func:`modarm.reproduce.measure` as an argument (no monkeypatching).
"""

import re

from modarm import reproduce
from modarm.assembly.claims import CLAIMS as ASSEMBLY_CLAIMS
from modarm.claim import Claim
from modarm.cli import main
from modarm.faults.claims import claim_unit_3r, claim_unit_4r


def test_foundation_claims_pass():
    """Eq. 6 and Table 2 rows, computed by the real code."""
    rows = [fn() for fn in ASSEMBLY_CLAIMS]
    assert [c.status for c in rows] == ["PASS", "PASS"]
    assert rows[0].measured == "4,398,046,511,104"
    assert rows[1].measured.startswith("d=1.1, 0.1, 1.8, 0.1, 1.6, 0, 0.05 a=1.6, 0, 0")


def test_every_claim_is_listed_once_in_the_papers_order():
    fns = reproduce.all_claims()
    assert len(fns) == len(set(fns)) >= 19
    assert fns[:2] == list(ASSEMBLY_CLAIMS)
    assert [f.__module__ for f in fns] == sorted(
        (f.__module__ for f in fns), key=["modarm.assembly.claims", "modarm.design.claims",
                                         "modarm.design.ft_claims", "modarm.faults.claims",
                                         "modarm.faults.traj_claims",
                                         "modarm.design.cert_claims"].index)


def _status_row(text: str, status: str) -> bool:
    """A row of the plain table starts with its status."""
    return re.search(rf"^{status}\s+\S", text, re.M) is not None


def test_plain_table_fits_in_100_columns_and_keeps_every_word():
    """Long names and values (the real rows reach 280 columns) are wrapped under their row:
    no line is wider than 100 columns and no word is lost or split."""
    long = " ".join(f"word{i}" for i in range(60))
    rows = [(Claim(f"name {long}", f"paper {long}", f"measured {long}", True), 1.25),
            (Claim("short", "1", "x" * 75, False, deviation=f"why {long}"), 0.0)]
    text, code = reproduce.report(rows)
    assert code == 0 and max(len(x) for x in text.splitlines()) <= reproduce.WIDTH
    words = text.split()
    for c, _ in rows:
        for field in (c.name, c.paper, c.measured):
            for w in field.split():
                assert w in words, w
    assert "1.2 s" in text or "1.3 s" in text
    assert re.search(r"^PASS +name word0", text, re.M) and re.search(r"^DEVIATES +short", text,
                                                                     re.M)
    # the Markdown table is one row per claim, not wrapped
    md, _ = reproduce.report(rows, markdown=True)
    assert f"| name {long} | paper {long} | measured {long} | PASS | 1.2 s |" in md


def test_real_rows_fit_in_100_columns(capsys):
    """The fast real rows as `modarm reproduce` prints them."""
    assert main(["reproduce", "-k", "table 2"]) == 0
    out = capsys.readouterr().out
    assert max(len(x) for x in out.splitlines()) <= 100 and _status_row(out, "PASS")


def test_pass_fail_and_deviation_statuses():
    dev = lambda: Claim("b", "2", "3", False, deviation="measured otherwise")
    bad = lambda: Claim("c", "4", "5", False)

    def boom():
        return 1 / 0

    text, code = reproduce.report(reproduce.measure([claim_unit_3r, dev]))
    assert code == 0
    assert _status_row(text, "PASS") and _status_row(text, "DEVIATES")
    assert "DEVIATES: b: measured otherwise" in text
    assert text.endswith("1 passed, 0 failed, 1 deviate from the paper (measured, documented)")
    text, code = reproduce.report(reproduce.measure([claim_unit_3r, bad]))
    assert code == 1 and _status_row(text, "FAIL") and text.endswith("1 passed, 1 failed")
    text, code = reproduce.report(reproduce.measure([boom]))  # a crash is a FAIL, not a skip
    assert code == 1 and "error: ZeroDivisionError" in text
    assert reproduce.report([]) == ("no claims", 1)


def test_k_filter_runs_only_matching_claims(capsys):
    """``-k`` matches the claim's name, docstring or module; the others are not run."""
    ran = []

    def spy(fn):
        def wrapped():
            ran.append(fn.__name__)
            return fn()
        wrapped.__name__, wrapped.__doc__ = fn.__name__, fn.__doc__
        return wrapped

    claims = [spy(f) for f in (*ASSEMBLY_CLAIMS, claim_unit_3r, claim_unit_4r)]
    rows = reproduce.measure(claims, "table 2")
    assert [c.name for c, _ in rows] == ["Table 1 -> Table 2: D-H of the 7-DOF design"]
    assert ran == ["claim_table2"]
    assert main(["reproduce", "-k", "unit 4R"]) == 0
    out = capsys.readouterr().out
    assert "Sec. 4.3 planar FTWS, unit 4R, k=1" in out and _status_row(out, "PASS")
    assert "unit 3R" not in out and out.rstrip().endswith("1 passed, 0 failed")


def test_markdown_table(capsys):
    assert main(["reproduce", "-k", "eq. 6", "--markdown"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[:2] == ["| claim | paper | modarm, measured now | status | time |",
                         "|---|---|---|---|---|"]
    assert lines[2].startswith("| Eq. 6: assemblies of the Fig. 4 task | 16^5 4^3 2 1 8^5 = "
                               "4,398,046,511,104 | 4,398,046,511,104 | PASS | ")
    text, _ = reproduce.report([(Claim("a|b", "1", "1", True), 0.0)], markdown=True)
    assert "| a\\|b | 1 | 1 | PASS | 0.0 s |" in text


def test_shipped_example_tasks_are_the_examples_folder():
    """The tasks the claims use when installed are the examples' files themselves (shipped
    as modarm/data/examples; in a clone, that is the examples folder)."""
    from pathlib import Path

    from modarm.data import ft_task_path, paper_fig4_path

    ex = Path(__file__).resolve().parents[1] / "examples"
    assert paper_fig4_path().samefile(ex / "paper-fig4.task")
    assert ft_task_path().samefile(ex / "ft-task.toml")


def test_the_sec_2_4_row_reports_the_mean_and_what_an_evaluation_is():
    """The Sec. 2.4 claim over two quick seeds (the row runs 20): the mean, the paper's
    statistic, beside the median and range; the row says what one evaluation is."""
    from modarm.design.claims import CLAIM_SEEDS, claim_fig4_solved
    from modarm.design.search import design
    from modarm.data import paper_fig4_path
    from modarm.task import load_task

    assert CLAIM_SEEDS == tuple(range(1, 21))
    task = load_task(paper_fig4_path())
    ev = [design(task, seed=s, budget=20_000).evaluations for s in (18, 19)]
    c = claim_fig4_solved(seeds=(18, 19))
    assert c.ok
    assert "P_conf of a new assembly" in c.name and "modarm's" in c.name
    assert c.measured == (f"2/2 seeds 18-19 solved, mean {sum(ev) / 2:.0f} evaluations "
                          f"(median {sum(ev) / 2:.0f}, range {min(ev)}-{max(ev)})")
