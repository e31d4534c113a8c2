"""Triangle mesh obstacles: loading (STL, OBJ, PLY, VRML), solid components, a BVH as arrays.

Loading
-------
* STL, binary and ASCII: parsed here (NumPy, no dependency; on PTP_3's ASCII file trimesh
  took 0.76-1.73 times as long in ``benchmarks/geometry.py`` runs).
* VRML ``.wrl`` ``IndexedFaceSet`` nodes (IMPROV's convex decompositions): parsed here,
  :func:`read_wrl` gives one (vertices, faces) pair per node.
* OBJ and PLY: trimesh, imported lazily (``pip install modarm[mesh]``).

Vertices with equal coordinates are merged (STL stores each triangle's corners apart), then
everything is scaled (a number or one per axis) and placed by the obstacle's pose.

What is solid
-------------
A mesh is split into *components*: faces joined across edges that exactly two faces share.
A component is *closed* when each of its edges is used by two of its faces in opposite
directions (a consistently oriented, watertight surface) and it encloses a volume; its
orientation is then made outward (positive signed volume). A closed component is a solid:
a body inside it collides even when it touches no triangle. A component that is not closed
(an open sheet, a surface with holes, a zero-volume double-sided patch) is only a surface:
crossing it collides, being behind it does not - there is no inside to be in. The mesh as a
whole is the union of its components (they may overlap, as CAD exports' parts do).
PTP_3's milling machine: 748 triangles in 15 components, all closed (the two that are
zero-volume sheets count as surfaces); 7 edges are shared by four faces where two parts meet.

BVH
---
Per component, an axis-aligned bounding box tree over the triangles (median split on the
longest axis of the centroids, at most 4 triangles a leaf), stored as flat arrays
(:class:`MeshArrays`) for the numba kernels in :mod:`modarm.geometry._mesh`. Each closed
component also gets an occupancy grid (32 cells along its longest side): a cell that no
triangle meets (exact triangle-box test) is wholly inside or wholly outside, and one ray
test per connected region of such cells says which; inside tests of points in those cells
are then a lookup.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from modarm.errors import ModarmError

#: triangles per BVH leaf (at most)
LEAF_SIZE = 4
#: occupancy grid cells along a closed component's longest side (inside tests in O(1)
#: where a cell holds no surface)
GRID_CELLS = 32


class MeshFileError(ModarmError, ValueError):
    """A mesh file is unreadable or malformed: ``FILE[:LINE]: expected ..., got ...``."""

    def __init__(self, file, expected: str, got: str, line: int | None = None):
        self.file = str(file)
        self.line = line
        where = f"{self.file}:{line}" if line is not None else self.file
        super().__init__(f"{where}: expected {expected}, got {got}")


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """A triangle mesh: ``vertices`` (V, 3) and ``faces`` (F, 3) (vertex indices)."""

    vertices: np.ndarray
    faces: np.ndarray
    name: str = ""

    def transformed(self, T) -> TriangleMesh:
        """The mesh with its vertices mapped by the rigid transform T (4, 4)."""
        T = np.asarray(T, dtype=float)
        return TriangleMesh(self.vertices @ T[:3, :3].T + T[:3, 3], self.faces, self.name)


def scale_vector(scale) -> np.ndarray:
    """A CoBRA ``scale`` (a number or three) as a (3,) vector."""
    s = np.broadcast_to(np.asarray(scale, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"mesh scale: expected positive numbers, got {scale}")
    return s


# ----------------------------------------------------------------------------- readers


def _merge(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Corners (3F, 3) -> unique vertices (V, 3) and faces (F, 3) (exactly equal coordinates
    merge; -0.0 counts as 0.0)."""
    c = np.ascontiguousarray(corners, dtype=float) + 0.0
    key = c.view(np.dtype((np.void, 24))).reshape(-1)
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    return c[first], inv.reshape(-1, 3).astype(np.int64)


def read_stl(path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) of a binary or ASCII STL file (vertices merged)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise MeshFileError(path, "a readable STL file", e.strerror or str(e)) from None
    if len(data) >= 84:
        n = int(np.frombuffer(data, "<u4", 1, 80)[0])
        if len(data) == 84 + 50 * n:  # binary (a binary header may also start with "solid")
            rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
            tri = np.frombuffer(data, rec, n, 84)["v"].astype(float)
            if n == 0:
                raise MeshFileError(path, "at least one triangle", "none")
            if not np.all(np.isfinite(tri)):
                raise MeshFileError(path, "finite vertex coordinates", "NaN or inf")
            return _merge(tri.reshape(-1, 3))
    head = data[:5].lower()
    if head != b"solid":
        raise MeshFileError(path, "a binary STL (84 + 50 n bytes) or an ASCII STL ('solid')",
                            f"{len(data)} bytes starting {data[:16]!r}")
    toks = np.array(data.lower().split())
    idx = np.flatnonzero(toks == b"vertex")
    text = None
    if idx.size == 0 or idx.size % 3:
        raise MeshFileError(path, "three 'vertex' lines per facet", f"{idx.size} in all")
    if idx[-1] + 3 >= toks.size:
        text = data.decode("ascii", errors="replace")
        raise MeshFileError(path, "'vertex X Y Z' with three numbers", "a truncated file",
                            line=text.count("\n") + 1)
    try:
        corners = toks[idx[:, None] + np.arange(1, 4)].astype(float)
    except ValueError:
        text = data.decode("ascii", errors="replace")
        raise MeshFileError(path, "'vertex X Y Z' with three numbers", "something else",
                            line=_first_bad_vertex_line(text)) from None
    if not np.all(np.isfinite(corners)):
        text = data.decode("ascii", errors="replace")
        raise MeshFileError(path, "finite vertex coordinates", "NaN or inf",
                            line=_first_bad_vertex_line(text, finite=True))
    return _merge(corners)


def _first_bad_vertex_line(text: str, finite: bool = False) -> int | None:
    for i, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if parts and parts[0].lower() == "vertex":
            try:
                xyz = [float(p) for p in parts[1:4]]
            except ValueError:
                return i
            if len(parts) != 4 or (finite and not np.all(np.isfinite(xyz))):
                return i
    return None


def read_wrl(path) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices (V, 3), faces (F, 3)) of each ``IndexedFaceSet`` of a VRML 2.0 file.

    Polygons (``coordIndex`` lists ended by -1) are fanned into triangles.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise MeshFileError(path, "a readable VRML file", e.strerror or str(e)) from None
    if not text.startswith("#VRML V2.0"):
        raise MeshFileError(path, "a VRML V2.0 file ('#VRML V2.0 utf8')", repr(text[:20]), 1)
    text_nc = re.sub(r"#[^\n]*", "", text)
    out = []
    for m in re.finditer(r"IndexedFaceSet\s*\{", text_nc):
        body = text_nc[m.end():]
        pts = re.search(r"point\s*\[([^\]]*)\]", body)
        idx = re.search(r"coordIndex\s*\[([^\]]*)\]", body)
        nxt = body.find("IndexedFaceSet")
        line = text_nc.count("\n", 0, m.start()) + 1
        if pts is None or idx is None or (0 <= nxt < max(pts.start(), idx.start())):
            raise MeshFileError(path, "an IndexedFaceSet with 'point [...]' and 'coordIndex [...]'",
                                "one without", line)
        try:
            v = np.array(pts.group(1).replace(",", " ").split(), dtype=float).reshape(-1, 3)
            ids = np.array(idx.group(1).replace(",", " ").split(), dtype=np.int64)
        except ValueError:
            raise MeshFileError(path, "numbers in 'point' (triples) and integers in "
                                "'coordIndex'", "something else", line) from None
        faces = []
        poly: list[int] = []
        for i in list(ids) + [-1]:
            if i < 0:
                faces += [(poly[0], poly[k], poly[k + 1]) for k in range(1, len(poly) - 1)]
                poly = []
            else:
                poly.append(int(i))
        f = np.array(faces, dtype=np.int64).reshape(-1, 3)
        if v.shape[0] == 0 or f.shape[0] == 0 or f.max() >= v.shape[0]:
            raise MeshFileError(path, "faces indexing the IndexedFaceSet's points",
                                f"{f.shape[0]} faces, {v.shape[0]} points", line)
        if not np.all(np.isfinite(v)):
            raise MeshFileError(path, "finite coordinates", "NaN or inf", line)
        out.append((v, f))
    if not out:
        raise MeshFileError(path, "at least one IndexedFaceSet", "none")
    return out


def _read_trimesh(path) -> tuple[np.ndarray, np.ndarray]:
    try:
        import trimesh
    except ImportError:
        raise MeshFileError(path, "trimesh installed to read OBJ and PLY files "
                            "(pip install 'modarm[mesh]')", "no trimesh") from None
    try:
        m = trimesh.load(str(path), force="mesh", process=False)
    except Exception as e:  # noqa: BLE001 - trimesh raises many kinds; say which file
        raise MeshFileError(path, "a mesh trimesh can read", f"{type(e).__name__}: {e}") from None
    v = np.asarray(m.vertices, dtype=float)
    f = np.asarray(m.faces, dtype=np.int64)
    if f.ndim != 2 or f.shape[0] == 0:
        raise MeshFileError(path, "at least one triangle", "none")
    corners = v[f.reshape(-1)]
    if not np.all(np.isfinite(corners)):
        raise MeshFileError(path, "finite vertex coordinates", "NaN or inf")
    return _merge(corners)


def load_mesh(path, scale=1.0, world_T_mesh=None) -> TriangleMesh:
    """Read a triangle mesh (STL, OBJ, PLY, WRL by extension), scale it, place it.

    Parameters
    ----------
    path : str or Path
    scale : float or (3,)
        Applied to the file's coordinates first (CoBRA's ``scale``; PTP_3's is 0.001).
    world_T_mesh : (4, 4), optional
        The obstacle's pose.
    """
    path = os.fspath(path)
    try:
        digest = hashlib.blake2b(Path(path).read_bytes(), digest_size=16).hexdigest()
    except OSError as e:
        raise MeshFileError(path, "a readable mesh file", e.strerror or str(e)) from None
    v, f = _read_cached(path, digest)
    v = v * scale_vector(scale)
    mesh = TriangleMesh(v, f, Path(path).name)
    return mesh if world_T_mesh is None else mesh.transformed(world_T_mesh)


@functools.lru_cache(maxsize=32)
def _read_cached(path: str, digest: str) -> tuple[np.ndarray, np.ndarray]:
    """Parse a file once per (path, content hash); read-only arrays."""
    return _read_file(path)


def _read_file(path: str) -> tuple[np.ndarray, np.ndarray]:
    ext = Path(path).suffix.lower()
    if ext == ".stl":
        v, f = read_stl(path)
    elif ext == ".wrl":
        pieces = read_wrl(path)
        offs = np.cumsum([0] + [p[0].shape[0] for p in pieces])
        v = np.concatenate([p[0] for p in pieces])
        f = np.concatenate([p[1] + o for p, o in zip(pieces, offs)])
    elif ext in (".obj", ".ply", ".off", ".glb", ".gltf", ".dae"):
        v, f = _read_trimesh(path)
    else:
        raise MeshFileError(path, "a mesh file .stl, .obj, .ply or .wrl", repr(ext or "no extension"))
    v.setflags(write=False)
    f.setflags(write=False)
    return v, f


# -------------------------------------------------------------------------- components


def _edges(faces: np.ndarray) -> np.ndarray:
    """Directed edges (3F, 2) of the faces: (f0, f1), (f1, f2), (f2, f0) per face."""
    return faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)


def components(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Component label per face, and whether each component is closed.

    Faces are joined across an edge that exactly two faces use. A component is closed when
    each of its edges is used by two of its faces, once in each direction.

    Returns
    -------
    label : ndarray of int, shape (F,)
    closed : ndarray of bool, shape (C,)
    """
    faces = np.asarray(faces, dtype=np.int64)
    F = faces.shape[0]
    e = _edges(faces)
    und = np.sort(e, axis=1)
    _, inv, cnt = np.unique(und, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    face_of = np.repeat(np.arange(F), 3)
    parent = np.arange(F)

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    order = np.argsort(inv, kind="stable")
    # pairs of faces sharing a manifold edge
    starts = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    two = np.flatnonzero(cnt == 2)
    fa = face_of[order[starts[two]]]
    fb = face_of[order[starts[two] + 1]]
    for a, b in zip(fa.tolist(), fb.tolist()):
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(i) for i in range(F)])
    _, label = np.unique(roots, return_inverse=True)
    label = label.reshape(-1)
    C = int(label.max()) + 1 if F else 0
    closed = np.ones(C, dtype=bool)
    # within each component: every undirected edge twice, in opposite directions
    lab_e = label[face_of]
    ck = np.stack([lab_e, und[:, 0], und[:, 1]], axis=1)
    _, cinv, ccnt = np.unique(ck, axis=0, return_inverse=True, return_counts=True)
    cinv = cinv.reshape(-1)
    sign = np.where(e[:, 0] < e[:, 1], 1, -1)
    balance = np.zeros(ccnt.shape[0], dtype=np.int64)
    np.add.at(balance, cinv, sign)
    bad = (ccnt[cinv] != 2) | (balance[cinv] != 0)
    closed[np.unique(lab_e[bad])] = False
    return label, closed


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume enclosed by the faces (positive for outward orientation)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


# --------------------------------------------------------------------------------- BVH


class MeshArrays(NamedTuple):
    """Mesh obstacles as flat arrays for the numba kernels (see :func:`mesh_arrays`).

    T triangles (world coordinates, grouped by component, in BVH leaf order), N BVH nodes,
    C components, M mesh obstacles.
    """

    tri: np.ndarray          # float64 (T, 3, 3)
    normal: np.ndarray       # float64 (T, 3) unit, outward for closed components
    node_lo: np.ndarray      # float64 (N, 3)
    node_hi: np.ndarray      # float64 (N, 3)
    node_left: np.ndarray    # int64 (N,) child nodes (-1 for a leaf)
    node_right: np.ndarray   # int64 (N,)
    node_start: np.ndarray   # int64 (N,) a leaf's triangles: start, count
    node_count: np.ndarray   # int64 (N,)
    comp_root: np.ndarray    # int64 (C,) root node of each component
    comp_closed: np.ndarray  # bool (C,) a solid (else a surface)
    comp_tstart: np.ndarray  # int64 (C,) its triangles
    comp_tcount: np.ndarray  # int64 (C,)
    obs_cstart: np.ndarray   # int64 (M,) components of mesh obstacle m
    obs_ccount: np.ndarray   # int64 (M,)
    obs_scale: np.ndarray    # float64 (M,) largest |coordinate| (touching tolerance)
    grid_start: np.ndarray   # int64 (C,) occupancy grid of a closed component (-1: none)
    grid_dims: np.ndarray    # int64 (C, 3) cells per axis
    grid_lo: np.ndarray      # float64 (C, 3) grid corner
    grid_h: np.ndarray       # float64 (C, 3) cell size
    grid: np.ndarray         # int8 (G,) cell states: 0 outside, 1 inside, 2 surface

    @property
    def n_obstacles(self) -> int:
        """Number of mesh obstacles M."""
        return int(self.obs_cstart.shape[0])


def _build_bvh(tri: np.ndarray, first_node: int, first_tri: int):
    """BVH of triangles tri (T, 3, 3). Returns (order, lo, hi, left, right, start, count);
    node indices offset by ``first_node``, triangle starts by ``first_tri``."""
    T = tri.shape[0]
    cen = tri.mean(axis=1)
    tlo, thi = tri.min(axis=1), tri.max(axis=1)
    order = np.arange(T)
    lo, hi, left, right, start, count = [], [], [], [], [], []
    stack = [(0, T, -1, 0)]  # (begin, end, parent node, side)
    while stack:
        b, e, par, side = stack.pop()
        node = len(lo)
        idx = order[b:e]
        lo.append(tlo[idx].min(axis=0))
        hi.append(thi[idx].max(axis=0))
        left.append(-1)
        right.append(-1)
        start.append(0)
        count.append(0)
        if par >= 0:
            (left if side == 0 else right)[par] = node + first_node
        if e - b <= LEAF_SIZE:
            start[node] = b + first_tri
            count[node] = e - b
            continue
        c = cen[idx]
        axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        srt = idx[np.argsort(c[:, axis], kind="stable")]
        order[b:e] = srt
        mid = (b + e) // 2
        stack.append((mid, e, node, 1))
        stack.append((b, mid, node, 0))
    return (order, np.array(lo), np.array(hi), np.array(left, np.int64),
            np.array(right, np.int64), np.array(start, np.int64), np.array(count, np.int64))


def mesh_arrays(meshes, grid_cells: int = GRID_CELLS) -> MeshArrays:
    """Flat arrays of mesh obstacles (each a :class:`TriangleMesh` in world coordinates).

    ``grid_cells``: resolution of the closed components' occupancy grids (cells along the
    longest side; 0: none, every inside test casts rays).
    """
    tris, normals = [], []
    nlo, nhi, nl, nr, ns, nc = [], [], [], [], [], []
    croot, cclosed, ctstart, ctcount = [], [], [], []
    ocstart, occount, oscale = [], [], []
    n_nodes = n_tris = n_comps = 0
    for mesh in meshes:
        v = np.asarray(mesh.vertices, dtype=float)
        f = np.asarray(mesh.faces, dtype=np.int64)
        label, closed = components(f)
        ocstart.append(n_comps)
        occount.append(closed.shape[0])
        oscale.append(float(np.abs(v).max()) if v.size else 0.0)
        for c in range(closed.shape[0]):
            fc = f[label == c]
            is_closed = bool(closed[c])
            if is_closed:
                vol = signed_volume(v, fc)
                size = np.ptp(v[fc.reshape(-1)], axis=0).max()
                if abs(vol) <= 1e-9 * size ** 3:  # a double-sided sheet: no inside
                    is_closed = False
                elif vol < 0:
                    fc = fc[:, ::-1]
            tri = v[fc]  # (Tc, 3, 3)
            order, lo, hi, left, right, start, count = _build_bvh(tri, n_nodes, n_tris)
            tri = tri[order]
            nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            nn = np.linalg.norm(nrm, axis=1, keepdims=True)
            nrm = np.divide(nrm, nn, out=np.zeros_like(nrm), where=nn > 0)
            tris.append(tri)
            normals.append(nrm)
            nlo.append(lo)
            nhi.append(hi)
            nl.append(left)
            nr.append(right)
            ns.append(start)
            nc.append(count)
            croot.append(n_nodes)
            cclosed.append(is_closed)
            ctstart.append(n_tris)
            ctcount.append(tri.shape[0])
            n_nodes += lo.shape[0]
            n_tris += tri.shape[0]
            n_comps += 1

    def cat(parts, shape, dtype=float):
        return (np.ascontiguousarray(np.concatenate(parts), dtype=dtype) if parts
                else np.zeros(shape, dtype))

    C = len(croot)
    arrays = MeshArrays(cat(tris, (0, 3, 3)), cat(normals, (0, 3)), cat(nlo, (0, 3)),
                        cat(nhi, (0, 3)), cat(nl, (0,), np.int64), cat(nr, (0,), np.int64),
                        cat(ns, (0,), np.int64), cat(nc, (0,), np.int64),
                        np.array(croot, np.int64), np.array(cclosed, np.bool_),
                        np.array(ctstart, np.int64), np.array(ctcount, np.int64),
                        np.array(ocstart, np.int64), np.array(occount, np.int64),
                        np.array(oscale, float), np.full(C, -1, np.int64),
                        np.ones((C, 3), np.int64), np.zeros((C, 3)), np.ones((C, 3)),
                        np.zeros(1, np.int8))
    return _with_grids(arrays, grid_cells)


def _with_grids(arrays: MeshArrays, cells: int) -> MeshArrays:
    """Occupancy grids (:func:`modarm.geometry._mesh.build_grid`) of the closed components,
    ``cells`` along each component's longest side."""
    from modarm.geometry import _mesh

    C = arrays.comp_root.shape[0]
    start = np.full(C, -1, np.int64)
    dims = np.ones((C, 3), np.int64)
    lo = np.zeros((C, 3))
    h = np.ones((C, 3))
    parts = []
    total = 0
    for c in range(C):
        if not arrays.comp_closed[c] or cells <= 0:
            continue
        r = arrays.comp_root[c]
        clo, chi = arrays.node_lo[r], arrays.node_hi[r]
        ext = chi - clo
        size = float(ext.max())
        pad = 1e-6 * size
        cell = (size + 2 * pad) / cells
        n = np.maximum(1, np.ceil((ext + 2 * pad) / cell)).astype(np.int64)
        lo[c] = clo - pad
        h[c] = (ext + 2 * pad) / n
        dims[c] = n
        g = np.empty(int(np.prod(n)), np.int8)
        _mesh.build_grid(arrays, c, lo[c], h[c], dims[c], g)
        start[c] = total
        total += g.shape[0]
        parts.append(g)
    grid = np.concatenate(parts) if parts else np.zeros(1, np.int8)
    return arrays._replace(grid_start=start, grid_dims=dims, grid_lo=lo, grid_h=h, grid=grid)


def empty_mesh_arrays() -> MeshArrays:
    """No mesh obstacles."""
    return mesh_arrays([])
