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
    "modarm.design.ft_claims",
    "modarm.faults.claims",
    "modarm.faults.traj_claims",
    "modarm.faults.cert_claims",
)


@dataclass(frozen=True)
class Claim:
    """One row: what the paper says, what modarm measures now, and whether they agree.

    ``deviation`` is set only for a claim that modarm has measured to be *false as the paper
    states it*, and says why (documented in the README). Such a row prints ``DEVIATES``
    when the measurement still disagrees with the paper, and does not fail the run. A
    claim without it that disagrees is a ``FAIL`` and the run exits 1.
    """

    name: str
    paper: str
    measured: str
    ok: bool
    deviation: str = ""

    @property
    def status(self) -> str:
        if self.ok:
            return "PASS"
        return "DEVIATES" if self.deviation else "FAIL"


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


def _may_match(fn, text: str, name: str = "") -> bool:
    """Whether ``text`` is in the claim's function name, docstring, module or row name
    (case, spaces and punctuation ignored)."""
    hay = " ".join(str(x) for x in (getattr(fn, "__name__", ""), getattr(fn, "__doc__", ""),
                                    getattr(fn, "__module__", ""), name))
    squash = lambda t: "".join(c for c in t.lower() if c.isalnum())
    return squash(text) in squash(hay)


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="check the paper's claims now (exit 1 if any fails)",
                       description="Measure each of the paper's claims that modarm reproduces "
                                   "and print paper value, measured value and pass/fail.")
    p.add_argument("-k", dest="match", default=None,
                   help="only claims whose name (or function, docstring) contains this text")
    p.add_argument("--markdown", action="store_true",
                   help="print the table as Markdown (as in the README)")
    p.set_defaults(run=run)


def run(args) -> int:
    rows = []
    for fn in collect():
        if args.match and not _may_match(fn, args.match):
            continue  # do not pay for a claim that cannot match
        t0 = time.perf_counter()
        try:
            claim = fn()
        except Exception as exc:  # noqa: BLE001 - a crashing claim is a FAIL row, not a crash
            claim = Claim(getattr(fn, "__name__", "?"), "-", f"error: {exc!r}", False)
        if args.match and not _may_match(fn, args.match, claim.name):
            continue
        rows.append((claim, time.perf_counter() - t0))
    if not rows:
        print("no claims")
        return 1
    if getattr(args, "markdown", False):
        cell = lambda t: str(t).replace("|", "\\|")
        print("| claim | paper | modarm, measured now | status | time |")
        print("|---|---|---|---|---|")
        for c, dt in rows:
            print(f"| {cell(c.name)} | {cell(c.paper)} | {cell(c.measured)} | {c.status} | "
                  f"{dt:.1f} s |")
    else:
        w = max(len(c.name) for c, _ in rows)
        wp = max(len(c.paper) for c, _ in rows)
        print(f"{'claim':<{w}}  {'paper':<{wp}}  measured")
        for c, dt in rows:
            print(f"{c.name:<{w}}  {c.paper:<{wp}}  {c.measured}  [{c.status}]  ({dt:.1f} s)")
    for c, _ in rows:
        if c.status == "DEVIATES":
            print(f"\nDEVIATES: {c.name}: {c.deviation}")
    failed = sum(c.status == "FAIL" for c, _ in rows)
    deviates = sum(c.status == "DEVIATES" for c, _ in rows)
    passed = len(rows) - failed - deviates
    tail = f", {deviates} deviate from the paper (measured, documented)" if deviates else ""
    print(f"\n{passed} passed, {failed} failed{tail}")
    return 1 if failed else 0
