"""``modarm reproduce``: the paper's claims, each measured now, with pass/fail.

Each capability contributes rows from a ``claims`` module holding ``CLAIMS``, a list of
functions returning :class:`Claim`. A claim computes its value (nothing is hard-coded) and
cites the paper's section, table or equation in its name.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass

#: modules with a CLAIMS list, in the paper's order
CLAIM_MODULES = (
    "modarm.assembly.claims",
    "modarm.design.claims",
    "modarm.faults.claims",
    "modarm.faults.traj_claims",
)


@dataclass(frozen=True)
class Claim:
    """One row: what the paper says, what modarm measures now, and whether they agree."""

    name: str
    paper: str
    measured: str
    ok: bool


def collect(modules=CLAIM_MODULES):
    """All claim functions of the modules that exist (a capability not built yet has none)."""
    fns = []
    for name in modules:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name and (name == exc.name or name.startswith(exc.name + ".")):
                continue
            raise
        fns.extend(mod.CLAIMS)
    return fns


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="check the paper's claims now (exit 1 if any fails)",
                       description="Measure each of the paper's claims that modarm reproduces "
                                   "and print paper value, measured value and pass/fail.")
    p.add_argument("-k", dest="match", default=None,
                   help="only claims whose name contains this text")
    p.set_defaults(run=run)


def run(args) -> int:
    rows = []
    for fn in collect():
        t0 = time.perf_counter()
        try:
            claim = fn()
        except Exception as exc:  # a crashing claim is a failed claim, reported as such
            claim = Claim(getattr(fn, "__name__", "?"), "-", f"error: {exc!r}", False)
        if args.match and args.match.lower() not in claim.name.lower():
            continue
        rows.append((claim, time.perf_counter() - t0))
    if not rows:
        print("no claims")
        return 1
    w = max(len(c.name) for c, _ in rows)
    wp = max(len(c.paper) for c, _ in rows)
    print(f"{'claim':<{w}}  {'paper':<{wp}}  measured")
    for c, dt in rows:
        print(f"{c.name:<{w}}  {c.paper:<{wp}}  {c.measured}  [{'PASS' if c.ok else 'FAIL'}]"
              f"  ({dt:.1f} s)")
    failed = sum(not c.ok for c, _ in rows)
    print(f"\n{len(rows) - failed} passed, {failed} failed")
    return 1 if failed else 0
