"""Convex shapes: GJK/EPA signed distance and pairwise penetration depths.

Oracles independent of the kernels: the support-function formula
``sd = -min_u h_A(u) + h_B(-u)`` minimised over the sphere of directions
(:mod:`modarm.geometry.collide_ref`), closed forms written in the tests, the box kernels'
NumPy references, and coal (pinocchio's collision library) for polytopes.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from modarm.geometry import _collide as C
from modarm.geometry import _gjk as G
from modarm.geometry import boxes as gb
from modarm.geometry import collide_ref as cr
from modarm.geometry import shapes as gs
from modarm.geometry.rotations import pose_matrix

KINDS = ("sphere", "capsule", "box", "cylinder", "convex")
NOFRAMES = np.zeros((1, 1, 4, 4))


def random_shape(rng, kind, spread=0.3):
    T = pose_matrix(rng.normal(size=3) * spread, rng.uniform(-np.pi, np.pi, 3))
    if kind == "sphere":
        return gs.sphere(rng.uniform(0.05, 0.4), T)
    if kind == "capsule":
        return gs.capsule_z(rng.uniform(0.05, 0.3), rng.uniform(0.0, 0.8), T)
    if kind == "box":
        return gs.box(rng.uniform(0.05, 0.8, 3), T)
    if kind == "cylinder":
        return gs.cylinder(rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.8), T)
    return gs.convex(rng.normal(size=(12, 3)) * rng.uniform(0.05, 0.4, 3), T)


def sd_kernel(a, b):
    out = np.zeros((1, 1))
    C.signed_distance_batch(gs.pack([a]), gs.pack([b]), NOFRAMES, NOFRAMES,
                            np.array([0]), np.array([0]), out)
    return out[0, 0]


def pen_kernel(a, b, rtol=1e-9):
    out = np.zeros((1, 1))
    C.pairs_batch(gs.pack([a]), gs.pack([b]), NOFRAMES, NOFRAMES, np.array([0]), np.array([0]),
                  rtol, out)
    return out[0, 0]


PAIRS = [(a, b) for i, a in enumerate(KINDS) for b in KINDS[i:]]


@pytest.mark.parametrize(("ka", "kb"), PAIRS)
def test_signed_distance_matches_support_function_oracle(ka, kb):
    """GJK distance (apart) and EPA depth (overlapping) against an independent minimisation."""
    rng = np.random.default_rng([KINDS.index(ka), KINDS.index(kb)])
    for overlap in (True, True, True, False, False):
        a = random_shape(rng, ka, 0.02 if overlap else 0.3)
        b = random_shape(rng, kb, 0.02 if overlap else 0.3)
        if not overlap:  # far enough apart along a random direction
            u = rng.normal(size=3)
            b = gs.transformed(b, _shift(2.5 * u / np.linalg.norm(u)))
        ref = cr.signed_distance_ref(a, np.eye(4), b, np.eye(4), samples=2000, starts=3)
        assert (ref < 0) == overlap
        assert sd_kernel(a, b) == pytest.approx(ref, abs=1e-8)
        assert sd_kernel(b, a) == pytest.approx(ref, abs=1e-8)


def test_polytopes_match_coal():
    """Box and convex pairs: coal's GJK/EPA gives the same signed distance (1e-8)."""
    coal = pytest.importorskip("coal")
    rng = np.random.default_rng(7)

    def coal_geom(s):
        if s.kind == gs.BOX:
            return coal.Box(*(2 * s.params[:3]))
        v = coal.StdVec_Vec3s()
        for x in s.vertices:
            v.append(x)
        return coal.Convex.convexHull(v, False, "")

    n_over = 0
    for _ in range(300):
        a = random_shape(rng, rng.choice(["box", "convex"]))
        b = random_shape(rng, rng.choice(["box", "convex"]))
        d = coal.distance(coal_geom(a), coal.Transform3s(a.pose[:3, :3], a.pose[:3, 3]),
                          coal_geom(b), coal.Transform3s(b.pose[:3, :3], b.pose[:3, 3]),
                          coal.DistanceRequest(), coal.DistanceResult())
        assert sd_kernel(a, b) == pytest.approx(d, abs=1e-8)
        n_over += d < 0
    assert 50 < n_over < 250


def test_point_in_cylinder_depth_is_the_nearest_face():
    """A sphere centred inside a cylinder: depth = r + min(R - rho, H - |z|) (closed form)."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        T = pose_matrix(rng.normal(size=3), rng.uniform(-np.pi, np.pi, 3))
        R, L, r = rng.uniform(0.1, 1.0), rng.uniform(0.1, 2.0), rng.uniform(0.0, 0.3)
        local = rng.uniform(-1, 1, 3) * [R / 1.5, R / 1.5, L / 2]
        centre = T[:3, :3] @ local + T[:3, 3]
        rho, z = np.hypot(*local[:2]), abs(local[2])
        if rho <= R and z <= L / 2:
            exact = -min(R - rho, L / 2 - z) - r
        else:
            exact = np.hypot(max(rho - R, 0), max(z - L / 2, 0)) - r
        sph = gs.sphere(r, pose_matrix(centre, np.zeros(3)))
        assert sd_kernel(sph, gs.cylinder(R, L, T)) == pytest.approx(exact, abs=1e-8)


def test_capsule_pairs_are_closed_forms():
    """Sphere/capsule pairs: pen = rA + rB - segment distance, against dense sampling."""
    rng = np.random.default_rng(4)
    t = np.linspace(0, 1, 401)
    for _ in range(60):
        a0, a1, b0, b1 = rng.normal(size=(4, 3)) * 0.5
        if rng.random() < 0.3:
            a1 = a0
        ra, rb = rng.uniform(0, 0.4, 2)
        A, B = gs.capsule(a0, a1, ra), gs.capsule(b0, b1, rb)
        pa = a0 + t[:, None] * (a1 - a0)
        pb = b0 + t[:, None] * (b1 - b0)
        dense = np.linalg.norm(pa[:, None] - pb[None], axis=-1).min()
        bound = (np.linalg.norm(a1 - a0) + np.linalg.norm(b1 - b0)) / 400
        pen = pen_kernel(A, B)
        want = ra + rb - dense  # dense sampling: a lower bound of the depth, within bound
        assert want - 1e-12 <= pen or pen == 0.0
        assert pen == pytest.approx(max(0.0, want), abs=bound + 1e-12)


def test_capsule_box_is_the_skeleton_kernel_bit_for_bit():
    """Capsule-box depth through the scene dispatch equals boxes.segment_box_penetration."""
    rng = np.random.default_rng(5)
    for _ in range(500):
        T = pose_matrix(rng.normal(size=3), rng.uniform(-np.pi, np.pi, 3))
        h = rng.uniform(0.05, 1.0, 3)
        p0, p1 = rng.normal(size=(2, 3)) * 1.2 + T[:3, 3]
        r = float(rng.choice([0.0, rng.uniform(0, 0.5)]))
        box = gs.Shape(gs.BOX, T, np.r_[h, np.zeros(5)])
        want = gb.segment_box_penetration(p0, p1, T, h, r)
        assert pen_kernel(gs.capsule(p0, p1, r), box) == want
        assert pen_kernel(box, gs.capsule(p0, p1, r)) == want


def test_touching_is_free_and_penetration_grows_continuously():
    """Boxes face to face: 0 when touching (rounding included), the overlap when pushed in,
    and along a path through each other the depth changes by at most the distance moved."""
    a = gs.box([1.0, 1.0, 1.0], pose_matrix([0.3, 0.1, 0.0], [0, 0, 0.0]))
    for x in (1.3, 1.3 + 1e-12, 1.3 - 1e-12):  # faces at 0.8
        b = gs.box([1.0, 0.5, 0.2], pose_matrix([x, 0.2, 0.1], [0, 0, 0]))
        assert pen_kernel(a, b) == 0.0
    b = gs.box([1.0, 0.5, 0.2], pose_matrix([1.3 - 1e-4, 0.2, 0.1], [0, 0, 0]))
    assert pen_kernel(a, b) == pytest.approx(1e-4, rel=1e-6)
    rng = np.random.default_rng(6)
    for ka in KINDS:
        for kb in KINDS:
            A, B = random_shape(rng, ka, 0.0), random_shape(rng, kb, 0.0)
            d = rng.normal(size=3)
            d /= np.linalg.norm(d)
            xs = np.linspace(-2.5, 2.5, 501)
            pens = [pen_kernel(A, gs.transformed(B, _shift(x * d))) for x in xs]
            pens = np.array(pens)
            assert pens[0] == 0.0 and pens[-1] == 0.0
            assert pens.max() > 0.0
            # the MTD is 1-Lipschitz in a translation (the capsule-box depth too)
            assert np.abs(np.diff(pens)).max() <= (xs[1] - xs[0]) * (1 + 1e-6) + 1e-9


def _shift(v):
    T = np.eye(4)
    T[:3, 3] = v
    return T


def test_flat_shapes():
    """A zero-thickness box (a rectangle) and a sphere centred on it: depth r (oracle)."""
    rect = gs.box([1.0, 0.6, 0.0], pose_matrix([0.1, 0.2, 0.3], [0.3, 0.2, 0.1]))
    s = gs.sphere(0.2, pose_matrix(rect.pose[:3, 3] + 0.01 * rect.pose[:3, 0], [0, 0, 0]))
    assert sd_kernel(s, rect) == pytest.approx(-0.2, abs=1e-9)
    seg = gs.capsule(rect.pose[:3, 3] - [0, 0, 0.5], rect.pose[:3, 3] + [0, 0, 0.5], 0.0)
    ref = cr.signed_distance_ref(seg, np.eye(4), rect, np.eye(4))
    assert sd_kernel(seg, rect) == pytest.approx(ref, abs=1e-8)
    assert ref < -1e-3


def test_constructors_validate_and_cobra_geometry():
    with pytest.raises(ValueError, match="box size"):
        gs.box([1, -1, 1])
    with pytest.raises(ValueError, match="rigid transform"):
        gs.sphere(1.0, np.diag([2.0, 1, 1, 1]))
    with pytest.raises(ValueError, match="cylinder radius"):
        gs.cylinder(np.nan, 1.0)
    with pytest.raises(ValueError, match="geometry type"):
        gs.from_cobra({"type": "cone", "parameters": {}})
    with pytest.raises(ValueError, match="box parameters"):
        gs.from_cobra({"type": "box", "parameters": {"x": 1}})
    T = pose_matrix([0, 0, 0.05], [0, 0, 0])
    (b,) = gs.from_cobra({"type": "box", "parameters": {"x": 0.1, "y": 0.2, "z": 0.3},
                          "pose": T.tolist()})
    assert b.kind == gs.BOX and np.allclose(b.params[:3], [0.05, 0.1, 0.15])
    (c,) = gs.from_cobra({"type": "cylinder", "parameters": {"r": 0.04, "z": 0.15}})
    assert c.kind == gs.CYLINDER and np.allclose(c.params[:2], [0.04, 0.075])
    (k,) = gs.from_cobra({"type": "capsule", "parameters": {"r": 0.1, "z": 1.0}})
    assert np.allclose(k.params[1:7], [0, 0, -0.5, 0, 0, 0.5])


@njit
def _core_sd(kA, WA, pA, vA, kB, WB, pB, vB):
    """GJK/EPA signed distance of two cores (a triangle: kind TRIANGLE, world vertices)."""
    ws = G.make_workspace()
    a = WA[:3, 3].copy()
    b = WB[:3, 3].copy()
    if kB == gs.TRIANGLE:
        b = (vB[0] + vB[1] + vB[2]) / 3
    sd, _ = G.core_signed_distance(kA, WA, pA, vA, 0, vA.shape[0], a, a, kB, WB, pB, vB, 0,
                                   vB.shape[0], b, b, a[0] - b[0], a[1] - b[1], a[2] - b[2],
                                   np.inf, 1.0, ws)
    return sd


def _near_touching_pairs(rng, kind, n):
    """n cylinders and shapes of ``kind`` placed near touching (from 0.1 into each other to
    0.2 apart along a random direction; a third share the cylinder's axes: parallel faces)."""
    out = []
    for _ in range(n):
        cyl = gs.cylinder(rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.8),
                          pose_matrix(np.zeros(3), rng.uniform(-np.pi, np.pi, 3)))
        T = np.eye(4)
        T[:3, :3] = cyl.pose[:3, :3] if rng.uniform() < 0.3 else \
            pose_matrix(np.zeros(3), rng.uniform(-np.pi, np.pi, 3))[:3, :3]
        if kind == "box":
            o = gs.box(rng.uniform(0.05, 0.8, 3), T)
        elif kind == "cylinder":
            o = gs.cylinder(rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.8), T)
        elif kind == "convex":
            o = gs.convex(rng.normal(size=(10, 3)) * rng.uniform(0.05, 0.3, 3), T)
        else:
            o = gs.Shape(gs.TRIANGLE, np.eye(4), np.zeros(8), rng.normal(size=(3, 3)) * 0.3)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        gap = cr.support_value(cyl, np.eye(4), u) + cr.support_value(o, np.eye(4), -u)
        t = (gap + rng.uniform(-0.1, 0.2)) * u
        if kind == "triangle":
            o = gs.Shape(gs.TRIANGLE, np.eye(4), np.zeros(8), o.vertices + t)
        else:
            o = gs.transformed(o, _shift(t))
        out.append((cyl, o))
    return out


@pytest.mark.parametrize("kind", ["box", "cylinder", "triangle", "convex"])
def test_cylinder_pairs_never_overlap_falsely(kind):
    """Cylinder against box, cylinder, triangle, convex piece, near touching: the signed
    distance is never below the bound ``-min_u h_A(u) + h_B(-u)`` over sampled directions
    (each direction's value is a lower bound of the true one: a separating plane when
    positive). GJK used to report overlaps of pairs 0.05-0.2 apart (about 1 in 1,000 here):
    a curved core's support points crowd together as GJK converges, the tetrahedron they
    make is flat to rounding, and its side tests said the origin was inside. Against the
    support-function oracle (Nelder-Mead) on the first pairs too."""
    rng = np.random.default_rng(["box", "cylinder", "triangle", "convex"].index(kind) + 40)
    U = cr.fibonacci_sphere(1500)
    apart = over = 0
    for n, (a, b) in enumerate(_near_touching_pairs(rng, kind, 2500)):
        vb = b.vertices if len(b.vertices) else np.zeros((1, 3))
        sd = _core_sd(a.kind, a.pose, a.params, np.zeros((1, 3)), b.kind, b.pose, b.params, vb)
        low = -(cr.support_value(a, np.eye(4), U) + cr.support_value(b, np.eye(4), -U)).min()
        assert sd >= low - 1e-9, (n, sd, low)
        apart += low > 1e-3
        over += sd < -1e-3
        if n < 5:
            ref = cr.signed_distance_ref(a, np.eye(4), b, np.eye(4), samples=2000, starts=3)
            assert sd == pytest.approx(ref, abs=1e-7)
    assert apart > 500 and over > 50, (apart, over)
