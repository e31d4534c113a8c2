"""Fuzz benchmark (issue 11): 60,000 mutated inputs through every loader of modarm.

Run by hand (not part of the tests; the suite runs 5,000 of these cases)::

    .venv/bin/python benchmarks/fuzz.py [--scale 1.0] [--seed 1] [--record]

(``--record``: the table goes to ``benchmarks/results/fuzz.json``, which the README embeds.)

The cases are those of ``tests/hardening/hardening_fuzz.py`` (seeds: the repository's example
files; 1-4 random edits each: lines deleted, repeated or swapped, tokens replaced by
NaN, 1e999, 400-digit integers, brackets, NUL or invalid UTF-8 bytes, JSON values replaced by
wrong types, deep nesting, non-standard literals...). For each kind it prints the cases, how
many still loaded and how many were refused, the share of refusals that locate the problem (its line; in a JSON document
the line of a syntax error or the JSON path of the bad value),
the findings (anything but a one-line modarm error naming the file; must be 0), and the cost:
cases per second and, as the baseline measured in the same run, the ratio of a mutated case's
time to loading the unmutated seed files (file write and read included in both).
Exit status 1 if there is any finding.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "hardening"))

from _record import Recorder  # noqa: E402 - benchmarks/_record.py, beside this script
from hardening_fuzz import kinds, run_kind  # noqa: E402

#: cases per kind at --scale 1 (60,000 in all)
CASES = {"paper": 20000, "toml": 10000, "path": 8000, "points": 8000, "spec": 8000,
         "json": 6000}


def baseline(kind, folder: Path, rounds: int = 200) -> float:
    """Seconds per load of an unmutated seed file (written and read like a case)."""
    t0 = time.perf_counter()
    for i in range(rounds):
        _, data = kind.seeds[i % len(kind.seeds)]
        if kind.spec:
            kind.load(data.decode())
            continue
        path = folder / f"seed-{i}{kind.suffix}"
        path.write_bytes(data)
        kind.load(path)
        path.unlink()
    return (time.perf_counter() - t0) / rounds


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every case count")
    ap.add_argument("--seed", type=int, default=1, help="fuzz seed (cases differ per seed)")
    ap.add_argument("--record", action="store_true",
                    help="save the table in benchmarks/results/fuzz.json")
    args = ap.parse_args()
    table = ["| kind | cases | still loaded | refused | refusal locates the problem | findings | "
             "cases/s | x a valid file's load |", "|---|---|---|---|---|---|---|---|"]
    ks = kinds()
    total = refused = findings = 0
    wall = 0.0
    print("(located: the refusal names its line, or for JSON documents the line of a syntax "
          "error or the JSON path of the bad value)")
    print(f"{'kind':<26} {'cases':>7} {'loaded':>7} {'refused':>8} {'located':>10} "
          f"{'findings':>9} {'cases/s':>8} {'x valid load':>13}")
    with tempfile.TemporaryDirectory(prefix="modarm-fuzz-") as tmp:
        folder = Path(tmp)
        for key, n in CASES.items():
            kind = ks[key]
            n = max(1, int(n * args.scale))
            base = baseline(kind, folder)
            t = run_kind(kind, n, folder, seed=args.seed)
            per = t.seconds / t.cases
            share = (f"{100 * t.located / t.refused:.1f}%" if t.refused and not kind.spec
                     else "-")
            print(f"{kind.name:<26} {t.cases:>7,} {t.accepted:>7,} {t.refused:>8,} "
                  f"{share:>10} {len(t.findings):>9} {t.cases / t.seconds:>8,.0f} "
                  f"{per / base:>12.2f}x")
            table.append(f"| {kind.name} | {t.cases:,} | {t.accepted:,} | {t.refused:,} | "
                         f"{share} | {len(t.findings)} | {t.cases / t.seconds:,.0f} | "
                         f"{per / base:.2f}x |")
            for f in t.findings[:10]:
                print(f"    finding: {f}")
            total += t.cases
            refused += t.refused
            findings += len(t.findings)
            wall += t.seconds
    print(f"\n{total:,} cases in {wall:.1f} s ({total / wall:,.0f} cases/s): {refused:,} refused, "
          f"{total - refused:,} loaded, {findings} findings")
    if args.record:
        rec = Recorder("fuzz")
        rec.table("fuzz", table)
        rec.save()
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
