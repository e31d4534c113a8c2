"""Triangle mesh obstacles: readers, solid components, BVH queries, penetration depth.

Oracles: trimesh (containment, closest points, its own readers), coal (shape-mesh
collision), the primitive box kernels (a sphere against a cube mesh must equal a sphere
against the box), and hand-made meshes.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from modarm.geometry import _collide as C
from modarm.geometry import _gjk
from modarm.geometry import _mesh as M
from modarm.geometry import collision as gc
from modarm.geometry import mesh as gm
from modarm.geometry import shapes as gs
from modarm.geometry.rotations import pose_matrix

DATA = Path(__file__).resolve().parents[1] / "data" / "geometry"
MACHINE = DATA / "QUASER_MV205_v3_compressed.stl"
PTP3_POSE = np.array([[1, 0, 0, -4.5], [0, 1, 0, 0.25], [0, 0, 1, -1], [0, 0, 0, 1.0]])


@pytest.fixture(scope="module")
def machine():
    return gm.load_mesh(MACHINE, 0.001, PTP3_POSE)


@pytest.fixture(scope="module")
def machine_arrays(machine):
    return gm.mesh_arrays([machine])


def cube_mesh(size=1.0, centre=(0.0, 0.0, 0.0), drop_face=False):
    """A closed cube (12 outward triangles); drop_face removes the two of the top face."""
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    v = v * size / 2 + np.asarray(centre)
    f = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
         [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    f = np.array(f)
    if drop_face:
        f = f[[i for i in range(12) if i not in (10, 11)]]
    return gm.TriangleMesh(v, f)


def triangle_set(v, f):
    return sorted(tuple(sorted(map(tuple, np.round(v[t], 9).tolist()))) for t in f)


def write_binary_stl(path, tri):
    with open(path, "wb") as fh:
        fh.write(b"solid but binary".ljust(80, b" "))
        fh.write(struct.pack("<I", len(tri)))
        fh.writelines(struct.pack("<12fH", 0, 0, 0, *t.reshape(-1), 0) for t in tri)


def write_ascii_stl(path, tri):
    lines = ["solid test"]
    for t in tri:
        lines += ["facet normal 0 0 0", " outer loop"]
        lines += [f"  vertex {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in t]
        lines += [" endloop", "endfacet"]
    Path(path).write_text("\n".join(lines + ["endsolid test"]) + "\n")


# ----------------------------------------------------------------------------- readers


def test_stl_binary_and_ascii_read_the_same_triangles(tmp_path):
    cube = cube_mesh(2.0, (0.5, -0.25, 1.0))
    tri = cube.vertices[cube.faces].astype(np.float32)
    write_binary_stl(tmp_path / "b.stl", tri)
    write_ascii_stl(tmp_path / "a.stl", tri.astype(float))
    want = triangle_set(cube.vertices, cube.faces)
    for name in ("a.stl", "b.stl"):
        v, f = gm.read_stl(tmp_path / name)
        assert v.shape == (8, 3) and f.shape == (12, 3)  # corners merged
        assert triangle_set(v, f) == want
    # the merged faces keep their orientation: same signed volume as the cube
    assert gm.signed_volume(*gm.read_stl(tmp_path / "b.stl")) == pytest.approx(8.0)


def test_machine_stl_matches_trimesh(machine):
    trimesh = pytest.importorskip("trimesh")
    t = trimesh.load(MACHINE, process=False)
    v, f = gm.read_stl(MACHINE)
    assert f.shape == (748, 3)
    assert triangle_set(v, f) == triangle_set(np.asarray(t.vertices), np.asarray(t.faces))
    np.testing.assert_allclose(machine.vertices.min(axis=0),
                               v.min(axis=0) * 0.001 + PTP3_POSE[:3, 3])


def test_obj_and_ply_through_trimesh(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    cube = cube_mesh(1.0)
    tm = trimesh.Trimesh(cube.vertices, cube.faces, process=False)
    for ext in ("obj", "ply"):
        tm.export(tmp_path / f"c.{ext}")
        m = gm.load_mesh(tmp_path / f"c.{ext}", scale=[1.0, 2.0, 3.0])
        want = triangle_set(cube.vertices * [1, 2, 3], cube.faces)
        assert triangle_set(m.vertices, m.faces) == want


def test_wrl_convex_pieces():
    pieces = gm.read_wrl(DATA / "L3.stl.wrl")
    assert [p[0].shape[0] for p in pieces] == [9, 21, 9, 18]
    for v, f in pieces:
        assert f.min() >= 0 and f.max() < v.shape[0]
        # each piece is convex: every vertex is a vertex of its hull
        assert gs.hull_vertices(v).shape[0] == np.unique(v, axis=0).shape[0]
    shapes = gs.from_cobra({"type": "mesh", "parameters": {"file": str(DATA / "L8.stl.wrl"),
                                                          "scale": [1, 1, 1]}})
    assert len(shapes) == 1 and shapes[0].kind == gs.CONVEX


@pytest.mark.parametrize(("content", "match"), [
    (b"solid x\n facet normal 0 0 0\n outer loop\n vertex 1 2\n", "truncated|three"),
    (b"solid x\nfacet\nvertex 1 2 3\nvertex 1 2 x\nvertex 1 1 1\nendfacet\n", r"\.stl:4: "),
    (b"solid x\nvertex 1 2 3\nvertex 1 2 nan\nvertex 1 1 1\n", r"\.stl:3: expected finite"),
    (b"\x00" * 100, "binary STL"),
    (b"solid x\nendsolid\n", "three 'vertex' lines"),
])
def test_bad_stl_is_one_line(tmp_path, content, match):
    p = tmp_path / "bad.stl"
    p.write_bytes(content)
    with pytest.raises(gm.MeshFileError, match=match) as e:
        gm.load_mesh(p)
    assert "\n" not in str(e.value) and str(p) in str(e.value)


def test_bad_files_are_one_line(tmp_path):
    with pytest.raises(gm.MeshFileError, match="readable mesh file"):
        gm.load_mesh(tmp_path / "missing.stl")
    (tmp_path / "x.step").write_text("")
    with pytest.raises(gm.MeshFileError, match=r"\.stl, \.obj, \.ply or \.wrl"):
        gm.load_mesh(tmp_path / "x.step")
    (tmp_path / "bad.wrl").write_text("#VRML V2.0 utf8\nShape { geometry IndexedFaceSet {\n"
                                      "coord Coordinate { point [ 0 0 0, 1 0 ] }\n"
                                      "coordIndex [ 0, 1, 2, -1 ] } }\n")
    with pytest.raises(gm.MeshFileError, match=r"bad\.wrl:2: "):
        gm.read_wrl(tmp_path / "bad.wrl")
    with pytest.raises(ValueError, match="mesh scale"):
        gm.load_mesh(MACHINE, scale=0.0)


# -------------------------------------------------------------------------- components


def test_components_of_the_machine_and_of_made_meshes(machine):
    _, closed = gm.components(machine.faces)
    assert closed.shape == (15,) and closed.all()
    arrays = gm.mesh_arrays([machine])
    assert arrays.comp_closed.sum() == 13  # two closed sheets enclose no volume
    open_cube = cube_mesh(drop_face=True)
    assert not gm.components(open_cube.faces)[1].any()
    # two cubes sharing an edge: that edge has four faces; they stay two closed parts
    a, b = cube_mesh(1.0), cube_mesh(1.0, (1.0, 1.0, 0.0))
    v = np.concatenate([a.vertices, b.vertices])
    v, inv = np.unique(v, axis=0, return_inverse=True)
    f = inv.reshape(-1)[np.concatenate([a.faces, b.faces + 8])]
    lab, cl = gm.components(f)
    assert cl.tolist() == [True, True] and len(set(lab[:12])) == 1
    # a flipped cube is made outward
    flipped = gm.TriangleMesh(a.vertices, a.faces[:, ::-1])
    arr = gm.mesh_arrays([flipped])
    assert np.allclose(np.abs(arr.normal).sum(axis=1), 1.0)
    centres = arr.tri.mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", arr.normal, centres) > 0)  # pointing away from 0


# ----------------------------------------------------------------------------- queries


@njit
def _inside_all(mesh, pts, fast):
    st = M.make_stack()
    out = np.zeros(pts.shape[0], np.bool_)
    for i in range(pts.shape[0]):
        for c in range(mesh.comp_root.shape[0]):
            if not mesh.comp_closed[c]:
                continue
            x, y, z = pts[i, 0], pts[i, 1], pts[i, 2]
            if (M.inside_fast(mesh, c, x, y, z, st) if fast else M.inside(mesh, c, x, y, z, st)):
                out[i] = True
    return out


@njit
def _nearest_all(mesh, pts):
    st = M.make_stack()
    out = np.full(pts.shape[0], np.inf)
    for i in range(pts.shape[0]):
        for c in range(mesh.comp_root.shape[0]):
            out[i] = min(out[i], M.nearest_dist2(mesh, c, pts[i, 0], pts[i, 1], pts[i, 2], st))
    return np.sqrt(out)


@njit
def _winding(mesh, c, pts):
    return np.array([M.winding_number(mesh, c, p[0], p[1], p[2]) for p in pts])


@pytest.mark.filterwarnings("ignore:.*encountered in divide:RuntimeWarning")  # trimesh, 0 volume
def test_inside_and_nearest_match_trimesh(machine, machine_arrays):
    trimesh = pytest.importorskip("trimesh")
    rng = np.random.default_rng(0)
    lo, hi = machine.vertices.min(axis=0), machine.vertices.max(axis=0)
    pts = rng.uniform(lo, hi, (3000, 3))
    tm = trimesh.Trimesh(machine.vertices, machine.faces, process=False)
    want = np.zeros(len(pts), bool)
    for part in tm.split(only_watertight=False):
        if part.is_watertight and abs(part.volume) > 1e-9:
            want |= part.contains(pts)
    assert 300 < want.sum() < 2700
    np.testing.assert_array_equal(_inside_all(machine_arrays, pts, False), want)
    np.testing.assert_array_equal(_inside_all(machine_arrays, pts, True), want)
    _, dist, _ = trimesh.proximity.closest_point(tm, pts[:400])
    np.testing.assert_allclose(_nearest_all(machine_arrays, pts[:400]), dist, atol=1e-12)
    # the winding number fallback agrees with ray parity
    c = int(np.argmax(machine_arrays.comp_tcount))
    w = _winding(machine_arrays, c, pts[:300])
    assert np.all((np.abs(w) < 1e-9) | (np.abs(w - 1) < 1e-9))


# ------------------------------------------------------------------------- penetration


def mesh_pen(shape, meshes, frames=None):
    model = gc.collision_model([gc.Body(0, (shape,))], meshes=meshes)
    return float(gc.obstacle_penetration(model, np.eye(4)[None, None] if frames is None
                                         else frames)[0])


def test_sphere_in_a_cube_mesh_equals_the_box_kernel():
    """Sphere against a closed cube mesh = sphere against the box, inside and out."""
    cube = gm.mesh_arrays([cube_mesh(1.0, (0.2, 0.1, -0.3))])
    box = gs.box([1.0, 1.0, 1.0], pose_matrix([0.2, 0.1, -0.3], [0, 0, 0]))
    rng = np.random.default_rng(1)
    n_inside = 0
    for _ in range(300):
        c = np.array([0.2, 0.1, -0.3]) + rng.uniform(-0.8, 0.8, 3)
        s = gs.sphere(rng.uniform(0.0, 0.3), pose_matrix(c, [0, 0, 0]))
        model = gc.collision_model([gc.Body(0, (s,))], obstacles=[box])
        want = float(gc.obstacle_penetration(model, np.eye(4)[None, None])[0])
        assert mesh_pen(s, cube) == pytest.approx(want, abs=1e-12)
        n_inside += bool(np.all(np.abs(c - [0.2, 0.1, -0.3]) < 0.5))
    assert 20 < n_inside < 280


def test_box_sunk_into_a_face_counts_its_depth():
    """A small box entering the cube's top face by d: depth d (its corners), growing past
    half its height and when wholly inside - where a triangle's own MTD would not."""
    cube = gm.mesh_arrays([cube_mesh(2.0)])
    for d in (1e-4, 0.05, 0.15, 0.19, 0.3, 0.6):
        b = gs.box([0.4, 0.3, 0.2], pose_matrix([0.1, -0.2, 1.0 + 0.1 - d], [0, 0, 0]))
        assert mesh_pen(b, cube) == pytest.approx(d, rel=1e-9)
    b = gs.box([0.4, 0.3, 0.2], pose_matrix([0.1, -0.2, 1.1 + 1e-12], [0, 0, 0]))
    assert mesh_pen(b, cube) == 0.0  # resting on the face


def test_open_meshes_are_surfaces():
    """Without its top face the cube is a surface: inside is free, crossing is not."""
    opened = gm.mesh_arrays([cube_mesh(2.0, drop_face=True)])
    assert mesh_pen(gs.sphere(0.3), opened) == 0.0
    s = gs.sphere(0.3, pose_matrix([0.0, 0.0, -0.9], [0, 0, 0]))
    assert mesh_pen(s, opened) == pytest.approx(0.2)  # into the bottom face, from inside


def random_shapes(rng, n, centre_lo, centre_hi):
    out = []
    for _ in range(n):
        T = pose_matrix(rng.uniform(centre_lo, centre_hi), rng.uniform(-np.pi, np.pi, 3))
        k = rng.integers(5)
        if k == 0:
            out.append(gs.sphere(rng.uniform(0.02, 0.2), T))
        elif k == 1:
            out.append(gs.capsule_z(rng.uniform(0.02, 0.1), rng.uniform(0.0, 0.4), T))
        elif k == 2:
            out.append(gs.box(rng.uniform(0.02, 0.4, 3), T))
        elif k == 3:
            out.append(gs.cylinder(rng.uniform(0.02, 0.15), rng.uniform(0.02, 0.4), T))
        else:
            out.append(gs.convex(rng.normal(size=(10, 3)) * 0.1, T))
    return out


def coal_geometry(coal, s):
    from coal_oracle import coal_shape

    return coal_shape(coal, s)


@pytest.mark.filterwarnings("ignore:.*encountered in divide:RuntimeWarning")  # trimesh, 0 volume
def test_zero_exactly_when_apart_from_the_machine(machine, machine_arrays):
    """pen > 0 iff the shape meets a triangle (coal) or sits inside a closed part."""
    coal = pytest.importorskip("coal")
    trimesh = pytest.importorskip("trimesh")
    rng = np.random.default_rng(2)
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(machine.faces), len(machine.vertices))
    for t in machine.vertices[machine.faces]:
        bvh.addTriangle(*t)
    bvh.endModel()
    tm = trimesh.Trimesh(machine.vertices, machine.faces, process=False)
    solids = [p for p in tm.split(only_watertight=False)
              if p.is_watertight and abs(p.volume) > 1e-9]
    shapes = random_shapes(rng, 400, [-1.0, 0.2, -0.3], [0.8, 1.5, 1.0])
    model = gc.collision_model([gc.Body(0, (s,)) for s in shapes], meshes=machine_arrays)
    ob, _ = gc.penetration_breakdown(model, np.eye(4)[None, None])
    pens = ob[0, :, 0]
    hits = 0
    for s, pen in zip(shapes, pens):
        g, T = coal_geometry(coal, s)
        res = coal.CollisionResult()
        touch = coal.collide(g, coal.Transform3s(T[:3, :3], T[:3, 3]), bvh, coal.Transform3s(),
                             coal.CollisionRequest(), res)
        centre = T[:3, 3][None]
        inside = any(p.contains(centre)[0] for p in solids)
        assert (pen > 0) == (touch or inside), (s, pen, touch, inside)
        hits += pen > 0
    assert 40 < hits < 360


def test_continuous_along_paths_through_the_machine(machine_arrays):
    """Each shape moved along a line through the machine: the depth never jumps (it is
    1-Lipschitz in a translation: an MTD or a distance to the surface)."""
    rng = np.random.default_rng(3)
    shapes = random_shapes(rng, 10, [-0.5, 0.5, -0.1], [0.3, 1.2, 0.4])
    xs = np.linspace(-1.2, 1.2, 2401)
    frames = np.tile(np.eye(4), (len(xs), 1, 1, 1))
    d = np.array([0.3, 0.8, -0.5]) / np.linalg.norm([0.3, 0.8, -0.5])
    frames[:, 0, :3, 3] = xs[:, None] * d
    model = gc.collision_model([gc.Body(0, (s,)) for s in shapes], meshes=machine_arrays)
    ob, _ = gc.penetration_breakdown(model, frames)
    pens = ob[:, :, 0]
    assert (pens.max(axis=0) > 0).sum() >= 5
    assert np.abs(np.diff(pens, axis=0)).max() <= (xs[1] - xs[0]) * (1 + 1e-6) + 1e-9


def test_grid_does_not_change_results(machine):
    rng = np.random.default_rng(4)
    shapes = random_shapes(rng, 300, [-1.0, 0.2, -0.3], [0.8, 1.5, 1.0])
    bodies = [gc.Body(0, (s,)) for s in shapes]
    F = np.eye(4)[None, None]
    a = gc.penetration_breakdown(gc.collision_model(bodies, meshes=gm.mesh_arrays([machine])),
                                 F)[0]
    b = gc.penetration_breakdown(
        gc.collision_model(bodies, meshes=gm.mesh_arrays([machine], grid_cells=0)), F)[0]
    np.testing.assert_array_equal(a, b)
    assert (a > 0).sum() > 30


def test_segment_triangle_closed_forms_match_gjk():
    """The capsule path's closed forms equal GJK/EPA on the same cores."""
    from modarm.geometry import _gjk as G

    rng = np.random.default_rng(5)

    @njit
    def both(a, b, T):
        ws = G.make_workspace()
        W = np.eye(4)
        prm = np.zeros(8)
        d = M.segment_triangle_distance(a, b, T)
        sd, _ = G.core_signed_distance(gs.CAPSULE, W, prm, T, 0, 0, a, b, gs.TRIANGLE, W, prm,
                                       T, 0, 3, a, b, a[0] - T[0, 0], a[1] - T[0, 1],
                                       a[2] - T[0, 2], np.inf, 1.0, ws)
        mtd = M.segment_triangle_mtd(a, b, T) if d == 0.0 else -1.0
        return d, sd, mtd

    n_cross = 0
    for _ in range(500):
        T = rng.normal(size=(3, 3))
        a, b = rng.normal(size=(2, 3)) * 0.7
        d, sd, mtd = both(a, b, T)
        if d > 0:
            assert d == pytest.approx(sd, abs=1e-9)
        else:
            n_cross += 1
            assert mtd == pytest.approx(-sd, abs=1e-9)
    assert n_cross > 30


def test_box_triangle_sat_matches_gjk():
    from modarm.geometry import _gjk as G

    rng = np.random.default_rng(6)

    @njit
    def both(W, h, T):
        ws = G.make_workspace()
        prm = np.zeros(8)
        prm[:3] = h
        o = M.box_triangle_mtd(W, prm, T)
        a = W[:3, 3].copy()
        sd, _ = G.core_signed_distance(gs.BOX, W, prm, T, 0, 0, a, a, gs.TRIANGLE, W, prm, T, 0,
                                       3, a, a, a[0] - T[0, 0], a[1] - T[0, 1], a[2] - T[0, 2],
                                       np.inf, 1.0, ws)
        return o, sd

    n_over = 0
    for _ in range(500):
        W = pose_matrix(rng.normal(size=3) * 0.3, rng.uniform(-np.pi, np.pi, 3))
        o, sd = both(W, rng.uniform(0.05, 0.5, 3), rng.normal(size=(3, 3)) * 0.6)
        if sd < 0:
            n_over += 1
            assert o == pytest.approx(-sd, abs=1e-9)
        else:
            assert o <= 1e-12
    assert n_over > 50


@njit
def _cylinder_triangle_gjk(W, prm, T):
    """modarm's GJK/EPA signed distance of a _random_cylinder_triangle pair's cores."""
    ws = _gjk.make_workspace()
    a = W[:3, 3].copy()
    sd, _ = _gjk.core_signed_distance(gs.CYLINDER, W, prm, T, 0, 0, a, a, gs.TRIANGLE, W, prm,
                                      T, 0, 3, a, a, a[0] - T[0, 0], a[1] - T[0, 1],
                                      a[2] - T[0, 2], np.inf, 1.0, ws)
    return sd


def _random_cylinder_triangle(rng):
    W = pose_matrix(rng.normal(size=3) * 0.2, rng.uniform(-np.pi, np.pi, 3))
    prm = np.zeros(8)
    prm[0], prm[1] = rng.uniform(0.05, 0.4), rng.uniform(0.02, 0.5)
    T = rng.normal(size=(3, 3)) * rng.choice([0.15, 0.6])
    if rng.uniform() < 0.3:  # a triangle in a plane parallel to the axis, or holding it
        T[:, :] = W[:3, 3] + rng.normal(size=(3, 1)) * W[:3, 2] * 0.5 \
            + rng.normal(size=(3, 1)) * W[:3, rng.integers(0, 2)] * 0.5 \
            + (rng.normal() * 0.3) * W[:3, 1 - rng.integers(0, 2)]
    return W, prm, T


def test_cylinder_triangle_overlap_matches_coal():
    """The exact cylinder-triangle test (clip to the caps' slab, 2-D distance to the axis)
    against coal's GJK on the same pair, wherever coal's distance is clear of 0."""
    coal = pytest.importorskip("coal")
    rng = np.random.default_rng(11)
    P = np.zeros((9, 3))
    n_meet = n_apart = 0
    for _ in range(3000):
        W, prm, T = _random_cylinder_triangle(rng)
        ours = M.cylinder_triangle_overlap(W, prm, T, P)
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(1, 3)
        bvh.addTriangle(*[np.asarray(t, float) for t in T])
        bvh.endModel()
        meets = []
        for shrink, margin in ((1e-6, 0.0), (0.0, 1e-6)):  # a thinner, a thicker cylinder
            req = coal.CollisionRequest()
            req.security_margin = margin
            meets.append(coal.collide(coal.Cylinder(prm[0] - shrink, 2 * (prm[1] - shrink)),
                                      coal.Transform3s(W[:3, :3], W[:3, 3]), bvh,
                                      coal.Transform3s(), req, coal.CollisionResult()) > 0)
        if meets[0] != meets[1]:
            continue  # touching to 1e-6: either answer is right
        assert ours == meets[0], (W, prm, T)
        n_meet += meets[0]
        n_apart += not meets[0]
    assert n_meet > 300 and n_apart > 300


def test_cylinder_triangle_overlap_matches_dense_sampling():
    """The same test against dense sampling of the triangle (60 x 60 barycentric grid): a
    sample inside the cylinder proves they meet; samples all farther from the cylinder than
    the grid's spacing times the triangle's size prove they are apart."""
    rng = np.random.default_rng(12)
    P = np.zeros((9, 3))
    u, v = np.meshgrid(np.linspace(0, 1, 61), np.linspace(0, 1, 61))
    keep = (u + v) <= 1 + 1e-12
    bary = np.stack([1 - u[keep] - v[keep], u[keep], v[keep]], axis=1)
    n_meet = n_apart = 0
    for _ in range(1500):
        W, prm, T = _random_cylinder_triangle(rng)
        ours = M.cylinder_triangle_overlap(W, prm, T, P)
        local = (bary @ T - W[:3, 3]) @ W[:3, :3]
        rho = np.hypot(local[:, 0], local[:, 1])
        dist = np.hypot(np.maximum(rho - prm[0], 0.0),
                        np.maximum(np.abs(local[:, 2]) - prm[1], 0.0))
        spacing = np.linalg.norm(T[:, None] - T[None], axis=2).max() / 60
        if ((rho < prm[0]) & (np.abs(local[:, 2]) < prm[1])).any():
            n_meet += 1
            assert ours, (W, prm, T)
        elif dist.min() > spacing:  # every point of the triangle is within spacing of a sample
            n_apart += 1
            assert not ours, (W, prm, T)
    assert n_meet > 200 and n_apart > 200



def test_cylinder_triangle_depth_is_exact():
    """The cylinder-triangle depth (min over the faces of their Minkowski difference, no
    iteration but the ellipse's roots) against the support-function oracle (dense
    directions, then Nelder-Mead: an upper bound of the minimum, to 1e-9), and never below
    EPA's (a polytope inside the difference: a lower bound; EPA stops at a tolerance or at
    its vertex limit, so it is short by up to 0.02 on some of these pairs)."""
    from modarm.geometry import _gjk as G
    from modarm.geometry import collide_ref as cr

    def epa_depth(W, prm, T):
        return -_cylinder_triangle_gjk(W, prm, T)

    rng = np.random.default_rng(13)
    P = np.zeros((9, 3))
    n = 0
    while n < 400:
        W, prm, T = _random_cylinder_triangle(rng)
        if not M.cylinder_triangle_overlap(W, prm, T, P):
            continue
        d = M.cylinder_triangle_depth(W, prm, T, P)
        assert d >= epa_depth(W, prm, T) - 1e-12
        if n < 60:
            ref = -cr.signed_distance_ref(gs.cylinder(prm[0], 2 * prm[1], W), np.eye(4),
                                          gs.Shape(gs.TRIANGLE, np.eye(4), np.zeros(8), T),
                                          np.eye(4), samples=3000, starts=4)
            assert d == pytest.approx(ref, abs=1e-9), (W, prm, T)
        n += 1
    # along a line through the cylinder the depth changes by at most the distance moved
    W, prm = pose_matrix([0.1, -0.2, 0.3], [0.4, -0.7, 1.1]), np.r_[0.2, 0.3, np.zeros(6)]
    T0 = rng.normal(size=(3, 3)) * 0.4
    u = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    xs = np.linspace(-1.5, 1.5, 3001)
    d = np.array([M.cylinder_triangle_depth(W, prm, T0 + x * u, P)
                  if M.cylinder_triangle_overlap(W, prm, T0 + x * u, P) else 0.0 for x in xs])
    assert d.max() > 0.05 and d[0] == 0.0 and d[-1] == 0.0
    assert np.abs(np.diff(d)).max() <= (xs[1] - xs[0]) * (1 + 1e-9)

def test_state_placement_is_what_the_frames_say():
    """A shape on frame 1 is placed by frames[1] @ frame_T_body @ pose (NumPy check)."""
    rng = np.random.default_rng(7)
    fTb = pose_matrix(rng.normal(size=3), rng.uniform(-3, 3, 3))
    s = gs.box([0.1, 0.2, 0.3], pose_matrix(rng.normal(size=3), rng.uniform(-3, 3, 3)))
    arrays = gc.robot_shapes([gc.Body(1, (s,), fTb)])
    F = np.stack([np.eye(4), pose_matrix(rng.normal(size=3), rng.uniform(-3, 3, 3))])
    st = C.make_state(1)
    assert C.place(arrays, F, st)
    np.testing.assert_allclose(st[0][0], F[1] @ fTb @ s.pose, atol=1e-14)


def _load_or_mesh_error(path):
    try:
        m = gm.load_mesh(path)
    except gm.MeshFileError as e:
        assert "\n" not in str(e) and str(path) in str(e)
        return None
    assert m.faces.ndim == 2 and m.faces.shape[1] == 3 and m.faces.max() < len(m.vertices)
    assert np.all(np.isfinite(m.vertices))
    return m


def test_readers_never_raise_anything_but_a_mesh_error(tmp_path):
    """Random bytes and mutations of valid files: a mesh or one MeshFileError line."""
    hyp = pytest.importorskip("hypothesis")
    st = hyp.strategies
    cube = cube_mesh(1.0)
    write_ascii_stl(tmp_path / "ok.stl", cube.vertices[cube.faces])
    ascii_ok = (tmp_path / "ok.stl").read_bytes()
    wrl_ok = (DATA / "L3.stl.wrl").read_bytes()

    @hyp.settings(max_examples=150, deadline=None, database=None)
    @hyp.given(st.sampled_from(["stl", "wrl"]), st.integers(0, 2),
               st.binary(max_size=300), st.integers(0, 10**6), st.integers(0, 400))
    def check(ext, how, junk, at, cut):
        base = ascii_ok if ext == "stl" else wrl_ok
        if how == 0:
            data = junk
        elif how == 1:  # splice junk into a valid file
            i = at % (len(base) + 1)
            data = base[:i] + junk + base[i:]
        else:  # truncate a valid file
            data = base[: max(0, len(base) - cut)]
        p = tmp_path / f"f.{ext}"
        p.write_bytes(data)
        if ext == "stl":
            _load_or_mesh_error(p)
        else:
            try:
                gm.read_wrl(p)
            except gm.MeshFileError as e:
                assert "\n" not in str(e)

    check()


def test_a_rewritten_file_is_read_again(tmp_path):
    """Parsing is cached by content, not by name, size or time stamp."""
    p = tmp_path / "m.stl"
    for centre in ((0.0, 0.0, 0.0), (0.5, 0.0, 0.0)):  # same byte count, other numbers
        cube = cube_mesh(1.0, centre)
        write_binary_stl(p, cube.vertices[cube.faces].astype(np.float32))
        m = gm.load_mesh(p)
        np.testing.assert_allclose(m.vertices.min(axis=0), np.asarray(centre) - 0.5)


def _cylinder_extent(W, R, h, u, n=3600):
    """(min, max) of u . x over a cylinder's two rims, sampled (independent of the kernel:
    short of the exact extent by at most R (1 - cos(pi / n)))."""
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    pts = [W[:3, :3] @ np.stack([R * np.cos(a), R * np.sin(a), np.full(n, z)]) + W[:3, 3:]
           for z in (-h, h)]
    p = u @ np.concatenate(pts, axis=1)
    return p.min(), p.max()


def test_cylinder_triangle_upper_bound():
    """The cylinder's extra upper bound of its depth into a triangle is the smallest overlap
    along the axis and axis x edge (sampled rims), and never below the depth (GJK/EPA)."""
    from modarm.geometry import _gjk as G

    rng = np.random.default_rng(11)

    @njit
    def both(W, prm, T):
        ws = G.make_workspace()
        a = W[:3, 3].copy()
        sd, _ = G.core_signed_distance(gs.CYLINDER, W, prm, T, 0, 0, a, a, gs.TRIANGLE, W, prm,
                                       T, 0, 3, a, a, a[0] - T[0, 0], a[1] - T[0, 1],
                                       a[2] - T[0, 2], np.inf, 1e-3, ws)
        return M._cylinder_upper(W, prm, T), sd

    n_over = 0
    for _ in range(300):
        W = pose_matrix(rng.normal(size=3) * 0.2, rng.uniform(-np.pi, np.pi, 3))
        R, h = rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.4)
        prm = np.zeros(8)
        prm[:2] = R, h
        T = rng.normal(size=(3, 3)) * 0.5
        up, sd = both(W, prm, T)
        dirs = [W[:3, 2]] + [np.cross(W[:3, 2], T[(e + 1) % 3] - T[e]) for e in range(3)]
        expect = np.inf
        for u in dirs:
            u = u / np.linalg.norm(u)
            clo, chi = _cylinder_extent(W, R, h, u)
            tp = T @ u
            expect = min(expect, chi - tp.min(), tp.max() - clo)
        assert up == pytest.approx(expect, abs=1e-6 * R + 1e-12)
        if sd < 0:
            n_over += 1
            assert up >= -sd - 1e-9
    assert n_over > 50


def test_mesh_terms_equal_the_reference_kernels(machine_arrays):
    """Shapes of every kind at random poses around the machine: each shape's depth equals
    the plain evaluation (every overlapping triangle through GJK/EPA, every probe tested,
    no bounds), written here apart from the pruned kernel."""
    from modarm.geometry import _gjk as G

    @njit
    def plain(sh, st, mesh, rtol):
        ws = G.make_workspace()
        stack = M.make_stack()
        out = np.zeros(sh.kind.shape[0])
        for s in range(sh.kind.shape[0]):
            _, A, B, LO, HI, SZ = st
            scale = max(mesh.obs_scale[0], SZ[s])
            scale = max(scale, max(abs(A[s, 0]), max(abs(A[s, 1]), abs(A[s, 2]))))
            scale = max(scale, max(abs(B[s, 0]), max(abs(B[s, 1]), abs(B[s, 2]))))
            tol = rtol * scale
            r = sh.margin[s]
            pen = 0.0
            for c in range(mesh.obs_cstart[0], mesh.obs_cstart[0] + mesh.obs_ccount[0]):
                best = 0.0
                crossing = False
                for t in range(mesh.comp_tstart[c], mesh.comp_tstart[c] + mesh.comp_tcount[c]):
                    T = mesh.tri[t]
                    k = sh.kind[s]
                    if k <= gs.CAPSULE:
                        sd = M.segment_triangle_distance(A[s], B[s], T)
                        if sd >= r + tol:
                            continue
                        if sd == 0.0 and k == gs.CAPSULE:
                            sd = -M.segment_triangle_mtd(A[s], B[s], T)
                        p = r - sd
                    elif k == gs.BOX:
                        p = M.box_triangle_mtd(st[0][s], sh.params[s], T)
                        if p <= tol:
                            continue
                    else:
                        apart, exact, depth, _ = M._tri_bounds(sh, s, st, T, mesh.normal[t])
                        if apart:
                            continue
                        if exact:
                            p = depth
                        else:
                            p = r - M._tri_sd(sh, s, st, T, tol, ws, np.inf)
                            if p <= tol:
                                continue
                    crossing = True
                    best = max(best, p)
                if mesh.comp_closed[c]:
                    if crossing:
                        for q in range(M.n_probes(sh.kind[s])):
                            px, py, pz = M.probe(sh, s, st, q)
                            if M.inside(mesh, c, px, py, pz, stack):
                                best = max(best, r + np.sqrt(
                                    M.nearest_dist2(mesh, c, px, py, pz, stack)))
                    else:
                        px, py, pz = M.probe(sh, s, st, 0)
                        if M.inside(mesh, c, px, py, pz, stack):
                            for q in range(M.n_probes(sh.kind[s])):
                                px, py, pz = M.probe(sh, s, st, q)
                                best = max(best, r + np.sqrt(
                                    M.nearest_dist2(mesh, c, px, py, pz, stack)))
                pen = max(pen, best)
            out[s] = pen if pen > tol else 0.0
        return out

    rng = np.random.default_rng(12)
    lo, hi = machine_arrays.node_lo.min(axis=0), machine_arrays.node_hi.max(axis=0)
    shapes = random_shapes(rng, 400, lo, hi)
    model = gc.collision_model([gc.Body(0, tuple(shapes))], meshes=machine_arrays)
    F = np.eye(4)[None, None]
    got = gc.penetration_breakdown(model, F)[0][0, :, 0]
    st = C.make_state(len(shapes))
    assert C.place(model.robot, F[0], st)
    want = plain(model.robot, st, machine_arrays, model.rtol)
    assert (want > 0).sum() > 40
    np.testing.assert_array_equal(got, want)


def test_gjk_cylinder_triangle_apart_is_not_an_overlap():
    """The pair GJK once called overlapping by 0.006 (the 121st draw below): a flat
    tetrahedron of three crowded rim points passed its side tests. Oracles: dense sampling
    of the triangle (the exact point-cylinder distance of each sample: the least is an
    upper bound of the distance, and short of it by at most the grid spacing), the
    support-function minimisation, and coal (its GJK stops at 1e-6)."""
    from modarm.geometry import _gjk as G
    from modarm.geometry import collide_ref as cr

    rng = np.random.default_rng(12)
    for _ in range(121):
        W, prm, T = _random_cylinder_triangle(rng)

    sd_of = _cylinder_triangle_gjk

    sd = sd_of(W, prm, T)
    u, v = np.meshgrid(np.linspace(0, 1, 301), np.linspace(0, 1, 301))
    keep = (u + v) <= 1 + 1e-12
    pts = np.stack([1 - u[keep] - v[keep], u[keep], v[keep]], axis=1) @ T
    local = (pts - W[:3, 3]) @ W[:3, :3]
    rho = np.hypot(local[:, 0], local[:, 1])
    dense = np.hypot(np.maximum(rho - prm[0], 0.0),
                     np.maximum(np.abs(local[:, 2]) - prm[1], 0.0)).min()
    spacing = np.linalg.norm(T[:, None] - T[None], axis=2).max() / 300
    assert dense - spacing <= sd <= dense + 1e-12
    assert dense > 0.04
    tri = gs.Shape(gs.TRIANGLE, np.eye(4), np.zeros(8), T)
    assert sd == pytest.approx(cr.signed_distance_ref(gs.cylinder(prm[0], 2 * prm[1], W),
                                                      np.eye(4), tri, np.eye(4)), abs=1e-9)
    try:
        import coal
    except ImportError:
        return
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(1, 3)
    bvh.addTriangle(*[np.asarray(t, float) for t in T])
    bvh.endModel()
    d = coal.distance(coal.Cylinder(prm[0], 2 * prm[1]), coal.Transform3s(W[:3, :3], W[:3, 3]),
                      bvh, coal.Transform3s(), coal.DistanceRequest(), coal.DistanceResult())
    assert sd == pytest.approx(d, abs=1e-6)
