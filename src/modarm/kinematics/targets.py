"""Targets: task points and poses as the world poses (..., 4, 4) that IK and the kernels take.

The one place where a task space's target format becomes the 4 x 4 pose the IK kernels
match on the space's rows (:data:`modarm.kinematics.jacobian.SPACE_ROWS`):

==================  ============================================  =================================
space               target                                        pose
==================  ============================================  =================================
"pose"              (..., 4, 4) world poses of the tool           as given
"planar-pose"       (..., 4, 4), or (..., 3) rows ``(x, y, h)``   ``Rz(h)`` at (x, y, 0)
"position"          (..., 3)                                      identity rotation at the point
"planar-position"   (..., 2) or (..., 3)                          identity rotation at the point
==================  ============================================  =================================

Headings ``h`` are radians. Only the rows a space matches matter to the IK; the rest of the
pose is filled so that every target is a valid rigid transform.
"""

from __future__ import annotations

import numpy as np

from modarm.errors import RequestError

SPACES = ("position", "pose", "planar-position", "planar-pose")


def as_targets(target, space: str) -> np.ndarray:
    """Targets of a task space as world poses, shape ``(..., 4, 4)`` (see the module table).

    Parameters
    ----------
    target : array_like
    space : {"pose", "position", "planar-position", "planar-pose"}

    Returns
    -------
    ndarray, shape (..., 4, 4)
        A new array (float64).

    Raises
    ------
    RequestError
        Unknown space or a shape the space does not take.
    """
    if space not in SPACES:
        raise RequestError(f"unknown task space {space!r}; expected one of {', '.join(SPACES)}")
    t = np.asarray(target, dtype=float)
    if space in ("pose", "planar-pose") and t.ndim >= 2 and t.shape[-2:] == (4, 4):
        return np.array(t)
    if space == "pose":
        raise RequestError(f"target for space 'pose' must have shape (..., 4, 4), "
                           f"got shape {t.shape}")
    if space == "planar-pose":
        if t.ndim < 1 or t.shape[-1] != 3:
            raise RequestError(f"target for space 'planar-pose' must have shape (..., 4, 4) or "
                               f"(..., 3) rows (x, y, heading), got shape {t.shape}")
        return planar_poses(t[..., :2], t[..., 2])
    want = (2, 3) if space == "planar-position" else (3,)
    if t.ndim < 1 or t.shape[-1] not in want:
        shape = "(..., 2) or (..., 3)" if space == "planar-position" else "(..., 3)"
        raise RequestError(f"target for space {space!r} must have shape {shape}, "
                           f"got shape {t.shape}")
    T = np.zeros(t.shape[:-1] + (4, 4))
    T[..., :, :] = np.eye(4)
    T[..., : t.shape[-1], 3] = t
    return T


def planar_poses(xy, heading) -> np.ndarray:
    """Poses ``Rz(heading)`` at ``(x, y, 0)``: (..., 2), (...) -> (..., 4, 4)."""
    xy = np.asarray(xy, dtype=float)
    h = np.asarray(heading, dtype=float)
    c, s = np.cos(h), np.sin(h)
    T = np.zeros(np.broadcast_shapes(xy.shape[:-1], h.shape) + (4, 4))
    T[..., :, :] = np.eye(4)
    T[..., 0, 0], T[..., 0, 1], T[..., 1, 0], T[..., 1, 1] = c, -s, s, c
    T[..., :2, 3] = xy
    return T


def stack_poses(poses) -> np.ndarray:
    """A sequence of world poses (each (4, 4), e.g. task points' ``world_T_point``) as one
    C-contiguous array (K, 4, 4)."""
    P = np.ascontiguousarray(np.stack([np.asarray(p, dtype=float) for p in poses]))
    if P.ndim != 3 or P.shape[1:] != (4, 4):
        raise RequestError(f"expected poses of shape (4, 4), got an array of shape {P.shape}")
    return P
