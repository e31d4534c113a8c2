"""Serial chains of general modules: a base, modules, an end effector.

A :class:`Chain` is a tuple of :class:`ChainElement` ``(module, in, out, orientation k,
symmetry R)``, base first. The **connection rule** (issue 12's result contract): with P the
world pose of the parent body carrying connector ``out`` (after the parent's joints at their
values), the child body carrying connector ``in`` has world pose::

    P . C_out . Rz(360 k / R) . Rx(180 deg) . inverse(C_in)

each C being a connector's pose in its own body's frame (timor's connection with a mounting
orientation added). The base module's body that carries its ``"base"`` connector has world
pose ``base_pose``; the tool frame is the end effector's TCP, the world pose of its ``"eef"``
connector (body pose . C_eef, as timor's ``to_pin_robot`` places its TCP frame, no flip).

Rules (:func:`validate_chain`):

* element 0 is a base module (exactly one ``"base"`` connector), ``in`` null, orientation 0;
  the last element is an end effector (exactly one ``"eef"`` connector), ``out`` null; a
  single element is a module that is both. ``out`` of the base is not its ``"base"``
  connector, ``in`` of the end effector not its ``"eef"`` connector, ``in != out``.
* consecutive connectors mate: type and size equal, genders m-f, f-m or h-h; ``R`` is the
  connection's number of mounting orientations (``max`` of the two connectors' orders, one
  dividing the other) and ``0 <= k < R``.
* inside a module the chain follows the joint tree from the ``in`` body to the ``out`` body.
  A joint may be passed child to parent: its axis is then reversed, so that q stays the
  module's own joint value and keeps its limits. (timor builds such chains too, but keeps the
  axis, so its q for that joint is the negative of the module's; modarm's is the module's.)
  Joints off that path must be fixed (modarm builds serial chains); passive joints are not
  supported (timor cannot build them either).

The text form (:func:`parse_chain`, :func:`format_chain`) is one token per module,
``MODULE[IN>OUT]@K``, where the connectors and the orientation can be left out when the DB
makes them unique: ``"base J2 i_30 J2@1 eef"``.

:func:`count_chains` counts the chains of a DB (the analogue of paper Eq. 6) by dynamic
programming over connector types, and :func:`assembly_problem` says why no chain can be
assembled, if none can.
"""

from __future__ import annotations

import math
import re
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from modarm.modules._errors import ChainError
from modarm.modules.model import (
    BASE_TYPE,
    EEF_TYPE,
    RX180,
    Connector,
    Module,
    ModuleDB,
    connection_symmetry,
)

#: characters a module or connector ID may not contain in the text form
_TEXT_RESERVED = re.compile(r"[\s\[\]>@]")


@dataclass(frozen=True)
class ChainElement:
    """One module of a chain.

    Parameters
    ----------
    module : str
        Module ID.
    in_connector : str or None
        The connector facing the base (None for the base).
    out_connector : str or None
        The connector facing the tool (None for the end effector).
    orientation : int
        Mounting orientation k of the connection at ``in_connector``, ``0 <= k < symmetry``.
    symmetry : int
        R, the connection's number of mounting orientations (1 for the base).
    """

    module: str
    in_connector: str | None = None
    out_connector: str | None = None
    orientation: int = 0
    symmetry: int = 1

    def to_json(self) -> dict:
        """``{"module", "in", "out", "orientation", "symmetry"}`` (the result contract)."""
        return {"module": self.module, "in": self.in_connector, "out": self.out_connector,
                "orientation": self.orientation, "symmetry": self.symmetry}

    def __str__(self) -> str:
        s = f"{self.module}[{self.in_connector or ''}>{self.out_connector or ''}]"
        return s + (f"@{self.orientation}" if self.orientation else "")


@dataclass(frozen=True)
class Chain:
    """A serial chain of modules, base first (hashable: a search can cache by it)."""

    elements: tuple[ChainElement, ...]

    def __post_init__(self):
        object.__setattr__(self, "elements", tuple(self.elements))

    def __len__(self) -> int:
        return len(self.elements)

    def __iter__(self):
        return iter(self.elements)

    def __getitem__(self, i):
        return self.elements[i]

    @property
    def modules(self) -> tuple[str, ...]:
        """Module IDs, base first."""
        return tuple(e.module for e in self.elements)

    def replace_element(self, index: int, **changes) -> Chain:
        """A copy with element ``index`` changed (pure; not validated)."""
        els = list(self.elements)
        old = els[index]
        els[index] = ChainElement(**{**old.__dict__, **changes})
        return Chain(tuple(els))

    def to_json(self) -> list[dict]:
        """The ``chain`` list of the result contract."""
        return [e.to_json() for e in self.elements]

    def __str__(self) -> str:
        return " ".join(str(e) for e in self.elements)


def chain_from_json(items, where: str = "chain") -> Chain:
    """A :class:`Chain` from the contract's list of ``{"module", "in", "out", "orientation",
    "symmetry"}`` (types checked here; :func:`validate_chain` checks it against a DB)."""
    if not isinstance(items, list) or not items:
        raise ChainError(f"{where}: expected a non-empty list of modules, got {items!r}")
    out = []
    for i, d in enumerate(items):
        w = f"{where}[{i}]"
        if not isinstance(d, dict):
            raise ChainError(f"{w}: expected an object, got {d!r}")
        unknown = set(d) - {"module", "in", "out", "orientation", "symmetry"}
        if unknown:
            raise ChainError(f"{w}: unknown key {min(unknown)!r} (expected module, in, "
                             "out, orientation, symmetry)")
        if not isinstance(d.get("module"), str) or not d["module"]:
            raise ChainError(f"{w}.module: expected a module ID, got {d.get('module')!r}")
        for key in ("in", "out"):
            v = d.get(key)
            if v is not None and (not isinstance(v, str) or not v):
                raise ChainError(f"{w}.{key}: expected a connector ID or null, got {v!r}")
        for key, default in (("orientation", 0), ("symmetry", 1)):
            v = d.get(key, default)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ChainError(f"{w}.{key}: expected an integer, got {v!r}")
        out.append(ChainElement(d["module"], d.get("in"), d.get("out"),
                                d.get("orientation", 0), d.get("symmetry", 1)))
    return Chain(tuple(out))


def assembly_to_json(chain: Chain, modules_file, base_pose=None) -> dict:
    """The ``assembly`` object of a ``modarm.design/1`` result for a module DB::

        {"catalog": "modules", "modules_file": PATH, "base_pose": 4x4, "chain": [...]}
    """
    T = np.eye(4) if base_pose is None else np.asarray(base_pose, dtype=float)
    return {"catalog": "modules", "modules_file": str(modules_file),
            "base_pose": [[float(x) for x in row] for row in T], "chain": chain.to_json()}


def assembly_from_json(d, where: str = "assembly") -> tuple[Chain, str, np.ndarray]:
    """``(chain, modules_file, base_pose)`` from :func:`assembly_to_json`'s object; errors name
    the JSON path under ``where`` (validate the chain against its DB with
    :func:`validate_chain`)."""
    from modarm.modules._errors import FieldError
    from modarm.modules.model import as_pose

    if not isinstance(d, dict):
        raise ChainError(f"{where}: expected an object, got {d!r}")
    for key in ("catalog", "modules_file", "base_pose", "chain"):
        if key not in d:
            raise ChainError(f"{where}: missing key {key!r}")
    unknown = set(d) - {"catalog", "modules_file", "base_pose", "chain"}
    if unknown:
        raise ChainError(f"{where}.{min(unknown)}: unknown key (expected catalog, modules_file, "
                         "base_pose, chain)")
    if d["catalog"] != "modules":
        raise ChainError(f"{where}.catalog: expected \"modules\", got {d['catalog']!r}")
    if not isinstance(d["modules_file"], str) or not d["modules_file"]:
        raise ChainError(f"{where}.modules_file: expected a path, got {d['modules_file']!r}")
    try:
        base = as_pose(d["base_pose"], "base_pose")
    except FieldError as e:
        raise ChainError(f"{where}.base_pose: {e.message}") from None
    return chain_from_json(d["chain"], f"{where}.chain"), d["modules_file"], base


# -- passing through a module ----------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Passage:
    """How a chain passes through one module: from the entry body to the exit body.

    ``order`` lists every body of the module in traversal order from the entry body as
    ``(body_id, joint_index, forward, on_path)`` (``joint_index`` -1 for the entry body):
    the body is reached from the previous one by that joint, parent to child (``forward``)
    or child to parent. ``path`` lists the joints from entry to exit as
    ``(joint_index, forward)``.
    """

    module: Module
    entry: str
    exit: str
    order: tuple[tuple[str, int, bool, bool], ...]
    path: tuple[tuple[int, bool], ...]
    reached_from: dict

    @property
    def dof(self) -> int:
        """Movable joints on the path."""
        return sum(1 for j, _ in self.path if self.module.joints[j].movable)

    def movable(self) -> list[tuple[int, bool]]:
        """``(joint_index, forward)`` of the movable joints on the path, entry to exit."""
        return [(j, f) for j, f in self.path if self.module.joints[j].movable]


def passage(module: Module, entry: str, exit_: str) -> Passage:
    """The :class:`Passage` of ``module`` from body ``entry`` to body ``exit_`` (cached).

    Raises
    ------
    ChainError
        If a movable joint lies off the path, or a joint on it is passive.
    """
    cache = module.__dict__.setdefault("_passages", {})
    key = (entry, exit_)
    if key in cache:
        return cache[key]
    adj = defaultdict(list)
    for ji, j in enumerate(module.joints):
        adj[j.parent].append((ji, True, j.child))
        adj[j.child].append((ji, False, j.parent))
    prev = {entry: None}
    order = [entry]
    k = 0
    while k < len(order):  # breadth first from the entry body, in joint order
        b = order[k]
        k += 1
        for ji, fwd, nb in adj[b]:
            if nb not in prev:
                prev[nb] = (b, ji, fwd)
                order.append(nb)
    path = []
    b = exit_
    while prev[b] is not None:
        pb, ji, fwd = prev[b]
        path.append((ji, fwd))
        b = pb
    path.reverse()
    on_path = {entry} | {module.joints[j].child if f else module.joints[j].parent
                         for j, f in path}
    path_joints = {j for j, _ in path}
    for ji, j in enumerate(module.joints):
        if j.movable and ji not in path_joints:
            raise ChainError(f"module {module.id!r}: joint {j.id!r} is not on the way from "
                             f"body {entry!r} to body {exit_!r}; modarm builds serial chains, "
                             "so joints off that way must be fixed")
        if j.passive and ji in path_joints:
            raise ChainError(f"module {module.id!r}: joint {j.id!r} is passive; modarm "
                             "builds chains of actuated joints only")
    rows = tuple((b, -1, True, True) if prev[b] is None else
                 (b, prev[b][1], prev[b][2], b in on_path) for b in order)
    p = Passage(module, entry, exit_, rows, tuple(path), prev)
    cache[key] = p
    return p


def _world_connector(module: Module, what: str) -> Connector:
    kind = BASE_TYPE if what == "base" else EEF_TYPE
    found = [c for c in module.connectors if c.type == kind]
    if not found:
        raise ChainError(f"module {module.id!r} is not {'a base' if what == 'base' else 'an end effector'}"
                         f" (no connector of type {kind!r})")
    if len(found) > 1:
        raise ChainError(f"module {module.id!r} has {len(found)} connectors of type {kind!r} "
                         f"({', '.join(c.id for c in found)}); modarm needs exactly one")
    return found[0]


def world_connector(module: Module) -> Connector:
    """The base module's ``"base"`` connector (ChainError unless exactly one)."""
    return _world_connector(module, "base")


def tcp_connector(module: Module) -> Connector:
    """The end effector's ``"eef"`` connector, its TCP (ChainError unless exactly one)."""
    return _world_connector(module, "eef")


# -- validation -------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ResolvedElement:
    """A validated chain element: its module, connectors and passage."""

    element: ChainElement
    module: Module
    c_in: Connector | None     # None for the base
    c_out: Connector | None    # None for the end effector
    world: Connector | None    # the base's "base" connector (element 0)
    tcp: Connector | None      # the end effector's "eef" connector (last element)
    passage: Passage


def _where(i: int, e: ChainElement) -> str:
    return f"chain element {i + 1} ({e.module})"


def validate_chain(chain: Chain, db: ModuleDB, *, prefix: bool = False
                   ) -> tuple[ResolvedElement, ...]:
    """Check ``chain`` against ``db`` and resolve it; raises :class:`ChainError` (one line).

    With ``prefix``, the chain may stop before its end effector (its last element keeps an
    ``out`` connector and need not be an end effector).
    """
    if not isinstance(chain, Chain) or len(chain) == 0:
        raise ChainError("chain: expected at least one module (a base and an end effector)")
    last = len(chain) if prefix else len(chain) - 1
    out: list[ResolvedElement] = []
    for i, e in enumerate(chain.elements):
        w = _where(i, e)
        if e.module not in db:
            raise ChainError(f"{w}: no module {e.module!r} in {db.source}")
        m = db[e.module]
        for key, cid in (("in", e.in_connector), ("out", e.out_connector)):
            if cid is not None and not m.has_connector(cid):
                raise ChainError(f"{w}: no connector {cid!r} in module {m.id!r} (it has "
                                 f"{', '.join(c.id for c in m.connectors)})")
        world = tcp = None
        try:
            if i == 0:
                world = world_connector(m)
            if i == last:
                tcp = tcp_connector(m)
        except ChainError as err:
            where = "the first module must be a base" if i == 0 and world is None else \
                "the last module must be an end effector"
            raise ChainError(f"{w}: {where}: {err}") from None
        if i == 0:
            if e.in_connector is not None:
                raise ChainError(f"{w}: expected in = null for the base (it stands on the world "
                                 f"by its connector {world.id!r}), got {e.in_connector!r}")
            if e.orientation != 0 or e.symmetry != 1:
                raise ChainError(f"{w}: expected orientation 0 and symmetry 1 for the base, got "
                                 f"{e.orientation} and {e.symmetry}")
        elif e.in_connector is None:
            raise ChainError(f"{w}: expected an 'in' connector")
        if i == last:
            if e.out_connector is not None:
                raise ChainError(f"{w}: expected out = null for the end effector (its tool is "
                                 f"connector {tcp.id!r}), got {e.out_connector!r}")
        elif e.out_connector is None:
            raise ChainError(f"{w}: expected an 'out' connector")
        c_in = m.connector(e.in_connector) if e.in_connector is not None else None
        c_out = m.connector(e.out_connector) if e.out_connector is not None else None
        if c_in is not None and c_out is not None and c_in.id == c_out.id:
            raise ChainError(f"{w}: expected different in and out connectors, got {c_in.id!r} twice")
        if world is not None and c_out is not None and c_out.id == world.id:
            raise ChainError(f"{w}: the base's out connector cannot be its world connector "
                             f"{world.id!r}")
        if tcp is not None and c_in is not None and c_in.id == tcp.id:
            raise ChainError(f"{w}: the end effector's in connector cannot be its TCP {tcp.id!r}")
        if i > 0:
            prev = out[-1]
            p_out = prev.c_out
            if not p_out.fits(c_in):
                raise ChainError(f"{w}: connector {c_in} does not mate with connector {p_out} of "
                                 f"{_where(i - 1, prev.element)}: {_misfit(p_out, c_in)}")
            R = connection_symmetry(p_out, c_in)
            if R is None:
                raise ChainError(f"{w}: connectors {p_out.id!r} and {c_in.id!r} have "
                                 f"{p_out.symmetry} and {c_in.symmetry} mounting orientations; "
                                 "one must divide the other")
            if e.symmetry != R:
                raise ChainError(f"{w}: expected symmetry {R} for this connection, got "
                                 f"{e.symmetry}")
            if not 0 <= e.orientation < R:
                raise ChainError(f"{w}: expected an orientation in 0..{R - 1}, got "
                                 f"{e.orientation}")
        entry = m.connector_body((c_in or world).id).id
        if c_out is None and tcp is None:  # a prefix's last module without an out connector
            break
        exit_ = m.connector_body((c_out or tcp).id).id
        try:
            p = passage(m, entry, exit_)
        except ChainError as err:
            raise ChainError(f"{w}: {err}") from None
        out.append(ResolvedElement(e, m, c_in, c_out, world, tcp, p))
    return tuple(out)


def _misfit(a: Connector, b: Connector) -> str:
    if a.type != b.type:
        return f"types {a.type!r} and {b.type!r} differ"
    if a.size != b.size:
        return f"sizes {list(a.size)} and {list(b.size)} differ"
    return f"genders {a.gender} and {b.gender} do not fit (m-f, f-m, h-h)"


def make_chain(db: ModuleDB, items) -> Chain:
    """A validated chain from ``(module, in, out, k)`` tuples, R filled in from the DB."""
    chain = Chain(tuple(_with_symmetry(db, items)))
    validate_chain(chain, db)
    return chain


def _with_symmetry(db: ModuleDB, items) -> list[ChainElement]:
    """Chain elements from ``(module, in, out[, k])`` with R taken from the connections."""
    els = []
    prev_out = None
    for i, it in enumerate(items):
        module, cin, cout, k = tuple(it) if len(it) == 4 else tuple(it) + (0,)
        R = 1
        if i > 0 and module in db and prev_out is not None and cin is not None:
            m = db[module]
            if m.has_connector(cin):
                R = connection_symmetry(prev_out, m.connector(cin)) or 1
        els.append(ChainElement(module, cin, cout, int(k), R))
        if module in db and cout is not None and db[module].has_connector(cout):
            prev_out = db[module].connector(cout)
        else:
            prev_out = None
    return els


# -- kinematics by direct composition (the general model's reference) ------------------------
def _rz(angle: float) -> np.ndarray:
    T = np.eye(4)
    if angle:
        c, s = math.cos(angle), math.sin(angle)
        T[0, 0], T[0, 1], T[1, 0], T[1, 1] = c, -s, s, c
    return T


def connection_transform(c_out: Connector, c_in: Connector, k: int, R: int) -> np.ndarray:
    """``C_out . Rz(360 k / R) . Rx(180 deg) . inverse(C_in)``: parent body -> child body."""
    return c_out.pose @ _rz(2.0 * math.pi * k / R) @ RX180 @ np.linalg.inv(c_in.pose)


def _step(joint, forward: bool, T, q):
    """The next body's pose after ``joint`` at q (forward: parent -> child)."""
    if forward:
        return T @ joint.pose_parent @ joint.motion(q) @ joint.pose_child
    return T @ np.linalg.inv(joint.pose_child) @ joint.motion(-q) @ np.linalg.inv(joint.pose_parent)


@dataclass(frozen=True, eq=False)
class ChainWalk:
    """World poses along a chain at given joint values (batched over q's leading shape).

    Attributes
    ----------
    bodies : list of (element, body_id, frame_index, pose (..., 4, 4))
        Every body of every module, in chain order; ``frame_index`` is the number of chain
        joints before it (the D-H frame it moves with).
    joints : list of (element, joint_id, chain_index, frame (..., 4, 4), prismatic)
        Movable joints in chain order; ``frame`` has its z axis along the direction a positive
        joint value turns about or slides along (reversed for a joint passed child to parent)
        and its origin on the axis, both before the joint's motion.
    points : list of (frame_index, point (..., 3))
        The skeleton: connector and joint origins (fixed joints included) in chain order.
    tcp : ndarray, shape (..., 4, 4)
        The tool frame.
    """

    bodies: list
    joints: list
    points: list
    tcp: np.ndarray


def walk(chain: Chain, db: ModuleDB, q=None, base_pose=None,
         resolved: tuple[ResolvedElement, ...] | None = None) -> ChainWalk:
    """Compose the chain's transforms at joint values ``q`` (..., n), radians / length unit.

    This is the general model's direct kinematics (no D-H): every body's pose, the joint
    frames, the skeleton points and the TCP. ``q=None`` means zero.
    """
    res = validate_chain(chain, db) if resolved is None else resolved
    n = sum(r.passage.dof for r in res)
    q = np.zeros(n) if q is None else np.asarray(q, dtype=float)
    if q.shape[-1] != n:
        raise ValueError(f"q has {q.shape[-1]} values, the chain has {n} joints")
    batch = q.shape[:-1]
    T = np.broadcast_to(np.eye(4) if base_pose is None else np.asarray(base_pose, float),
                        batch + (4, 4))
    bodies, joints, points = [], [], []
    ji = 0
    prev_pose = None
    for i, r in enumerate(res):
        m = r.module
        if i > 0:
            p = res[i - 1]
            T = prev_pose @ connection_transform(p.c_out, r.c_in, r.element.orientation,
                                                 r.element.symmetry)
        pose = {r.passage.entry: T}
        frame = {r.passage.entry: ji}
        # the skeleton enters the module at its in connector (the base: its world connector)
        points.append((ji, (T @ (r.c_in or r.world).pose)[..., :3, 3]))
        for body_id, jidx, fwd, on_path in r.passage.order:
            if jidx < 0:
                continue
            j = m.joints[jidx]
            src = r.passage.reached_from[body_id][0]
            Tsrc = pose[src]
            if on_path:
                if fwd:
                    F = Tsrc @ j.pose_parent
                else:
                    F = Tsrc @ np.linalg.inv(j.pose_child)
                points.append((frame[src], F[..., :3, 3]))
                if j.movable:
                    Fz = F.copy() if fwd else F @ RX180  # reversed axis: z -> -z
                    joints.append((i, j.id, ji, Fz, j.type == "prismatic"))
                    qi = q[..., ji]
                    ji += 1
                else:
                    qi = np.zeros(batch)
            else:
                qi = np.zeros(batch)
            pose[body_id] = _step(j, fwd, Tsrc, qi)
            frame[body_id] = ji if on_path else frame[src]
        # bodies off the path move with the body they hang from (their joints are fixed)
        for body_id, jidx, fwd, on_path in r.passage.order:
            bodies.append((i, body_id, frame[body_id], pose[body_id]))
        exit_pose = pose[r.passage.exit]
        if r.c_out is not None:
            points.append((frame[r.passage.exit], (exit_pose @ r.c_out.pose)[..., :3, 3]))
        if r.tcp is not None:
            tcp = exit_pose @ r.tcp.pose
            points.append((frame[r.passage.exit], tcp[..., :3, 3]))
        prev_pose = exit_pose
    return ChainWalk(bodies, joints, points, tcp)


def chain_fk(chain: Chain, db: ModuleDB, q, base_pose=None) -> np.ndarray:
    """Tool (TCP) pose by direct composition of the module transforms: (..., n) -> (..., 4, 4)."""
    return walk(chain, db, q, base_pose).tcp


def chain_dof(chain: Chain, db: ModuleDB) -> int:
    """Degrees of freedom of a (valid) chain."""
    return sum(r.passage.dof for r in validate_chain(chain, db))


# -- text form --------------------------------------------------------------------------------
_TOKEN = re.compile(r"^(?P<module>[^\s\[\]>@]+)(?:\[(?P<cin>[^\s\[\]>@]*)>(?P<cout>[^\s\[\]>@]*)\])?"
                    r"(?:@(?P<k>\d+))?$")


def _candidates_in(m: Module, prev_out: Connector | None, is_last: bool) -> list[Connector]:
    tcp = [c.id for c in m.connectors if c.type == EEF_TYPE] if is_last else []
    return [c for c in m.connectors if prev_out is not None and prev_out.fits(c)
            and c.id not in tcp]


def _candidates_out(m: Module, cin: str | None, is_base: bool, next_m: Module | None):
    base = [c.id for c in m.connectors if c.type == BASE_TYPE] if is_base else []
    cands = [c for c in m.connectors if c.id != cin and c.id not in base
             and c.type not in (BASE_TYPE, EEF_TYPE)]
    if len(cands) > 1 and next_m is not None:
        fitting = [c for c in cands if any(c.fits(d) for d in next_m.connectors)]
        if fitting:
            cands = fitting
    return cands


class _InferError(ChainError):
    """No unique connector for element ``index``; ``done`` holds the ones chosen before."""

    def __init__(self, message, index, done):
        super().__init__(message)
        self.index = index
        self.done = done


def _infer(db: ModuleDB, mods: list[str], explicit: list) -> list[tuple]:
    """In/out connectors for each element: explicit ones, else the unique candidate."""
    n = len(mods)
    res = []
    prev_out = None
    for i, mid in enumerate(mods):
        m = db[mid]
        cin, cout = explicit[i]
        if i == 0:
            cin_v = None
        elif cin is not None:
            cin_v = cin
        else:
            cands = _candidates_in(m, prev_out, i == n - 1)
            if len(cands) != 1:
                why = ("none mates with" if not cands else
                       f"{len(cands)} mate ({', '.join(c.id for c in cands)}) with")
                raise _InferError(f"chain element {i + 1} ({mid}): cannot choose its in "
                                  f"connector: {why} "
                                  f"{prev_out if prev_out else 'the previous module'}; "
                                  f"write {mid}[IN>OUT]", i, res)
            cin_v = cands[0].id
        if i == n - 1:
            cout_v = None
        elif cout is not None:
            cout_v = cout
        else:
            nxt = db.get(mods[i + 1])
            cands = _candidates_out(m, cin_v, i == 0, nxt)
            if len(cands) != 1:
                why = "it has none" if not cands else \
                    f"{len(cands)} fit ({', '.join(c.id for c in cands)})"
                raise _InferError(f"chain element {i + 1} ({mid}): cannot choose its out "
                                  f"connector: {why}; write {mid}[IN>OUT]", i, res)
            cout_v = cands[0].id
        res.append((cin_v, cout_v))
        prev_out = m.connector(cout_v) if cout_v is not None and m.has_connector(cout_v) else None
    return res


def parse_chain(text: str, db: ModuleDB) -> Chain:
    """Parse the text form, e.g. ``"base J2 i_30 J2@1 eef"``, against ``db``.

    One token per module: ``MODULE``, optionally ``[IN>OUT]`` naming its connectors (either
    side may be empty to let the DB choose; the base has no IN, the end effector no OUT) and
    ``@K``, the mounting orientation of its connection to the previous module (default 0).
    The result is validated.
    """
    if not isinstance(text, str) or not text.strip():
        raise ChainError("chain: expected modules like 'base J2 i_30 J2 eef', got nothing")
    mods, explicit, ks = [], [], []
    for i, tok in enumerate(text.split()):
        mt = _TOKEN.match(tok)
        if not mt:
            raise ChainError(f"chain element {i + 1}: expected MODULE, MODULE[IN>OUT] or "
                             f"MODULE@K, got {tok!r}")
        mid = mt["module"]
        if mid not in db:
            raise ChainError(f"chain element {i + 1}: no module {mid!r} in {db.source}")
        mods.append(mid)
        explicit.append((mt["cin"] or None, mt["cout"] or None))
        ks.append(int(mt["k"]) if mt["k"] else 0)
    for i, role, find in ((0, "the first module must be a base", world_connector),
                          (len(mods) - 1, "the last module must be an end effector",
                           tcp_connector)):
        try:
            find(db[mods[i]])
        except ChainError as err:
            raise ChainError(f"chain element {i + 1} ({mods[i]}): {role}: {err}") from None
    try:
        conns = _infer(db, mods, explicit)
    except _InferError as err:
        # a mistake in what was written before (e.g. a connector that does not mate) is the
        # better message: check the modules before this one, with its explicit in connector
        i = err.index
        done = err.done + [(explicit[i][0], explicit[i][1] if i < len(mods) - 1 else None)]
        if i > 0:
            els = _with_symmetry(db, [(m, a, b, k) for m, (a, b), k in zip(mods, done, ks)])
            if done[-1][0] is None:
                els = els[:-1]
            validate_chain(Chain(tuple(els)), db, prefix=True)
        raise ChainError(str(err)) from None
    items = [(mid, cin, cout, k) for mid, (cin, cout), k in zip(mods, conns, ks)]
    return make_chain(db, items)


def format_chain(chain: Chain, db: ModuleDB) -> str:
    """The shortest text form that :func:`parse_chain` reads back as ``chain``."""
    validate_chain(chain, db)
    mods = [e.module for e in chain]
    for e in chain:
        for x in (e.module, e.in_connector, e.out_connector):
            if x is not None and _TEXT_RESERVED.search(x):
                raise ChainError(f"chain: ID {x!r} contains white space or one of '[]>@' and "
                                 "cannot be written in the text form; use the JSON form")
    tokens = []
    for i, e in enumerate(chain):
        # would the DB choose the same connectors with both left out?
        exp = [(x.in_connector, x.out_connector) for x in chain]
        exp[i] = (None, None)
        try:
            same = _infer(db, mods, exp)[i] == (e.in_connector, e.out_connector)
        except ChainError:
            same = False
        tok = e.module
        if not same:
            tok += f"[{e.in_connector or ''}>{e.out_connector or ''}]"
        if e.orientation:
            tok += f"@{e.orientation}"
        tokens.append(tok)
    return " ".join(tokens)


# -- the space of chains ----------------------------------------------------------------------
@dataclass(frozen=True)
class Usage:
    """One way a module can sit in a chain: ``in`` and ``out`` connectors (None at the ends)."""

    module: str
    c_in: Connector | None
    c_out: Connector | None
    dof: int


def usages(db: ModuleDB) -> tuple[list[Usage], list[Usage], list[Usage], list[Usage]]:
    """The ways each module can be used: as base, in the middle, as end effector, or as a
    whole robot (base and end effector at once); the same rules as :func:`validate_chain`."""
    bases, mids, eefs, wholes = [], [], [], []
    for m in db:
        world = tcp = None
        try:
            world = world_connector(m)
        except ChainError:
            pass
        try:
            tcp = tcp_connector(m)
        except ChainError:
            pass
        body = {c.id: m.connector_body(c.id).id for c in m.connectors}

        def ok(a, b, m=m, body=body):
            try:
                return passage(m, body[a.id], body[b.id]).dof
            except ChainError:
                return None

        for c in m.connectors:
            if world is not None and c.id != world.id:
                d = ok(world, c)
                if d is not None:
                    bases.append(Usage(m.id, None, c, d))
            if tcp is not None and c.id != tcp.id:
                d = ok(c, tcp)
                if d is not None:
                    eefs.append(Usage(m.id, c, None, d))
            for c2 in m.connectors:
                if c2.id != c.id:
                    d = ok(c, c2)
                    if d is not None:
                        mids.append(Usage(m.id, c, c2, d))
        if world is not None and tcp is not None:
            d = ok(world, tcp)
            if d is not None:
                wholes.append(Usage(m.id, None, None, d))
    return bases, mids, eefs, wholes


def _weight(out: Connector, cin: Connector) -> int:
    if not out.fits(cin):
        return 0
    return connection_symmetry(out, cin) or 0


@dataclass(frozen=True)
class ChainSpace:
    """The number of chains of a DB within bounds, and how it is made up.

    ``by_size[(modules, dof)]`` counts chains of that many modules (base and end effector
    included) and DOF; every mounting orientation counts as its own chain, as the paper's
    Eq. 6 counts relative orientations.
    """

    total: int
    by_size: dict
    max_modules: int | None
    min_dof: int
    max_dof: int | None
    bases: tuple[str, ...]
    end_effectors: tuple[str, ...]

    def lines(self) -> list[str]:
        """The count and its breakdown as printed by ``modarm count``."""
        if self.min_dof == self.max_dof:
            what = f"{self.min_dof} DOF"
        elif self.max_dof is None:
            what = f"at least {self.min_dof} DOF" if self.min_dof else "any DOF"
        else:
            what = f"{self.min_dof}..{self.max_dof} DOF"
        mods = f" with at most {self.max_modules} modules" if self.max_modules else ""
        out = [f"{self.total:,} chains of {what}{mods}"]
        terms = [f"{c:,} ({n} modules, {d} DOF)" for (n, d), c in sorted(self.by_size.items())]
        if len(terms) > 1:
            out.append("  = " + " + ".join(terms[:6]) + (" + ..." if len(terms) > 6 else ""))
        elif terms:
            out.append(f"  = {terms[0]}")
        out.append(f"  (base {', '.join(self.bases)}; end effector "
                   f"{', '.join(self.end_effectors)}; the module counts include both; every "
                   "mounting orientation counts as a chain of its own)")
        return out


def _selected_usages(db: ModuleDB, bases, end_effectors):
    """:func:`usages`, keeping only the named bases and end effectors (checked)."""
    b_use, m_use, e_use, w_use = usages(db)
    for names, what, test in ((bases, "base", "is_base"), (end_effectors, "end effector", "is_eef")):
        if names is None:
            continue
        if isinstance(names, str):
            raise ChainError(f"expected a list of {what} module IDs, got the string {names!r}")
        for mid in names:
            if mid not in db:
                raise ChainError(f"no module {mid!r} in {db.source}")
            if not getattr(db[mid], test):
                raise ChainError(f"module {mid!r} is not {'a base' if what == 'base' else 'an end effector'}")
    if bases is not None:
        keep = set(bases)
        b_use = [u for u in b_use if u.module in keep]
        w_use = [u for u in w_use if u.module in keep]
    if end_effectors is not None:
        keep = set(end_effectors)
        e_use = [u for u in e_use if u.module in keep]
        w_use = [u for u in w_use if u.module in keep]
    return b_use, m_use, e_use, w_use


def count_chains(db: ModuleDB, *, max_modules: int | None = None, dof: int | None = None,
                 min_dof: int = 0, max_dof: int | None = None, bases=None,
                 end_effectors=None) -> ChainSpace:
    """The number of valid chains of ``db`` (the analogue of paper Eq. 6), by dynamic
    programming over the open connector's signature (type, size, gender, symmetry).

    Parameters
    ----------
    max_modules : int, optional
        At most this many modules, base and end effector included.
    dof, min_dof, max_dof : int, optional
        Exactly ``dof`` degrees of freedom, or a range.
    bases, end_effectors : iterable of str, optional
        Only these base / end-effector module IDs (default: all).

    Raises
    ------
    ChainError
        If the bounds leave infinitely many chains (modules without joints can be chained
        without end: bound the number of modules).
    """
    if dof is not None:
        min_dof = max_dof = int(dof)
    b_use, m_use, e_use, w_use = _selected_usages(db, bases, end_effectors)
    hi = math.inf if max_dof is None else max_dof
    if max_modules is None:
        max_modules = _module_bound(b_use, m_use, e_use, max_dof)
        bounded_by_modules = None
    else:
        bounded_by_modules = max_modules
    by_size: dict = defaultdict(int)
    for u in w_use:
        if max_modules >= 1 and min_dof <= u.dof <= hi:
            by_size[(1, u.dof)] += 1
    # frontier: (open connector signature, dof) -> (connector, count), after n modules
    sig_conn = {}
    front: dict = defaultdict(int)
    for u in b_use:
        if u.dof <= hi:
            sig_conn[u.c_out.signature] = u.c_out
            front[(u.c_out.signature, u.dof)] += 1
    mids_by_sig: dict = defaultdict(list)
    for u in m_use:
        mids_by_sig[u.c_in.signature].append(u)
    eefs_by_sig: dict = defaultdict(list)
    for u in e_use:
        eefs_by_sig[u.c_in.signature].append(u)
    in_conn = {u.c_in.signature: u.c_in for u in m_use + e_use}
    # weight of (open signature, in signature)
    wcache: dict = {}

    def weight(so, si):
        key = (so, si)
        if key not in wcache:
            wcache[key] = _weight(sig_conn[so], in_conn[si])
        return wcache[key]

    n = 1
    while front and n < max_modules:
        # close with an end effector: n + 1 modules
        for (so, d), cnt in front.items():
            for si, us in eefs_by_sig.items():
                w = weight(so, si)
                if not w:
                    continue
                for u in us:
                    dd = d + u.dof
                    if min_dof <= dd <= hi:
                        by_size[(n + 1, dd)] += cnt * w
        if n + 1 >= max_modules:
            break
        nxt: dict = defaultdict(int)
        for (so, d), cnt in front.items():
            for si, us in mids_by_sig.items():
                w = weight(so, si)
                if not w:
                    continue
                for u in us:
                    dd = d + u.dof
                    if dd <= hi:
                        sig_conn[u.c_out.signature] = u.c_out
                        nxt[(u.c_out.signature, dd)] += cnt * w
        front = nxt
        n += 1
    by_size = {k: v for k, v in by_size.items() if v}
    return ChainSpace(sum(by_size.values()), dict(sorted(by_size.items())), bounded_by_modules,
                      min_dof, max_dof, tuple(sorted({u.module for u in b_use + w_use})),
                      tuple(sorted({u.module for u in e_use + w_use})))


def _module_bound(b_use, m_use, e_use, max_dof) -> int:
    """A bound on the chain length when only the DOF is bounded: no chain of useful zero-DOF
    modules may loop, and then no (open signature, dof) pair repeats along a chain."""
    if max_dof is None:
        raise ChainError("count: infinitely many chains: bound the number of modules or the DOF")
    # useful signatures: reachable from a base and able to reach an end effector
    sigs_out = {u.c_out.signature: u.c_out for u in b_use + m_use}
    edges = defaultdict(set)      # open sig -> open sig (any dof)
    zero = defaultdict(set)       # ... by zero-DOF modules
    for so, co in sigs_out.items():
        for u in m_use:
            if co.fits(u.c_in) and connection_symmetry(co, u.c_in):
                edges[so].add(u.c_out.signature)
                if u.dof == 0:
                    zero[so].add(u.c_out.signature)
    reach = set()
    stack = [u.c_out.signature for u in b_use]
    while stack:
        s = stack.pop()
        if s not in reach:
            reach.add(s)
            stack.extend(edges[s])
    good = {s for s in reach if any(sigs_out[s].fits(u.c_in) for u in e_use)}
    changed = True
    while changed:
        changed = False
        for s in reach - good:
            if edges[s] & good:
                good.add(s)
                changed = True
    # Kahn on the zero-DOF graph restricted to useful signatures
    indeg = {s: 0 for s in good}
    for s in good:
        for t in zero[s] & good:
            indeg[t] += 1
    queue = [s for s, k in indeg.items() if k == 0]
    seen = 0
    while queue:
        s = queue.pop()
        seen += 1
        for t in zero[s] & good:
            indeg[t] -= 1
            if indeg[t] == 0:
                queue.append(t)
    if seen < len(good):
        raise ChainError("count: infinitely many chains: modules without joints can follow one "
                         "another without end; bound the number of modules")
    return (len(good) + 1) * (max_dof + 1) + 2


def assembly_problem(db: ModuleDB) -> str | None:
    """Why no chain with at least one joint can be assembled from ``db``, or None if one can."""
    b_use, m_use, e_use, w_use = usages(db)
    if any(u.dof > 0 for u in w_use):
        return None
    if not db.bases:
        return "no chain can be assembled: no base module (a module with a connector of type 'base')"
    if not db.end_effectors:
        return ("no chain can be assembled: no end effector (a module with a connector of type "
                "'eef')")
    if not b_use:
        return "no chain can be assembled: no base module has exactly one 'base' connector and an out connector"
    if not e_use and not w_use:
        return ("no chain can be assembled: no end effector has exactly one 'eef' connector and an "
                "in connector")
    # search over (open connector signature, has a joint yet)
    conn = {}
    start = set()
    for u in b_use:
        conn[u.c_out.signature] = u.c_out
        start.add((u.c_out.signature, u.dof > 0))
    seen = set()
    stack = list(start)
    while stack:
        s, moved = stack.pop()
        if (s, moved) in seen:
            continue
        seen.add((s, moved))
        co = conn[s]
        for u in e_use:
            if _weight(co, u.c_in) and (moved or u.dof > 0):
                return None
        for u in m_use:
            if _weight(co, u.c_in):
                conn[u.c_out.signature] = u.c_out
                stack.append((u.c_out.signature, moved or u.dof > 0))
    outs = sorted({f"{c.type}/{c.gender}" for c in (u.c_out for u in b_use)})
    ins = sorted({f"{c.type}/{c.gender}" for c in (u.c_in for u in e_use)})
    return ("no chain with a joint can be assembled: no sequence of modules joins a base "
            f"(out connectors {', '.join(outs)}) to an end effector (in connectors "
            f"{', '.join(ins)}) through a joint")


# -- uniform random chains ------------------------------------------------------------------
def _randbelow(rng: np.random.Generator, n: int) -> int:
    """A uniform integer in ``0..n-1`` for any Python int n (rejection sampling on bytes)."""
    if n <= 0:
        raise ValueError("n must be positive")
    if n <= 2**62:
        return int(rng.integers(n))
    bits = n.bit_length()
    while True:
        x = int.from_bytes(rng.bytes((bits + 7) // 8), "little") >> (8 * ((bits + 7) // 8) - bits)
        if x < n:
            return x


def _choose(rng, options):
    """Pick ``(item, weight)`` with probability proportional to the (int) weight."""
    total = sum(w for _, w in options)
    x = _randbelow(rng, total)
    for item, w in options:
        if x < w:
            return item, x
        x -= w
    raise AssertionError("unreachable")


def random_chain(db: ModuleDB, rng=None, *, max_modules: int, dof: int | None = None,
                 min_dof: int = 0, max_dof: int | None = None, bases=None,
                 end_effectors=None) -> Chain:
    """A chain drawn uniformly from those :func:`count_chains` counts (same arguments).

    ``rng`` is a ``numpy.random.Generator``, a seed or None. Raises :class:`ChainError` if
    there is no such chain.
    """
    rng = np.random.default_rng(rng)
    if dof is not None:
        min_dof = max_dof = int(dof)
    hi = math.inf if max_dof is None else max_dof
    b_use, m_use, e_use, w_use = _selected_usages(db, bases, end_effectors)
    memo: dict = {}

    def completions(c_open: Connector, r: int, d: int) -> int:
        """Ways to finish from open connector c_open with at most r more modules, d DOF so far."""
        key = (c_open.signature, r, d)
        if key in memo:
            return memo[key]
        total = 0
        if r >= 1:
            for u in e_use:
                if min_dof <= d + u.dof <= hi:
                    total += _weight(c_open, u.c_in)
        if r >= 2:
            for u in m_use:
                if d + u.dof <= hi:
                    w = _weight(c_open, u.c_in)
                    if w:
                        total += w * completions(u.c_out, r - 1, d + u.dof)
        memo[key] = total
        return total

    first = [(("whole", u), 1) for u in w_use if max_modules >= 1 and min_dof <= u.dof <= hi]
    first += [(("base", u), completions(u.c_out, max_modules - 1, u.dof))
              for u in b_use if u.dof <= hi]
    first = [(it, w) for it, w in first if w]
    if not first:
        raise ChainError("random chain: no chain of the catalog meets the bounds")
    (kind, u), _ = _choose(rng, first)
    if kind == "whole":
        return Chain((ChainElement(u.module),))
    els = [ChainElement(u.module, None, u.c_out.id)]
    c_open, r, d = u.c_out, max_modules - 1, u.dof
    while True:
        options = []
        if r >= 1:
            for v in e_use:
                if min_dof <= d + v.dof <= hi:
                    w = _weight(c_open, v.c_in)
                    if w:
                        options.append((("eef", v, w), w))
        if r >= 2:
            for v in m_use:
                if d + v.dof <= hi:
                    w = _weight(c_open, v.c_in)
                    if w:
                        n = completions(v.c_out, r - 1, d + v.dof)
                        if n:
                            options.append((("mid", v, w), w * n))
        (kind, v, R), _ = _choose(rng, options)
        k = int(rng.integers(R))
        els.append(ChainElement(v.module, v.c_in.id, v.c_out.id if v.c_out else None, k, R))
        if kind == "eef":
            return Chain(tuple(els))
        c_open, r, d = v.c_out, r - 1, d + v.dof
