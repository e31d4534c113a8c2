"""Design search over a module database (issue 12): moves, bounds, determinism."""

import numpy as np
import pytest

from modarm.design.kit import KitSpace
from modarm.design.search import design
from modarm.errors import RequestError
from modarm.modules import compile_chain, parse_chain, sample_db_path, validate_chain
from modarm.modules.chain import chain_dof
from modarm.task.model import Box, Task, TaskOptions, TaskPoint, load_module_catalog


def _task(points, dof=6, obstacles=(), **cat):
    c = load_module_catalog(sample_db_path("IMPROV"), **cat)
    return Task(dof=dof, dims=3, catalog=c, mi_min=0.0, points=tuple(points),
                obstacles=tuple(obstacles), options=TaskOptions(first_joint_vertical=False),
                source="improv-test")


def _reachable_points(n, seed=3):
    """Poses an IMPROV arm (1 21 7 22 8 29 13) reaches, so the task has a solution."""
    from scipy.spatial.transform import Rotation

    from modarm.kinematics.reference import fk_ref

    db = load_module_catalog(sample_db_path("IMPROV")).db
    m = compile_chain(parse_chain("1 21 7 22 8 29 13", db), db)
    rng = np.random.default_rng(seed)
    pts = []
    while len(pts) < n:
        T = fk_ref(m.dh, rng.uniform(m.dh.q_min, m.dh.q_max))
        if T[2, 3] > 0.15:
            eul = Rotation.from_matrix(T[:3, :3]).as_euler("xyz", degrees=True)
            pts.append(TaskPoint(tuple(float(x) for x in T[:3, 3]), tuple(float(x) for x in eul)))
    return pts


@pytest.fixture(scope="module")
def space():
    return KitSpace.for_task(_task(_reachable_points(1)))


def test_moves_keep_chains_valid_and_in_bounds(space):
    rng = np.random.default_rng(0)
    a = space.random(rng)
    kinds = set()
    for _ in range(300):
        b = space.neighbour(a, rng)
        validate_chain(b, space.db)
        assert chain_dof(b, space.db) == 6
        assert 2 <= len(b) <= space.max_modules
        assert b.modules[0] in space.bases and b.modules[-1] in space.end_effectors
        if b != a:
            kinds.add("length" if len(b) != len(a) else "same length")
        a = b
    assert kinds == {"length", "same length"}


def test_neighbours_are_all_one_move_away_and_valid(space):
    a = space.random(np.random.default_rng(4))
    nb = space.neighbours(a)
    assert nb and a not in nb
    for b in nb:
        validate_chain(b, space.db)
        assert chain_dof(b, space.db) == 6
        assert abs(len(b) - len(a)) <= 1


def test_same_seed_same_moves(space):
    def walk(seed):
        rng = np.random.default_rng(seed)
        a = space.random(rng)
        out = [a]
        for _ in range(40):
            a = space.neighbour(a, rng)
            out.append(a)
        return out

    assert walk(9) == walk(9)
    assert walk(9) != walk(10)


def test_dof_growth_reaches_every_dof_in_range():
    sp = KitSpace.for_task(_task(_reachable_points(1)), max_dof=10)
    rng = np.random.default_rng(1)
    a = sp.random(rng)
    seen = set()
    for _ in range(400):
        a = sp.neighbour(a, rng)
        seen.add(chain_dof(a, sp.db))
    assert seen <= set(range(6, 11)) and {6, 8, 10} <= seen  # IMPROV joints come in pairs


def test_refusals_name_the_problem():
    with pytest.raises(RequestError, match="no module 'nope'"):
        KitSpace.for_task(_task(_reachable_points(1), base="nope"))
    with pytest.raises(RequestError, match="is not an end effector"):
        KitSpace.for_task(_task(_reachable_points(1), end_effector="21"))
    with pytest.raises(RequestError, match="no chain of 7 DOF"):  # IMPROV: 2-DOF modules only
        KitSpace.for_task(_task(_reachable_points(1), dof=7))


def test_improv_design_is_solved_and_deterministic():
    task = _task(_reachable_points(3),
                 obstacles=[Box((0.6, 0.6, 0.2), (0.0, 0.0, 0.0), (0.2, 0.2, 0.4))])
    a = design(task, seed=2, budget=400)
    b = design(task, seed=2, budget=400)
    assert a.success and a.penalty == 0.0
    assert (a.assembly, a.evaluations) == (b.assembly, b.evaluations)
    assert a.chain.n == 6 and a.breakdown.q.shape == (3, 6)


def test_improv_fault_tolerant_design_grows_to_8_dof_and_is_confirmed():
    import dataclasses

    from modarm.faults.ftcheck import check_points

    # two points: with the modules' volume, self-collision and torques counted (issue 14)
    # after every failure too, three points take ~1,400 evaluations (seed 2), two ~280;
    # with timor's self-collision pairs (overlaps at q = 0 kept, IMPROV's rigid_via_joint)
    # seed 2 takes 375 (seed 1, used before: 891)
    task = _task(_reachable_points(2),
                 obstacles=[Box((0.6, 0.6, 0.2), (0.0, 0.0, 0.0), (0.2, 0.2, 0.4))])
    task = dataclasses.replace(task, options=dataclasses.replace(task.options,
                                                                 fault_tolerance=1))
    r = design(task, seed=2, budget=600)
    assert r.success and r.fault_tolerance["confirmed"] and r.fault_tolerance["achieved"] == 1
    assert r.chain.n == 8  # IMPROV's joint modules hold two joints: 6 -> 8 DOF
    # an independent check: every joint frozen anywhere in its range, the rest still reach
    targets = np.stack([p.world_T_point for p in task.points])
    fc = check_points(r.chain, targets, 1, space="pose", joint_limits=True)
    assert fc.fault_tolerant.all()
