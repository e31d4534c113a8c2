"""Pose tolerances as CoBRA defines them: a box in projection space.

A tolerated pose is a nominal pose ``D`` (4x4, world) and a list of bounds, each a projection
with ``[lo, hi]`` and the frame it is measured in. A real pose ``T`` is within the tolerance
when **every** bound holds. The deviation is ``delta = D^-1 T`` (the real pose in the nominal
frame); a bound measured in another frame ``F`` sees it with axes turned to ``F``'s::

    nominal   delta_F = delta
    world     delta_F = R_D delta R_D^T            (translation = p_T - p_D in world axes)
    frame F   delta_F = R_F^T R_D delta R_D^T R_F  (R_F the world rotation of a named frame)

The projections (timor-python 1.1.1 ``Transformation.projection``; angles in radians):

=============  ======================================================================
``x y z``      the translation t of delta_F
``r_cyl``      ``sqrt(t_x^2 + t_y^2)``
``phi_cyl``    ``+-arccos(t_x / r_cyl)`` (sign of t_y, + for t_y = 0), 0 at r_cyl = 0
``r_sph``      ``|t|``
``theta``      ``arccos(t_z / r_sph)``, 0 at the origin
``phi_sph``    ``atan2(t_y, t_x)`` (+pi for t_y = 0, t_x < 0), 0 on the z axis
``N_x N_y N_z``  the rotation vector (axis times angle, angle in [0, pi]) of delta_F
``Theta_R``    the rotation angle of delta_F, in [0, pi]
=============  ======================================================================

timor accepts ``lo - 1e-12 <= value <= hi + 1e-12``; :func:`within` is exact (no slack), so
a pose modarm accepts is one timor accepts. :func:`tolerance_excess` is the amount by which
a pose misses the box: ``sum over bounds of max(0, lo - v, v - hi)``, angle projections
times a characteristic length, zero exactly when :func:`within`. It is the NumPy reference
of the design penalty's reach term (DESIGN.md's ``P_reach`` is the case ``r_sph`` +
``Theta_R``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: projection name -> (kind, lowest allowed lo, highest allowed hi); kind is "length" or "angle"
PROJECTIONS: dict[str, tuple[str, float, float]] = {
    "x": ("length", -math.inf, math.inf),
    "y": ("length", -math.inf, math.inf),
    "z": ("length", -math.inf, math.inf),
    "r_cyl": ("length", 0.0, math.inf),
    "phi_cyl": ("angle", -math.pi, math.pi),
    "r_sph": ("length", 0.0, math.inf),
    "theta": ("angle", 0.0, math.pi),
    "phi_sph": ("angle", -math.pi, math.pi),
    "N_x": ("angle", -math.pi, math.pi),
    "N_y": ("angle", -math.pi, math.pi),
    "N_z": ("angle", -math.pi, math.pi),
    "Theta_R": ("angle", 0.0, math.pi),
}
#: the order of :data:`PROJECTIONS` (column order of :func:`projections`)
PROJECTION_NAMES: tuple[str, ...] = tuple(PROJECTIONS)
#: frames a bound may name besides a frame of the task's frame tree
SPECIAL_FRAMES = ("nominal", "world")
#: projections that constrain the position (rows 0-2 of a pose error) and the orientation
POSITION_PROJECTIONS = ("x", "y", "z", "r_cyl", "phi_cyl", "r_sph", "theta", "phi_sph")
ROTATION_PROJECTIONS = ("N_x", "N_y", "N_z", "Theta_R")


@dataclass(frozen=True)
class ToleranceBound:
    """One bound of a tolerated pose: ``lo <= projection(delta in frame) <= hi``.

    Parameters
    ----------
    projection : str
        One of :data:`PROJECTION_NAMES`.
    lo, hi : float
        Bounds in length units (length projections) or radians (angle projections).
    frame : str
        ``"nominal"`` (default), ``"world"`` or the ID of a frame of the task.
    """

    projection: str
    lo: float
    hi: float
    frame: str = "nominal"

    def problem(self) -> str | None:
        """What makes this bound invalid (timor refuses the same), or None."""
        if self.projection not in PROJECTIONS:
            return (f"expected a projection ({', '.join(PROJECTION_NAMES)}), got "
                    f"{self.projection!r}")
        if not isinstance(self.frame, str) or not self.frame:
            return f"expected a frame name, got {self.frame!r}"
        _, lo_min, hi_max = PROJECTIONS[self.projection]
        for v in (self.lo, self.hi):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                return f"expected numbers [lo, hi], got [{self.lo!r}, {self.hi!r}]"
        if self.lo > self.hi:
            return f"expected lo <= hi, got [{self.lo!r}, {self.hi!r}]"
        if self.lo < lo_min or self.hi > hi_max:
            return (f"expected bounds within [{lo_min:g}, {hi_max:g}] for {self.projection}, "
                    f"got [{self.lo!r}, {self.hi!r}]")
        return None

    @property
    def kind(self) -> str:
        """``"length"`` or ``"angle"``."""
        return PROJECTIONS[self.projection][0]


@dataclass(frozen=True)
class PoseTolerance:
    """Bounds that must all hold (``()``: any pose is within the tolerance)."""

    bounds: tuple[ToleranceBound, ...] = ()

    @classmethod
    def spherical(cls, position: float, angle: float) -> PoseTolerance:
        """DESIGN.md's default form: ``r_sph in [0, position]``, ``Theta_R in [0, angle]``."""
        return cls((ToleranceBound("r_sph", 0.0, float(position)),
                    ToleranceBound("Theta_R", 0.0, float(angle))))

    @property
    def frames(self) -> tuple[str, ...]:
        """The frames named by the bounds (each once, in order)."""
        return tuple(dict.fromkeys(b.frame for b in self.bounds))

    @property
    def constrains_position(self) -> bool:
        """Some bound constrains the position."""
        return any(b.projection in POSITION_PROJECTIONS for b in self.bounds)

    @property
    def constrains_rotation(self) -> bool:
        """Some bound constrains the orientation."""
        return any(b.projection in ROTATION_PROJECTIONS for b in self.bounds)


# ----------------------------------------------------------------------------- projections


def _rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (axis * angle, angle in [0, pi]) of rotation matrices (..., 3, 3)."""
    from scipy.spatial.transform import Rotation

    flat = np.ascontiguousarray(R, dtype=float).reshape(-1, 3, 3)
    v = Rotation.from_matrix(flat).as_rotvec()
    return v.reshape(R.shape[:-2] + (3,))


def frame_delta(T_real, T_nominal, frame_R=None) -> tuple[np.ndarray, np.ndarray]:
    """The deviation of real poses from nominal poses, with axes in a bound's frame.

    Parameters
    ----------
    T_real, T_nominal : array_like, shape (..., 4, 4)
    frame_R : None, "world" or array_like, shape (3, 3)
        None: the nominal frame; ``"world"``: world axes; a matrix: the world rotation of a
        named frame.

    Returns
    -------
    R, t : ndarray, shapes (..., 3, 3) and (..., 3)
        Rotation and translation of ``delta_F``.
    """
    Tr = np.asarray(T_real, dtype=float)
    Tn = np.asarray(T_nominal, dtype=float)
    Rn = Tn[..., :3, :3]
    RnT = np.swapaxes(Rn, -1, -2)
    R = RnT @ Tr[..., :3, :3]
    t = np.einsum("...ij,...j->...i", RnT, Tr[..., :3, 3] - Tn[..., :3, 3])
    if frame_R is None:
        return R, t
    # world axes: R_D delta R_D^T; a named frame F: R_F^T (that) R_F
    R = Rn @ R @ RnT
    t = np.einsum("...ij,...j->...i", Rn, t)
    if isinstance(frame_R, str):
        if frame_R != "world":
            raise ValueError(f"frame_R: expected None, 'world' or a 3x3 rotation, got {frame_R!r}")
        return R, t
    F = np.asarray(frame_R, dtype=float)
    return F.T @ R @ F, t @ F


def projections(R, t) -> np.ndarray:
    """Every projection of deviations ``(R, t)`` (..., 3, 3), (..., 3) -> (..., 12).

    Columns in the order of :data:`PROJECTION_NAMES` (see the module docstring).
    """
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    x, y, z = t[..., 0], t[..., 1] + 0.0, t[..., 2]   # + 0.0: -0.0 counts as t_y >= 0
    r_cyl = np.hypot(x, y)
    with np.errstate(invalid="ignore", divide="ignore"):
        phi_cyl = np.where(r_cyl > 0, np.arccos(np.clip(x / np.where(r_cyl > 0, r_cyl, 1.0),
                                                         -1.0, 1.0)), 0.0)
        phi_cyl = np.where(y >= 0, phi_cyl, -phi_cyl)
        r_sph = np.sqrt(x * x + y * y + z * z)
        theta = np.where(r_sph > 0, np.arccos(np.clip(z / np.where(r_sph > 0, r_sph, 1.0),
                                                       -1.0, 1.0)), 0.0)
        phi_sph = np.where(r_sph > 0, np.arctan2(y, x), 0.0)
    v = _rotvec(R)
    angle = np.linalg.norm(v, axis=-1)
    return np.stack([x, y, z, r_cyl, phi_cyl, r_sph, theta, phi_sph,
                     v[..., 0], v[..., 1], v[..., 2], angle], axis=-1)


def _frame_rotation(name: str, frames: dict | None):
    if name == "nominal":
        return None
    if name == "world":
        return "world"
    if frames is None or name not in frames:
        raise KeyError(f"tolerance frame {name!r} is not a frame of the task")
    return np.asarray(frames[name], dtype=float)[:3, :3]


def bound_values(T_real, T_nominal, tolerance: PoseTolerance, frames=None) -> np.ndarray:
    """The value of each bound's projection: (..., 4, 4) -> (..., len(bounds)).

    ``frames`` maps a named frame to its world pose (4x4); only needed for bounds that name
    one (see :meth:`modarm.task.model.Task.frame_poses`).
    """
    Tr = np.asarray(T_real, dtype=float)
    shape = np.broadcast_shapes(Tr.shape[:-2], np.asarray(T_nominal).shape[:-2])
    out = np.empty(shape + (len(tolerance.bounds),))
    cache = {}
    for i, b in enumerate(tolerance.bounds):
        if b.frame not in cache:
            cache[b.frame] = projections(*frame_delta(Tr, T_nominal,
                                                      _frame_rotation(b.frame, frames)))
        out[..., i] = cache[b.frame][..., PROJECTION_NAMES.index(b.projection)]
    return out


def tolerance_excess(T_real, T_nominal, tolerance: PoseTolerance, char_length: float = 1.0,
                     frames=None) -> np.ndarray:
    """How far real poses miss the tolerance box: zero exactly when every bound holds.

    ``sum over bounds of max(0, lo - v, v - hi)``, with angle projections (radians) times
    ``char_length`` so that the sum is a length.

    Parameters
    ----------
    T_real, T_nominal : array_like, shape (..., 4, 4)
    tolerance : PoseTolerance
    char_length : float
    frames : mapping of str to (4, 4), optional
        World poses of the named frames the bounds refer to.

    Returns
    -------
    ndarray, shape (...)
    """
    v = bound_values(T_real, T_nominal, tolerance, frames)
    if not tolerance.bounds:
        return np.zeros(v.shape[:-1])
    lo = np.array([b.lo for b in tolerance.bounds])
    hi = np.array([b.hi for b in tolerance.bounds])
    w = np.array([1.0 if b.kind == "length" else float(char_length) for b in tolerance.bounds])
    ex = np.maximum(0.0, np.maximum(lo - v, v - hi))
    return (ex * w).sum(-1)


def within(T_real, T_nominal, tolerance: PoseTolerance, frames=None) -> np.ndarray:
    """Every bound holds (exactly, no slack): (..., 4, 4) -> (...) bool."""
    v = bound_values(T_real, T_nominal, tolerance, frames)
    lo = np.array([b.lo for b in tolerance.bounds])
    hi = np.array([b.hi for b in tolerance.bounds])
    return np.all((v >= lo) & (v <= hi), axis=-1)


__all__ = ["POSITION_PROJECTIONS", "PROJECTIONS", "PROJECTION_NAMES", "ROTATION_PROJECTIONS",
           "SPECIAL_FRAMES", "PoseTolerance", "ToleranceBound", "bound_values", "frame_delta",
           "projections", "tolerance_excess", "within"]
