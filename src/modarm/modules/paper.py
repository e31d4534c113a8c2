"""The paper's catalog (DESIGN.md's module model) as a general module database.

Each module of a :class:`modarm.task.model.Catalog` becomes a :class:`Module` whose transform
from its input interface to its output interface is DESIGN.md's, exactly
(``S = [[0,0,1],[0,-1,0],[1,0,0]]``)::

    link L, then orientation k : Tz(L) Rz(360 k / R)
    joint type 0 (roll)        : Tz(l1) Rz(q) Tz(d + l2)
    joint type 1 (turret)      : Rz(q) Tz(d) S Tz(l1 + l2)
    joint type 2 (elbow-out)   : Tz(l1) S Rz(q) Tz(d + l2)
    joint type 3 (pivot)       : Tz(l1) S Rz(q) Tz(d) S Tz(l2)
    wrist                      : Tz(l1) Rz(q1) S Rz(q2) S Rz(q3) Tz(l2)

An interface frame is a connector's frame: an output connector's pose is the interface frame
(z along the chain), an input connector's pose is ``Rx(180 deg)`` at the body origin (z out of
the body, backwards), so that the connection rule puts the next body's frame on the previous
module's output interface turned by ``Rz(360 k / R)``. Corners of the module skeleton (the
point after ``Tz(d)`` of types 1 and 3) are fixed joints, whose origins are skeleton points.

Connector types alternate ``paper_link`` (base and joint outputs, link inputs) and
``paper_joint`` (link outputs, joint and wrist inputs), so a chain is the paper's Table 1:
``base, (link, joint)*, link, wrist`` (3-D) or ``base, (link, joint)+, tool`` (planar, the
tool point being the last joint module's output interface). The relative orientation k sits
between a link and the next joint or wrist: each link's output connector has symmetry R (the
catalog's ``orientations``), every other connector 1. The base module (``base``) stands on
the world by its ``"base"`` connector; its body frame is the base interface (DESIGN.md: the
world frame unless the task places the base elsewhere). The wrist's tool point is its
``"eef"`` connector.

:func:`paper_db` with ``expanded=True`` is the CoBRA form of the same catalog: each link has R
output connectors ``out0 .. out{R-1}``, rotated copies ``Tz(L) Rz(360 k / R)`` with R = 1
each, as CoBRA expresses mounting orientations; :func:`paper_chain` maps an assembly to
either form.
"""

from __future__ import annotations

import math

import numpy as np

from modarm.modules.chain import Chain, ChainElement
from modarm.modules.model import (
    BASE_TYPE,
    EEF_TYPE,
    RX180,
    Body,
    Connector,
    Joint,
    Module,
    ModuleDB,
    ModuleHeader,
)

#: connector type of base / joint outputs and link inputs
TO_LINK = "paper_link"
#: connector type of link outputs and joint / wrist inputs
TO_JOINT = "paper_joint"
#: DESIGN.md's S (a rotation, S S = I) as a 4x4 transform
S4 = np.array([[0.0, 0, 1, 0], [0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]])


def _tz(L: float) -> np.ndarray:
    T = np.eye(4)
    T[2, 3] = L
    return T


def _rz(a: float) -> np.ndarray:
    T = np.eye(4)
    if a:
        c, s = math.cos(a), math.sin(a)
        T[0, 0], T[0, 1], T[1, 0], T[1, 1] = c, -s, s, c
    return T


def link_id(number: int) -> str:
    """Module ID of link module ``number``."""
    return f"L{number}"


def joint_id(number: int) -> str:
    """Module ID of joint module ``number``."""
    return f"J{number}"


def wrist_id(number: int) -> str:
    """Module ID of wrist module ``number``."""
    return f"W{number}"


#: module IDs of the base and of the planar tool point
BASE_ID, TOOL_ID = "base", "tool"


def _in(cid="in", kind=TO_JOINT) -> Connector:
    return Connector(cid, RX180, "f", kind)


def _out(pose=None, cid="out", kind=TO_LINK, symmetry=1) -> Connector:
    return Connector(cid, np.eye(4) if pose is None else pose, "m", kind, symmetry=symmetry)


def _tcp() -> Connector:
    return Connector("tcp", np.eye(4), "m", EEF_TYPE)


def _rev(jid, parent, child, pp, pc, lo, hi) -> Joint:
    return Joint(jid, "revolute", parent, child, pp, pc, q_min=lo, q_max=hi)


def _fixed(parent, child, pc) -> Joint:
    return Joint("corner", "fixed", parent, child, np.eye(4), pc)


def base_module() -> Module:
    """The base: its body frame is the base interface; output ``out`` at the body origin."""
    world = Connector("world", RX180, "f", BASE_TYPE)
    return Module(ModuleHeader(BASE_ID, "base interface"),
                  (Body("base", connectors=(world, _out(kind=TO_LINK))),))


def tool_module() -> Module:
    """The planar tool point: the last joint module's output interface as a TCP."""
    return Module(ModuleHeader(TOOL_ID, "tool point"),
                  (Body("tool", connectors=(_in(kind=TO_LINK), _tcp())),))


def link_module(link, orientations: int, expanded: bool = False) -> Module:
    """Link module ``Tz(L)``: output of symmetry R, or R rotated copies (``expanded``)."""
    L = float(link.length)
    if expanded:
        outs = tuple(_out(_tz(L) @ _rz(2.0 * math.pi * k / orientations), f"out{k}", TO_JOINT)
                     for k in range(orientations))
    else:
        outs = (_out(_tz(L), kind=TO_JOINT, symmetry=orientations),)
    return Module(ModuleHeader(link_id(link.number), f"link L = {L:g}"),
                  (Body(link_id(link.number), connectors=(_in(kind=TO_LINK),) + outs),))


def joint_module(m) -> Module:
    """Joint module of type 0-3 (DESIGN.md), one revolute joint ``q``."""
    lo, hi = m.th_min, m.th_max
    name = f"joint type {m.type} (l1 {m.l1:g}, d {m.d:g}, l2 {m.l2:g})"
    p, c, a = "proximal", "distal", "arm"
    if m.type == 0:
        bodies = (Body(p, connectors=(_in(),)), Body(c, connectors=(_out(),)))
        joints = (_rev("q", p, c, _tz(m.l1), _tz(m.d + m.l2), lo, hi),)
    elif m.type == 1:
        bodies = (Body(p, connectors=(_in(),)), Body(c), Body(a, connectors=(_out(),)))
        joints = (_rev("q", p, c, np.eye(4), _tz(m.d), lo, hi),
                  _fixed(c, a, S4 @ _tz(m.l1 + m.l2)))
    elif m.type == 2:
        bodies = (Body(p, connectors=(_in(),)), Body(c, connectors=(_out(),)))
        joints = (_rev("q", p, c, _tz(m.l1) @ S4, _tz(m.d + m.l2), lo, hi),)
    elif m.type == 3:
        bodies = (Body(p, connectors=(_in(),)), Body(c), Body(a, connectors=(_out(),)))
        joints = (_rev("q", p, c, _tz(m.l1) @ S4, _tz(m.d), lo, hi),
                  _fixed(c, a, S4 @ _tz(m.l2)))
    else:  # the task reader validates joint types; this is a programming error
        raise ValueError(f"unknown joint type {m.type}")
    return Module(ModuleHeader(joint_id(m.number), name), bodies, joints)


def wrist_module(w) -> Module:
    """The roll-pitch-roll wrist: ``Tz(l1) Rz(q1) S Rz(q2) S Rz(q3) Tz(l2)``, TCP ``tcp``."""
    lim = w.limits
    b = ("w0", "w1", "w2", "w3")
    bodies = (Body(b[0], connectors=(_in(),)), Body(b[1]), Body(b[2]),
              Body(b[3], connectors=(_tcp(),)))
    joints = (_rev("q1", b[0], b[1], _tz(w.l1), S4, lim[0, 0], lim[0, 1]),
              _rev("q2", b[1], b[2], np.eye(4), S4, lim[1, 0], lim[1, 1]),
              _rev("q3", b[2], b[3], np.eye(4), _tz(w.l2), lim[2, 0], lim[2, 1]))
    return Module(ModuleHeader(wrist_id(w.number), f"wrist (l1 {w.l1:g}, l2 {w.l2:g})"),
                  bodies, joints)


def paper_db(catalog, *, expanded: bool = False) -> ModuleDB:
    """The catalog as a :class:`ModuleDB` (``expanded``: the CoBRA form, R output copies)."""
    R = int(catalog.orientations)
    mods = [base_module()]
    mods += [link_module(lk, R, expanded) for lk in catalog.links]
    mods += [joint_module(j) for j in catalog.joints]
    mods += [wrist_module(w) for w in catalog.wrists]
    mods.append(tool_module())
    return ModuleDB(tuple(mods), source="<paper catalog>")


def paper_chain(assembly, catalog, *, expanded: bool = False) -> Chain:
    """The chain of :func:`paper_db` equal to a paper :class:`~modarm.assembly.Assembly`.

    Row ``link/k/joint`` gives the link module, then the joint (or wrist) module mounted at
    orientation k; an assembly that does not end in a wrist ends in the ``tool`` module.
    With ``expanded``, the link's output is its copy ``out{k}`` and the connection has R = 1.
    """
    R = int(catalog.orientations)
    els = [ChainElement(BASE_ID, None, "out")]
    for row in assembly.rows:
        k = row.orientation
        out = f"out{k}" if expanded else "out"
        els.append(ChainElement(link_id(row.link), "in", out, 0, 1))
        kk, RR = (0, 1) if expanded else (k, R)
        if row.is_wrist:
            els.append(ChainElement(wrist_id(row.joint), "in", None, kk, RR))
        else:
            els.append(ChainElement(joint_id(row.joint), "in", "out", kk, RR))
    if not assembly.rows[-1].is_wrist:
        els.append(ChainElement(TOOL_ID, "in", None, 0, 1))
    return Chain(tuple(els))
