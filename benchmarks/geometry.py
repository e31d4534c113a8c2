"""Geometry benchmark: collision checks and statics per posture, numba against baselines.

Run by hand (not part of the tests)::

    .venv/bin/python benchmarks/geometry.py [--quick] [--no-coal] [--baseline DIR]

Every rate is measured in this run on one thread (best of several repeats, CPU time), and
every comparison is a ratio against a baseline measured in the same run:

1. **Skeleton vs boxes** (the design penalty's obstacle term today): the paper's Fig. 4 boxes
   and the module skeleton of the Table 1 design (16 segments), numba against the NumPy
   reference.
2. **Capsules vs the Fig. 4 boxes** through the collision model (``modarm.geometry.
   collision``: placement from the D-H frames included), radius 0 and 0.05; baseline: the
   skeleton kernel on precomputed points.
3. **PTP_3's milling machine** (CoBRA ``simple/PTP_3``, 748 triangles): a 6-DOF robot built
   from the geometric_primitive_modules (19 bodies, 29 cylinders, spheres and a box) at
   random postures within its joint limits, base at the task's origin; the same robot with
   every cylinder replaced by the capsule around its axis; both against coal (pinocchio's
   collision library: ``updateGeometryPlacements`` + ``computeCollisions`` / 
   ``computeDistances`` over the same shape-mesh pairs, one C++ call per posture).
4. **Self-collision** of that robot (pairs after pruning), numba against coal.
5. **Statics**: joint torques of that robot per posture, and the share of one design
   evaluation (the Fig. 4 task's penalty of the Table 1 assembly) if every posture such an
   evaluation looks at (``starts + extra_starts + n_refine * refine_iter`` per task point)
   also got its torques.
6. **Mesh loading**: modarm's STL reader against trimesh's.
7. **coal's depth of a sphere inside a cylinder** against the closed form
   ``r + min(R - rho, L/2 - |z|)`` (and modarm's), on random poses.

``--baseline DIR`` (a checkout of the previous code, see ``_baseline.py``) measures the
rows of sections 1 to 3 (the skeleton kernel and the design penalty's own masked loop of it,
capsules vs the Fig. 4 boxes, PTP_3's mesh) on this tree and on
``DIR/src`` in child processes, alternating, and prints the ratios and whether the two
trees' values are equal (largest difference otherwise); nothing else runs.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported: one core

import argparse
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np
from _baseline import emit, modarm_origin, run_child
from _cobra_chain import assemble, load_db  # benchmarks/_cobra_chain.py, beside this script
from _record import Recorder, fmt  # the record's start time and load: taken at import
from numba import njit

from modarm.assembly import parse_assembly, skeleton_anchors, to_dh
from modarm.geometry import boxes as gb
from modarm.geometry import collision as gc
from modarm.geometry import mesh as gm
from modarm.geometry import shapes as gs
from modarm.geometry._kernels import skeleton_penetration_posture
from modarm.kinematics import fk_frames, random_q
from modarm.kinematics.reference import fk_frames_ref
from modarm.kinematics.statics import gravity_torques, make_loads
from modarm.task import load_task

ROOT = Path(__file__).resolve().parents[1]
#: what the sections measured, for the record (``--record``)
MEASURED: dict = {}
DATA = ROOT / "tests" / "data" / "geometry"
PTP3_POSE = np.array([[1, 0, 0, -4.5], [0, 1, 0, 0.25], [0, 0, 1, -1], [0, 0, 0, 1.0]])
ROBOT = ["base", "J2", "i_30", "J2", "l_30", "J2", "i_30", "J2", "l_15", "J2", "i_15", "J2",
         "eef"]


def best_cpu(fn, repeat: int) -> float:
    """Best CPU time of ``repeat`` calls (seconds): less disturbed by other processes."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def rate(n, t):
    return f"{n / t:12,.0f} postures/s"


# ----------------------------------------------------------------------------- section 1, 2


@njit(cache=True)
def skeleton_from_frames_kernel(F, idx, local, boxes_T, boxes_half, radius):
    """The design penalty kernel's obstacle term: points from the frames, then the skeleton
    kernel (design/_kernels.py's loop, written again here as the baseline)."""
    out = np.empty(F.shape[0])
    pts = np.empty((idx.shape[0], 3))
    for n in range(F.shape[0]):
        for k in range(idx.shape[0]):
            Fk = F[n, idx[k]]
            x, y, z = local[k, 0], local[k, 1], local[k, 2]
            for r in range(3):
                pts[k, r] = Fk[r, 0] * x + Fk[r, 1] * y + Fk[r, 2] * z + Fk[r, 3]
        out[n] = skeleton_penetration_posture(pts, boxes_T, boxes_half, radius, gb.TOUCH_RTOL)
    return out


def fig4_sections(n_fast, n_ref, repeat):
    task = load_task(ROOT / "examples" / "paper-fig4.task")
    assembly = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    base = task.options.world_T_base
    chain = to_dh(assembly, task.catalog, base)
    idx, local = skeleton_anchors(assembly, task.catalog, base, chain=chain)
    F = np.ascontiguousarray(fk_frames(chain, random_q(chain, (n_fast,), 0)))
    # the skeleton points as the design penalty kernel computes them (same rounding)
    Fk = F[:, idx]
    pts = np.ascontiguousarray((Fk[..., 0] * local[:, 0, None] + Fk[..., 1] * local[:, 1, None]
                                + Fk[..., 2] * local[:, 2, None] + Fk[..., 3])[..., :3])
    boxes_T, boxes_half = gb.boxes_from_task(task)
    pairs = (pts.shape[1] - 1) * len(boxes_T)
    print(f"== 1. skeleton vs the Fig. 4 boxes (P = {pts.shape[1]} points, "
          f"B = {len(boxes_T)} boxes)")
    base_rates = {}
    for radius in (0.0, 0.05):
        gb.skeleton_penetration(pts[:8], boxes_T, boxes_half, radius)
        t_fast = best_cpu(lambda r=radius: gb.skeleton_penetration(pts, boxes_T, boxes_half, r),
                          repeat)
        fast = gb.skeleton_penetration(pts[:n_ref], boxes_T, boxes_half, radius)
        t_ref = best_cpu(lambda r=radius: gb.skeleton_penetration_ref(pts[:n_ref], boxes_T,
                                                                      boxes_half, r), 1)
        ref = gb.skeleton_penetration_ref(pts[:n_ref], boxes_T, boxes_half, radius)
        base_rates[radius] = n_fast / t_fast
        MEASURED[("skeleton", radius)] = n_fast / t_fast
        print(f"  radius {radius}: {np.mean(fast > 0):.0%} of postures collide")
        print(f"    numba     {rate(n_fast, t_fast)}  ({n_fast / t_fast * pairs:,.0f} pairs/s)")
        print(f"    numpy ref {rate(n_ref, t_ref)}  -> numba / ref = "
              f"{(n_fast / t_fast) / (n_ref / t_ref):,.0f}x; max |numba - ref| = "
              f"{np.abs(fast - ref).max():.2e}")
    print("== 2. capsule links vs the Fig. 4 boxes through the collision model "
          "(frames -> capsules -> depths)")
    obstacles = gc.obstacle_shapes_from_boxes(boxes_T, boxes_half)
    idx64, loc = np.ascontiguousarray(idx, dtype=np.int64), np.ascontiguousarray(local)
    skeleton_from_frames_kernel(F[:8], idx64, loc, boxes_T, boxes_half, 0.0)
    for radius in (0.0, 0.05):
        t0 = best_cpu(lambda r=radius: skeleton_from_frames_kernel(F, idx64, loc, boxes_T,
                                                                   boxes_half, r), repeat)
        print(f"  baseline, radius {radius}: skeleton points from the frames + the skeleton "
              f"kernel, as the design penalty does: {rate(n_fast, t0)}")
        base_rates[radius] = n_fast / t0
    for radius in (0.0, 0.05):
        bodies, _ = gc.skeleton_bodies(idx, local, radius)
        model = gc.collision_model(bodies, obstacles)
        gc.obstacle_penetration(model, F[:8])
        t = best_cpu(lambda m=model: gc.obstacle_penetration(m, F), repeat)
        same = np.array_equal(gc.obstacle_penetration(model, F[:2000]),
                              gb.skeleton_penetration(pts[:2000], boxes_T, boxes_half, radius))
        MEASURED[("capsules", radius)] = (n_fast / t, n_fast / t / base_rates[radius], same)
        print(f"  radius {radius}: {rate(n_fast, t)}  = {n_fast / t / base_rates[radius]:.2f}x "
              f"the baseline; equal to the skeleton term bit for bit: {same}")


# ------------------------------------------------------------------------------ section 3-5


def primitive_robot(capsules: bool):
    db = load_db(DATA / "geometric_primitive_modules.json")
    chain, bodies, adjacent, fidx, masses, coms = assemble(db, ROBOT)
    if capsules:  # every cylinder -> the capsule around its axis segment
        bodies = [gc.Body(b.frame, tuple(
            gs.capsule_z(s.params[0], 2 * s.params[1], s.pose) if s.kind == gs.CYLINDER else s
            for s in b.shapes), b.frame_T_body, b.name) for b in bodies]
    return chain, bodies, adjacent, fidx, masses, coms


def coal_scene(chain, bodies, machine, pairs_self):
    """A pinocchio model of the chain with the bodies' shapes and the machine as a BVH."""
    import coal
    import pinocchio as pin

    model = pin.Model()
    parent = 0
    place = pin.SE3(chain.world_T_base[:3, :3].copy(), chain.world_T_base[:3, 3].copy())
    K = []
    for i in range(chain.n):
        jm = pin.JointModelPZ() if chain.prismatic[i] else pin.JointModelRZ()
        parent = model.addJoint(parent, jm, place, f"j{i}")
        ct, st = np.cos(chain.theta_offset[i]), np.sin(chain.theta_offset[i])
        ca, sa = np.cos(chain.alpha[i]), np.sin(chain.alpha[i])
        Ki = np.array([[ct, -st * ca, st * sa, chain.a[i] * ct],
                       [st, ct * ca, -ct * sa, chain.a[i] * st], [0, sa, ca, chain.d[i]],
                       [0, 0, 0, 1.0]])
        K.append(Ki)
        place = pin.SE3(Ki[:3, :3].copy(), Ki[:3, 3].copy())
    geom = pin.GeometryModel()
    robot_ids = []
    for body in bodies:
        for s in body.shapes:
            P = (chain.world_T_base if body.frame == 0 else K[body.frame - 1]) @ body.frame_T_body
            if s.kind == gs.CAPSULE:
                a, b = s.params[1:4], s.params[4:7]
                z = (b - a) / max(np.linalg.norm(b - a), 1e-300)
                x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
                x /= np.linalg.norm(x)
                T = np.eye(4)
                T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
                T[:3, 3] = (a + b) / 2
                g = coal.Capsule(s.params[0], float(np.linalg.norm(b - a)))
            else:
                T = s.pose
                if s.kind == gs.SPHERE:
                    g = coal.Sphere(s.params[0])
                elif s.kind == gs.BOX:
                    g = coal.Box(*(2 * s.params[:3]))
                else:
                    g = coal.Cylinder(s.params[0], 2 * s.params[1])
            P = P @ T
            robot_ids.append(geom.addGeometryObject(pin.GeometryObject(
                f"s{len(robot_ids)}", int(body.frame), pin.SE3(P[:3, :3].copy(), P[:3, 3].copy()),
                g)))
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(machine.faces), len(machine.vertices))
    for t in machine.vertices[machine.faces]:
        bvh.addTriangle(*t)
    bvh.endModel()
    mid = geom.addGeometryObject(pin.GeometryObject("machine", 0, pin.SE3.Identity(), bvh))
    geom_obs = pin.GeometryModel()
    for i in range(geom.ngeoms):
        geom_obs.addGeometryObject(geom.geometryObjects[i])
    for i in robot_ids:
        geom_obs.addCollisionPair(pin.CollisionPair(i, mid))
    geom_self = pin.GeometryModel()
    for i in range(geom.ngeoms):
        geom_self.addGeometryObject(geom.geometryObjects[i])
    for i, j in pairs_self:
        geom_self.addCollisionPair(pin.CollisionPair(int(i), int(j)))
    return pin, model, geom_obs, geom_self


def coal_rate(pin, model, geom, qs, what, repeat):
    data = model.createData()
    gdata = pin.GeometryData(geom)
    fn = pin.computeCollisions if what == "collide" else pin.computeDistances

    def run():
        for q in qs:
            pin.updateGeometryPlacements(model, data, geom, gdata, q)
            fn(geom, gdata) if what == "distance" else fn(geom, gdata, False)

    run()
    t = best_cpu(run, repeat)
    return t, gdata


def ptp3_sections(n_mesh, repeat, with_coal):
    machine = gm.load_mesh(DATA / "QUASER_MV205_v3_compressed.stl", 0.001, PTP3_POSE)
    t0 = time.process_time()
    arrays = gm.mesh_arrays([machine])
    t_arrays = time.process_time() - t0
    print(f"== 3. PTP_3's milling machine ({len(machine.faces)} triangles, "
          f"{arrays.comp_root.shape[0]} components, {arrays.comp_closed.sum()} solid; "
          f"components, BVHs and occupancy grids built in {t_arrays * 1e3:.0f} ms)")
    out = {}
    for capsules in (False, True):
        chain, bodies, adjacent, fidx, masses, coms = primitive_robot(capsules)
        q = random_q(chain, (n_mesh,), 0)
        F = np.ascontiguousarray(fk_frames_ref(chain, q))
        home = fk_frames_ref(chain, np.zeros(chain.dof))
        pairs = gc.self_collision_pairs(bodies, home, adjacent)
        model = gc.collision_model(bodies, meshes=arrays, pairs=pairs)
        mesh_only = gc.collision_model(bodies, meshes=arrays)
        place_only = gc.collision_model(bodies)
        gc.penetration(model, F[:4])
        obs, slf = gc.penetration(model, F)
        coll = obs > 0
        name = "capsules" if capsules else "primitive shapes (cylinders, spheres, a box)"
        S = sum(len(b.shapes) for b in bodies)
        print(f"  robot {'-'.join(ROBOT)}: {name}, {S} shapes, {len(pairs)} self pairs")
        print(f"    {coll.mean():.0%} of random postures enter the machine, "
              f"{(slf > 0).mean():.0%} collide with themselves")
        t_all = best_cpu(partial(gc.penetration, mesh_only, F), repeat)
        t_place = best_cpu(partial(gc.penetration, place_only, F), repeat)
        Fc, Ff = np.ascontiguousarray(F[coll]), np.ascontiguousarray(F[~coll])
        t_c = best_cpu(partial(gc.penetration, mesh_only, Fc), repeat)
        t_f = best_cpu(partial(gc.penetration, mesh_only, Ff), repeat)
        MEASURED[("mesh", capsules)] = (n_mesh / t_all, len(Fc) / t_c, len(Ff) / t_f,
                                        float(coll.mean()))
        print(f"    numba mesh term, all postures   {rate(n_mesh, t_all)}")
        print(f"      postures clear of the machine {rate(len(Ff), t_f)}")
        print(f"      postures entering it          {rate(len(Fc), t_c)}")
        print(f"      (placing the shapes alone     {rate(n_mesh, t_place)})")
        t_self = best_cpu(partial(gc.penetration, gc.collision_model(bodies, pairs=pairs), F),
                          repeat) - t_place
        out[capsules] = {"chain": chain, "bodies": bodies, "pairs": pairs, "q": q, "F": F,
                         "t_all": t_all, "fidx": fidx, "masses": masses, "coms": coms}
        if with_coal:
            try:
                pin, pmodel, g_obs, g_self = coal_scene(chain, bodies, machine, pairs)
            except ImportError:
                print("    coal: not installed (pip install 'modarm[pinocchio]')")
                continue
            nq = min(n_mesh, 5000)
            qs = [np.ascontiguousarray(x) for x in chain.full_q(q[:nq])]
            t_col, _ = coal_rate(pin, pmodel, g_obs, qs, "collide", max(1, repeat // 2))
            t_dist, _ = coal_rate(pin, pmodel, g_obs, qs, "distance", 1)
            MEASURED[("coal mesh", capsules)] = (nq / t_col, nq / t_dist)
            # agreement on the last posture: coal's boolean (surfaces) vs our depth
            print(f"    coal computeCollisions   {rate(nq, t_col)}  -> numba / coal = "
                  f"{(n_mesh / t_all) / (nq / t_col):.2f}x")
            print(f"    coal computeDistances    {rate(nq, t_dist)}  -> numba / coal = "
                  f"{(n_mesh / t_all) / (nq / t_dist):.2f}x")
            if not capsules:
                t_scol, _ = coal_rate(pin, pmodel, g_self, qs, "collide", max(1, repeat // 2))
                MEASURED["self"] = (len(pairs), n_mesh / t_self, nq / t_scol)
                print(f"== 4. self-collision, {len(pairs)} pairs: numba "
                      f"{rate(n_mesh, t_self)}; coal computeCollisions {rate(nq, t_scol)} "
                      f"-> numba / coal = {(n_mesh / t_self) / (nq / t_scol):.2f}x")
        elif not capsules:
            MEASURED["self"] = (len(pairs), n_mesh / t_self, None)
            print(f"== 4. self-collision, {len(pairs)} pairs: numba {rate(n_mesh, t_self)}")
    return out


def statics_section(robot, repeat):
    chain, F = robot["chain"], robot["F"]
    loads = make_loads(chain, robot["fidx"], robot["coms"], robot["masses"], (0, 0, -9.81),
                       payload_mass=1.0, payload_com=(0, 0, 0.05))
    gravity_torques(chain, F[:4], loads)
    N = F.shape[0]
    t = best_cpu(lambda: gravity_torques(chain, F, loads), repeat)
    per = t / N
    # one design evaluation (Fig. 4 task, Table 1 assembly), measured now
    from modarm.design.penalty import PenaltyModel, Settings

    task = load_task(ROOT / "examples" / "paper-fig4.task")
    assembly = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    PenaltyModel(task)(assembly)  # compile / load the cache

    def one():
        PenaltyModel(task)(assembly)

    t_eval = best_cpu(one, 3)
    st = Settings()
    postures = len(task.points) * (st.starts + st.extra_starts + st.n_refine * st.refine_iter)
    print(f"== 5. statics ({len(robot['masses'])} bodies + payload, {chain.dof} joints)")
    print(f"    gravity torques          {rate(N, t)}  ({per * 1e9:.0f} ns per posture)")
    MEASURED["torque_share"] = (postures * per / t_eval, t_eval)
    MEASURED["torque_ns"] = (per * 1e9, len(robot["masses"]), chain.dof, postures)
    print(f"    one design evaluation    {t_eval * 1e3:.1f} ms; torques at {postures} postures "
          f"would take {postures * per * 1e3:.3f} ms = {postures * per / t_eval:.2%} of it")


def loading_section(repeat):
    path = DATA / "QUASER_MV205_v3_compressed.stl"
    t_own = best_cpu(lambda: gm.read_stl(path), repeat)
    print("== 6. loading the machine's ASCII STL")
    MEASURED["stl"] = (t_own, None)
    print(f"    modarm read_stl          {t_own * 1e3:8.2f} ms")
    try:
        import trimesh
    except ImportError:
        print("    trimesh: not installed")
        return
    t_tm = best_cpu(lambda: trimesh.load(path), repeat)
    MEASURED["stl"] = (t_own, t_tm)
    print(f"    trimesh.load             {t_tm * 1e3:8.2f} ms  -> trimesh / modarm = "
          f"{t_tm / t_own:.2f}x")


def coal_cylinder_section(n):
    """Sphere centres inside a cylinder: depth = r + distance to the nearest face."""
    try:
        import coal
    except ImportError:
        return
    from modarm.geometry import _collide as C
    from modarm.geometry.rotations import pose_matrix

    rng = np.random.default_rng(0)
    bad_coal = bad_ours = total = 0
    worst = (0.0, 0.0, 0.0)
    for _ in range(n):
        Tb = pose_matrix(rng.normal(size=3) * 0.3, rng.uniform(-np.pi, np.pi, 3))
        R, L, r = rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.8), rng.uniform(0.05, 0.4)
        local = rng.uniform(-1, 1, 3) * [R, R, L / 2]
        if np.hypot(*local[:2]) > R:
            continue
        total += 1
        p = Tb[:3, :3] @ local + Tb[:3, 3]
        exact = -(min(R - np.hypot(*local[:2]), L / 2 - abs(local[2])) + r)
        d = coal.distance(coal.Sphere(r), coal.Transform3s(np.eye(3), p), coal.Cylinder(R, L),
                          coal.Transform3s(Tb[:3, :3], Tb[:3, 3]), coal.DistanceRequest(),
                          coal.DistanceResult())
        out = np.zeros((1, 1))
        C.signed_distance_batch(gs.pack([gs.sphere(r, pose_matrix(p, [0, 0, 0]))]),
                                gs.pack([gs.cylinder(R, L, Tb)]), np.zeros((1, 1, 4, 4)),
                                np.zeros((1, 1, 4, 4)), np.array([0]), np.array([0]), out)
        bad_coal += abs(d - exact) > 1e-4
        bad_ours += abs(out[0, 0] - exact) > 1e-8
        if abs(d - exact) > abs(worst[0] - worst[1]):
            worst = (d, exact, out[0, 0])
    MEASURED["coal_cylinder"] = (total, int(bad_coal), int(bad_ours), *worst)
    print(f"== 7. a sphere centred inside a cylinder, {total} random cases: coal's signed "
          f"distance is off the closed form by > 1e-4 in {bad_coal}, modarm's by > 1e-8 in "
          f"{bad_ours}; worst coal {worst[0]:.4f} for {worst[1]:.4f} (modarm {worst[2]:.4f})")


def child(n_fast, n_mesh, repeat) -> None:
    """Sections 1 to 3's rates and values on the modarm first on the path (public calls,
    and the design penalty's kernel where the tree has one, so that an older tree runs them
    too): one JSON line each."""
    task = load_task(ROOT / "examples" / "paper-fig4.task")
    assembly = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    chain = to_dh(assembly, task.catalog, task.options.world_T_base)
    idx, local = skeleton_anchors(assembly, task.catalog, task.options.world_T_base,
                                  chain=chain)
    F = np.ascontiguousarray(fk_frames(chain, random_q(chain, (n_fast,), 0)))
    boxes_T, boxes_half = gb.boxes_from_task(task)
    Fk = F[:, idx]  # the skeleton points as the design penalty kernel computes them
    pts = np.ascontiguousarray((Fk[..., 0] * local[:, 0, None] + Fk[..., 1] * local[:, 1, None]
                                + Fk[..., 2] * local[:, 2, None] + Fk[..., 3])[..., :3])
    design_loop = _design_skeleton_loop()
    for radius in (0.0, 0.05):  # section 1's kernel, and the design penalty's own loop
        gb.skeleton_penetration(pts[:8], boxes_T, boxes_half, radius)
        t = best_cpu(partial(gb.skeleton_penetration, pts, boxes_T, boxes_half, radius), repeat)
        v = gb.skeleton_penetration(pts, boxes_T, boxes_half, radius)
        emit(key=f"skeleton kernel vs the Fig. 4 boxes, radius {radius}", rate=n_fast / t,
             values=v[:5000].tolist(), origin=modarm_origin())
        if design_loop is not None:
            args = (pts, boxes_T, boxes_half, radius, gb.TOUCH_RTOL)
            design_loop(*args)
            t = best_cpu(partial(design_loop, *args), repeat)
            v = design_loop(*args)
            emit(key=f"design penalty's skeleton kernel, radius {radius}", rate=n_fast / t,
                 values=v[:5000].tolist(), origin=modarm_origin())
    obstacles = gc.obstacle_shapes_from_boxes(boxes_T, boxes_half)
    for radius in (0.0, 0.05):
        model = gc.collision_model(gc.skeleton_bodies(idx, local, radius)[0], obstacles)
        gc.obstacle_penetration(model, F[:8])
        t = best_cpu(partial(gc.obstacle_penetration, model, F), repeat)
        v = gc.obstacle_penetration(model, F)
        emit(key=f"capsules vs the Fig. 4 boxes, radius {radius}", rate=n_fast / t,
             values=v[:5000].tolist(), origin=modarm_origin())
    machine = gm.load_mesh(DATA / "QUASER_MV205_v3_compressed.stl", 0.001, PTP3_POSE)
    arrays = gm.mesh_arrays([machine])
    for capsules in (False, True):
        chain, bodies, *_ = primitive_robot(capsules)
        F = np.ascontiguousarray(fk_frames_ref(chain, random_q(chain, (n_mesh,), 0)))
        model = gc.collision_model(bodies, meshes=arrays)
        gc.penetration(model, F[:4])
        t = best_cpu(partial(gc.penetration, model, F), repeat)
        v = gc.penetration(model, F)[0]
        name = "capsules" if capsules else "primitive shapes"
        emit(key=f"PTP_3 mesh, {name}", rate=n_mesh / t, values=v.tolist(),
             origin=modarm_origin())


def _design_skeleton_loop():
    """The design penalty's own obstacle kernel (``design._kernels.skeleton_penetration``,
    per-point face masks) over a batch of polylines, or None on a tree without it."""
    try:
        from modarm.design._kernels import skeleton_penetration as kernel
    except ImportError:
        return None

    @njit
    def loop(points, boxes_T, boxes_half, radius, rtol):
        out = np.empty(points.shape[0])
        for n in range(points.shape[0]):
            out[n] = kernel(points[n], boxes_T, boxes_half, radius, rtol)
        return out

    return loop


def compare(baseline, n_fast, n_mesh, repeat, rounds=2) -> None:
    """This tree against ``baseline``, alternating; the best rate of each."""
    script = str(Path(__file__).resolve())
    args = [str(n_fast), str(n_mesh), str(repeat)]
    best: dict = {}
    values: dict = {}
    print(f"load average before: {os.getloadavg()[0]:.2f}; baseline {baseline}")
    for i in range(rounds):
        for tree in ([None, baseline] if i % 2 == 0 else [baseline, None]):
            for r in run_child(script, args, tree):
                k = (r["key"], tree)
                best[k] = max(best.get(k, 0.0), r["rate"])
                values[k] = np.asarray(r["values"])
    for key in dict.fromkeys(k for k, _ in best):
        a, b = best[(key, None)], best[(key, baseline)]
        va, vb = values[(key, None)], values[(key, baseline)]
        same = np.array_equal(va, vb)
        diff = "values equal bit for bit" if same else (
            f"values differ: max |this - baseline| = {np.abs(va - vb).max():.3e} "
            f"({(va != vb).sum()} of {va.size} postures)")
        print(f"  {key}: this tree {a:12,.0f} postures/s, baseline {b:12,.0f} -> "
              f"{a / b:.2f}x; {diff}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller batches")
    ap.add_argument("--no-coal", action="store_true", help="skip the coal baselines")
    ap.add_argument("--record", action="store_true",
                    help="save the performance table's rows (benchmarks/results/)")
    ap.add_argument("--baseline", metavar="DIR",
                    help="compare sections 1-3 with this checkout's src/ (only that)")
    ap.add_argument("--child", nargs=3, type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    n_fast, n_ref, n_mesh, repeat = ((20_000, 200, 2_000, 2) if args.quick
                                     else (200_000, 2_000, 20_000, 5))
    if args.child:
        child(*args.child)
        return 0
    if args.baseline:
        if args.record:
            ap.error("--record measures this tree alone: run it without --baseline")
        compare(args.baseline, n_fast, n_mesh, repeat)
        return 0
    fig4_sections(n_fast, n_ref, repeat)
    robots = ptp3_sections(n_mesh, repeat, not args.no_coal)
    statics_section(robots[False], repeat)
    loading_section(repeat)
    if not args.no_coal:
        coal_cylinder_section(300 if args.quick else 3000)
    if args.record:
        record()
    return 0


def record() -> None:
    """The performance table's rows of this run (issue 14's targets)."""
    rec = Recorder("geometry")
    m = MEASURED
    rec.row("skeleton-box penetration, 16 segments x 5 boxes (the paper's Fig. 4 task)",
            f"**{fmt(m[('skeleton', 0.0)])} postures/s** (radius 0), "
            f"{fmt(m[('skeleton', 0.05)])} (capsules of radius 0.05): the kernel the design "
            "penalty uses for box obstacles", "issue 14: capsules >= 1 M/s/core")
    r0, x0, s0 = m[("capsules", 0.0)]
    r5, x5, s5 = m[("capsules", 0.05)]
    rec.row("capsules vs the Fig. 4 boxes through the collision model (frames -> capsules -> "
            "depths)",
            f"**{fmt(r5)} postures/s** at radius 0.05 ({x5:.2f}x the skeleton kernel on the "
            f"same frames), {fmt(r0)} at radius 0; equal to the skeleton term bit for bit: "
            f"{s0 and s5}", "issue 14: >= 1 M/s/core")
    a, c, f, frac = m[("mesh", False)]
    ac = m[("mesh", True)][0]
    rec.row("PTP_3's milling machine mesh (748 triangles) vs a 6-DOF geometric-primitive robot "
            "(29 shapes), random postures",
            f"**{fmt(a)} postures/s** ({frac:.0%} enter the machine: {fmt(c)}/s, the others "
            f"{fmt(f)}/s); the same robot with capsules {fmt(ac)}/s",
            "issue 14: >= 50 k/s/core")
    share, t_eval = m["torque_share"]
    rec.row("torque term: joint torques of the 19-body robot at every posture one design "
            "evaluation looks at (the Fig. 4 task's penalty of the Table 1 assembly)",
            f"**{share:.1%}** of that {t_eval * 1e3:.1f} ms evaluation", "issue 14: <= 10 %")
    rec.table("geometry", geometry_table(m))
    rec.save(["benchmarks/geometry.py", *sys.argv[1:]])


def geometry_table(m: dict) -> list[str]:
    """The README's collision-model table: modarm's kernels beside coal and trimesh."""
    def coal_ratio(ours, key, i):
        c = m.get(key)
        return "" if c is None else f"; coal {fmt(c[i])}/s ({ours / c[i]:.1f}x slower)"

    out = ["| what | modarm | beside it |", "|---|---|---|"]
    r5, x5, _ = m[("capsules", 0.05)]
    r0 = m[("capsules", 0.0)][0]
    out.append(f"| capsule links vs the Fig. 4 boxes (16 capsules x 5 boxes, from the D-H "
               f"frames), radius 0 / 0.05 | **{fmt(r0)} / {fmt(r5)} postures/s** | "
               f"{x5:.2f}x the skeleton term as the design penalty computes it, equal to it "
               "bit for bit |")
    for caps, name in ((False, "a 6-DOF robot of geometric_primitive_modules shapes (29 "
                        "cylinders, spheres, a box)"),
                       (True, "the same robot with capsules for its cylinders")):
        a, c, f, frac = m[("mesh", caps)]
        cm = m.get(("coal mesh", caps))
        coal = ("-" if cm is None else
                f"coal {fmt(cm[0])}/s booleans ({a / cm[0]:.1f}x slower), {fmt(cm[1])}/s "
                f"distances ({a / cm[1]:.0f}x slower)")
        out.append(f"| PTP_3's machine vs {name}, random postures ({frac:.0%} enter the "
                   f"machine) | **{fmt(a)} postures/s** ({fmt(f)}/s clear of the machine, "
                   f"{fmt(c)}/s entering it) | {coal} |")
    if "self" in m:
        n, ours, theirs = m["self"]
        out.append(f"| self-collision of the primitive-shape robot, {n} pairs after pruning | "
                   f"**{fmt(ours)} postures/s** | "
                   + ("-" if theirs is None else
                      f"coal {fmt(theirs)}/s ({ours / theirs:.1f}x slower)") + " |")
    ns, nb, dof, postures = m["torque_ns"]
    share, t_eval = m["torque_share"]
    out.append(f"| gravity torques, {nb} bodies + payload, {dof} joints | **{ns:.0f} ns per "
               f"posture** | at all {postures:,} postures a Fig. 4 design evaluation looks at: "
               f"{share:.1%} of that evaluation ({t_eval * 1e3:.1f} ms) |")
    own, tm = m["stl"]
    out.append(f"| reading PTP_3's ASCII STL (748 triangles) | **{own * 1e3:.1f} ms** | "
               + ("-" if tm is None else f"trimesh {tm * 1e3:.1f} ms") + " |")
    if "coal_cylinder" in m:
        total, bad_c, bad_o, wc, we, wo = m["coal_cylinder"]
        out.append(f"| signed distance of a sphere centred inside a cylinder, {total:,} random "
                   f"cases, against the closed form | off by > 1e-8 in **{bad_o}** | coal "
                   f"off by > 1e-4 in {bad_c:,} (worst {wc:.3f} where the answer is "
                   f"{we:.3f}) |")
    return out


if __name__ == "__main__":
    raise SystemExit(main())
