"""Oriented boxes: signed distance, segment distance and capsule penetration depth.

Checked against brute force (dense sampling of the box surface and of the segment), against
the NumPy references, and on the paper's Fig. 4 obstacles, whose task points lie on obstacle
faces: DESIGN.md, "A link that only touches a box face does not collide".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numba import njit

from modarm.geometry import _kernels
from modarm.geometry import boxes as gb
from modarm.geometry.rotations import pose_matrix

FIG4 = Path(__file__).resolve().parents[1] / "data" / "paper-fig4.task"


# ----------------------------------------------------------------------------- helpers


def random_box(rng, flat=False):
    """A box with random centre, random rotation and random half extents (one may be 0)."""
    T = pose_matrix(rng.normal(size=3) * 2.0, rng.uniform(-np.pi, np.pi, 3))
    h = rng.uniform(0.1, 1.5, 3)
    if flat:
        h[rng.integers(3)] = 0.0
    return T, h


def to_world(T, local):
    return local @ T[:3, :3].T + T[:3, 3]


def random_segments(rng, T, h, n):
    """Segments of several kinds near the box (world coordinates), shape (n, 3) each."""
    kind = rng.integers(5, size=n)
    a = rng.normal(size=(n, 3)) * (1.5 * h.max() + 0.3)
    d = rng.normal(size=(n, 3)) * rng.uniform(0, 3, (n, 1))
    # axis-parallel in the box frame
    ax = rng.integers(3, size=n)
    par = np.zeros((n, 3))
    par[np.arange(n), ax] = rng.normal(size=n) * 3
    d = np.where((kind == 1)[:, None], par, d)
    # zero length
    d = np.where((kind == 2)[:, None], 0.0, d)
    # through the box, both ends outside: from outside across the centre region
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    inner = rng.uniform(-0.5, 0.5, (n, 3)) * h
    span = 3 * h.max() + 0.5
    a = np.where((kind == 3)[:, None], inner - span * u, a)
    d = np.where((kind == 3)[:, None], 2 * span * u, d)
    # fully inside
    a = np.where((kind == 4)[:, None], rng.uniform(-1, 1, (n, 3)) * h, a)
    b_in = rng.uniform(-1, 1, (n, 3)) * h
    d = np.where((kind == 4)[:, None], b_in - a, d)
    return to_world(T, a), to_world(T, a + d)


def brute_segment_min(p0, p1, T, h, samples=4001):
    """min over densely sampled segment points of the box sdf, and its sampling bound."""
    t = np.linspace(0.0, 1.0, samples)
    pts = p0[..., None, :] + t[:, None] * (p1 - p0)[..., None, :]
    sdf = gb.box_signed_distance_ref(pts, T, h).min(axis=-1)
    # The sdf is 1-Lipschitz, so between samples it can dip at most half a spacing lower.
    return sdf, np.linalg.norm(p1 - p0, axis=-1) / (samples - 1) / 2


def surface_samples(T, h, n=41):
    """A grid of points on each of the box's six faces (world), and the grid spacing."""
    g = np.linspace(-1, 1, n)
    u, v = np.meshgrid(g, g)
    u, v = u.ravel(), v.ravel()
    faces = []
    for axis in range(3):
        o1, o2 = [i for i in range(3) if i != axis]
        for s in (-1.0, 1.0):
            f = np.zeros((u.size, 3))
            f[:, axis] = s * h[axis]
            f[:, o1] = u * h[o1]
            f[:, o2] = v * h[o2]
            faces.append(f)
    local = np.concatenate(faces)
    return to_world(T, local), 2 * h.max() / (n - 1)


def fig4_boxes():
    from modarm.task import load_task

    return gb.boxes_from_task(load_task(FIG4))


@pytest.fixture(scope="module")
def fig4_postures():
    """Skeleton points of the Table 1 design at random postures, and the Fig. 4 boxes."""
    from modarm.assembly import parse_assembly, skeleton_anchors, to_dh
    from modarm.kinematics import fk_frames, random_q
    from modarm.task import load_task

    task = load_task(FIG4)
    assembly = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    base = task.options.world_T_base
    chain = to_dh(assembly, task.catalog, base)
    idx, local = skeleton_anchors(assembly, task.catalog, base, chain=chain)
    F = fk_frames(chain, random_q(chain, (400,), 3))[:, idx]
    pts = np.einsum("npij,pj->npi", F[..., :3, :3], local) + F[..., :3, 3]
    boxes_T, boxes_half = gb.boxes_from_task(task)
    return pts, boxes_T, boxes_half


# ----------------------------------------------------------------------------- signed distance


def test_box_signed_distance_against_surface_sampling():
    rng = np.random.default_rng(10)
    for trial in range(6):
        T, h = random_box(rng, flat=trial == 5)
        local = rng.uniform(-2, 2, (300, 3)) * (h + 0.2)
        pts = to_world(T, local)
        sdf = gb.box_signed_distance(pts, T, h)
        surf, spacing = surface_samples(T, h)
        brute = np.linalg.norm(pts[:, None] - surf[None], axis=-1).min(axis=1)
        # |sdf| is the distance to the surface; the grid overestimates it by at most half a
        # cell diagonal.
        assert np.all(brute - np.abs(sdf) >= -1e-12)
        assert np.all(brute - np.abs(sdf) <= spacing * np.sqrt(2) / 2 + 1e-12)
        inside = np.all(np.abs(local) < h, axis=1)
        assert np.all(sdf[inside] <= 0) and np.all(sdf[~inside] >= -1e-15)
        np.testing.assert_allclose(sdf, gb.box_signed_distance_ref(pts, T, h), atol=1e-14)


def test_box_signed_distance_inside_is_minus_nearest_face():
    T = pose_matrix([1.0, -2.0, 0.5], [0.1, 0.2, 0.3])
    h = np.array([1.0, 2.0, 3.0])
    local = np.array([[0.0, 0.0, 0.0], [0.9, 0.0, 0.0], [0.0, -1.5, 0.0], [0.0, 0.0, 2.95]])
    np.testing.assert_allclose(gb.box_signed_distance(to_world(T, local), T, h),
                               [-1.0, -0.1, -0.5, -0.05], atol=1e-14)
    # outside a corner: Euclidean distance to the corner
    corner = to_world(T, h + [3.0, 4.0, 0.0])
    assert gb.box_signed_distance(corner, T, h) == pytest.approx(5.0, abs=1e-14)


# ----------------------------------------------------------------------------- segment distance


def test_segment_box_distance_against_dense_sampling_and_reference():
    rng = np.random.default_rng(11)
    for trial in range(12):
        T, h = random_box(rng, flat=trial % 4 == 3)
        p0, p1 = random_segments(rng, T, h, 150)
        dist = gb.segment_box_distance(p0, p1, T, h)
        brute, bound = brute_segment_min(p0, p1, T, h)
        # exact minimum: never above any sample, and below the samples by at most the
        # Lipschitz bound of the sampling
        assert np.all(brute - dist >= -1e-12)
        assert np.all(brute - dist <= bound + 1e-12)
        scale = np.abs(T[:3, 3]).max() + h.max() + np.abs(p0).max() + np.abs(p1).max()
        ref = gb.segment_box_distance_ref(p0, p1, T, h)
        np.testing.assert_allclose(dist, ref, rtol=0, atol=1e-12 * scale)


def exact_inside_min(p0, p1, T, h):
    """Exact min over the segment of g = max_i |x_i| - h_i (box coordinates), in rationals.

    An oracle independent of the kernel's method: g is the upper envelope of the six lines
    +-x_i(t) - h_i, so its minimum over [0, 1] lies at t = 0, t = 1 or where two of the
    lines cross; every such t (all 15 pairs) is evaluated exactly.
    """
    from fractions import Fraction as Q

    R = [[Q(float(T[i, j])) for j in range(3)] for i in range(3)]
    c = [Q(float(T[i, 3])) for i in range(3)]
    hq = [Q(float(x)) for x in h]

    def local(p):
        w = [Q(float(p[i])) - c[i] for i in range(3)]
        return [sum(R[i][j] * w[i] for i in range(3)) for j in range(3)]

    a, b = local(p0), local(p1)
    d = [b[i] - a[i] for i in range(3)]
    lines = [(s * a[i] - hq[i], s * d[i]) for i in range(3) for s in (1, -1)]
    ts = {Q(0), Q(1)}
    for k, (ak, sk) in enumerate(lines):
        for al, sl in lines[k + 1:]:
            if sk != sl:
                t = (al - ak) / (sk - sl)
                if 0 < t < 1:
                    ts.add(t)
    return float(min(max(abs(a[i] + t * d[i]) - hq[i] for i in range(3)) for t in ts))


def test_segment_box_inside_part_against_exact_rational_oracle(fig4_postures):
    """Where a segment meets a box its signed distance is the exact min of g (1e-12 of the
    coordinate scale), on Fig. 4 skeletons at random postures and on random boxes and
    segments of every kind (axis-parallel, zero length, through, inside)."""
    pts, boxes_T, boxes_half = fig4_postures
    cases = []
    for n in range(60):
        for b in range(len(boxes_T)):
            cases += [(pts[n, k], pts[n, k + 1], boxes_T[b], boxes_half[b])
                      for k in range(pts.shape[1] - 1)]
    rng = np.random.default_rng(41)
    for trial in range(6):
        T, h = random_box(rng, flat=trial == 5)
        p0, p1 = random_segments(rng, T, h, 60)
        cases += [(p0[k], p1[k], T, h) for k in range(len(p0))]
    inside = 0
    for p0, p1, T, h in cases:
        scale = max(np.abs(T[:3, 3]).max(), h.max(), np.abs(p0).max(), np.abs(p1).max())
        # only pairs near the box (the rest is the outside part, tested above)
        if gb.segment_box_distance_ref(p0, p1, T, h, iterations=40) > 0.05 * scale:
            continue
        want = exact_inside_min(p0, p1, T, h)
        got = float(gb.segment_box_distance(p0, p1, T, h))
        if want <= 0.0:
            inside += 1
            assert abs(got - want) <= 1e-12 * scale, (p0, p1, T, h, got, want)
        else:  # misses the box: its distance is at least min g (g <= sdf)
            assert got >= want - 1e-12 * scale
    assert inside > 500  # the test sees many segments that meet a box


def candidate_inside_min(a, b, h):
    """The candidate formulation of min over t in [0, 1] of g = max_i |x_i(t)| - h_i (box
    coordinates, arrays (n, 3)): g evaluated at t = 0, t = 1 and every crossing in (0, 1) of
    two of its six lines +-x_i(t) - h_i (the method the kernel used before its 1-D LP)."""
    d = b - a
    s = np.array([1.0, -1.0])
    v0 = (s[None, None, :] * a[..., None] - h[..., None]).reshape(len(a), 6)  # lines at t=0
    sl = (s[None, None, :] * d[..., None]).reshape(len(a), 6)                 # their slopes
    ts = [np.zeros(len(a)), np.ones(len(a))]
    for k in range(6):
        for m in range(k + 1, 6):
            den = sl[:, k] - sl[:, m]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (v0[:, m] - v0[:, k]) / den
            ts.append(np.where((den != 0.0) & (t > 0.0) & (t < 1.0), t, 0.0))
    t = np.stack(ts, axis=1)[..., None]                                        # (n, 17, 1)
    x = (1.0 - t) * a[:, None] + t * b[:, None]
    return (np.abs(x) - h[:, None]).max(axis=-1).min(axis=1)


def test_lp_inside_part_equals_the_candidate_formulation():
    """The kernel's inside part (a 1-D LP by Helly's theorem: no candidate t formed) is the
    candidate formulation's minimum to 1e-12 of the coordinate scale, on random segments and
    boxes of every kind: general, an axis (or two, or all) flat in the box frame, zero length,
    end points on faces, a half extent 0, far away, and coordinates shared between axes."""
    rng = np.random.default_rng(77)
    n = 40_000
    h = rng.uniform(0.05, 2.0, (n, 3))
    h[rng.random((n, 3)) < 0.05] = 0.0
    a = rng.normal(size=(n, 3)) * rng.choice([0.5, 2.0, 20.0], (n, 1))
    b = a + rng.normal(size=(n, 3)) * rng.uniform(0, 4, (n, 1))
    kind = rng.integers(6, size=n)
    flat = rng.random((n, 3)) < 0.4                      # coordinates equal at both ends
    b = np.where((kind == 1)[:, None] & flat, a, b)
    b = np.where((kind == 2)[:, None], a, b)             # zero length
    on = rng.integers(3, size=n)                         # an end point on a face
    sgn = rng.choice([-1.0, 1.0], n)
    a[kind == 3, on[kind == 3]] = sgn[kind == 3] * h[kind == 3, on[kind == 3]]
    inside = rng.uniform(-1, 1, (n, 3)) * h              # both ends inside
    a = np.where((kind == 4)[:, None], inside, a)
    b = np.where((kind == 4)[:, None], rng.uniform(-1, 1, (n, 3)) * h, b)
    a[kind == 5, 1] = a[kind == 5, 0]                    # ties between axes
    b[kind == 5, 2] = -b[kind == 5, 0]
    h[kind == 5, 1] = h[kind == 5, 0]
    want = candidate_inside_min(a, b, h)
    got = np.array([_kernels._gmin(*a[k], *b[k], *h[k]) for k in range(n)])
    scale = np.maximum(np.abs(a).max(axis=1), np.abs(b).max(axis=1)) + h.max(axis=1)
    err = np.abs(got - want)
    assert np.all(err <= 1e-12 * scale), (err / scale).max()
    assert not np.any(np.signbit(got) & (got == 0.0))    # 0.0, never -0.0
    assert np.sum(want < 0.0) > 5000 and np.sum(want > 0.0) > 5000  # both parts seen


def test_segment_box_distance_known_values():
    T = np.eye(4)
    h = np.array([1.0, 1.0, 1.0])
    cases = [
        (([3, 0, 0], [3, 5, 0]), 2.0),            # parallel to a face
        (([3, 3, 0], [3, 3, 0]), np.sqrt(8.0)),   # a point off an edge
        (([-5, 0, 0], [5, 0, 0]), -1.0),          # through the centre
        (([-5, 0.5, 0.2], [5, 0.5, 0.2]), -0.5),  # through, off centre
        (([0, 0, 0], [0.5, 0, 0]), -1.0),         # inside
        (([3, -3, 3], [3, 3, 3]), np.sqrt(8.0)),  # parallel to an edge
        (([0, 0, 1], [0, 0, 4]), 0.0),            # ending on a face
    ]
    for (a, b), expected in cases:
        assert gb.segment_box_distance(a, b, T, h) == pytest.approx(expected, abs=1e-15)
    # Passing a corner diagonally: closest approach to the corner (1, 1, 0) direction.
    d = gb.segment_box_distance([3, 0, 0], [0, 3, 0], T, h)
    assert d == pytest.approx(np.sqrt(2) / 2, abs=1e-15)


def test_segment_box_distance_zero_length_is_point_sdf():
    rng = np.random.default_rng(12)
    T, h = random_box(rng)
    p = rng.normal(size=(50, 3)) * 2 + T[:3, 3]
    np.testing.assert_array_equal(gb.segment_box_distance(p, p, T, h),
                                  gb.box_signed_distance(p, T, h))


# ----------------------------------------------------------------------------- touching


def fig4_touching_skeletons():
    """Polylines that touch the Fig. 4 obstacles at the task points 1, 4, 5, 8 (z = 1.0, on
    the lower faces of obstacles 3 and 4, z = 1.425 - 0.425): the wrist approaching from
    below along the tool z axis, the bare point, a link lying in the face, a slanted link
    from the slot between the boxes ending on the face."""
    up = np.array([0.0, 0.0, 1.0])
    out = []
    for p in ([0.5, 0.5, 1.0], [0.5, -0.5, 1.0], [1.5, 0.5, 1.0], [1.5, -0.5, 1.0]):
        p = np.array(p)
        out += [np.array([p - 0.15 * up, p - 0.05 * up, p]), np.array([p, p]),
                np.array([p, p + [1.0, 0.0, 0.0], p + [1.0, 0.1 * np.sign(p[1]), 0.0]]),
                np.array([p - [0.2, p[1], 0.1], p])]
    return out


def test_fig4_task_points_on_faces_do_not_collide():
    """Paper Fig. 4 / Sec. 2.4: task points lie on obstacle faces; touching is not a
    collision, entering by 1e-3 is. Also in a tilted world frame (as a base pose elsewhere
    gives), where rounding puts face points a few ulps inside the boxes."""
    boxes_T, boxes_half = fig4_boxes()
    assert boxes_T.shape == (5, 4, 4) and boxes_half.shape == (5, 3)
    for p in ([0.5, 0.5, 1.0], [0.5, -0.5, 1.0], [1.5, 0.5, 1.0], [1.5, -0.5, 1.0]):
        sdf = [gb.box_signed_distance(p, boxes_T[b], boxes_half[b]) for b in range(5)]
        assert min(abs(s) for s in sdf) < 1e-15  # the point lies on a face (to rounding)
    tilted = pose_matrix([0.3, -0.7, 0.1], np.radians([5.0, -7.0, 0.0]))
    rounding_inside = 0
    for W in (np.eye(4), tilted):
        wT = W @ boxes_T
        for skel in fig4_touching_skeletons():
            skel = skel @ W[:3, :3].T + W[:3, 3]
            assert gb.skeleton_penetration(skel, wT, boxes_half) == 0.0
            rounding_inside += gb.skeleton_penetration(skel, wT, boxes_half, rtol=0.0) > 0
            # entering by 1e-3 along the approach (tool z) is a collision of depth 1e-3
            up = W[:3, 2]
            deep = np.array([skel[-1] - 0.05 * up, skel[-1] + 1e-3 * up])
            if np.allclose(skel[-1], skel[0]):
                continue
            assert gb.skeleton_penetration(deep, wT, boxes_half) == pytest.approx(1e-3,
                                                                                  abs=1e-12)
    assert rounding_inside > 0  # without the tolerance, rounding would report collisions


def test_fig4_links_between_the_boxes_and_along_faces():
    """Sec. 2.4: links move in the horizontal slot between the four boxes (z in [0.85, 1.0])
    and past the face x = -0.05 of obstacle 5 (= -1 + 0.95 in floating point)."""
    boxes_T, boxes_half = fig4_boxes()
    slot = np.array([[0.0, 0.0, 0.85], [1.6, 0.0, 0.85], [1.6, 1.0, 1.0], [3.0, 1.0, 0.9]])
    assert gb.skeleton_penetration(slot, boxes_T, boxes_half) == 0.0
    gap = np.array([[0.5, -0.15, 0.2], [3.0, -0.15, 1.7], [3.0, 0.15, 1.7], [0.5, 0.15, 0.3]])
    assert gb.skeleton_penetration(gap, boxes_T, boxes_half) == 0.0
    face5 = np.array([[-0.05, -1.0, 0.5], [-0.05, 1.0, 1.5], [-0.05, 2.0, 0.0]])
    assert gb.skeleton_penetration(face5, boxes_T, boxes_half) == 0.0
    brk = gb.skeleton_penetration_breakdown(face5 - [1e-3, 0, 0], boxes_T, boxes_half)
    assert brk.shape == (2, 5)
    assert brk[0, 4] == pytest.approx(1e-3, abs=1e-12)
    assert brk[1, 4] == pytest.approx(1e-3, abs=1e-12)
    assert np.count_nonzero(brk) == 2


def test_touching_random_rotated_boxes_is_exactly_zero():
    rng = np.random.default_rng(13)
    for _ in range(40):
        T, h = random_box(rng)
        axis = rng.integers(3)
        sign = rng.choice([-1.0, 1.0])
        n_local = np.zeros(3)
        n_local[axis] = sign
        on_face = rng.uniform(-0.9, 0.9, (2, 3)) * h
        on_face[:, axis] = sign * h[axis]
        a, b = to_world(T, on_face)  # both on the face: a segment lying in the face
        n = T[:3, :3] @ n_local
        edge = h.copy()
        edge[(axis + 1) % 3] *= -1
        e0, e1 = to_world(T, np.array([edge, edge * np.where(np.arange(3) == axis, 1, -1)]))
        corner_local = h * rng.choice([-1.0, 1.0], 3)
        corner_local[axis] = sign * h[axis]
        corner = to_world(T, corner_local)
        touching = [(a, a), (a, b), (a + 0.3 * n, a), (a + 0.3 * n + 0.2 * (b - a), a),
                    (e0, e1), (corner, corner + rng.normal(size=3) * 0.1 + 0.5 * n)]
        for p0, p1 in touching:
            if gb.box_signed_distance(p1, T, h) < -1e-12:  # the random corner move went in
                continue
            assert gb.segment_box_penetration(p0, p1, T, h) == 0.0
            assert abs(gb.segment_box_distance(p0, p1, T, h)) < 1e-14
        # entering through that face by 1e-3 (the point is far from other faces)
        mid = np.zeros(3)
        mid[axis] = sign * h[axis]
        m = to_world(T, mid)
        pen = gb.segment_box_penetration(m + 0.3 * n, m - 1e-3 * n, T, h)
        assert pen == pytest.approx(1e-3, abs=1e-13)
        pen = gb.segment_box_penetration(a - 1e-3 * n, b - 1e-3 * n, T, h)
        if np.all(np.abs(on_face[:, [i for i in range(3) if i != axis]])
                  < h[[i for i in range(3) if i != axis]] - 1e-3):
            assert pen == pytest.approx(1e-3, abs=1e-13)
        # well above the touching tolerance, still a collision
        assert gb.segment_box_penetration(m + 0.3 * n, m - 1e-7 * n, T, h) > 0.0


def test_touching_tolerance_is_relative_to_scale():
    T = pose_matrix([1000.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    h = np.array([1.0, 1.0, 1.0])
    p = np.array([1001.0, 0.0, 0.0])
    # 1e-7 deep at coordinates ~1000 is rounding-level: 1e-9 * 1001 ~ 1e-6 > 1e-7
    assert gb.segment_box_penetration(p + [1, 0, 0], p - [1e-7, 0, 0], T, h) == 0.0
    assert gb.segment_box_penetration(p + [1, 0, 0], p - [1e-5, 0, 0], T, h) > 0.0
    assert gb.segment_box_penetration(p + [1, 0, 0], p - [1e-7, 0, 0], T, h, rtol=0.0) > 0.0


# ----------------------------------------------------------------------------- depth, radius


def test_segments_inside_give_their_depth():
    T = pose_matrix([0.3, -0.2, 1.0], [0.4, -0.1, 1.2])
    h = np.array([0.5, 1.0, 2.0])
    centre = T[:3, 3]
    # through the centre, fully inside: depth = distance from the centre to the nearest face
    p0 = to_world(T, np.array([-0.2, 0.0, 0.0]))
    assert gb.segment_box_penetration(p0, centre, T, h) == pytest.approx(0.5, abs=1e-14)
    rng = np.random.default_rng(14)
    a = to_world(T, rng.uniform(-1, 1, (100, 3)) * h)
    b = to_world(T, rng.uniform(-1, 1, (100, 3)) * h)
    pen = gb.segment_box_penetration(a, b, T, h)
    brute, bound = brute_segment_min(a, b, T, h)
    assert np.all(pen > 0)
    assert np.all((-brute <= pen + 1e-12) & (pen <= -brute + bound + 1e-12))


def test_capsule_radius():
    rng = np.random.default_rng(15)
    for _ in range(6):
        T, h = random_box(rng)
        p0, p1 = random_segments(rng, T, h, 100)
        r = rng.uniform(0.01, 0.5)
        pen = gb.segment_box_penetration(p0, p1, T, h, radius=r)
        dist = gb.segment_box_distance(p0, p1, T, h)
        np.testing.assert_allclose(pen, np.maximum(0.0, r - dist), rtol=0, atol=1e-15)
        brute, bound = brute_segment_min(p0, p1, T, h)
        expected_lo = np.maximum(0.0, r - brute)
        assert np.all(pen >= expected_lo - 1e-12)
        assert np.all(pen <= expected_lo + bound + 1e-12)
    # a capsule touching a face, or an edge, is not a collision; 1e-3 closer is
    T, h = np.eye(4), np.array([1.0, 2.0, 3.0])
    r = 0.25
    assert gb.segment_box_penetration([1.25, -1, 0], [1.25, 1, 0], T, h, radius=r) == 0.0
    assert gb.segment_box_penetration([1.249, -1, 0], [1.249, 1, 0], T, h,
                                      radius=r) == pytest.approx(1e-3, abs=1e-14)
    p = np.array([1.0, 2.0, 0.0]) + r / np.sqrt(2) * np.array([1.0, 1.0, 0.0])  # off edge
    assert gb.segment_box_penetration(p, p + [0, 0, 1], T, h, radius=r) == 0.0


# ----------------------------------------------------------------------------- batches


def test_batch_equals_loop_and_broadcasting():
    rng = np.random.default_rng(16)
    T, h = random_box(rng)
    p0 = rng.normal(size=(4, 5, 3)) + T[:3, 3]
    p1 = rng.normal(size=(4, 5, 3)) + T[:3, 3]
    d = gb.segment_box_distance(p0, p1, T, h)
    pen = gb.segment_box_penetration(p0, p1, T, h, radius=0.1)
    assert d.shape == pen.shape == (4, 5)
    for idx in np.ndindex(4, 5):
        assert d[idx] == gb.segment_box_distance(p0[idx], p1[idx], T, h)
        assert pen[idx] == gb.segment_box_penetration(p0[idx], p1[idx], T, h, radius=0.1)
    # a common start point broadcasts against many end points
    db = gb.segment_box_distance(p0[0, 0], p1, T, h)
    np.testing.assert_array_equal(db, gb.segment_box_distance(np.broadcast_to(p0[0, 0], p1.shape),
                                                             p1, T, h))
    assert gb.box_signed_distance(p0, T, h).shape == (4, 5)


def random_skeletons(rng, shape, P):
    steps = rng.normal(size=shape + (P, 3))
    steps *= 0.3 / np.linalg.norm(steps, axis=-1, keepdims=True)
    return np.cumsum(steps, axis=-2) + [0.5, 0.0, 0.3]


def test_skeleton_penetration_sum_breakdown_and_loop():
    rng = np.random.default_rng(17)
    boxes_T, boxes_half = fig4_boxes()
    pts = random_skeletons(rng, (3, 4), 9)
    for r in (0.0, 0.05):
        total = gb.skeleton_penetration(pts, boxes_T, boxes_half, radius=r)
        brk = gb.skeleton_penetration_breakdown(pts, boxes_T, boxes_half, radius=r)
        assert total.shape == (3, 4) and brk.shape == (3, 4, 8, 5)
        np.testing.assert_allclose(total, brk.sum(axis=(-2, -1)), rtol=1e-14, atol=1e-15)
        for k in range(8):
            for b in range(5):
                seg = gb.segment_box_penetration(pts[..., k, :], pts[..., k + 1, :], boxes_T[b],
                                                 boxes_half[b], radius=r)
                np.testing.assert_array_equal(brk[..., k, b], seg)
        for idx in np.ndindex(3, 4):
            assert total[idx] == gb.skeleton_penetration(pts[idx], boxes_T, boxes_half, r)
        assert np.count_nonzero(total) > 0  # the test sees collisions


def test_skipped_boxes_change_no_bit(fig4_postures):
    """The skeleton kernels skip the boxes that the polyline's bounding box misses: the
    breakdown must be each pair's own depth (segment_box_penetration, nothing skipped) and
    the total their sum in the kernel's order (boxes outer, segments inner), bit for bit."""
    pts, boxes_T, boxes_half = fig4_postures
    pts = pts[:150]
    skipped = 0
    for r in (0.0, 0.05, 0.3):
        brk = gb.skeleton_penetration_breakdown(pts, boxes_T, boxes_half, r)
        total = gb.skeleton_penetration(pts, boxes_T, boxes_half, r)
        for b in range(len(boxes_T)):
            pair = gb.segment_box_penetration(pts[:, :-1], pts[:, 1:], boxes_T[b], boxes_half[b],
                                              r)
            np.testing.assert_array_equal(brk[:, :, b], pair)
        want = np.zeros(len(pts))
        for b in range(len(boxes_T)):
            for k in range(pts.shape[1] - 1):
                want = want + brk[:, k, b]
        assert total.tobytes() == want.tobytes()
        lo, hi = pts.min(axis=1), pts.max(axis=1)  # the polyline misses a box by > radius
        c, h = boxes_T[:, :3, 3], boxes_half
        miss = ((lo[:, None] > c + h + r + 1e-6) | (hi[:, None] < c - h - r - 1e-6)).any(-1)
        skipped += miss.sum()
        assert np.count_nonzero(total) > 10
    assert skipped > 100  # the skip is exercised


def test_numba_equals_reference():
    rng = np.random.default_rng(18)
    boxes = [random_box(rng, flat=i == 2) for i in range(3)]
    boxes_T = np.stack([b[0] for b in boxes])
    boxes_half = np.stack([b[1] for b in boxes])
    pts = random_skeletons(rng, (40,), 12) + boxes_T[0, :3, 3] - [0.5, 0.0, 0.3]
    for r in (0.0, 0.1):
        brk = gb.skeleton_penetration_breakdown(pts, boxes_T, boxes_half, r)
        ref = gb.skeleton_penetration_breakdown_ref(pts, boxes_T, boxes_half, r)
        np.testing.assert_allclose(brk, ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(gb.skeleton_penetration(pts, boxes_T, boxes_half, r),
                                   gb.skeleton_penetration_ref(pts, boxes_T, boxes_half, r),
                                   rtol=0, atol=1e-11)
        assert np.count_nonzero(brk) > 10
    T, h = boxes[0]
    p = pts[:, 0]
    np.testing.assert_allclose(gb.box_signed_distance(p, T, h),
                               gb.box_signed_distance_ref(p, T, h), atol=1e-15)


@njit(cache=True)
def _sum_over_postures(points, boxes_T, boxes_half, radius, rtol):
    total = 0.0
    for n in range(points.shape[0]):
        total += _kernels.skeleton_penetration_posture(points[n], boxes_T, boxes_half, radius,
                                                       rtol)
    return total


@njit(cache=True)
def _first_segment(points, boxes_T, boxes_half, radius, rtol):
    return _kernels.segment_penetration_world(points[0], points[1], boxes_T[0], boxes_half[0],
                                              radius, rtol)


def test_inner_functions_are_njit_callable():
    rng = np.random.default_rng(19)
    boxes_T, boxes_half = fig4_boxes()
    pts = random_skeletons(rng, (30,), 10)
    expected = gb.skeleton_penetration(pts, boxes_T, boxes_half, 0.02)
    got = _sum_over_postures(pts, boxes_T, boxes_half, 0.02, gb.TOUCH_RTOL)
    assert got == pytest.approx(expected.sum(), rel=1e-13)
    assert expected.sum() > 0
    for n in range(5):
        assert _first_segment(pts[n], boxes_T, boxes_half, 0.02, gb.TOUCH_RTOL) == \
            gb.segment_box_penetration(pts[n, 0], pts[n, 1], boxes_T[0], boxes_half[0], 0.02)


# ----------------------------------------------------------------------------- edge cases, task


def test_empty_inputs():
    boxes_T, boxes_half = fig4_boxes()
    pts = np.zeros((2, 1, 3))
    np.testing.assert_array_equal(gb.skeleton_penetration(pts, boxes_T, boxes_half), [0, 0])
    assert gb.skeleton_penetration_breakdown(pts, boxes_T, boxes_half).shape == (2, 0, 5)
    np.testing.assert_array_equal(
        gb.skeleton_penetration(np.zeros((2, 0, 3)), boxes_T, boxes_half), [0, 0])
    pts = np.ones((2, 4, 3))
    none_T, none_half = np.zeros((0, 4, 4)), np.zeros((0, 3))
    np.testing.assert_array_equal(gb.skeleton_penetration(pts, none_T, none_half), [0, 0])
    assert gb.skeleton_penetration_breakdown(pts, none_T, none_half).shape == (2, 3, 0)
    assert gb.segment_box_distance(np.zeros((0, 3)), np.zeros((0, 3)), np.eye(4),
                                   np.ones(3)).shape == (0,)


def test_bad_shapes_raise_value_error():
    with pytest.raises(ValueError, match="world_T_box"):
        gb.segment_box_distance([0, 0, 0], [1, 0, 0], np.eye(3), np.ones(3))
    with pytest.raises(ValueError, match="half_extents"):
        gb.segment_box_penetration([0, 0, 0], [1, 0, 0], np.eye(4), np.ones(2))
    with pytest.raises(ValueError, match="p0"):
        gb.segment_box_distance([0, 0], [1, 0, 0], np.eye(4), np.ones(3))
    with pytest.raises(ValueError, match="boxes_half"):
        gb.skeleton_penetration(np.zeros((3, 3)), np.zeros((2, 4, 4)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=">= 0"):
        gb.segment_box_distance([0, 0, 0], [1, 0, 0], np.eye(4), [1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match=">= 0"):
        gb.skeleton_penetration(np.zeros((3, 3)), np.eye(4)[None], [[1.0, np.nan, 1.0]])
    with pytest.raises(ValueError, match="points"):
        gb.skeleton_penetration(np.zeros(3), np.zeros((2, 4, 4)), np.zeros((2, 3)))


def test_boxes_from_task_fig4():
    """Paper Fig. 4 obstacles: centres and full sizes as given; faces where the table puts
    them (the lower boxes' tops at z = 0.85, the upper boxes' bottoms at z = 1.0)."""
    boxes_T, boxes_half = fig4_boxes()
    np.testing.assert_array_equal(boxes_T[:, :3, 3], [[2, -2, 0.425], [2, 2, 0.425],
                                                       [2, -2, 1.425], [2, 2, 1.425],
                                                       [-1, 0, 1]])
    np.testing.assert_array_equal(boxes_T[:, :3, :3], np.broadcast_to(np.eye(3), (5, 3, 3)))
    np.testing.assert_allclose(2 * boxes_half, [[3.7, 3.7, 0.85]] * 4 + [[1.9, 4.0, 2.0]],
                               rtol=1e-15)
    np.testing.assert_allclose(boxes_T[:2, 2, 3] + boxes_half[:2, 2], 0.85, atol=1e-15)
    np.testing.assert_allclose(boxes_T[2:4, 2, 3] - boxes_half[2:4, 2], 1.0, atol=1e-15)


def test_boxes_from_task_rotated_box():
    from types import SimpleNamespace

    from modarm.task.model import Box

    box = Box(center=(1.0, 2.0, 3.0), rotation_deg=(0.0, 90.0, 0.0), size=(2.0, 4.0, 6.0))
    boxes_T, boxes_half = gb.boxes_from_task(SimpleNamespace(obstacles=(box,)))
    np.testing.assert_array_equal(boxes_half, [[1.0, 2.0, 3.0]])
    # Yrot = 90 turns the box's z side (length 6) along world x.
    assert gb.box_signed_distance([1.0 + 3.0, 2.0, 3.0], boxes_T[0], boxes_half[0]) == \
        pytest.approx(0.0, abs=1e-15)
    assert gb.box_signed_distance([1.0, 2.0, 3.0 + 1.0], boxes_T[0], boxes_half[0]) == \
        pytest.approx(0.0, abs=1e-15)


def test_non_finite_points_give_nan_not_zero():
    boxes_T, boxes_half = fig4_boxes()
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5], [np.nan, 0.0, 1.0], [0.5, 0.0, 1.0]])
    assert np.isnan(gb.skeleton_penetration(pts, boxes_T, boxes_half))
    pts[2] = [np.inf, 0.0, 1.0]
    assert np.isnan(gb.skeleton_penetration(pts, boxes_T, boxes_half, radius=0.1))
    brk = gb.skeleton_penetration_breakdown(pts, boxes_T, boxes_half)
    assert np.all(np.isnan(brk))
    assert np.isnan(gb.segment_box_distance([np.nan, 0, 0], [1, 0, 0], np.eye(4), np.ones(3)))
    assert np.isnan(gb.segment_box_penetration([0, 0, 0], [1, np.nan, 0], np.eye(4),
                                               np.ones(3)))


def test_planar_task_rectangles_block_planar_links():
    """A 2-D obstacle (z size 0 in the model) must still collide with a planar link at z=0."""
    from modarm.task.model import Box

    class _Task:  # only what boxes_from_task reads
        dims = 2
        obstacles = (Box((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.4, 0.4, 0.0)),)

    T, half = gb.boxes_from_task(_Task())
    assert half[0, 2] > 0
    pts = np.array([[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]])  # a link straight through it
    assert gb.skeleton_penetration(pts, T, half)[0] == pytest.approx(0.2)
    above = np.array([[[0.0, 0.5, 0.0], [2.0, 0.5, 0.0]]])  # passes beside it in the plane
    assert gb.skeleton_penetration(above, T, half)[0] == 0.0
