"""Second order task specific fault tolerance of the planar 4R (n = m + 2, paper Sec. 5
extended to k = 2): the frozen-chain reduction, the 2-D preimage, the viable set, the
search, and the verification by simulated failure sequences, against oracles of our own
(planar kinematics written here, hand-made graphs, a geometric impossibility argument).

Example path ``examples/paths/planar4r-circle-ok.csv``: circle of radius 0.3 about (2, 0).
"""

from pathlib import Path

import numpy as np
import pytest

from modarm.errors import RequestError
from modarm.faults import trajectory as T
from modarm.faults.robots import planar_chain
from modarm.faults.traj_claims import ORDER2_GRID, example_path
from modarm.kinematics.dh import DHChain

ROOT = Path(__file__).resolve().parents[2]
PATHS = ROOT / "examples" / "paths"
UNIT4 = (1.0, 1.0, 1.0, 1.0)


def planar_points(q, lengths):
    """Joint origins and tool of a planar chain at the origin: (..., n) -> (..., n + 1, 2)."""
    q = np.asarray(q, dtype=float)
    cum = np.cumsum(q, axis=-1)
    steps = np.stack([np.asarray(lengths) * np.cos(cum), np.asarray(lengths) * np.sin(cum)], -1)
    return np.concatenate([np.zeros(q.shape[:-1] + (1, 2)), np.cumsum(steps, axis=-2)], axis=-2)


def wrapped(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


@pytest.fixture(scope="module")
def found():
    g = ORDER2_GRID
    chain = planar_chain(UNIT4)
    path = T.resample_closed(example_path("planar4r-circle-ok"), g["na"])
    res = T.fault_tolerant_trajectory_order2(chain, path, nphi=g["nphi"], nb=g["nb"],
                                             nv=g["nv"], nb3=g["nb3"])
    return chain, path, res


def test_example_csv_is_the_documented_circle():
    pts, _ = T.read_path_csv(PATHS / "planar4r-circle-ok.csv", dim=2)
    np.testing.assert_allclose(pts, example_path("planar4r-circle-ok"), atol=1e-8)
    np.testing.assert_allclose(np.linalg.norm(pts - [2.0, 0.0], axis=1), 0.3, atol=1e-8)


def test_freezing_a_joint_leaves_a_planar_chain_with_one_link_fewer():
    """The reduced chain's tool point, at the other joints' angles, is the full chain's with
    the frozen joint at its value (our own kinematics), for every joint, with D-H offsets, a
    negative link length, a tool offset and a moved, rotated base."""
    rows = np.array([[0, 1.0], [0, -0.8], [0, 1.2], [0, 0.5]])
    base = np.eye(4)
    base[:2, :2] = [[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]]
    base[:2, 3] = [0.3, -0.2]
    tool = np.eye(4)
    tool[:2, 3] = [0.1, 0.2]
    off = np.array([0.1, -0.3, 0.5, 0.2])
    chain = DHChain(d=np.zeros(4), a=rows[:, 1], alpha=np.zeros(4), theta_offset=off,
                    world_T_base=base, n_T_tool=tool)
    m = T.planar_links_of(chain)
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (50, 4))

    def ours(qq):  # D-H in 2-D: rotate by theta, then a along the new x
        th = qq + off
        ang = 0.7 + np.cumsum(th, axis=-1)
        a = rows[:, 1]
        p = np.stack([np.sum(a * np.cos(ang), -1), np.sum(a * np.sin(ang), -1)], -1)
        p += np.stack([0.1 * np.cos(ang[:, -1]) - 0.2 * np.sin(ang[:, -1]),
                       0.1 * np.sin(ang[:, -1]) + 0.2 * np.cos(ang[:, -1])], -1)
        return p + [0.3, -0.2]

    np.testing.assert_allclose(m.fk(q), ours(q), atol=1e-12)
    for j in range(4):
        keep = [k for k in range(4) if k != j]
        for qq in q[:10]:
            r = m.freeze(j, qq[j])
            assert r.n == 3
            np.testing.assert_allclose(r.fk(qq[keep]), ours(qq[None])[0], atol=1e-12)


def test_4r_preimage_lies_on_the_path_and_covers_it():
    chain = planar_chain(UNIT4)
    m = T.planar_links_of(chain)
    rng = np.random.default_rng(0)
    q_true = rng.uniform(-np.pi, np.pi, (6, 4))
    path = planar_points(q_true, UNIT4)[:, -1]
    from modarm.faults.trajectory.order2 import planar4r_preimage

    pre = planar4r_preimage(m, path, 72, 72)
    tips = planar_points(pre.q, UNIT4)[..., -1, :]
    err = np.linalg.norm(tips - path[:, None, None, None, :], axis=-1)
    assert err[pre.valid].max() < 1e-9
    # each random posture has a grid node within about one cell (5 deg grid)
    d = np.max(np.abs(wrapped(pre.q - q_true[:, None, None, None, :])), axis=-1)
    d = np.where(pre.valid, d, np.inf).reshape(len(path), -1).min(axis=1)
    assert d.max() < np.radians(12)


def test_viable_set_prunes_dead_ends():
    """Three columns, two nodes each; node 1 of column 2 has no successor, so the nodes whose
    walks all end there go too; node 0 loops 0 -> 0 -> 0 -> 0."""
    from modarm.faults.trajectory.order2 import viable_set

    acc = np.ones((3, 2), bool)
    # column 0: 0->0, 1->1; column 1: 0->0, 1->1; column 2: 0->0 (1 has none)
    ptr = np.array([0, 2, 4, 5])
    src = np.array([0, 1, 0, 1, 0])
    dst = np.array([0, 1, 0, 1, 0])
    V = viable_set(acc, T.Edges(ptr=ptr, src=src, dst=dst))
    np.testing.assert_array_equal(V, [[True, False], [True, False], [True, False]])
    # a cross edge from column 1's node 1 to column 2's node 0 saves nodes 1 of columns 0, 1
    ptr2 = np.array([0, 2, 5, 6])
    src2 = np.array([0, 1, 0, 1, 1, 0])
    dst2 = np.array([0, 1, 0, 1, 0, 0])
    V2 = viable_set(acc, T.Edges(ptr=ptr2, src=src2, dst=dst2))
    np.testing.assert_array_equal(V2, [[True, True], [True, True], [True, False]])


def test_order2_reproduce_row_passes():
    from modarm.faults.traj_claims import claim_k_redundant_dofs_suffice_order2

    c = claim_k_redundant_dofs_suffice_order2()
    assert c.ok, c.measured
    assert "0 fail" in c.measured and "2-FTWS is empty" in c.measured


def test_found_trajectory_follows_the_path_and_is_continuous(found):
    chain, path, res = found
    assert res.fault_tolerant
    tips = planar_points(res.q, UNIT4)[:, -1]
    np.testing.assert_allclose(tips, path, atol=1e-9)
    steps = np.max(np.abs(wrapped(np.roll(res.q, -1, 0) - res.q)), axis=1)
    assert steps.max() == pytest.approx(res.max_step)
    assert res.max_step < np.radians(20)
    # every posture is locally 2-fault tolerant: each pair of free joints spans the plane
    P = planar_points(res.q, UNIT4)
    r = P[:, -1:, :] - P[:, :-1, :]
    for a in range(4):
        for b in range(a + 1, 4):
            det = r[:, a, 0] * r[:, b, 1] - r[:, a, 1] * r[:, b, 0]
            assert np.all(np.abs(det) > 1e-3)


def _stretched_posture(p):
    """A posture at p with joints 3 and 4 straight (links 2-4 one rod of length 3): joints 3
    and 4 then form a stretched 2R, singular at once when joints 1 and 2 are frozen."""
    r = np.linalg.norm(p)
    c2 = (r * r - 1.0 - 9.0) / 6.0
    t2 = np.arccos(np.clip(c2, -1, 1))
    t1 = np.arctan2(p[1], p[0]) - np.arctan2(3 * np.sin(t2), 1 + 3 * np.cos(t2))
    return np.array([t1, t2, 0.0, 0.0])


def test_verification_fails_on_a_perturbed_trajectory(found):
    chain, path, res = found
    i = int(np.argmax(np.linalg.norm(path, axis=1)))  # r = 2.3: the 1-3 arm reaches it
    q_bad = res.q.copy()
    q_bad[i] = _stretched_posture(path[i])
    np.testing.assert_allclose(planar_points(q_bad[i], UNIT4)[-1], path[i], atol=1e-12)
    pairs = [(j, i) for j in range(4)]
    good = T.verify_order2(chain, path, res.q, pairs=pairs, nb3=96)
    assert good.ok and good.first == 4 and good.sequences > 0
    bad = T.verify_order2(chain, path, q_bad, pairs=pairs, nb3=96)
    assert not bad.ok
    # joint 1 or 2 failing there: the other then leaves the stretched 2R of joints 3, 4
    hits = {(j1, j2) for j1, i1, j2, t, s in bad.failed_second if i1 == i and t == 0}
    hits |= {(j1, None) for j1, i1, _ in bad.failed_first if i1 == i}
    assert hits & {(0, 1), (1, 0), (0, None), (1, None)}


def test_verification_of_random_first_failures(found):
    chain, path, res = found
    v = T.verify_order2(chain, path, res.q, first=12, rng=5, nb3=96)
    assert v.ok and v.first == 12 and v.fk_error < 1e-9
    assert v.min_sigma_2r > 1e-3 and v.min_sigma_3r > 1e-3
    lo, hi = v.continuation_len
    assert lo > len(path)  # every continuation goes round the whole path before repeating


def test_order2_impossible_when_a_frozen_base_leaves_the_path_out_of_reach():
    """A circle of radius 2.2 about the base: with joint 1 frozen at any angle the other
    three links turn about a point at distance 1 from the base, and the far side of the
    circle is 2.2 + 1 = 3.2 > 3 away (our geometry). So joint 1 may fail neither first nor
    second: every first failure is blocking (joint 1 can fail after it)."""
    t = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    path = np.c_[2.2 * np.cos(t), 2.2 * np.sin(t)]
    for th1 in np.linspace(-np.pi, np.pi, 13):
        far = np.linalg.norm(path - [np.cos(th1), np.sin(th1)], axis=1).max()
        assert far > 3.0 + 0.15
    res = T.fault_tolerant_trajectory_order2(planar_chain(UNIT4), path, nphi=24, nb=24, nv=24,
                                             nb3=48)
    assert not res.fault_tolerant and res.q is None
    assert not res.accept_joint[0].any() and not res.accept.any()
    assert res.blocking_joints == [0, 1, 2, 3] and res.empty_column is not None
    assert "joints 1, 2, 3, 4" in res.reason


def test_order2_requests_checked():
    path = T.resample_closed(example_path("planar4r-circle-ok"), 12)
    with pytest.raises(RequestError, match="n = m \\+ 2 = 4"):
        T.fault_tolerant_trajectory(planar_chain((1.0, 1.0, 1.0)), path, order=2)
    with pytest.raises(RequestError, match="order 1 .* and order 2"):
        T.fault_tolerant_trajectory(planar_chain(UNIT4), path, order=3)
    with pytest.raises(T.PathFileError, match="reach"):
        T.fault_tolerant_trajectory_order2(planar_chain(UNIT4), path * 3.0)


def test_cli_order2_writes_a_verified_trajectory(tmp_path, capsys):
    import json

    from modarm.cli import main

    out = tmp_path / "t2.json"
    rc = main(["trajectory", "planar:1,1,1,1", str(PATHS / "planar4r-circle-ok.csv"),
               "--order", "2", "--grid", "24,32", "-o", str(out)])
    stdout = capsys.readouterr().out
    assert rc == 0, stdout
    assert "order 2 fault tolerant trajectory found" in stdout and "verified" in stdout
    doc = json.loads(out.read_text())
    assert doc["order"] == 2 and doc["verified"] and doc["verification"]["ok"]
    q = np.radians(np.asarray(doc["theta_deg"]))
    assert q.shape == (24, 4)
    pts = T.resample_closed(example_path("planar4r-circle-ok"), 24)
    np.testing.assert_allclose(planar_points(q, UNIT4)[:, -1], pts, atol=1e-6)
    assert doc["verification"]["first_failures"] == 96


@pytest.mark.parametrize("extra, match", [
    (["--png", "PNG"], "--png: the pictures are drawn for order 1 only"),
    (["--fail", "1:2"], "--fail: the alternate trajectory is written for order 1 only"),
    (["--grid", "24,80"], "--grid: order 2 expects NA <= 120 and NB <= 64"),
])
def test_cli_order2_declines_order1_options(tmp_path, capsys, extra, match):
    from modarm.cli import main

    extra = [str(tmp_path / e) if e == "PNG" else e for e in extra]
    rc = main(["trajectory", "planar:1,1,1,1", str(PATHS / "planar4r-circle-ok.csv"),
               "--order", "2", "-o", str(tmp_path / "o.json"), *extra])
    assert rc == 2 and match in capsys.readouterr().err
