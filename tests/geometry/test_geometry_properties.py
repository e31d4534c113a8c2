"""Invariants of the segment-box distance, property-based (hypothesis).

A rigid motion of the whole scene and a reversal of the segment leave the distance unchanged,
a uniform scaling scales it, and the minimum over a segment is never above the minimum over a
sub-segment or an end point (it is a minimum over a larger set).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from modarm.geometry import boxes as gb
from modarm.geometry.rotations import pose_matrix

coord = st.floats(-3.0, 3.0, allow_nan=False)
vec = st.tuples(coord, coord, coord).map(np.array)
angle = st.floats(-np.pi, np.pi, allow_nan=False)
angles = st.tuples(angle, angle, angle).map(np.array)
half = st.tuples(*[st.floats(0.0, 2.0, allow_nan=False)] * 3).map(np.array)

SETTINGS = settings(max_examples=150, deadline=None)


@SETTINGS
@given(c=vec, ang=angles, h=half, p0=vec, p1=vec, move_t=vec, move_r=angles)
def test_rigid_motion_and_reversal_invariance(c, ang, h, p0, p1, move_t, move_r):
    T = pose_matrix(c, ang)
    d = gb.segment_box_distance(p0, p1, T, h)
    assert abs(gb.segment_box_distance(p1, p0, T, h) - d) <= 1e-12
    M = pose_matrix(move_t, move_r)
    q0, q1 = M[:3, :3] @ p0 + M[:3, 3], M[:3, :3] @ p1 + M[:3, 3]
    assert abs(gb.segment_box_distance(q0, q1, M @ T, h) - d) <= 1e-12


@SETTINGS
@given(c=vec, ang=angles, h=half, p0=vec, p1=vec, scale=st.floats(1e-3, 1e3))
def test_uniform_scaling(c, ang, h, p0, p1, scale):
    T = pose_matrix(c, ang)
    Ts = T.copy()
    Ts[:3, 3] *= scale
    d = gb.segment_box_distance(p0, p1, T, h)
    ds = gb.segment_box_distance(scale * p0, scale * p1, Ts, scale * h)
    assert abs(ds - scale * d) <= 1e-12 * scale * 10


@SETTINGS
@given(c=vec, ang=angles, h=half, p0=vec, p1=vec, s=st.floats(0, 1), u=st.floats(0, 1))
def test_minimum_over_a_larger_set(c, ang, h, p0, p1, s, u):
    T = pose_matrix(c, ang)
    d = gb.segment_box_distance(p0, p1, T, h)
    s, u = min(s, u), max(s, u)
    a, b = (1 - s) * p0 + s * p1, (1 - u) * p0 + u * p1
    assert d <= gb.segment_box_distance(a, b, T, h) + 1e-12
    assert d <= min(gb.box_signed_distance(p0, T, h), gb.box_signed_distance(p1, T, h)) + 1e-15
    pen = gb.segment_box_penetration(p0, p1, T, h)
    assert pen >= 0.0
    assert (pen > 0.0) == (d < -gb.TOUCH_RTOL * max(np.abs(c).max(), h.max(),
                                                     np.abs(p0).max(), np.abs(p1).max()))
