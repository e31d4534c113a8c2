"""Module model -> D-H (DESIGN.md), checked against the paper's Table 2 and by direct
composition of the module transforms."""

import numpy as np
import pytest

from modarm.assembly import (
    Assembly,
    Row,
    module_fk,
    module_skeleton,
    parse_assembly,
    skeleton_anchors,
    skeleton_from_frames,
    to_dh,
)
from modarm.kinematics.reference import fk_frames_ref, fk_ref
from modarm.task.model import Catalog, JointModule, LinkModule, WristModule

TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"


def test_table1_gives_table2(catalog):
    """Paper Table 1 -> Table 2: d and a exact (to rounding), |alpha| exact."""
    chain = to_dh(parse_assembly(TABLE1), catalog)
    assert chain.n == 7
    np.testing.assert_allclose(chain.d, [1.1, 0.1, 1.8, 0.1, 1.6, 0.0, 0.05], rtol=0, atol=1e-12)
    np.testing.assert_allclose(chain.a, [1.6, 0, 0, 0, 0, 0, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.degrees(chain.alpha[:6])), [180, 90, 90, 90, 90, 90],
                               atol=1e-9)
    # the limits come from the modules: four joints of +-150, the wrist's three ranges
    np.testing.assert_allclose(np.degrees(chain.q_min), [-150] * 4 + [-100, -150, -266])
    np.testing.assert_allclose(np.degrees(chain.q_max), [150] * 4 + [100, 150, 266])


def test_table1_fk_equals_module_chain(catalog):
    A = parse_assembly(TABLE1)
    chain = to_dh(A, catalog)
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, (200, 7))
    np.testing.assert_allclose(fk_ref(chain, q), module_fk(A, catalog, q), atol=1e-10)


def _random_assembly(rng, catalog, n_joints, wrist=True):
    rows = []
    for i in range(n_joints):
        rows.append(Row(int(rng.integers(len(catalog.links))),
                        int(rng.integers(catalog.orientations)),
                        int(rng.integers(len(catalog.joints)))))
    if wrist:
        rows.append(Row(int(rng.integers(len(catalog.links))),
                        int(rng.integers(catalog.orientations)), 0, True))
    return Assembly(tuple(rows))


def _random_catalog(rng):
    """Random dimensions for all four joint types, zero arms included."""
    links = tuple(LinkModule(i, float(v)) for i, v in enumerate(rng.uniform(0, 1.5, 6)))
    joints = []
    for t in range(4):
        l1, d, l2 = rng.choice([0.0, 0.05, 0.1, 0.3], 3)
        joints.append(JointModule(t, t, float(l1), float(d), float(l2), -150.0, 150.0))
    wrists = (WristModule(0, float(rng.uniform(0, .2)), float(rng.uniform(0, .2)),
                          ((-100.0, 100.0), (-150.0, 150.0), (-266.0, 266.0))),)
    return Catalog(int(rng.integers(1, 9)), links, tuple(joints), wrists)


@pytest.mark.parametrize("seed", range(40))
def test_random_assemblies_fk_equals_module_chain(seed):
    """For random assemblies of all four joint types, D-H FK == module FK for random q."""
    rng = np.random.default_rng(seed)
    catalog = _random_catalog(rng)
    A = _random_assembly(rng, catalog, int(rng.integers(1, 7)), wrist=bool(seed % 3))
    base = np.eye(4)
    if seed % 2:  # a base placed elsewhere in the world
        from modarm.geometry.rotations import pose_matrix

        base = pose_matrix(rng.normal(size=3), rng.uniform(-3, 3, 3))
    chain = to_dh(A, catalog, base)
    q = rng.uniform(-np.pi, np.pi, (50, A.dof))
    np.testing.assert_allclose(fk_ref(chain, q), module_fk(A, catalog, q, base), atol=1e-9)
    idx, local = skeleton_anchors(A, catalog, base, chain)
    np.testing.assert_allclose(skeleton_from_frames(fk_frames_ref(chain, q), idx, local),
                               module_skeleton(A, catalog, q, base), atol=1e-9)


def test_dh_frames_are_standard(catalog):
    """Each D-H link transform really is Rz(theta) Tz(d) Tx(a) Rx(alpha): consecutive frames
    of the chain put z_i on joint i+1's axis found by the module chain."""
    A = parse_assembly("3/1/1 5/2/2 0/3/3 7/0/0 2/5/W")
    chain = to_dh(A, catalog)
    # axis of joint i+1 from module FK: rotate joint i+1 and see which points stay fixed
    q0 = np.zeros(A.dof)
    F = fk_frames_ref(chain, q0)
    for j in range(A.dof):
        dq = np.zeros(A.dof)
        dq[j] = 0.7
        T0 = module_fk(A, catalog, q0)
        T1 = module_fk(A, catalog, q0 + dq)
        # a point on the D-H axis z_j, expressed in the tool frame, must not move
        p_axis = F[j, :3, 3] + 0.37 * F[j, :3, 2]
        local = np.linalg.solve(T0, np.append(p_axis, 1))
        np.testing.assert_allclose((T1 @ local)[:3], p_axis, atol=1e-9)


def test_skeleton_starts_at_base_and_ends_at_tool(catalog):
    A = parse_assembly(TABLE1)
    q = np.random.default_rng(3).uniform(-1, 1, 7)
    pts = module_skeleton(A, catalog, q)
    np.testing.assert_allclose(pts[0], 0.0)
    np.testing.assert_allclose(pts[-1], module_fk(A, catalog, q)[:3, 3], atol=1e-12)
    # Fig. 4 Table 1 at q=0: first link vertical to z=1.0, joint 1's d to z=1.1, then the
    # first horizontal segment at height 1.1 (the one that enters the upper boxes)
    z = module_skeleton(A, catalog, np.zeros(7))[:, 2]
    np.testing.assert_allclose(z[:6], [0, 1.0, 1.1, 1.1, 1.1, 1.1], atol=1e-12)
