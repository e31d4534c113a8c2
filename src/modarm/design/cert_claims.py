"""Claims of issue 17, measured now: Eq. 1, Sec. 4.1's joint duplication, and the certified
check against the sampled one (:mod:`modarm.faults.certify`)."""

from __future__ import annotations

import math
from itertools import permutations

import numpy as np

from modarm.claim import Claim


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


#: Fig. 3 reconstructed (the figure is lost): a planar 2-link arm, base at the origin, must
#: reach the point FIG3_TARGET behind the wall FIG3_BOX (x in [0.4, 0.6], y in [-1, 0.3]),
#: its elbow within +-FIG3_ELBOW (joint 1 free)
FIG3_TARGET = (1.0, 0.0)
FIG3_BOX = ((0.4, -1.0), (0.6, 0.3))
FIG3_ELBOW = math.radians(120.0)


def _segment_meets_box(p0, p1, lo, hi) -> np.ndarray:
    """Liang-Barsky: does each segment p0-p1 (N, 2) meet the closed box [lo, hi]?"""
    d = p1 - p0
    t0 = np.zeros(p0.shape[0])
    t1 = np.ones(p0.shape[0])
    for a in range(2):
        par = d[:, a] == 0
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo[a] - p0[:, a]) / d[:, a]
            tb = (hi[a] - p0[:, a]) / d[:, a]
        inside = (p0[:, a] >= lo[a]) & (p0[:, a] <= hi[a])
        t0 = np.maximum(t0, np.where(par, np.where(inside, -np.inf, np.inf),
                                     np.minimum(ta, tb)))
        t1 = np.minimum(t1, np.where(par, np.where(inside, np.inf, -np.inf),
                                     np.maximum(ta, tb)))
    return t0 <= t1


def fig3_classify(L1, L2) -> np.ndarray:
    """Per design (L1, L2) (arrays of one shape): 0 when some elbow posture reaches the
    target within the elbow limit without touching the wall, else the requirement that
    stops the elbow posture that gets furthest, checked in the order 1 reach, 2 elbow limit,
    3 link 1 meets the wall, 4 link 2 does (closed-form 2R IK, exact segment-box test)."""
    L1 = np.asarray(L1, dtype=float)
    L2 = np.asarray(L2, dtype=float)
    p = np.asarray(FIG3_TARGET)
    lo, hi = (np.asarray(v) for v in FIG3_BOX)
    c2 = (p @ p - L1 ** 2 - L2 ** 2) / (2 * L1 * L2)
    reach = np.abs(c2) <= 1
    worst = np.zeros(L1.shape, dtype=int)
    solved = np.zeros(L1.shape, dtype=bool)
    for s in (1.0, -1.0):
        q2 = s * np.arccos(np.clip(c2, -1, 1))
        q1 = math.atan2(p[1], p[0]) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
        elbow = np.stack([L1 * np.cos(q1), L1 * np.sin(q1)], -1).reshape(-1, 2)
        h1 = _segment_meets_box(np.zeros_like(elbow), elbow, lo, hi).reshape(L1.shape)
        h2 = _segment_meets_box(elbow, np.broadcast_to(p, elbow.shape), lo,
                                hi).reshape(L1.shape)
        c = np.where(~reach, 1, np.where(np.abs(q2) > FIG3_ELBOW, 2,
                                         np.where(h1, 3, np.where(h2, 4, 0))))
        solved |= c == 0
        worst = np.maximum(worst, c)
    return np.where(solved, 0, worst)


def claim_fig3_two_link_region() -> Claim:
    """Fig. 3: the two-link design's solution region, bounded by curves (reconstructed)."""
    from scipy import ndimage

    g = np.linspace(0.01, 3.0, 300)
    A, B = np.meshgrid(g, g, indexing="ij")
    code = fig3_classify(A, B)
    ok = code == 0
    _, n_comp = ndimage.label(ok)
    bounded = not (ok[0].any() or ok[-1].any() or ok[:, 0].any() or ok[:, -1].any())
    kinds = {}
    for ax in (0, 1):
        for sh in (1, -1):
            nb = np.roll(code, sh, ax)
            for c in (1, 2, 3, 4):
                kinds[c] = kinds.get(c, 0) + int(np.sum(ok & (nb == c)))
    names = {1: "reach", 2: "elbow limit", 3: "link 1 on the wall", 4: "link 2 on the wall"}
    curves = [f"{names[c]} ({kinds[c]} cells)" for c in (3, 4, 2, 1) if kinds[c]]
    ok_all = bool(n_comp == 1 and bounded and len(curves) == 3)
    return Claim("Fig. 3: a 2-link planar design reaching behind an obstacle (reconstructed: "
                 "target (1, 0), wall x 0.4-0.6 up to y 0.3, elbow +-120 deg)",
                 "the solutions fill a region of the (L1, L2) plane bounded by curves c, d, e",
                 f"{int(ok.sum())} of {ok.size} designs on a 300x300 grid of L1, L2 in "
                 f"[0.01, 3] solve it: one bounded region (L1 {A[ok].min():.2f}-"
                 f"{A[ok].max():.2f}, L2 {B[ok].min():.2f}-{B[ok].max():.2f}) bounded by "
                 + ", ".join(curves), ok_all)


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


def claim_sec5_witness_survives_refinement() -> Claim:
    """Sec. 5's impossibility witness (the example path of traj_claims) refined to a 0.001
    degree beta step: still no posture survives, and not by the tolerance: at every beta
    some ROD's sigma_min is exactly 0 somewhere on the path (it cannot reach that point)."""
    from modarm.faults import trajectory as T
    from modarm.faults.robots import planar_chain
    from modarm.faults.traj_claims import example_path

    chain = planar_chain([1.0, 1.0, 1.0])
    path = T.resample_closed(example_path("planar-circle-impossible"), 120)
    res = T.fault_tolerant_trajectory(chain, path, nb=360)
    name = ("Sec. 5: the impossibility witness survives refinement (unit 3R, example circle, "
            "beta step 1 -> 0.1 -> 0.01 -> 0.001 deg)")
    if res.fault_tolerant or res.empty_column is None:
        return Claim(name, "no fault tolerant trajectory", "no empty column found", False)
    m = T.planar3r_of(chain)
    i = res.empty_column
    pb = m.to_base(path)
    counts, best = [], 0.0
    for nb in (3600, 36000, 360000):
        q = T.planar3r_preimage(m, path[i:i + 1], nb).q.reshape(-1, 3)
        sig = T.planar3r_rod_sigma(m, q, pb)
        counts.append(int((sig > res.acc.sigma_tol).all(axis=1).sum()))
        best = max(best, float(sig.min(axis=1).max()))
    ok = all(c == 0 for c in counts) and best == 0.0
    return Claim(name, "no continuous beta(alpha) avoids the gray set",
                 f"path sample {i + 1} of 120: surviving postures {counts[0]}/3,600, "
                 f"{counts[1]}/36,000, {counts[2]}/360,000; at every beta some ROD misses a path "
                 f"point (best worst-ROD sigma_min {best:g}, tolerance {res.acc.sigma_tol:g})", ok)


CLAIMS = [claim_fig3_two_link_region, claim_eq1_lookup_table_count,
          claim_sec41_joint_duplication,
          claim_issue17_between_samples, claim_table4_joint7_band,
          claim_template_ftws_no_holes_and_scaling, claim_sec5_witness_survives_refinement]
