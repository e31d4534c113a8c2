"""Standard D-H parameters of any serial chain, from its joint axes at the zero posture.

A serial chain of revolute and prismatic joints is fully described, for kinematics, by the
world lines of its joint axes at ``q = 0`` (a point and a direction each, the direction being
the one a positive joint value turns about or slides along), the pose of its base and the pose
of its tool at ``q = 0``. :func:`dh_from_axes` places the D-H frames on those lines
(:mod:`modarm.kinematics.dh`'s convention) and returns the :class:`DHChain`, whose forward
kinematics equals the physical chain's for every q.

Frame placement:

* frame 0: z along axis 1, origin at the foot of the base origin on axis 1, x the base's x
  (or y) made perpendicular to z;
* frame i (1 <= i < n): on axis i+1, at the foot of the common normal of axes i and i+1; for
  parallel axes the normal through axis i+1's point (which gives the paper's d1 = 1.1 in
  Table 2); x along the normal, or along ``z_i x z_{i+1}`` when the axes intersect;
* frame n: at the foot of the tool point on the last axis; the rest is ``n_T_tool``.

Lengths and angles within 1e-14 of a 12-decimal number are snapped to it (:func:`clean`), so
that tables equal the catalog's decimals; other values are kept exactly. The paper catalog
keeps its historical rounding of every value to 12 decimals (:func:`clean_paper`).

:func:`rigid_anchors` expresses rigid bodies that move with the chain in the D-H frame they
move with, for collision geometry, skeletons and masses.
"""

from __future__ import annotations

import math

import numpy as np

from modarm.kinematics.dh import DHChain

#: below this, two axes count as parallel and a normal as zero length
PARALLEL_EPS = 1e-9


#: a value this close to a number of 12 decimals is taken to be that number
SNAP = 1e-14


def clean(x: float) -> float:
    """Drop floating dust: a value within :data:`SNAP` of a 12-decimal number becomes it.

    Sums of catalog lengths such as 0.1 + 0.3 + 0.1 + 1.2 + 0.1 carry ~1e-16 of rounding;
    this keeps D-H tables equal to a kit's decimals, while any other value (an arbitrary
    pose, a twist of pi) is kept exactly, so the chain is exact to ~1e-14.
    """
    x = float(x)
    r = round(x, 12)
    return (0.0 if r == 0.0 else r) if abs(r - x) < SNAP else x


def clean_paper(x: float) -> float:
    """The paper catalog's rounding: every value to 12 decimals (|x| < 1e-12 -> 0).

    This is what modarm's paper-catalog tables (Table 2) and every published paper-task
    result were computed with; it moves a twist of pi by 2e-13 rad, so it is kept for the
    paper catalog only (bit-identical results), and :func:`clean` serves every other chain.
    """
    return 0.0 if abs(x) < 1e-12 else round(float(x), 12)


def _cross(a, b) -> np.ndarray:
    """``np.cross`` of two 3-vectors, the same operations (bit-identical), without its
    generality's overhead (it dominated the search's per-assembly cost)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def frame_from(x, z, o) -> np.ndarray:
    """The 4x4 frame with axes ``x``, ``z x x``, ``z`` and origin ``o``."""
    T = np.eye(4)
    T[:3, 0] = x
    T[:3, 1] = _cross(z, x)
    T[:3, 2] = z
    T[:3, 3] = o
    return T


def dh_from_axes(world_T_base, axes, world_T_tool, *, prismatic=None, q_min=None, q_max=None,
                 name: str = "", rounding=clean) -> tuple[DHChain, np.ndarray]:
    """The D-H chain of a serial chain given by its joint axes at ``q = 0``.

    Parameters
    ----------
    world_T_base : array_like, shape (4, 4)
        The chain's base (mounting) frame; frame 0 takes its x direction where it can.
    axes : sequence of (point, direction)
        World line of each joint axis at q = 0, base to tool; directions are unit vectors
        along which a positive joint value turns (right hand) or slides.
    world_T_tool : array_like, shape (4, 4)
        The tool frame at q = 0.
    prismatic : array_like of bool, shape (n,), optional
        Prismatic joints (default: all revolute).
    q_min, q_max : array_like, shape (n,), optional
        Joint limits, carried into the chain.
    name : str
        Label of the chain.
    rounding : callable
        Applied to every D-H parameter: :func:`clean` (default) or :func:`clean_paper`.

    Returns
    -------
    chain : DHChain
    frames : ndarray, shape (n + 1, 4, 4)
        The D-H frames 0..n in the world at q = 0 (``frames[0] == chain.world_T_base``).
    """
    base = np.asarray(world_T_base, dtype=float)
    T_end = np.asarray(world_T_tool, dtype=float)
    n = len(axes)
    if n == 0:
        raise ValueError("a chain needs at least one joint")
    pts = [np.asarray(p, dtype=float) for p, _ in axes]
    dirs = [np.asarray(z, dtype=float) for _, z in axes]
    for i, z in enumerate(dirs):  # taken as given (unit to rounding): bit-stable tables
        if abs(np.linalg.norm(z) - 1.0) > 1e-9:
            raise ValueError(f"axis {i + 1}: expected a unit direction, got {z.tolist()}")

    # frame 0: z along axis 1, origin at the foot of the base origin, x from the base x
    p1, z = pts[0], dirs[0]
    b = base[:3, 3]
    O = p1 + np.dot(b - p1, z) * z
    x = base[:3, 0] - np.dot(base[:3, 0], z) * z
    if np.linalg.norm(x) < 1e-6:
        x = base[:3, 1] - np.dot(base[:3, 1], z) * z
    x = x / np.linalg.norm(x)
    F = [frame_from(x, z, O)]
    d, a, alpha, off = [], [], [], []
    for i in range(n):
        if i + 1 < n:
            p, zn = pts[i + 1], dirs[i + 1]
            cr = _cross(z, zn)
            if np.linalg.norm(cr) < PARALLEL_EPS:  # parallel: normal through the next point
                c_next = p
                c = O + np.dot(p - O, z) * z
            else:  # closest points of the two axis lines
                w0 = O - p
                bb = np.dot(z, zn)
                dd, ee = np.dot(z, w0), np.dot(zn, w0)
                den = 1.0 - bb * bb
                c = O + ((bb * ee - dd) / den) * z
                c_next = p + ((ee - bb * dd) / den) * zn
        else:  # last frame: at the foot of the tool point on the last axis
            zn = z
            cr = np.zeros(3)
            c_next = T_end[:3, 3]
            c = O + np.dot(c_next - O, z) * z
        v = c_next - c
        ai = np.linalg.norm(v)
        if ai > PARALLEL_EPS:
            xn = v / ai
        elif np.linalg.norm(cr) > PARALLEL_EPS:
            xn = cr / np.linalg.norm(cr)
        else:
            xn = x
            ai = 0.0
        al = math.atan2(np.dot(_cross(z, zn), xn), np.dot(z, zn))
        if abs(abs(al) - math.pi) < 1e-12:
            al = math.pi
        th = math.atan2(np.dot(_cross(x, xn), z), np.dot(x, xn))
        d.append(rounding(np.dot(c - O, z)))
        a.append(rounding(ai))
        alpha.append(rounding(al))
        off.append(rounding(th))
        # the frame origin sits exactly c + a x (== c_next up to rounding)
        O = c + ai * xn
        x, z = xn, zn
        F.append(frame_from(x, z, O))
    n_T_tool = np.linalg.inv(F[-1]) @ T_end
    n_T_tool[np.abs(n_T_tool) < 1e-12] = 0.0
    chain = DHChain(d=d, a=a, alpha=alpha, theta_offset=off, q_min=q_min, q_max=q_max,
                    world_T_base=F[0], n_T_tool=n_T_tool, prismatic=prismatic, name=name)
    return chain, np.stack(F)


def rigid_anchors(frames0, frame_index, world_T_bodies0) -> np.ndarray:
    """Rigid bodies in the D-H frame they move with.

    Parameters
    ----------
    frames0 : ndarray, shape (n + 1, 4, 4)
        The D-H frames at q = 0 (from :func:`dh_from_axes`).
    frame_index : array_like of int, shape (B,)
        For each body, the number of joints between the base and it (the D-H frame it moves
        with: 0 for the base, i after joint i).
    world_T_bodies0 : array_like, shape (B, 4, 4)
        Each body's world pose at q = 0.

    Returns
    -------
    ndarray, shape (B, 4, 4)
        ``frame_T_body`` such that ``world_T_body(q) = frames(q)[frame_index] @ frame_T_body``.
    """
    idx = np.asarray(frame_index, dtype=np.int64)
    W = np.asarray(world_T_bodies0, dtype=float)
    return np.linalg.inv(np.asarray(frames0)[idx]) @ W
