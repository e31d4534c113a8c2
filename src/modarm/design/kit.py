"""Design search over a module database: chains of general modules (issue 12).

The paper's catalog is searched row by row (:mod:`modarm.design.moves`: a link, a relative
orientation, a joint per row); a module database (:class:`modarm.task.model.ModuleCatalog`,
:mod:`modarm.modules`) is searched over serial chains ``base, modules..., end effector``
(:class:`modarm.modules.Chain`). :class:`KitSpace` gives the same three things as
:class:`~modarm.design.moves.MoveSpace` (``random``, ``neighbour``, ``neighbours``), so the
annealer and the search wiring are the same for both; :class:`KitPenaltyModel` is the same
P_conf (:class:`~modarm.design.penalty.PenaltyModel`, the same kernel) on the chain compiled by
:func:`modarm.modules.compile_chain`.

**Moves** (each keeps every connection valid and the DOF and module count in bounds):

* ``orientation``: the mounting orientation k of one connection (R > 1), half the time to a
  neighbouring value (cyclically), else uniform;
* ``replace``: one module by another usage (module, in and out connectors) that fits both of
  its neighbours;
* ``insert`` / ``delete``: one module more or less (a link, or a joint module when the DOF
  may grow);
* ``move``: one module taken out and put back elsewhere (how a joint module travels along the
  chain when the DOF is fixed).

A move kind with no candidate is not drawn; among those left, the weights are
:data:`MOVE_WEIGHTS`. The same seed gives the same moves.

**Bounds**: the DOF is ``task.dof`` (``..max_dof`` when it may grow, as with fault tolerance);
a chain has at most ``max_modules`` modules, base and end effector included (the catalog's
``max_modules``, else ``2 * max_dof + 2``: every joint module with a link after it).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from modarm.design.penalty import PenaltyModel
from modarm.errors import RequestError
from modarm.modules.chain import Chain, ChainElement, random_chain, usages, validate_chain
from modarm.modules.compile import ChainModel, compile_chain
from modarm.modules.model import connection_symmetry

#: relative weights of the move kinds (those without a candidate are left out)
MOVE_WEIGHTS = {"replace": 0.35, "orientation": 0.25, "insert": 0.15, "delete": 0.15,
                "move": 0.10}


def kit_db(task):
    """The task's :class:`~modarm.modules.ModuleDB` (RequestError if the task has none)."""
    cat = task.catalog
    db = getattr(cat, "db", None)
    if db is None:
        raise RequestError(f"{task.source}: the task's catalog is not a loaded module database")
    return db


def _ends(db, kind, want, source) -> tuple[str, ...]:
    """The base (or end effector) modules the search may use: the one asked, else all."""
    ids = tuple(m.id for m in (db.bases if kind == "base" else db.end_effectors))
    if want is None:
        if not ids:
            raise RequestError(f"{source}: {db.source} has no "
                               f"{'base module' if kind == 'base' else 'end effector'}")
        return ids
    if want not in db:
        raise RequestError(f"{source}: no module {want!r} in {db.source}")
    if want not in ids:
        raise RequestError(f"{source}: module {want!r} is not "
                           f"{'a base' if kind == 'base' else 'an end effector'}")
    return (want,)


@dataclass(frozen=True, eq=False)
class KitSpace:
    """The chains a task allows over its module database, and the moves between them.

    Attributes
    ----------
    db : ModuleDB
    bases, end_effectors : tuple of str
        Module IDs the two ends may be (the catalog's choice, else every one the DB has).
    min_dof, max_dof : int
        DOF bounds (equal unless the DOF may grow).
    max_modules : int
        Most modules in a chain, both ends included.
    """

    db: object
    bases: tuple
    end_effectors: tuple
    min_dof: int
    max_dof: int
    max_modules: int

    @classmethod
    def for_task(cls, task, max_dof: int | None = None) -> KitSpace:
        """The chains of ``task``'s module database; ``max_dof`` (>= task.dof) lets it grow."""
        if task.dims != 3:
            raise RequestError(f"{task.source}: design search supports 3-D tasks (dims 3), "
                               f"got dims {task.dims}")
        db = kit_db(task)
        cat = task.catalog
        bases = _ends(db, "base", cat.base, task.source)
        eefs = _ends(db, "eef", cat.end_effector, task.source)
        hi = int(task.dof if max_dof is None else max_dof)
        if hi < task.dof:
            raise RequestError(f"--max-dof: expected at least the task's dof {task.dof}, "
                               f"got {max_dof}")
        mm = cat.max_modules if cat.max_modules is not None else 2 * hi + 2
        space = cls(db=db, bases=bases, end_effectors=eefs, min_dof=int(task.dof), max_dof=hi,
                    max_modules=int(mm))
        if not space._count_ok():
            raise RequestError(
                f"{task.source}: no chain of {space._dof_text()} with at most "
                f"{space.max_modules} modules (base {'/'.join(bases)}, end effector "
                f"{'/'.join(eefs)}) can be assembled from {db.source}")
        return space

    # -- the space -------------------------------------------------------------------------
    def _dof_text(self) -> str:
        if self.min_dof == self.max_dof:
            return f"{self.min_dof} DOF"
        return f"{self.min_dof}..{self.max_dof} DOF"

    @functools.cached_property
    def _usages(self):
        b, m, e, _ = usages(self.db)
        return ([u for u in b if u.module in self.bases], m,
                [u for u in e if u.module in self.end_effectors])

    def _count_ok(self) -> bool:
        try:
            self.random(np.random.default_rng(0))
        except Exception:  # noqa: BLE001 - ChainError: no chain within the bounds
            return False
        return True

    @property
    def grows(self) -> bool:
        """The DOF may vary."""
        return self.max_dof > self.min_dof

    def random(self, rng: np.random.Generator) -> Chain:
        """A chain drawn uniformly among those within the bounds."""
        return random_chain(self.db, rng, max_modules=self.max_modules, min_dof=self.min_dof,
                            max_dof=self.max_dof, bases=list(self.bases),
                            end_effectors=list(self.end_effectors))

    # -- moves -----------------------------------------------------------------------------
    def _resolved(self, chain: Chain):
        return validate_chain(chain, self.db)

    def _dof(self, res) -> int:
        return sum(r.passage.dof for r in res)

    def _candidates(self, chain: Chain) -> dict:
        """Every move kind with its candidates (deterministic order)."""
        res = self._resolved(chain)
        n = len(res)
        dof = self._dof(res)
        b_use, m_use, e_use = self._usages
        out: dict = {"replace": [], "orientation": [], "insert": [], "delete": [], "move": []}

        def c_out(i):
            return res[i].c_out

        def c_in(i):
            return res[i].c_in

        def fits(a, b):
            return a.fits(b) and connection_symmetry(a, b) is not None

        # replace: element i by another usage fitting both neighbours
        for i in range(n):
            e = res[i]
            cur = (e.element.module, e.element.in_connector, e.element.out_connector)
            if i == 0:
                pool = [u for u in b_use if n > 1 and fits(u.c_out, c_in(1))]
            elif i == n - 1:
                pool = [u for u in e_use if fits(c_out(i - 1), u.c_in)]
            else:
                pool = [u for u in m_use if fits(c_out(i - 1), u.c_in) and fits(u.c_out, c_in(i + 1))]
            for u in pool:
                key = (u.module, u.c_in.id if u.c_in else None, u.c_out.id if u.c_out else None)
                if key == cur:
                    continue
                d = dof - e.passage.dof + u.dof
                if self.min_dof <= d <= self.max_dof:
                    out["replace"].append((i, u))
        # orientation of the connection at element i's in connector
        for i in range(1, n):
            if chain[i].symmetry > 1:
                out["orientation"].append(i)
        # insert before element i (1..n-1)
        if n < self.max_modules:
            for i in range(1, n):
                for u in m_use:
                    if (fits(c_out(i - 1), u.c_in) and fits(u.c_out, c_in(i))
                            and self.min_dof <= dof + u.dof <= self.max_dof):
                        out["insert"].append((i, u))
        # delete middle element i
        for i in range(1, n - 1):
            d = dof - res[i].passage.dof
            if self.min_dof <= d <= self.max_dof and fits(c_out(i - 1), c_in(i + 1)):
                out["delete"].append(i)
        # move middle element i before element j (j != i, i + 1): delete + insert
        for i in range(1, n - 1):
            if not fits(c_out(i - 1), c_in(i + 1)):
                continue
            for j in range(1, n):
                if j in (i, i + 1):
                    continue
                before = c_out(j - 1)
                after = c_in(j)
                if fits(before, c_in(i)) and fits(c_out(i), after):
                    out["move"].append((i, j))
        return out

    def neighbour(self, chain: Chain, rng: np.random.Generator) -> Chain:
        """A chain one move away from ``chain`` (``chain`` itself if no move exists)."""
        cand = self._candidates(chain)
        kinds = [k for k in MOVE_WEIGHTS if cand[k]]
        if not kinds:
            return chain
        w = np.array([MOVE_WEIGHTS[k] for k in kinds])
        kind = kinds[int(rng.choice(len(kinds), p=w / w.sum()))]
        options = cand[kind]
        pick = options[int(rng.integers(len(options)))]
        return self._apply(chain, kind, pick, rng)

    def neighbours(self, chain: Chain) -> list[Chain]:
        """Every chain one move away (orientation moves: every other k)."""
        out = []
        cand = self._candidates(chain)
        for kind in MOVE_WEIGHTS:
            for pick in cand[kind]:
                if kind == "orientation":
                    R = chain[pick].symmetry
                    out += [self._with_orientation(chain, pick, k) for k in range(R)
                            if k != chain[pick].orientation]
                else:
                    out.append(self._apply(chain, kind, pick, None))
        return out

    # -- applying a move ---------------------------------------------------------------------
    def _with_orientation(self, chain: Chain, i: int, k: int) -> Chain:
        return chain.replace_element(i, orientation=int(k))

    def _apply(self, chain: Chain, kind: str, pick, rng) -> Chain:
        els = list(chain.elements)
        if kind == "orientation":
            i = pick
            R = els[i].symmetry
            k = els[i].orientation
            if rng is None:
                return self._with_orientation(chain, i, (k + 1) % R)
            if R > 2 and rng.random() < 0.5:
                k2 = (k + (1 if rng.random() < 0.5 else -1)) % R
            else:
                k2 = (k + 1 + int(rng.integers(R - 1))) % R
            return self._with_orientation(chain, i, k2)
        if kind == "replace":
            i, u = pick
            els[i] = ChainElement(u.module, u.c_in.id if u.c_in else None,
                                  u.c_out.id if u.c_out else None, 0, 1)
        elif kind == "insert":
            i, u = pick
            els.insert(i, ChainElement(u.module, u.c_in.id, u.c_out.id, 0, 1))
        elif kind == "delete":
            del els[pick]
        else:  # move
            i, j = pick
            e = els.pop(i)
            els.insert(j if j < i else j - 1, e)
        return self._settle(els, rng)

    def _settle(self, els, rng) -> Chain:
        """Recompute every connection's R; keep each k that is still valid, else draw one."""
        mods = self.db
        out = [ChainElement(els[0].module, None, els[0].out_connector, 0, 1)]
        for i in range(1, len(els)):
            e = els[i]
            prev = mods[els[i - 1].module].connector(els[i - 1].out_connector)
            cin = mods[e.module].connector(e.in_connector)
            R = connection_symmetry(prev, cin) or 1
            k = e.orientation if (e.symmetry == R and e.orientation < R) else (
                0 if rng is None or R == 1 else int(rng.integers(R)))
            out.append(ChainElement(e.module, e.in_connector, e.out_connector, k, R))
        return Chain(tuple(out))


@dataclass
class KitPenaltyModel(PenaltyModel):
    """P_conf of chains of a module database (the same terms and kernel as the paper's).

    A chain is compiled (:func:`modarm.modules.compile_chain`) at the task's base pose when it
    is evaluated; the obstacle term uses its skeleton (connector and joint origins in chain
    order).
    """

    def __post_init__(self):
        super().__post_init__()
        self.db = kit_db(self.task)

    def model(self, chain: Chain) -> ChainModel:
        """The compiled chain at the task's base pose (the last ones kept)."""
        cache = self.__dict__.setdefault("_models", {})
        m = cache.get(chain)
        if m is None:
            if len(cache) >= 64:
                cache.clear()
            m = cache[chain] = compile_chain(chain, self.db, self.problem.world_T_base)
        return m

    def chain(self, assembly):
        """The chain's D-H chain in this task (base pose, joint limits)."""
        return self.model(assembly).dh

    def compiled(self, assembly):
        m = self.model(assembly)
        return m.dh, (np.ascontiguousarray(m.skeleton_frame, dtype=np.int64),
                      np.ascontiguousarray(m.skeleton_local, dtype=float))

    def _make_body(self, assembly, chain, anchors):
        """The chain's bodies (collision geometry, masses, torque limits) in the task."""
        from modarm.design.bodies import body_problem

        return body_problem(self.task, chain, chain_model=self.model(assembly), db=self.db)
