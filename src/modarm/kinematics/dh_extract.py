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


def _norm(v) -> float:
    """``np.linalg.norm`` of a vector by its very operations (the square root of
    ``v.dot(v)`` over the vector made contiguous), without its generality's overhead."""
    v = np.asarray(v).ravel(order="K")
    return math.sqrt(v.dot(v))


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
    if len(axes) == 0:
        raise ValueError("a chain needs at least one joint")
    pts = [np.asarray(p, dtype=float) for p, _ in axes]
    dirs = [np.asarray(z, dtype=float) for _, z in axes]
    for i, z in enumerate(dirs):  # taken as given (unit to rounding): bit-stable tables
        _check_unit(i, z)
    return DHPrefix.start(world_T_base, rounding).extend(zip(pts, dirs), checked=True).close(
        world_T_tool, prismatic=prismatic, q_min=q_min, q_max=q_max, name=name)


def _check_unit(i: int, z) -> None:
    if abs(_norm(z) - 1.0) > 1e-9:
        raise ValueError(f"axis {i + 1}: expected a unit direction, got {np.asarray(z).tolist()}")


# The D-H placement on 3-vectors as tuples of floats: NumPy's per-call overhead on 3-vectors
# was most of a design search's Python per assembly. Element-wise operations are IEEE ones
# either way; a dot product is ``0.0 + x0 y0 + x1 y1 + x2 y2`` in this order, which is what
# ``np.dot`` of two 3-vectors returns with OpenBLAS (its ddot sums a short vector in order
# from 0.0, without fused multiply-adds; tests/kinematics/test_dh_extract.py checks this
# against the NumPy form), so the D-H tables keep their bits.

def _dot(a, b) -> float:
    return 0.0 + a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _vnorm(a) -> float:
    return math.sqrt(0.0 + a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def _xcross(a, b) -> tuple:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _axpy(o, s, z) -> tuple:
    """``o + s * z``."""
    return (o[0] + s * z[0], o[1] + s * z[1], o[2] + s * z[2])


def _sub(a, b) -> tuple:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _scale(a, s) -> tuple:
    """``a / s``."""
    return (a[0] / s, a[1] / s, a[2] / s)


def _frame(x, z, o) -> np.ndarray:
    """The 4x4 frame with axes ``x``, ``z x x``, ``z`` and origin ``o`` (3-tuples)."""
    y = _xcross(z, x)
    return np.array([[x[0], y[0], z[0], o[0]], [x[1], y[1], z[1], o[1]],
                     [x[2], y[2], z[2], o[2]], [0.0, 0.0, 0.0, 1.0]])


def _vec(v) -> tuple:
    return tuple(np.asarray(v, dtype=float).reshape(3).tolist())


class DHPrefix:
    """:func:`dh_from_axes` one axis at a time: the D-H frames of a chain's first axes.

    The parameters of joint i need axes i and i + 1 (the last joint's need the tool), so a
    prefix of k axes holds frames 0..k-1 and the parameters of joints 1..k-1; :meth:`extend`
    adds axes (a new prefix; this one is unchanged, so chains sharing their first axes share
    the work: :func:`modarm.assembly.to_dh.walk_dh` keeps one per prefix of modules) and
    :meth:`close` ends the chain at its tool. ``DHPrefix.start(base).extend(axes).close(tool)``
    is :func:`dh_from_axes`.
    """

    __slots__ = ("base", "rounding", "n", "O", "x", "z", "params", "frames")

    def __init__(self, base, rounding, n, O, x, z, params, frames):
        self.base, self.rounding, self.n = base, rounding, n
        self.O, self.x, self.z = O, x, z     # frame n-1's origin and axes, 3-tuples
        self.params = params     # tuple of (d, a, alpha, theta_offset), one per joint done
        self.frames = frames     # tuple of the D-H frames placed (0..n-1), 4x4 arrays

    @classmethod
    def start(cls, world_T_base, rounding=clean) -> DHPrefix:
        """No axis yet: the chain's base frame and the rounding of its parameters."""
        return cls(np.asarray(world_T_base, dtype=float), rounding, 0, None, None, None, (), ())

    def extend(self, axes, checked: bool = False) -> DHPrefix:
        """This prefix followed by ``axes`` (a sequence of (point, unit direction));
        ``checked``: the directions are known to be unit ones."""
        n, O, x, z = self.n, self.O, self.x, self.z
        params, frames = list(self.params), list(self.frames)
        for p, zn in axes:
            if not checked:
                _check_unit(n, zn)
            p, zn = _vec(p), _vec(zn)
            if n == 0:  # frame 0: z along axis 1, origin at the foot of the base origin,
                base = self.base  # x from the base x
                z = zn
                O = _axpy(p, _dot(_sub(_vec(base[:3, 3]), p), z), z)
                bx = _vec(base[:3, 0])
                x = _axpy(bx, -_dot(bx, z), z)
                if _vnorm(x) < 1e-6:
                    by = _vec(base[:3, 1])
                    x = _axpy(by, -_dot(by, z), z)
                x = _scale(x, _vnorm(x))
                frames.append(_frame(x, z, O))
            else:
                cr = _xcross(z, zn)
                if _vnorm(cr) < PARALLEL_EPS:  # parallel: normal through the next point
                    c_next = p
                    c = _axpy(O, _dot(_sub(p, O), z), z)
                else:  # closest points of the two axis lines
                    w0 = _sub(O, p)
                    bb = _dot(z, zn)
                    dd, ee = _dot(z, w0), _dot(zn, w0)
                    den = 1.0 - bb * bb
                    c = _axpy(O, (bb * ee - dd) / den, z)
                    c_next = _axpy(p, (ee - bb * dd) / den, zn)
                O, x, z = self._step(O, x, z, zn, cr, c, c_next, params, frames)
            n += 1
        return DHPrefix(self.base, self.rounding, n, O, x, z, tuple(params), tuple(frames))

    def _step(self, O, x, z, zn, cr, c, c_next, params, frames):
        """Joint ``len(params)``'s parameters and the next frame, from the foot ``c`` of the
        common normal on this axis and ``c_next`` on the next one (appended in place)."""
        rounding = self.rounding
        v = _sub(c_next, c)
        ai = _vnorm(v)
        if ai > PARALLEL_EPS:
            xn = _scale(v, ai)
        elif _vnorm(cr) > PARALLEL_EPS:
            xn = _scale(cr, _vnorm(cr))
        else:
            xn = x
            ai = 0.0
        al = math.atan2(_dot(_xcross(z, zn), xn), _dot(z, zn))
        if abs(abs(al) - math.pi) < 1e-12:
            al = math.pi
        th = math.atan2(_dot(_xcross(x, xn), z), _dot(x, xn))
        params.append((rounding(_dot(_sub(c, O), z)), rounding(ai), rounding(al), rounding(th)))
        # the frame origin sits exactly c + a x (== c_next up to rounding)
        O = _axpy(c, ai, xn)
        frames.append(_frame(xn, zn, O))
        return O, xn, zn

    def close(self, world_T_tool, *, prismatic=None, q_min=None, q_max=None,
              name: str = "") -> tuple[DHChain, np.ndarray]:
        """The chain ending at ``world_T_tool``: ``(chain, frames)`` as :func:`dh_from_axes`."""
        if self.n == 0:
            raise ValueError("a chain needs at least one joint")
        T_end = np.asarray(world_T_tool, dtype=float)
        params, frames = list(self.params), list(self.frames)
        # last frame: at the foot of the tool point on the last axis
        O, x, z = self.O, self.x, self.z
        c_next = _vec(T_end[:3, 3])
        c = _axpy(O, _dot(_sub(c_next, O), z), z)
        self._step(O, x, z, z, (0.0, 0.0, 0.0), c, c_next, params, frames)
        n_T_tool = np.linalg.inv(frames[-1]) @ T_end
        n_T_tool[np.abs(n_T_tool) < 1e-12] = 0.0
        d, a, alpha, off = (list(col) for col in zip(*params))
        chain = DHChain(d=d, a=a, alpha=alpha, theta_offset=off, q_min=q_min, q_max=q_max,
                        world_T_base=frames[0], n_T_tool=n_T_tool, prismatic=prismatic,
                        name=name)
        return chain, np.stack(frames)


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
