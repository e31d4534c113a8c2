"""The penalty's fast paths give the very bits of the plain ones (issue 16: faster without
changing a single evaluation): the pruned skeleton-obstacle sum, the kinematics that resumes
at a perturbed joint, the refinement's reach-free gradient terms, and the module walk memo."""

import math

import numpy as np
import pytest
from numba import njit

from modarm.assembly import parse_assembly, skeleton_anchors, to_dh
from modarm.assembly.to_dh import module_walk
from modarm.design import _kernels as K
from modarm.design.moves import MoveSpace
from modarm.design.penalty import PenaltyModel, kernel_problem
from modarm.geometry._kernels import segment_penetration_world, skeleton_penetration_posture
from modarm.geometry.rotations import pose_matrix
from modarm.kinematics._kernels import frames_from_into, frames_into
from modarm.kinematics.dh import DHChain

#: the module (``modarm.assembly.to_dh`` is also the name of its function)
TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"


def _boxes(rng, B):
    T = np.empty((B, 4, 4))
    for b in range(B):
        T[b] = pose_matrix(rng.uniform(-1, 1, 3), rng.uniform(-180, 180, 3))
    return T, rng.uniform(0.05, 0.6, (B, 3))


@njit(cache=True)
def _every_pair(points, boxes_T, boxes_half, radius, rtol):
    """The obstacle term with nothing skipped: every segment-box pair's depth (one pair at a
    time, its own coordinates and scale), boxes outer and segments inner."""
    total = 0.0
    for b in range(boxes_T.shape[0]):
        for k in range(1, points.shape[0]):
            total += segment_penetration_world(points[k - 1], points[k], boxes_T[b],
                                               boxes_half[b], radius, rtol)
    return total


@pytest.mark.parametrize("radius", [0.0, 0.05, 0.3])
def test_pruned_skeleton_penetration_is_the_reference_bit_for_bit(radius):
    rng = np.random.default_rng(16)
    hits = misses = 0
    for trial in range(300):
        T, half = _boxes(rng, int(rng.integers(1, 6)))
        # a random walk of points: some segments inside, some near faces, most far
        pts = np.cumsum(rng.normal(0.0, 0.4, (int(rng.integers(1, 16)), 3)), axis=0)
        if trial % 3 == 0:  # a polyline on a face of box 0 (touching) and just beyond it
            face = T[0, :3, 3] + T[0, :3, 0] * (half[0, 0] + radius * rng.choice([0.0, 1.0]))
            pts = face + np.outer(np.linspace(-0.1, 0.1, 5), T[0, :3, 1])
        ref = _every_pair(pts, T, half, radius, 1e-12)
        got = K.skeleton_penetration(pts, T, half, radius, 1e-12)
        assert skeleton_penetration_posture(pts, T, half, radius, 1e-12) == got
        assert got == ref or (math.isnan(got) and math.isnan(ref))
        assert np.float64(got).tobytes() == np.float64(ref).tobytes()
        hits += ref > 0.0
        misses += ref == 0.0
    assert hits > 20 and misses > 20  # both kinds were exercised
    bad = np.array([[0.0, 0, 0], [np.nan, 0, 0], [1.0, 1, 1]])
    assert math.isnan(K.skeleton_penetration(bad, T, half, radius, 1e-12))


def test_frames_resume_at_a_joint_bit_for_bit():
    rng = np.random.default_rng(3)
    n = 7
    chain = DHChain(d=rng.uniform(-1, 1, n), a=rng.uniform(-1, 1, n),
                    alpha=rng.uniform(-3, 3, n), theta_offset=rng.uniform(-3, 3, n),
                    prismatic=np.arange(n) == 2, q_min=np.full(n, -2.0), q_max=np.full(n, 2.0),
                    world_T_base=pose_matrix([0.1, 0.2, 0.3], [10, 20, 30]))
    for model in (chain.kernel_model(), chain.lock([1, 4], [0.3, -0.7]).kernel_model()):
        free = model.free
        dof = free.shape[0]
        for _ in range(20):
            q = rng.uniform(-2, 2, dof)
            F = np.empty((n + 1, 4, 4))
            frames_into(model, q, F)
            j = int(rng.integers(0, dof))
            q2 = q.copy()
            q2[j:] += rng.normal(0, 0.5, dof - j)
            frames_from_into(model, q2, F, int(free[j]), j)
            ref = np.empty_like(F)
            frames_into(model, q2, ref)
            assert F.tobytes() == ref.tobytes()


def test_gradient_terms_resume_at_the_joint_bit_for_bit(fig4_task):
    model = PenaltyModel(fig4_task)
    chain, (idx, local) = model.compiled(parse_assembly(TABLE1))
    km = chain.kernel_model()
    kp = kernel_problem((idx, local), model.problem)
    ws = K.posture_work(chain.n, len(idx), kp.body)
    rng = np.random.default_rng(5)
    terms, raw = np.empty(K.N_TERMS), np.empty(K.N_TERMS)
    seen_obstacle = False
    for _ in range(40):
        q = rng.uniform(chain.q_min, chain.q_max)
        K.posture_terms(km, kp, 0, q, ws, terms, raw)      # ws.F holds q's frames
        for j in range(chain.n - 1, -1, -1):              # the refinement's order
            qt = q.copy()
            qt[j] += 1e-6
            got = K._other_from(km, kp, qt, ws, int(km.free[j]), j, terms, raw)
            got_terms = terms[1:].copy()
            ref_ws = K.posture_work(chain.n, len(idx), kp.body)
            K.posture_terms(km, kp, 0, qt, ref_ws, terms, raw)
            assert np.float64(got).tobytes() == np.float64(K._other(terms)).tobytes()
            assert got_terms.tobytes() == terms[1:].tobytes()
            seen_obstacle |= terms[K.OBSTACLES] > 0.0
            K.posture_terms(km, kp, 0, q, ws, terms, raw)  # back to q for the next joint
            frames_into(km, q, ws.F)
    assert seen_obstacle


def test_penalty_with_walk_memo_equals_a_fresh_model(fig4_task, neighbour_walk):
    shared = PenaltyModel(fig4_task)
    for a in neighbour_walk(fig4_task, 6, seed=1):
        fresh = PenaltyModel(fig4_task)
        b1, b2 = shared.breakdown(a), fresh.breakdown(a)
        assert b1.total == b2.total and b1.q.tobytes() == b2.q.tobytes()
        assert b1.terms.tobytes() == b2.terms.tobytes()


@pytest.mark.parametrize("grow", [0, 2])
def test_walk_dh_memo_equals_the_direct_walk_and_chain(fig4_task, grow):
    """walk_dh (the search's path: one memo node per prefix of rows) gives the very walk and
    D-H chain of module_walk + to_dh without a memo, on neighbour sequences of the paper
    catalog (rows inserted and removed too when ``grow``), through memo restarts."""
    from modarm.assembly.to_dh import WalkMemo, walk_dh

    cat = fig4_task.catalog
    base = fig4_task.options.world_T_base
    memo = WalkMemo(size=40)
    nodes, lengths = [], set()
    for seed in range(4):
        space = MoveSpace.for_task(fig4_task, max_dof=fig4_task.dof + grow)
        rng = np.random.default_rng(seed)
        a = space.random(rng)
        for _ in range(80):
            walk, chain = walk_dh(a, cat, base, memo)
            plain = module_walk(a, cat, base)
            assert [op for op, _ in walk] == [op for op, _ in plain]
            assert all(T.tobytes() == P.tobytes() for (_, T), (_, P) in zip(walk, plain))
            assert all(not T.flags.writeable for _, T in walk)
            direct = to_dh(a, cat, base)
            assert chain == direct and chain.name == direct.name
            for k in ("d", "a", "alpha", "theta_offset", "q_min", "q_max", "world_T_base",
                      "n_T_tool"):
                assert getattr(chain, k).tobytes() == getattr(direct, k).tobytes()
            nodes.append(memo.nodes)
            lengths.add(len(a))
            a = space.neighbour(a, rng)
    assert max(nodes) <= 40 + 7 and min(nodes[20:]) < max(nodes)  # bounded, and restarted
    assert (len(lengths) > 1) == bool(grow)


def test_penalty_model_compiles_through_the_walk_memo(fig4_task, neighbour_walk):
    """The model's chain and anchors are the direct ones (to_dh, skeleton_anchors)."""
    model = PenaltyModel(fig4_task)
    cat, base = fig4_task.catalog, fig4_task.options.world_T_base
    for a in neighbour_walk(fig4_task, 40, seed=3):
        chain, (idx, local) = model.compiled(a)
        direct = to_dh(a, cat, base)
        assert chain == direct and chain.n_T_tool.tobytes() == direct.n_T_tool.tobytes()
        i2, l2 = skeleton_anchors(a, cat, base)
        assert idx.tobytes() == i2.tobytes() and local.tobytes() == l2.tobytes()
    # one memo node per distinct prefix of the assemblies' rows: prefixes are shared
    seen = neighbour_walk(fig4_task, 40, seed=3)
    prefixes = {tuple(b.rows[:i]) for b in seen for i in range(1, len(b.rows) + 1)}
    assert model._walks.nodes == len(prefixes)
