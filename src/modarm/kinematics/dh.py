"""The D-H chain: one immutable value for every serial manipulator in modarm.

Convention (standard, distal Denavit-Hartenberg, as in the paper's Tables 2-4)::

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)
    revolute joint i:   theta_i = q_i + theta_offset_i,  d_i fixed
    prismatic joint i:  theta_i = theta_offset_i,        d_i + q_i
    world_T_tool(q) = world_T_base @ A_1 @ ... @ A_n @ n_T_tool

``q_i`` is the module joint value (an angle in radians for a revolute joint, a length in the
task's unit for a prismatic one), bounded by ``q_min..q_max``. Joint i (0-based) turns about,
or slides along, the z axis of frame i (frame 0 is ``world_T_base``).

Locked joints (a k-reduced order derivative, paper Sec. 3) are part of the value: a locked
joint keeps its frozen angle ``locked_q`` and is not a degree of freedom. Every kinematic
function takes ``q`` over the *free* joints only, shape ``(..., chain.dof)``; use
:meth:`DHChain.full_q` to see all ``n`` angles.

The numba kernels see a chain as one :class:`~modarm.kinematics.model.KernelModel`
(:meth:`DHChain.kernel_model`, built once per chain and cached on it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _ro(x, shape=None, dtype=float):
    a = np.array(x, dtype=dtype)
    if shape is not None:
        a = a.reshape(shape)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class DHChain:
    """A serial chain of revolute and prismatic joints in standard D-H parameters.

    Parameters
    ----------
    d, a, alpha, theta_offset : array_like, shape (n,)
        D-H parameters; angles in radians.
    q_min, q_max : array_like, shape (n,)
        Joint limits of the module joint angle q, radians (``-inf``/``inf`` for none).
    world_T_base : array_like, shape (4, 4)
        Frame 0 in the world.
    n_T_tool : array_like, shape (4, 4)
        The tool frame in frame n.
    locked : array_like of bool, shape (n,)
        Joints frozen at ``locked_q`` (not degrees of freedom).
    locked_q : array_like, shape (n,)
        Frozen joint values (ignored where not locked).
    prismatic : array_like of bool, shape (n,)
        Prismatic joints (q adds to ``d``); the others are revolute (q adds to theta).
    """

    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    theta_offset: np.ndarray
    q_min: np.ndarray = None
    q_max: np.ndarray = None
    world_T_base: np.ndarray = None
    n_T_tool: np.ndarray = None
    locked: np.ndarray = None
    locked_q: np.ndarray = None
    prismatic: np.ndarray = None
    name: str = field(default="", compare=False)

    def __post_init__(self):
        n = len(np.atleast_1d(self.d))
        set_ = object.__setattr__
        set_(self, "d", _ro(self.d, (n,)))
        for key in ("a", "alpha", "theta_offset"):
            set_(self, key, _ro(getattr(self, key), (n,)))
        set_(self, "q_min", _ro(np.full(n, -np.inf) if self.q_min is None else self.q_min, (n,)))
        set_(self, "q_max", _ro(np.full(n, np.inf) if self.q_max is None else self.q_max, (n,)))
        for key in ("world_T_base", "n_T_tool"):
            v = getattr(self, key)
            set_(self, key, _ro(np.eye(4) if v is None else v, (4, 4)))
        set_(self, "locked", _ro(np.zeros(n, bool) if self.locked is None else self.locked,
                                 (n,), bool))
        set_(self, "locked_q", _ro(np.zeros(n) if self.locked_q is None else self.locked_q, (n,)))
        set_(self, "prismatic", _ro(np.zeros(n, bool) if self.prismatic is None
                                    else self.prismatic, (n,), bool))

    # -- sizes ---------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints, locked ones included."""
        return self.d.shape[0]

    @property
    def dof(self) -> int:
        """Number of free joints (degrees of freedom)."""
        return int(self.n - self.locked.sum())

    @property
    def free(self) -> np.ndarray:
        """Indices of the free joints, shape (dof,)."""
        return np.flatnonzero(~self.locked)

    @property
    def free_q_min(self) -> np.ndarray:
        """Lower limits of the free joints, shape (dof,)."""
        return self.q_min[~self.locked]

    @property
    def free_q_max(self) -> np.ndarray:
        """Upper limits of the free joints, shape (dof,)."""
        return self.q_max[~self.locked]

    def full_q(self, q) -> np.ndarray:
        """All n joint angles from the free ones: (..., dof) -> (..., n)."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.dof:
            raise ValueError(f"q has {q.shape[-1]} angles, the chain has {self.dof} free joints")
        out = np.broadcast_to(self.locked_q, q.shape[:-1] + (self.n,)).copy()
        out[..., ~self.locked] = q
        return out

    # -- variants (pure) -----------------------------------------------------------------
    def lock(self, joints, angles) -> DHChain:
        """A reduced-order chain with ``joints`` (indices into all n) frozen at ``angles``.

        Joints already locked stay locked. Angles are module joint angles in radians.
        """
        joints = np.atleast_1d(np.asarray(joints, dtype=int))
        angles = np.broadcast_to(np.asarray(angles, dtype=float), joints.shape)
        locked = self.locked.copy()
        locked_q = self.locked_q.copy()
        if np.any(locked[joints]):
            raise ValueError(f"joint(s) {joints[locked[joints]].tolist()} already locked")
        locked[joints] = True
        locked_q[joints] = angles
        return self.replace(locked=locked, locked_q=locked_q)

    def replace(self, **changes) -> DHChain:
        """A copy with some fields changed."""
        kw = {k: getattr(self, k) for k in _FIELDS + ("name",)}
        kw.update(changes)
        return DHChain(**kw)

    @property
    def has_prismatic(self) -> bool:
        """Any joint is prismatic."""
        return bool(self.prismatic.any())

    def without_limits(self) -> DHChain:
        """The same chain without revolute joint limits (the paper's fault tolerance theory).

        A prismatic joint keeps its stroke: its range is not periodic, so "any value" has no
        meaning without one (frozen values are sampled over it, random starts drawn in it).
        """
        return self.replace(q_min=np.where(self.prismatic, self.q_min, -np.inf),
                            q_max=np.where(self.prismatic, self.q_max, np.inf))

    def kernel_model(self, limits: bool = True):
        """The chain as one :class:`~modarm.kinematics.model.KernelModel` for the numba
        kernels (built once per chain and flag, then cached on this immutable value).

        ``limits=False`` gives ``-inf``/``inf`` limits (IK without limits)."""
        cache = self.__dict__.setdefault("_kernel_models", {})
        key = bool(limits)
        if key not in cache:
            from modarm.kinematics.model import build

            cache[key] = build(self, key)
        return cache[key]

    def params(self) -> np.ndarray:
        """Packed parameters ``[d, a, alpha, theta_offset]``, shape (n, 4), for the kernels."""
        return np.ascontiguousarray(np.stack([self.d, self.a, self.alpha, self.theta_offset], 1))

    def __eq__(self, other):
        if not isinstance(other, DHChain):
            return NotImplemented
        return all(np.array_equal(getattr(self, k), getattr(other, k)) for k in _FIELDS)

    __hash__ = None

    def __repr__(self):
        kinds = "".join("P" if p else "R" for p in self.prismatic)
        return (f"DHChain(n={self.n}, dof={self.dof}, joints={kinds}, d={self.d.tolist()}, "
                f"a={self.a.tolist()}, alpha_deg={np.degrees(self.alpha).round(6).tolist()})")


#: the value fields of a DHChain (``name`` is a label, not part of the value)
_FIELDS = ("d", "a", "alpha", "theta_offset", "q_min", "q_max", "world_T_base", "n_T_tool",
           "locked", "locked_q", "prismatic")


def dh_matrix(theta, d, a, alpha):
    """Standard D-H link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``, batched: (...,) -> (..., 4, 4)."""
    theta, d, a, alpha = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (theta, d, a, alpha)))
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st * ca
    T[..., 0, 2] = st * sa
    T[..., 0, 3] = a * ct
    T[..., 1, 0] = st
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -ct * sa
    T[..., 1, 3] = a * st
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T
