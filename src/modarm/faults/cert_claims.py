"""Claims of issue 17, measured now: Eq. 1, Sec. 4.1's joint duplication, and the certified
check against the sampled one (:mod:`modarm.faults.certify`)."""

from __future__ import annotations

import math
from itertools import permutations

import numpy as np

from modarm.reproduce import Claim


def _eq1_enumerated(N: int, R: int) -> int:
    """Eq. 1's count by enumeration: every ordered sequence of 1..N distinct modules, times
    R relative orientations at each of its i - 1 connections."""
    return sum(R ** (len(seq) - 1)
               for i in range(1, N + 1) for seq in permutations(range(N), i))


def claim_eq1_lookup_table_count() -> Claim:
    """Eq. 1: the lookup-table count, formula against enumeration."""
    from modarm.assembly import eq1_configurations
    cases = [(3, 2), (4, 3), (5, 4), (6, 2)]
    got = [(N, R, eq1_configurations(N, R), _eq1_enumerated(N, R)) for N, R in cases]
    ok = all(a == b for _, _, a, b in got)
    return Claim("Eq. 1: configurations of up to N distinct modules, R orientations "
                 "(a lookup table's size)",
                 "Num = sum_i R^(i-1) N!/(N-i)!",
                 "formula = enumeration: " + ", ".join(f"N={N},R={R}: {a:,}"
                                                     for N, R, a, _ in got)
                 + f"; N=10, R=4: {eq1_configurations(10, 4):,}", ok)


def _duplicated(lengths, k):
    """Planar lengths with every joint duplicated k times: k zero-length links before each."""
    out = []
    for v in lengths:
        out.extend([0.0] * k + [float(v)])
    return out


def _duplicated_chain(chain, k):
    """A spatial D-H chain with every joint duplicated k times: k joints on the same axis
    (zero d, a, alpha) before each original joint."""
    from modarm.kinematics.dh import DHChain
    rows = []
    for i in range(chain.n):
        rows.extend([(0.0, 0.0, 0.0, 0.0)] * k)
        rows.append((chain.d[i], chain.a[i], chain.alpha[i], chain.theta_offset[i]))
    d, a, al, th = (np.array(c) for c in zip(*rows))
    return DHChain(d=d, a=a, alpha=al, theta_offset=th, world_T_base=chain.world_T_base,
                   n_T_tool=chain.n_T_tool)


def claim_sec41_joint_duplication() -> Claim:
    """Sec. 4.1: duplicating every joint k times gives a k-fault tolerant arm."""
    from modarm.faults import planar
    from modarm.faults.certify import certify_points
    from modarm.kinematics.dh import DHChain
    from modarm.kinematics.fk import fk
    from modarm.kinematics.jacobian import fk_jacobian

    rng = np.random.default_rng(41)
    n_planar = 0
    planar_ok = True
    for _ in range(20):
        lengths = rng.uniform(0.2, 1.5, int(rng.integers(2, 5)))
        for k in (1, 2):
            lo, hi = planar.annulus(lengths)
            got = planar.ftws_radii(_duplicated(lengths, k), k)
            planar_ok &= len(got) == 1 and abs(got[0][0] - lo) < 1e-9 \
                and abs(got[0][1] - hi) < 1e-9
            n_planar += 1
    # spatial: random 3R position chains, each joint doubled (6 joints); points of the
    # original workspace where its Jacobian's sigma_min > 0.15, certified for every frozen
    # value
    n_cert = n_pts = 0
    n_orig_fail = 0
    for s in range(3):
        g = np.random.default_rng(100 + s)
        chain = DHChain(d=g.uniform(-0.5, 0.5, 3), a=g.uniform(0.3, 1.0, 3),
                        alpha=g.uniform(-2.5, 2.5, 3), theta_offset=np.zeros(3))
        q = g.uniform(-np.pi, np.pi, (40, 3))
        _, J = fk_jacobian(chain, q)
        sig = np.linalg.svd(J[:, :3, :], compute_uv=False)[:, -1]
        pts = fk(chain, q[sig > 0.15][:4])[:, :3, 3]  # away from the workspace boundary
        res = certify_points(_duplicated_chain(chain, 1), pts, space="position")
        n_cert += int(res.certified.sum())
        n_pts += pts.shape[0]
        n_orig_fail += int(certify_points(chain, pts, space="position").failed.sum())
    ok = bool(planar_ok and n_cert == n_pts and n_orig_fail == n_pts)
    return Claim("Sec. 4.1: every joint duplicated k times -> k-fault tolerant",
                 "a (k+1)n-DOF arm built by joint duplication is k-fault tolerant",
                 f"planar closed form: k-FTWS of the duplicated chain = workspace of the "
                 f"original for {n_planar} random chains (k = 1, 2); spatial 3R position "
                 f"chains doubled: {n_cert}/{n_pts} workspace points certified 1-fault "
                 f"tolerant for every frozen value (the undoubled chains fail at "
                 f"{n_orig_fail}/{n_pts})",
                 ok)


def claim_issue17_between_samples() -> Claim:
    """Issue 17: a failure between the samples, caught by the certified check."""
    from modarm.faults import planar
    from modarm.faults.certify import certify_points
    from modarm.faults.ftcheck import check_points
    from modarm.faults.robots import planar_chain

    lengths = [1.5, 1.0, 1.0, 1.0]
    R, psi = 1.5 + 1e-4, math.radians(1.2)
    p = np.array([[R * math.cos(psi), R * math.sin(psi)]])
    chain = planar_chain(lengths)
    sampled = bool(check_points(chain, p, 1).fault_tolerant[0])
    res = certify_points(chain, p)
    th = float(res.stop[0, 0])
    exact = not planar.planar_rod_reaches(lengths, [0], [th], p)[0]
    ok = bool(sampled and res.failed[0] and res.status[0, 0] == 2 and exact)
    return Claim("Issue 17: fault tolerance certified, not sampled (planar 4R 1.5,1,1,1, "
                 "radius 1.5001)",
                 "(the sampled check can miss a failure between samples)",
                 f"sampled check (72 angles): {'passes' if sampled else 'fails'}; certified "
                 f"check: joint 1 frozen at {math.degrees(th):.3f} deg has no posture "
                 f"(closed form: {'unreachable' if exact else 'reachable'})", ok)


def joint7_band(n: int = 100, step_deg: float = 2.5, rng=1):
    """Table 4 (8-DOF template, a = 0.3, b = 0.2) with joint 7 (the wrist pitch) frozen on
    a grid of angles: random dextrous poses (positions uniform in Table 3's FTWS, uniform
    orientations), each ROD solved by the IK from the previous angle's posture, then 16 and
    64 fixed random starts (200 iterations). Returns ``(poses (n, 4, 4), grid (G,) radians,
    fail (G, n) bool)``."""
    from modarm.faults.robots import template_8dof
    from modarm.faults.templates import sample_table3_ftws
    from modarm.faults.workspace import random_rotations
    from modarm.kinematics.ik import best_start, ik_flat, random_q
    from modarm.kinematics.jacobian import space_rows

    g = np.random.default_rng(rng)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = sample_table3_ftws(n, g)
    T[:, :3, :3] = random_rotations(n, g)
    chain = template_8dof()
    rows = space_rows("pose")
    grid = np.radians(np.arange(-180.0, 180.0, step_deg))
    fail = np.zeros((grid.size, n), bool)
    template = chain.lock([6], [0.0])
    sa = random_q(template, (16,), 2)
    sb = random_q(template, (64,), 3)
    warm = None
    for k, th in enumerate(grid):
        rod = chain.lock([6], [th])
        km = rod.kernel_model()
        ok = np.zeros(n, bool)
        q = random_q(rod, (n,), 10 + k)
        todo = np.arange(n)
        stages = ([] if warm is None else [warm[:, None, :]]) + \
            [np.broadcast_to(sa, (n,) + sa.shape), np.broadcast_to(sb, (n,) + sb.shape)]
        for st in stages:
            if todo.size == 0:
                break
            r = best_start(ik_flat(km, np.ascontiguousarray(T[todo]),
                                   np.ascontiguousarray(st[todo]), rows, max_iter=200,
                                   stop_first=True))
            q[todo[r.success]] = r.q[r.success]
            ok[todo[r.success]] = True
            todo = todo[~r.success]
        fail[k] = ~ok
        warm = q
    return T, grid, fail


def _circular_intervals(grid_deg, mask) -> str:
    """Runs of True of a circular grid as ``[a, b]`` degree intervals (b may exceed 180)."""
    G = mask.size
    if mask.all():
        return "every angle"
    start = int(np.flatnonzero(~mask)[0])
    runs, cur = [], None
    for s in range(1, G + 1):
        i = (start + s) % G
        if mask[i] and cur is None:
            cur = [i, i]
        elif mask[i]:
            cur[1] = i
        elif cur is not None:
            runs.append(cur)
            cur = None
    if cur is not None:
        runs.append(cur)
    out = []
    for a, b in runs:
        lo, hi = grid_deg[a], grid_deg[b]
        if hi < lo:
            hi += 360.0
        out.append(f"[{lo:g}, {hi:g}]")
    return " U ".join(out)


def claim_table4_joint7_band() -> Claim:
    """Table 4's DEVIATES row as a band: which frozen angles of joint 7 fail, and the
    fraction of the dextrous FTWS (random poses) that is lost."""
    from dataclasses import replace

    from modarm.faults.templates import wrist_pitch_straight_residual

    step = 2.5
    T, grid, fail = joint7_band(100, step, 1)
    deg = np.degrees(grid)
    band = fail.any(axis=1)
    lost = fail.any(axis=0)
    at0 = np.flatnonzero(fail[np.argmin(np.abs(grid))])
    confirmed = [wrist_pitch_straight_residual(T[i], grid=41) for i in at0[:2]]
    conf = (f"; at 0 deg {at0.size} poses fail, residual >= {min(confirmed):.2g} by "
            "exhaustive search" if confirmed else "")
    c = Claim("Table 4, joint 7 (wrist pitch) frozen: the failure band (100 random dextrous "
              f"poses, {step:g} deg grid)",
              "all reachable, every frozen angle",
              f"failing angles {_circular_intervals(deg, band)} deg; "
              f"{int(lost.sum())}/{lost.size} poses ({lost.mean():.0%}) not 1-fault tolerant "
              f"for joint 7{conf}", bool(not band.any()))
    return replace(c, deviation=(
        "near 0 and 180 deg the wrist pitch folds joints 6 and 8 onto one axis; the band of "
        "frozen angles where some dextrous pose is unreachable is measured, on a grid "
        "(sampled, IK-based), with the poses at 0 deg confirmed without IK"))


def _section_holes(ft) -> int:
    """Holes of an axisymmetric FTWS from its half-plane section ``ft`` (v rows, u columns,
    column 0 on the axis): components of the complement that reach neither the first or
    last row nor the last column (revolved, each is a hole or a void; the axis is no
    border)."""
    from scipy import ndimage
    lab, n_out = ndimage.label(~np.asarray(ft, bool))
    border = set(np.concatenate([lab[0], lab[-1], lab[:, -1]]).tolist())
    return len(set(range(1, n_out + 1)) - border)


def claim_template_ftws_no_holes_and_scaling() -> Claim:
    """Sec. 4.5 / Table 3: the template's FTWS has no holes or voids, and scaling the
    template by lambda > 1 contains it (numerically, on the x-z cross-section)."""
    from scipy import ndimage

    from modarm.faults.robots import template_5dof
    from modarm.faults.workspace import ftws_grid

    kw = {"plane": "xz", "grid": 31, "bounds": ((0, 3), (-3, 3)), "n_angles": 36}
    g1 = ftws_grid(template_5dof(0.3, 0.2), 1, **kw)
    lam = 1.25
    g2 = ftws_grid(template_5dof(0.3, 0.2, lam), 1, **kw)
    ft1, ft2 = np.asarray(g1.fault_tolerant, bool), np.asarray(g2.fault_tolerant, bool)
    holes = _section_holes(ft1)
    _, n_in = ndimage.label(ft1)
    lost = int(np.sum(ft1 & ~ft2))
    ok = holes == 0 and n_in == 1 and lost == 0 and ft2.sum() > ft1.sum()
    return Claim("Table 3: the template's FTWS has no holes or voids; scaled by "
                 f"lambda = {lam:g} it contains the unscaled one (x-z section, 31x31 grid)",
                 "no holes or voids; FTWS(lambda template) contains FTWS(template)",
                 f"{int(ft1.sum())} FT samples in {n_in} component(s), {holes} holes; scaled: "
                 f"{int(ft2.sum())} FT samples, {lost} of the unscaled ones lost", bool(ok))


CLAIMS = [claim_eq1_lookup_table_count, claim_sec41_joint_duplication,
          claim_issue17_between_samples, claim_table4_joint7_band,
          claim_template_ftws_no_holes_and_scaling]
