"""Rows of ``modarm reproduce`` for the general-purpose fault tolerance claims (Secs. 4.2-4.5).

Every row computes its value now (closed forms checked against numerics where cheap); each
runs in a few seconds at most.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np


def _claim(name, paper, measured, ok):
    from modarm.claim import Claim

    return Claim(name, paper, measured, bool(ok))


def _fmt(radii):
    if not radii:
        return "empty"
    return " u ".join(f"[{lo:.4g}, {hi:.4g}]" if hi > lo else f"r={lo:.4g}" for lo, hi in radii)


def _annulus_claim(lengths, k, expected, label):
    from modarm.faults.planar import ftws_radii

    got = ftws_radii(lengths, k)
    ok = len(got) == len(expected) and np.allclose(got, expected, atol=1e-9)
    return _claim(f"Sec. 4.3 planar FTWS, {label}, k={k}", _fmt(expected), _fmt(got), ok)


def claim_unit_3r():
    return _annulus_claim((1, 1, 1), 1, [(1.0, 1.0)], "unit 3R")


def claim_unit_4r():
    return _annulus_claim((1, 1, 1, 1), 1, [(0.0, 2.0)], "unit 4R")


def claim_4r_short_last():
    return _annulus_claim((1, 1, 1, 0.5), 1, [(0.5, 1.5)], "links (1,1,1,0.5)")


def claim_unit_5r():
    return _annulus_claim((1, 1, 1, 1, 1), 1, [(0.0, 3.0)], "unit 5R")


def claim_unit_6r_k2():
    return _annulus_claim((1,) * 6, 2, [(0.0, 2.0)], "unit 6R")


def claim_annulus_numeric():
    """The closed form against multi-start IK over every ROD (links 1,1,1,0.5)."""
    from modarm.faults.planar import contains, ftws_radii, radial_margin
    from modarm.faults.robots import planar_chain
    from modarm.faults.workspace import check_points

    lengths = (1, 1, 1, 0.5)
    radii = ftws_radii(lengths, 1)
    r = np.linspace(0.05, 3.4, 24)
    r = r[np.abs(radial_margin(radii, r)) > 0.03]
    pts = np.stack([r * np.cos(0.9), r * np.sin(0.9)], -1)
    res = check_points(planar_chain(lengths), pts, 1, space="planar-position", n_angles=36)
    agree = int(np.sum(res.fault_tolerant == contains(radii, r)))
    return _claim("Sec. 4.2 annulus (1,1,1,0.5) = numerical FTWS (IK on every 1-ROD)",
                  f"{len(r)}/{len(r)} radii agree", f"{agree}/{len(r)} radii agree",
                  agree == len(r))


def claim_boundary_critical():
    """Sec. 4.2: the FTWS boundary radii are critical values |sum +-l_i|."""
    from modarm.faults.planar import critical_radii, ftws_radii

    rng = np.random.default_rng(0)
    worst = 0.0
    count = 0
    for _ in range(30):
        n = int(rng.integers(4, 7))
        k = 1 if n < 6 else 2
        lengths = rng.uniform(0.3, 2.0, n)
        crit = critical_radii(lengths)
        for lo, hi in ftws_radii(lengths, k):
            for e in (lo, hi):
                if e > 0:
                    worst = max(worst, float(np.min(np.abs(crit - e))))
                    count += 1
    return _claim("Sec. 4.2 FTWS boundary lies on critical values (30 random planar chains)",
                  "distance 0", f"max distance {worst:.1e} over {count} boundary radii",
                  worst < 1e-9 and count > 0)


def claim_eq10():
    """Eq. 10: a (2k+1)-DOF planar chain's FTWS is at best one-dimensional."""
    from modarm.faults.planar import ftws_radii

    rng = np.random.default_rng(1)
    widest = 0.0
    for k in (1, 2):
        for _ in range(40):
            radii = ftws_radii(rng.uniform(0.2, 2.0, 2 * k + 1), k)
            widest = max(widest, sum(hi - lo for lo, hi in radii))
    return _claim("Eq. 10 (2k+1)-DOF planar: R_max = R_min at best (k=1,2; 80 random chains)",
                  "width 0", f"max width {widest:.1e}", widest <= 1e-9)


def claim_eq11():
    """Eq. 11: (l, l, l, l, 0) with orientation, k = 1: disk of radius 2l in every heading."""
    from modarm.faults.planar import pose_wrist_radii
    from modarm.faults.robots import planar_chain
    from modarm.faults.workspace import check_points

    radii = pose_wrist_radii((1, 1, 1, 1, 0))
    poses = np.array([[r * np.cos(0.4), r * np.sin(0.4), h]
                      for r in (0.5, 1.8, 2.2) for h in np.radians([0, 120, -90])])
    res = check_points(planar_chain((1, 1, 1, 1, 0)), poses, 1, space="planar-pose",
                       n_angles=36)
    want = np.hypot(poses[:, 0], poses[:, 1]) < 2
    ok = np.allclose(radii, [(0.0, 2.0)]) and np.array_equal(res.fault_tolerant, want)
    return _claim("Eq. 11 planar (l,l,l,l,0) with orientation, k=1",
                  "|p| <= 2l, any heading",
                  f"wrist radii {_fmt(radii)}; IK {int(np.sum(res.fault_tolerant == want))}/"
                  f"{len(want)} poses agree", ok)


def claim_eq11_k2():
    """Eq. 11 for k = 2: the 7-DOF (l, l, l, l, l, l, 0) chain, numerically."""
    from modarm.faults.robots import planar_chain
    from modarm.faults.workspace import check_points

    poses = np.array([[r * np.cos(0.5), r * np.sin(0.5), h]
                      for r in (0.4, 1.85, 2.2) for h in np.radians([0, 130])])
    res = check_points(planar_chain((1,) * 6 + (0,)), poses, 2, space="planar-pose",
                       n_angles=16)
    want = np.hypot(poses[:, 0], poses[:, 1]) < 2
    agree = int(np.sum(res.fault_tolerant == want))
    return _claim("Eq. 11 planar (2k+3) DOF with orientation, k=2 (IK on every 2-ROD)",
                  "|p| <= 2l, any heading", f"{agree}/{len(want)} poses agree",
                  agree == len(want))


def claim_table3():
    """Table 3 / Fig. 8: the cross-section is two arcs of radius 2 about (1, 0) and x = 2."""
    from modarm.faults.robots import template_5dof
    from modarm.faults.templates import in_table3_ftws, table3_boundary_distance
    from modarm.faults.workspace import ftws_grid

    g = ftws_grid(template_5dof(0.3, 0.2), 1, plane="xz", grid=31, bounds=((0, 3), (-3, 3)),
                  n_angles=36)
    X, Z = np.meshgrid(g.u, g.v)
    ana = in_table3_ftws(np.stack([X, np.zeros_like(X), Z], -1))
    far = table3_boundary_distance(X, Z) > 0.02
    wrong = int(np.sum(far & (ana != g.fault_tolerant)))
    dev = float(np.max(table3_boundary_distance(g.boundary[:, 0], g.boundary[:, 1])))
    return _claim("Table 3 / Fig. 8 FTWS cross-section (x-z, 31x31 grid, a=0.3, b=0.2)",
                  "arcs r=2 about (1,0) + line x=2, |z|<=sqrt3",
                  f"{wrong} disagreements off the boundary; traced boundary within {dev:.3f}",
                  wrong == 0 and dev < 0.11)


def claim_table3_rays():
    """Table 3: the boundary located precisely by bisection along rays (no holes)."""
    from modarm.faults.robots import template_5dof
    from modarm.faults.templates import table3_boundary_distance
    from modarm.faults.workspace import ray_boundary

    t = np.radians(np.arange(-120, 121, 15))
    dirs = np.stack([np.cos(t), np.zeros_like(t), np.sin(t)], -1)
    r = ray_boundary(template_5dof(0.3, 0.2), 1, [1.0, 0.0, 0.0], dirs, 3.0, steps=14)
    p = np.array([1.0, 0.0, 0.0]) + r[:, None] * dirs
    dev = float(np.max(table3_boundary_distance(np.abs(p[:, 0]), p[:, 2])))
    return _claim(f"Table 3 boundary by bisection along {len(t)} rays from (1, 0, 0)",
                  "on the arcs / line x=2", f"max distance {dev:.1e}", dev < 1e-3)


def claim_table4():
    """Table 4: 1-fault tolerant in any orientation at points of Table 3's FTWS."""
    from modarm.faults.templates import dextrous_monte_carlo

    res = dextrous_monte_carlo(n_points=20, n_orientations=2, n_faults=3, rng=0,
                               joints=[0, 1, 2, 3, 4, 5, 7])
    return _claim("Table 4 dextrous FTWS, joints 1-6, 8 failing (Monte Carlo: points, "
                  "orientations, joint, angle)",
                  "all reachable", f"{res.successes}/{res.trials} trials reachable",
                  res.successes == res.trials)


def claim_table4_wrist_pitch():
    """Table 4 with the wrist's middle joint frozen straight: measured, not assumed."""
    from modarm.faults.robots import template_8dof
    from modarm.faults.templates import sample_table3_ftws, wrist_pitch_straight_residual
    from modarm.faults.workspace import random_rotations
    from modarm.kinematics import ik_best

    rng = np.random.default_rng(1)
    n = 40
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = sample_table3_ftws(n, rng)
    T[:, :3, :3] = random_rotations(n, rng)
    rod = template_8dof().lock([6], [0.0])
    q0 = np.random.default_rng(2).uniform(-np.pi, np.pi, (64, rod.dof))
    _, ok = ik_best(rod, T, q0, space="pose", limits=False, max_iter=300)
    miss = np.flatnonzero(~ok)
    confirmed = [wrist_pitch_straight_residual(T[i], grid=41) for i in miss[:3]]
    extra = (f"; misses confirmed by exhaustive search (residual >= {min(confirmed):.2g})"
             if confirmed else "")
    c = _claim("Table 4 dextrous FTWS, joint 7 (wrist pitch) frozen at 0 deg",
               "all reachable", f"{int(ok.sum())}/{n} random poses reachable{extra}",
               bool(ok.all()))
    return replace(c, deviation=(
        "with the wrist's middle joint frozen straight, joints 6 and 8 are collinear and "
        "the approach axis must lie along the last link; the 5-DOF arm cannot point it in "
        "every direction at every FTWS point, so Sec. 4.5's 'in any direction' fails for "
        "some poses (confirmed without IK by an exhaustive search)"))


CLAIMS = [claim_unit_3r, claim_unit_4r, claim_4r_short_last, claim_unit_5r, claim_unit_6r_k2,
          claim_annulus_numeric, claim_boundary_critical, claim_eq10, claim_eq11, claim_eq11_k2,
          claim_table3, claim_table3_rays, claim_table4,
          claim_table4_wrist_pitch]
