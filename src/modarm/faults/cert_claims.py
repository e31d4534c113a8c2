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
                 f"tolerant for every frozen value (the undoubled chains fail at {n_orig_fail}/{n_pts})",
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


CLAIMS = [claim_eq1_lookup_table_count, claim_sec41_joint_duplication,
          claim_issue17_between_samples]
