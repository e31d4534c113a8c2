"""``modarm reproduce``: the paper's claims, each measured now, with pass/fail.

Each capability contributes rows from a ``claims`` module holding ``CLAIMS``, a list of
functions returning :class:`Claim`. A claim computes its value (nothing is hard-coded) and
cites the paper's section, table or equation in its name.
"""

from __future__ import annotations

import time

from modarm.claim import Claim


def all_claims() -> list:
    """Every claim function, in the paper's order (each capability's ``CLAIMS`` list)."""
    from modarm.assembly.claims import CLAIMS as assembly
    from modarm.design.claims import CLAIMS as design
    from modarm.design.ft_claims import CLAIMS as ft_design
    from modarm.design.cert_claims import CLAIMS as certified
    from modarm.faults.claims import CLAIMS as faults
    from modarm.faults.traj_claims import CLAIMS as trajectories

    return [*assembly, *design, *ft_design, *faults, *trajectories, *certified]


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


def measure(claims, match: str | None = None) -> list[tuple[Claim, float]]:
    """Run each claim function (those that may match ``match``); ``(claim, seconds)`` rows.

    A claim that raises is a FAIL row naming the error, not a crash.
    """
    rows = []
    for fn in claims:
        if match and not _may_match(fn, match):
            continue  # do not pay for a claim that cannot match
        t0 = time.perf_counter()
        try:
            claim = fn()
        except Exception as exc:  # noqa: BLE001 - a crashing claim is a FAIL row, not a crash
            claim = Claim(getattr(fn, "__name__", "?"), "-", f"error: {exc!r}", False)
        if match and not _may_match(fn, match, claim.name):
            continue
        rows.append((claim, time.perf_counter() - t0))
    return rows


def report(rows, markdown: bool = False) -> tuple[str, int]:
    """The printed table of :func:`measure`'s rows and the exit status (1 on any FAIL)."""
    if not rows:
        return "no claims", 1
    out = []
    if markdown:
        cell = lambda t: str(t).replace("|", "\\|")
        out.append("| claim | paper | modarm, measured now | status | time |")
        out.append("|---|---|---|---|---|")
        for c, dt in rows:
            out.append(f"| {cell(c.name)} | {cell(c.paper)} | {cell(c.measured)} | "
                       f"{c.status} | {dt:.1f} s |")
    else:
        w = max(len(c.name) for c, _ in rows)
        wp = max(len(c.paper) for c, _ in rows)
        out.append(f"{'claim':<{w}}  {'paper':<{wp}}  measured")
        for c, dt in rows:
            out.append(f"{c.name:<{w}}  {c.paper:<{wp}}  {c.measured}  [{c.status}]  "
                       f"({dt:.1f} s)")
    for c, _ in rows:
        if c.status == "DEVIATES":
            out.append(f"\nDEVIATES: {c.name}: {c.deviation}")
    failed = sum(c.status == "FAIL" for c, _ in rows)
    deviates = sum(c.status == "DEVIATES" for c, _ in rows)
    passed = len(rows) - failed - deviates
    tail = f", {deviates} deviate from the paper (measured, documented)" if deviates else ""
    out.append(f"\n{passed} passed, {failed} failed{tail}")
    return "\n".join(out), 1 if failed else 0


def run(args) -> int:
    text, status = report(measure(all_claims(), args.match), getattr(args, "markdown", False))
    print(text)
    return status
