"""The skeleton's motion bound holds (every point's path length along a joint move)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from motion_data import planar3, spatial_rp


def _path_lengths(sk, q0, dq, steps=400):
    u = np.linspace(0, 1, steps + 1)[:, None]
    pts = sk.points(q0 + u * dq)
    return np.linalg.norm(np.diff(pts, axis=0), axis=2).sum(0)     # per skeleton point


def _kit_skeletons():
    from modarm.modules import compile_chain, parse_chain, read_db, sample_db_path
    from modarm.motion import Skeleton

    out = []
    for name, text in (("IMPROV", "1 21 4 22 5 23 12"),
                       ("geometric_primitive_modules", "base J2 i_30 J1 l_15 J2 J2 eef")):
        db = read_db(sample_db_path(name))
        m = compile_chain(parse_chain(text, db), db)
        out.append(Skeleton(m.dh, m.skeleton_frame, m.skeleton_local))
    return out


@pytest.mark.parametrize("which", ["planar3", "spatial_rp", "IMPROV", "primitives"])
def test_motion_bound_holds_for_random_moves(which):
    sk = {"planar3": planar3, "spatial_rp": spatial_rp}.get(which)
    sk = sk() if sk else _kit_skeletons()[0 if which == "IMPROV" else 1]
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(150):
        q0 = rng.uniform(np.maximum(sk.dh.q_min, -3), np.minimum(sk.dh.q_max, 3))
        q1 = rng.uniform(np.maximum(sk.dh.q_min, -3), np.minimum(sk.dh.q_max, 3))
        dq = (q1 - q0) * rng.uniform(0.01, 1.0)
        worst = max(worst, float(_path_lengths(sk, q0, dq).max() / sk.motion_bound(dq)))
    assert worst <= 1.0
    assert worst > 0.2      # and it is not vacuous


def test_arms_of_a_planar_arm():
    """Joint 1 moves 2.5 of links, joint 2 1.5, joint 3 0.5 (the polyline beyond each)."""
    np.testing.assert_allclose(planar3().arms, [2.5, 1.5, 0.5])
