"""The paper's Table 1 (modules) and Table 2 (D-H parameters) as text."""

from __future__ import annotations

import math


def format_assembly_table(assembly) -> str:
    """Table 1: one row per module row, ``link#  angle#  joint#`` (the wrist shown as W)."""
    lines = ["      link#  angle#  joint#"]
    for i, row in enumerate(assembly.rows, 1):
        joint = ("W" if row.joint == 0 else f"W{row.joint}") if row.is_wrist else str(row.joint)
        lines.append(f"{i:>4}  {row.link:>5}  {row.orientation:>6}  {joint:>6}")
    return "\n".join(lines)


def _fmt(x: float, digits: int = 4) -> str:
    s = f"{x:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def format_dh_table(chain, *, limits: bool = True) -> str:
    """Table 2: ``DOF  d  a  alpha`` (+ theta offset and limits), degrees, one row a joint.

    A prismatic joint's limits are lengths (its value adds to ``d``), marked ``prismatic``.
    """
    head = f"{'DOF':>4}  {'d':>8}  {'a':>8}  {'alpha':>8}  {'offset':>8}"
    if limits:
        head += f"  {'min':>8}  {'max':>8}"
    lines = [head]
    for i in range(chain.n):
        alpha = "-" if i == chain.n - 1 and chain.alpha[i] == 0 else _fmt(math.degrees(chain.alpha[i]), 2)
        row = (f"{i + 1:>4}  {_fmt(chain.d[i]):>8}  {_fmt(chain.a[i]):>8}  {alpha:>8}  "
               f"{_fmt(math.degrees(chain.theta_offset[i]), 2):>8}")
        prismatic = bool(chain.prismatic[i])
        value = (lambda x, digits: _fmt(x)) if prismatic else (
            lambda x, digits: _fmt(math.degrees(x), digits))
        if limits:
            row += f"  {value(chain.q_min[i], 1):>8}  {value(chain.q_max[i], 1):>8}"
        if prismatic:
            row += "  prismatic"
        if chain.locked[i]:
            row += f"  locked at {value(chain.locked_q[i], 2)}"
        lines.append(row)
    return "\n".join(lines)


def format_chain_table(chain, db, model=None) -> str:
    """A chain of modules, one line per module: its ID and name, the connectors it enters
    and leaves by, the mounting orientation ``k/R`` and its joints (the D-H joint numbers
    when the compiled ``model`` is given)."""
    from modarm.modules.chain import validate_chain

    res = validate_chain(chain, db)
    dh_of = {}
    if model is not None:
        for n, (i, jid) in enumerate(model.joints, 1):
            dh_of.setdefault(i, []).append(f"{n}:{jid}")
    rows = [("#", "module", "name", "in", "out", "k/R", "joints")]
    for i, (e, r) in enumerate(zip(chain, res)):
        joints = dh_of.get(i) or [j.id for j in r.module.joints if j.movable]
        rows.append((str(i), e.module, r.module.name, e.in_connector or "-",
                     e.out_connector or "-", f"{e.orientation}/{e.symmetry}" if i else "-",
                     ", ".join(joints) or "-"))
    width = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(r, width)).rstrip() for r in rows)
