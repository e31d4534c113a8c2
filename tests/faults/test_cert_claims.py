"""The claims rows of issue 17 (modarm.design.cert_claims): each computed and passing, and
their helpers checked against independent counts."""

import math

import numpy as np

from modarm.design import cert_claims as C
from modarm.reproduce import all_claims


def test_rows_are_registered_and_pass():
    fns = all_claims()
    for fn in C.CLAIMS:
        assert fn in fns
        row = fn()
        assert row.status == ("DEVIATES" if row.deviation else "PASS"), (row.name, row.measured)


def test_eq1_enumeration_counts_sequences_by_hand():
    # N = 2, R = 3: 2 singletons, 2 ordered pairs with 3 orientations each
    assert C._eq1_enumerated(2, 3) == 2 + 2 * 3
    assert C._eq1_enumerated(3, 1) == 3 + 6 + 6
    from modarm.assembly import eq1_configurations
    assert eq1_configurations(4, 3) == C._eq1_enumerated(4, 3) == 4 + 12 * 3 + 24 * 9 + 24 * 27


def test_duplicated_chain_has_the_same_kinematics_with_twin_joints_summed():
    from modarm.kinematics.dh import DHChain
    from modarm.kinematics.fk import fk
    g = np.random.default_rng(3)
    chain = DHChain(d=g.uniform(-0.5, 0.5, 3), a=g.uniform(0.3, 1, 3),
                    alpha=g.uniform(-2, 2, 3), theta_offset=g.uniform(-1, 1, 3))
    dup = C._duplicated_chain(chain, 2)
    assert dup.dof == 9
    q = g.uniform(-3, 3, (5, 9))
    summed = q.reshape(5, 3, 3).sum(axis=2)
    np.testing.assert_allclose(fk(dup, q), fk(chain, summed), atol=1e-12)
    assert C._duplicated([1.0, 2.0], 1) == [0.0, 1.0, 0.0, 2.0]
    assert math.isclose(sum(C._duplicated([1.0, 2.0], 2)), 3.0)


def test_circular_intervals_wrap_around():
    deg = np.arange(-180.0, 180.0, 10.0)
    mask = (np.abs(deg) <= 20) | (np.abs(deg) >= 170)
    assert C._circular_intervals(deg, mask) == "[-20, 20] U [170, 190]"
    assert C._circular_intervals(deg, np.ones(deg.size, bool)) == "every angle"


def test_joint7_band_failures_at_zero_are_confirmed_without_ik():
    from modarm.faults.templates import wrist_pitch_straight_residual
    T, grid, fail = C.joint7_band(30, 5.0, 1)
    at0 = np.flatnonzero(fail[np.argmin(np.abs(grid))])
    assert at0.size >= 1
    for i in at0[:3]:
        assert wrist_pitch_straight_residual(T[i], grid=41) > 1e-3
    # the poses reachable at 0 deg are reachable by the exhaustive search too
    ok0 = np.flatnonzero(~fail[np.argmin(np.abs(grid))])
    assert wrist_pitch_straight_residual(T[ok0[0]], grid=41) < 1e-6
    # the band is where the wrist folds: it holds 0 and 180 deg, not 90
    band = fail.any(axis=1)
    deg = np.degrees(grid)
    assert band[np.argmin(np.abs(deg))] and band[np.argmin(np.abs(np.abs(deg) - 180))]
    assert not band[np.argmin(np.abs(deg - 90))]


def test_section_holes_counts_enclosed_complement_only():
    v, u = np.mgrid[-10:11, 0:15]
    disk = u ** 2 + v ** 2 <= 64
    assert C._section_holes(disk) == 0
    ring = disk & (((u - 4) ** 2 + v ** 2) > 4)       # a hole off the axis: a torus void
    assert C._section_holes(ring) == 1
    notch = disk & ~((u <= 2) & (np.abs(v) <= 2))      # a gap on the axis: a void too
    assert C._section_holes(notch) == 1


def _fig3_postures(L1, L2):
    """Every posture modarm's IK finds for the 2-link design (elbow within its limit), and
    whether each keeps its links (densely sampled) out of the wall."""
    from modarm.kinematics.dh import DHChain
    from modarm.kinematics.fk import fk_frames
    from modarm.kinematics.ik import ik_flat, random_q
    from modarm.kinematics.jacobian import space_rows
    chain = DHChain(d=np.zeros(2), a=np.array([L1, L2]), alpha=np.zeros(2),
                    theta_offset=np.zeros(2), q_min=np.array([-np.inf, -C.FIG3_ELBOW]),
                    q_max=np.array([np.inf, C.FIG3_ELBOW]))
    T = np.eye(4)
    T[:2, 3] = C.FIG3_TARGET
    q0 = random_q(chain, (1, 32), 0)
    r = ik_flat(chain.kernel_model(), T[None], q0, space_rows("planar-position"),
                max_iter=100)
    qs = r.q[0][r.success[0]]
    (lo_x, lo_y), (hi_x, hi_y) = C.FIG3_BOX
    free = []
    for q in qs:
        F = fk_frames(chain, q)
        pts = np.concatenate([F[i, :2, 3] + t[:, None] * (F[i + 1, :2, 3] - F[i, :2, 3])
                              for i in range(2) for t in [np.linspace(0, 1, 400)]])
        inside = (pts[:, 0] >= lo_x) & (pts[:, 0] <= hi_x) & (pts[:, 1] >= lo_y) & \
            (pts[:, 1] <= hi_y)
        free.append(not inside.any())
    return qs, free


def test_fig3_region_agrees_with_ik_and_dense_collision_sampling():
    g = np.random.default_rng(4)
    L = g.uniform(0.3, 1.6, (400, 2))
    code = C.fig3_classify(L[:, 0], L[:, 1])
    checked = {0: 0, 2: 0, 3: 0, 4: 0}       # solved, elbow limit, link 1 / link 2 on wall
    for (l1, l2), c in zip(L, code):
        if c not in checked or checked[c] >= 4:
            continue
        qs, free = _fig3_postures(l1, l2)
        if c == 0:
            assert any(free), (l1, l2)
        elif c == 2:
            assert len(qs) == 0, (l1, l2)       # no posture within the elbow limit
        else:
            assert len(qs) and not any(free), (l1, l2, c)
        checked[c] += 1
    assert all(v == 4 for v in checked.values()), checked


def test_sec5_witness_postures_each_lose_a_path_point_by_the_closed_form():
    """Independent of the trajectory code's sigma: at the witness sample every posture has a
    joint whose ROD (closed-form annulus of modarm.faults.planar) misses some path point."""
    from modarm.faults import planar
    from modarm.faults import trajectory as T
    from modarm.faults.robots import planar_chain
    from modarm.faults.traj_claims import example_path

    chain = planar_chain([1.0, 1.0, 1.0])
    path = T.resample_closed(example_path("planar-circle-impossible"), 120)
    res = T.fault_tolerant_trajectory(chain, path, nb=360)
    m = T.planar3r_of(chain)
    q = T.planar3r_preimage(m, path[res.empty_column:res.empty_column + 1],
                            3600).q.reshape(-1, 3)
    from modarm.kinematics.fk import fk
    np.testing.assert_allclose(fk(chain, q[::100])[:, :2, 3],
                               np.broadcast_to(path[res.empty_column], (36, 2)), atol=1e-9)
    for qq in q[::37]:
        lost = [not planar.planar_rod_reaches([1, 1, 1], [j], [qq[j]], path).all()
                for j in range(3)]
        assert any(lost), qq
    row = C.claim_sec5_witness_survives_refinement()
    assert row.ok, row.measured
