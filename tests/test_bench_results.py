"""Numbers that cannot go stale (issue 16): the README's performance, scale-out and
reproduce tables, and benchmarks/RESULTS.md, are exactly what benchmarks/results.py makes of
the recorded benchmark results (benchmarks/results/), so a number typed into the README, or
a record changed without regenerating, fails here."""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"


@pytest.fixture(scope="module")
def results():
    spec = importlib.util.spec_from_file_location("bench_results", BENCH / "results.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_tables_are_the_records(results):
    records = results.load_records()
    readme = (ROOT / "README.md").read_text()
    assert results.update_readme(readme, results.blocks(records)) == readme, \
        "README tables differ from benchmarks/results/: run python benchmarks/results.py"


def test_results_md_is_the_records(results):
    assert (BENCH / "RESULTS.md").read_text() == results.results_md(results.load_records())


def test_every_record_says_where_and_when_and_names_a_script(results):
    records = results.load_records()
    assert {r["benchmark"] for r in records} >= {"design", "kinematics"}
    for r in records:
        assert r["machine"]["cores"] >= 1 and r["versions"]["numba"]
        assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", r["date"]) and len(r["load"]) == 2
        script = r["command"].split()[1]
        assert (ROOT / script).is_file(), script
        for row in r["rows"]:
            assert row["what"] and row["measured"] and row["target"]


def test_a_changed_record_changes_the_readme(results, tmp_path):
    """The check can fail: one measured value edited in a copy of the records."""
    folder = tmp_path / "results"
    shutil.copytree(BENCH / "results", folder)
    recs = results.load_records(folder)
    readme = (ROOT / "README.md").read_text()
    p = folder / f"{recs[0]['benchmark']}.json"
    doc = json.loads(p.read_text())
    doc["rows"][0]["measured"] += " (edited)"
    p.write_text(json.dumps(doc))
    new = results.update_readme(readme, results.blocks(results.load_records(folder)))
    assert new != readme and "(edited)" in new
