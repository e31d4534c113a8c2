"""``modarm reproduce``: the paper's claims, each measured now, with pass/fail.

Each capability contributes rows from a ``claims`` module holding ``CLAIMS``, a list of
functions returning :class:`Claim`. A claim computes its value (nothing is hard-coded) and
cites the paper's section, table or equation in its name.
"""

from __future__ import annotations

import textwrap
import time

from modarm.claim import Claim

#: the width of the plain table (``--markdown`` rows are not wrapped)
WIDTH = 100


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
    from modarm.cli_inputs import epilog

    p = sub.add_parser("reproduce", help="check the paper's claims now (exit 1 if any fails)",
                       description="Measure each of the paper's claims that modarm reproduces "
                                   "and print paper value, measured value and pass/fail.",
                       **epilog("modarm reproduce              # every claim (about 2 min)",
                                'modarm reproduce -k "Eq. 6"   # the claims matching a text',
                                "modarm reproduce --markdown   # the README's table"))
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
        for k, (c, dt) in enumerate(rows):
            out.extend(_plain_row(c, dt, first=k == 0))
    for c, _ in rows:
        if c.status == "DEVIATES":
            text = f"DEVIATES: {c.name}: {c.deviation}"
            out.append("\n" + (text if markdown else "\n".join(
                textwrap.wrap(text, WIDTH, subsequent_indent="  ", break_on_hyphens=False))))
    failed = sum(c.status == "FAIL" for c, _ in rows)
    deviates = sum(c.status == "DEVIATES" for c, _ in rows)
    passed = len(rows) - failed - deviates
    tail = f", {deviates} deviate from the paper (measured, documented)" if deviates else ""
    out.append(f"\n{passed} passed, {failed} failed{tail}")
    return "\n".join(out), 1 if failed else 0


def _plain_row(c: Claim, dt: float, first: bool) -> list[str]:
    """One claim as lines of at most :data:`WIDTH` columns: status, name and time, then the
    paper's value and modarm's, each wrapped under its label."""
    status = f"{c.status:<8}  "
    tail = f"  {dt:.1f} s"
    name = textwrap.wrap(c.name, WIDTH - len(status) - len(tail), break_on_hyphens=False)
    lines = [] if first else [""]
    lines.append(f"{status}{name[0]:<{WIDTH - len(status) - len(tail)}}{tail}".rstrip())
    lines += [" " * len(status) + x for x in name[1:]]
    for label, text in (("paper:", c.paper), ("modarm:", c.measured)):
        lines += textwrap.wrap(str(text), WIDTH, initial_indent=f"{'':10}{label:<8}",
                               subsequent_indent=" " * 18, break_on_hyphens=False) or [
            f"{'':10}{label}"]
    return lines


def run(args) -> int:
    text, status = report(measure(all_claims(), args.match), getattr(args, "markdown", False))
    print(text)
    return status
