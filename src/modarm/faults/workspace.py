"""The fault tolerant workspace (paper Secs. 3, 4.2, 4.5): cross-sections and boundaries.

:func:`ftws_grid` classifies a ``grid x grid`` sample of a plane cross-section with
ft-check's machinery (:func:`modarm.faults.ftcheck.check_points`, which decides single
targets), or with the planar closed form where one is exact (planar positional revolute
chains without limits, :mod:`modarm.faults.planar`). "Not reachable" from a finite
multi-start is the hard case near a boundary (a miss of 1e-3 is "outside" only at IK
tolerance); the grid therefore reports a grid-resolution signed margin to the traced boundary
for every sample. :func:`critical_values` samples the images of singular postures (Sec. 4.2,
Fig. 8), :func:`ray_boundary` bisects the boundary along rays (Sec. 4.5).

Structure used: a chain whose first joint turns about the base z axis (revolute, no limit) has
an FTWS symmetric about that axis (a free first joint spins every ROD's workspace, and a
frozen one is intersected over all its angles), so an x-z cross-section with x >= 0
determines it (``FTWSGrid.axisymmetric``).

The names of :mod:`modarm.faults.ftcheck` (``check_points``, ``FaultCheck``,
``targets_4x4``, ...) and the planar ROD test of :mod:`modarm.faults.planar`
(``planar_rod_reaches``, ``planar_failing``) are importable from here too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from modarm.errors import RequestError
from modarm.faults import planar as P
from modarm.faults.ftcheck import (  # noqa: F401 (this module's interface since the split)
    SPACES,
    FaultCheck,
    _reach,
    _Solver,
    check_points,
    default_n_angles,
    is_axisymmetric,
    targets_4x4,
)
from modarm.faults.planar import planar_failing, planar_rod_reaches  # noqa: F401
from modarm.faults.robots import is_planar, robot_space_default
from modarm.faults.rod import check_order
from modarm.geometry.rotations import rot_xyz
from modarm.kinematics.dh import DHChain
from modarm.kinematics.ik import random_q
from modarm.kinematics.jacobian import space_rows
from modarm.kinematics.manipulability import sigma_min

PLANES = {"xz": (0, 2, 1), "xy": (0, 1, 2), "yz": (1, 2, 0)}


@dataclass(frozen=True)
class FTWSGrid:
    """A sampled FTWS cross-section.

    Attributes
    ----------
    plane : str
        "xz", "xy" or "yz" (world axes; the third coordinate is ``offset``).
    u, v : ndarray, shape (Nu,), (Nv,)
        Sample coordinates along the plane's first and second axis.
    points : ndarray, shape (Nv, Nu, 3)
        World positions.
    fault_tolerant : ndarray of bool, shape (Nv, Nu)
    failing_joints : ndarray of int, shape (Nv, Nu, k)
    failing_angles : ndarray, shape (Nv, Nu, k)
        Radians; nan / -1 inside.
    margin : ndarray, shape (Nv, Nu)
        Signed distance to the boundary, > 0 inside: exact for the planar closed form,
        else to the traced boundary (midpoints between unlike neighbours; grid resolution).
    boundary : ndarray, shape (B, 2)
        Traced boundary points (u, v).
    annulus : tuple or None
        ``(R_min, R_max)`` when the planar closed form applies and is one annulus.
    axisymmetric : bool
        The FTWS is symmetric about the base z axis (then this x-z half-section with
        ``u = x >= 0`` determines it).
    method : str
        "closed-form" or "numeric".
    settings : dict
    certificate : GridCertificate or None
        With ``certify`` (numeric grids): each cell's certified / sampled / fails status and
        certified margin (:func:`certify_cells`).
    """

    plane: str
    u: np.ndarray
    v: np.ndarray
    points: np.ndarray
    fault_tolerant: np.ndarray
    failing_joints: np.ndarray
    failing_angles: np.ndarray
    margin: np.ndarray
    boundary: np.ndarray
    annulus: tuple | None
    axisymmetric: bool
    method: str
    settings: dict = field(default_factory=dict)
    certificate: GridCertificate | None = None


#: a cell's certificate status: outside (the sampled check already failed it), certified for
#: every frozen value, fault tolerant at the samples only, or failing between the samples
OUTSIDE, CERT_CERTIFIED, CERT_SAMPLED, CERT_FAILS = -1, 0, 1, 2
STATUS_NAMES = {OUTSIDE: None, CERT_CERTIFIED: "certified", CERT_SAMPLED: "sampled",
                CERT_FAILS: "fails"}


@dataclass(frozen=True)
class GridCertificate:
    """The certification of an FTWS grid's sampled fault tolerant cells
    (:mod:`modarm.faults.certify`, order 1).

    A cell is all its targets (one for positions, ``orientations`` for poses): certified when
    every one is, fails when one has a frozen value without ROD posture (between the
    samples: the cell is then outside the grid's FTWS), else sampled.

    Attributes
    ----------
    status : ndarray of int, shape (Nv, Nu)
        :data:`OUTSIDE` (-1), :data:`CERT_CERTIFIED` (0), :data:`CERT_SAMPLED` (1) or
        :data:`CERT_FAILS` (2).
    margin : ndarray, shape (Nv, Nu)
        Certified sigma margin (the smallest over the cell's targets of the lower bound, over
        every frozen value, of the ROD Jacobian's smallest singular value); nan unless
        certified.
    verdicts : tuple of str, length Nv * Nu
        Per cell (row-major), the first verdict that is not "certified" among its targets
        (:meth:`modarm.faults.certify.Certification.verdict`); "" when certified or outside.
    settings : dict
        The certificate's settings (order, Lipschitz constant, floor, ...); ``physical``
        (the task's world, checked at the samples only) and ``reach_certified`` (cells whose
        reach is proved) in a task's world.
    """

    status: np.ndarray
    margin: np.ndarray
    verdicts: tuple
    settings: dict = field(default_factory=dict)

    @property
    def n_checked(self) -> int:
        """Cells the sampled check called fault tolerant (all were certified or tried)."""
        return int(np.sum(self.status != OUTSIDE))

    @property
    def n_certified(self) -> int:
        return int(np.sum(self.status == CERT_CERTIFIED))

    @property
    def n_sampled(self) -> int:
        return int(np.sum(self.status == CERT_SAMPLED))

    @property
    def n_failed(self) -> int:
        return int(np.sum(self.status == CERT_FAILS))

    def summary(self) -> str:
        """``"certified for every frozen value: N of M fault tolerant cells; K sampled, not
        certified; F fail between samples"`` (M: the cells the sampling calls fault
        tolerant; in a task's world, what of it is proved)."""
        world = self.settings.get("physical")
        tail = f"; {self.n_failed} fail between samples"
        if world:
            return (f"reach certified for every frozen value: "
                    f"{self.settings.get('reach_certified', 0)} of {self.n_checked} fault "
                    f"tolerant cells; {world}: checked at the sampled values only{tail}")
        return (f"certified for every frozen value: {self.n_certified} of {self.n_checked} "
                f"fault tolerant cells; {self.n_sampled} sampled, not certified{tail}")


def reach_bound(chain: DHChain) -> float:
    """An upper bound of the distance from the base origin to the tool point (a prismatic
    joint counted at the end of its stroke farther from zero; ``inf`` without one)."""
    d = np.asarray(chain.d, dtype=float)
    pr = chain.prismatic
    if pr.any():
        with np.errstate(invalid="ignore"):
            ext = np.maximum(np.abs(chain.d + chain.q_min), np.abs(chain.d + chain.q_max))
        d = np.where(pr, ext, d)
    return float(np.sum(np.hypot(chain.a, d)) + np.linalg.norm(chain.n_T_tool[:3, 3]))


def planar_lengths(chain: DHChain) -> np.ndarray | None:
    """Effective link lengths when a planar closed form applies (planar, revolute, no locked
    joints), the tool offset folded into the last link; else None."""
    if not is_planar(chain) or chain.locked.any() or chain.has_prismatic:
        return None
    lengths = np.array(chain.a, dtype=float)
    t = chain.n_T_tool[:2, 3]
    lengths[-1] = float(np.hypot(lengths[-1] + t[0], t[1]))
    return lengths


def trace_boundary(u, v, inside) -> np.ndarray:
    """Midpoints between horizontally or vertically adjacent samples of unlike class.

    Parameters
    ----------
    u, v : ndarray, shape (Nu,), (Nv,)
    inside : ndarray of bool, shape (Nv, Nu)

    Returns
    -------
    ndarray, shape (B, 2)
    """
    U, V = np.meshgrid(u, v)
    pts = []
    dh = inside[:, 1:] != inside[:, :-1]
    pts.append(np.stack([(U[:, 1:] + U[:, :-1])[dh] / 2, V[:, 1:][dh]], -1))
    dv = inside[1:, :] != inside[:-1, :]
    pts.append(np.stack([U[1:, :][dv], (V[1:, :] + V[:-1, :])[dv] / 2], -1))
    return np.concatenate(pts, 0) if pts else np.zeros((0, 2))


def _grid_margin(u, v, inside, boundary) -> np.ndarray:
    """Distance from every sample to the nearest traced boundary point, signed (> 0 inside).

    Brute force in chunks of samples (``sqrt(du^2 + dv^2)``, the minimum over the boundary):
    a grid's boundary has a few hundred points, so this is milliseconds, and it spares the
    first grid of a process importing ``scipy.spatial`` (a third of a second) for a k-d tree.
    """
    if boundary.shape[0] == 0:
        return np.where(inside, np.inf, -np.inf)
    U, V = np.meshgrid(u, v)
    pu = U.ravel()
    pv = V.ravel()
    bu = boundary[:, 0]
    bv = boundary[:, 1]
    d = np.empty(pu.size)
    chunk = max(1, 2_000_000 // boundary.shape[0])
    for i in range(0, pu.size, chunk):
        du = pu[i:i + chunk, None] - bu[None, :]
        dv = pv[i:i + chunk, None] - bv[None, :]
        d[i:i + chunk] = np.sqrt(np.min(du * du + dv * dv, axis=1))
    d = d.reshape(U.shape)
    return np.where(inside, d, -d)


def ftws_grid(chain: DHChain, order: int = 1, *, plane: str = "xz", grid: int = 101,
              bounds=None, offset: float = 0.0, space: str | None = None,
              joint_limits: bool = False, method: str = "auto", n_orientations: int = 8,
              rng: np.random.Generator | int | None = 0, certify: bool = False,
              progress=None, **check_kw) -> FTWSGrid:
    """Classify a ``grid x grid`` sample of a plane cross-section as inside/outside the FTWS.

    Parameters
    ----------
    chain : DHChain
    order : int
        k.
    plane : {"xz", "xy", "yz"}
    grid : int
        Samples per axis (>= 2).
    bounds : ((u0, u1), (v0, v1)), optional
        Default: the reach bound ``R`` in every direction; ``u`` in ``[0, R]`` when the FTWS
        is axisymmetric and the plane is "xz".
    offset : float
        The third coordinate of the plane.
    space : str, optional
        Default :func:`robot_space_default`. For "pose", each sample is tested in
        ``n_orientations`` random orientations (the *dextrous* FTWS, Sec. 4.5); for
        "planar-pose", in ``n_orientations`` equally spaced headings.
    joint_limits : bool
    method : {"auto", "closed-form", "numeric"}
        "auto" uses the planar closed form when exact (planar positional, no limits).
    rng : seed of the random IK starts and orientations.
    certify : bool
        Numeric grids: certify every cell the sampling calls fault tolerant
        (:func:`certify_cells`, order 1; the grid's ``certificate``); a cell whose
        certificate finds a failure between the samples is outside. The closed form is
        exact and needs none.
    progress : callable ``info -> None``, optional
        Called during the certification with ``{"phase": "certify", "done", "total"}``
        (targets).
    **check_kw
        Passed to :func:`check_points` (n_angles, n_starts, max_iter, parallel, workers,
        executor, ...).

    Returns
    -------
    FTWSGrid
    """
    if plane not in PLANES:
        raise RequestError(f"unknown plane {plane!r}; expected one of {', '.join(PLANES)}")
    space = space or robot_space_default(chain)
    if space not in SPACES:
        raise RequestError(f"unknown space {space!r}; expected one of {', '.join(SPACES)}")
    if int(grid) < 2:
        raise RequestError(f"grid needs at least 2 samples per axis, got {grid}")
    k = check_order(chain, order)
    if space.startswith("planar") and plane != "xy":
        raise RequestError(f"space {space!r} lives in the x-y plane; got plane {plane!r}")
    iu, iv, iw = PLANES[plane]
    axisym = (is_axisymmetric(chain, joint_limits) and not space.startswith("planar")
              and check_kw.get("posture_check") is None)   # obstacles break the symmetry
    R = reach_bound(chain) * 1.05
    if bounds is None:
        if not np.isfinite(R):
            raise RequestError("ftws grid: the chain's reach is unbounded (a prismatic joint "
                               "without finite limits); give the bounds")
        bounds = ((0.0 if (axisym and plane == "xz") else -R, R), (-R, R))
    (u0, u1), (v0, v1) = bounds
    u = np.linspace(u0, u1, int(grid))
    v = np.linspace(v0, v1, int(grid))
    U, V = np.meshgrid(u, v)
    pts = np.zeros(U.shape + (3,))
    pts[..., iu], pts[..., iv], pts[..., iw] = U, V, offset
    flat = pts.reshape(-1, 3)
    lengths = planar_lengths(chain)
    closed = (lengths is not None and not joint_limits and space == "planar-position"
              and plane == "xy" and offset == 0.0
              and check_kw.get("posture_check") is None)
    if method == "closed-form" and not closed:
        raise RequestError("the closed form applies only to planar positional chains "
                           "without joint limits, in the x-y plane (and without a task "
                           "world)")
    annulus = None
    rng = np.random.default_rng(rng)
    settings = {"order": k, "space": space, "plane": plane, "grid": int(grid),
                "bounds": [[float(u0), float(u1)], [float(v0), float(v1)]],
                "offset": float(offset), "joint_limits": bool(joint_limits)}
    if closed and method != "numeric":
        radii = P.ftws_radii(lengths, k)
        r = np.linalg.norm(flat[:, :2], axis=1)
        inside = P.contains(radii, r)
        fj, fa = planar_failing(lengths, k, flat[:, :2], inside)
        margin = P.radial_margin(radii, r).reshape(U.shape)
        if len(radii) == 1:
            annulus = (float(radii[0][0]), float(radii[0][1]))
        inside = inside.reshape(U.shape)
        settings.update({"method": "closed-form", "radii": [list(x) for x in radii]})
        if certify:   # nothing to certify: the classification is exact
            settings["certificate"] = "exact (closed form) for every frozen value"
        boundary = trace_boundary(u, v, inside)
        return FTWSGrid(plane, u, v, pts, inside, fj.reshape(U.shape + (k,)),
                        fa.reshape(U.shape + (k,)), margin, boundary, annulus, axisym,
                        "closed-form", settings)
    targets, n_or = _grid_targets(flat, space, n_orientations, rng)
    res = check_points(chain, targets, k, space=space, joint_limits=joint_limits, rng=rng,
                       **check_kw)
    cert = None
    if certify:
        res, cert = certify_cells(chain, targets, res, n_or, space=space,
                                  joint_limits=joint_limits, shape=U.shape,
                                  workers=check_kw.get("workers", 1),
                                  executor=check_kw.get("executor"),
                                  posture_check=check_kw.get("posture_check"),
                                  progress=progress)
    ft = res.fault_tolerant.reshape(-1, n_or)
    inside = ft.all(axis=1)
    first_bad = np.argmin(ft, axis=1)
    rows = np.arange(flat.shape[0]) * n_or + first_bad
    fj = np.where(inside[:, None], -1, res.failing_joints[rows])
    fa = np.where(inside[:, None], np.nan, res.failing_angles[rows])
    inside = inside.reshape(U.shape)
    boundary = trace_boundary(u, v, inside)
    margin = _grid_margin(u, v, inside, boundary)
    settings.update({"method": "numeric", "orientations": n_or, **res.settings})
    settings.pop("certify", None)
    if cert is None:
        settings["certificate"] = ("sampled at the frozen values, not certified (--certify "
                                   "proves each fault tolerant cell for every frozen value)")
    return FTWSGrid(plane, u, v, pts, inside, fj.reshape(U.shape + (k,)),
                    fa.reshape(U.shape + (k,)), margin, boundary, None, axisym, "numeric",
                    settings, cert)


def certify_cells(chain: DHChain, targets, fc: FaultCheck, n_or: int, *, space: str,
                  joint_limits: bool, shape, workers=1, executor=None, posture_check=None,
                  progress=None) -> tuple[FaultCheck, GridCertificate]:
    """Certify the cells a sampled :class:`FaultCheck` of grid targets calls fault tolerant.

    ``targets`` are the grid's (cells x ``n_or``, row-major: a cell's orientations are
    consecutive) and ``fc`` their sampled check. Only cells whose every target passed are
    certified (:func:`modarm.faults.certify.attach_certificate`, order 1; k >= 2 and
    prismatic chains: every cell "sampled, not certified"). Returns the check with the
    failures the certificate found between the samples (those targets not fault tolerant,
    with the joint and frozen value), and the cells' :class:`GridCertificate`. The result
    does not depend on ``workers``/``executor``.
    """
    from dataclasses import replace

    from modarm.faults.certify import attach_certificate
    from modarm.faults.ftcheck import _reach_only_certificate

    ft0 = np.asarray(fc.fault_tolerant, bool)
    cells = ft0.reshape(-1, n_or).all(axis=1)
    todo = np.repeat(cells, n_or)            # the targets of sampled fault tolerant cells
    report = None
    if progress is not None:
        def report(done, total):
            progress({"phase": "certify", "done": int(done), "total": int(total)})
    # the other targets of a failed cell are not worth certifying: marked failed here only
    cert = attach_certificate(chain, targets, replace(fc, fault_tolerant=ft0 & todo),
                              space=space, joint_limits=joint_limits, workers=workers,
                              executor=executor, progress=report)
    if posture_check is not None:
        cert = _reach_only_certificate(cert, posture_check)
    keep = todo[:, None]
    merged = replace(fc, fault_tolerant=np.where(todo, cert.fault_tolerant, ft0),
                     failing_joints=np.where(keep, cert.failing_joints, fc.failing_joints),
                     failing_angles=np.where(keep, cert.failing_angles, fc.failing_angles),
                     miss=np.where(todo, cert.miss, fc.miss))
    t_ok = np.asarray(cert.certified, bool).reshape(-1, n_or)
    t_fail = (todo & ~np.asarray(cert.fault_tolerant, bool)).reshape(-1, n_or)
    status = np.full(cells.size, OUTSIDE)
    status[cells] = CERT_SAMPLED
    status[cells & t_ok.all(axis=1)] = CERT_CERTIFIED
    status[cells & t_fail.any(axis=1)] = CERT_FAILS
    m = np.asarray(cert.margin, float).reshape(-1, n_or)
    with np.errstate(invalid="ignore"):
        margin = np.where(status == CERT_CERTIFIED, np.min(m, axis=1), np.nan)
    verdicts = []
    for c in range(cells.size):
        if status[c] in (OUTSIDE, CERT_CERTIFIED):
            verdicts.append("")
            continue
        vs = cert.verdicts[c * n_or:(c + 1) * n_or]
        bad = [v for v in vs if v.startswith("fails")] if status[c] == CERT_FAILS else \
            [v for v in vs if v != "certified"]
        verdicts.append(bad[0] if bad else "")
    settings = {key: cert.settings[key] for key in ("lipschitz", "physical")
                if cert.settings.get(key) is not None}
    settings["order"] = int(fc.failing_joints.shape[-1])
    if posture_check is not None:
        # the reach proved for every target of a cell: counted by cells
        reach = np.array([v.startswith("sampled: reach certified") for v in cert.verdicts])
        settings["reach_certified"] = int(np.sum(cells & reach.reshape(-1, n_or).all(axis=1)
                                                 & (status != CERT_FAILS)))
    return merged, GridCertificate(status.reshape(shape), margin.reshape(shape),
                                   tuple(verdicts), settings)


def random_rotations(n: int, rng) -> np.ndarray:
    """Uniform random rotations (unit quaternions), shape (n, 3, 3)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], 1)


def _grid_targets(flat, space, n_orientations, rng):
    """Targets for grid positions (N, 3): the positions, or N x O poses."""
    if space in ("position", "planar-position"):
        return flat if space == "position" else flat[:, :2], 1
    O = max(1, int(n_orientations))
    N = flat.shape[0]
    T = np.zeros((N, O, 4, 4))
    T[:] = np.eye(4)
    T[..., :3, 3] = flat[:, None, :]
    if space == "pose":
        T[..., :3, :3] = random_rotations(O, rng)[None]
    else:
        h = 2 * np.pi * np.arange(O) / O
        T[..., :3, :3] = rot_xyz(np.stack([np.zeros(O), np.zeros(O), h], -1))[None]
    return T.reshape(N * O, 4, 4), O


# ------------------------------------------------------------------------------------------
# critical values (Sec. 4.2, Fig. 8): images of postures where the full Jacobian is singular


def _sigma_min(chain, q, rows):
    from modarm.kinematics.jacobian import fk_jacobian

    T, J = fk_jacobian(chain, q)
    return T, sigma_min(J[..., rows, :])


def critical_values(chain: DHChain, space: str | None = None, *, plane: str = "xz",
                    n: int = 3000, iters: int = 60, rng=0, tol: float = 1e-6) -> np.ndarray:
    """Sample the critical values of the full chain: tool positions at singular postures.

    Random postures are driven to the singular set by Newton steps on the smallest singular
    value ``sigma(q)`` of the task Jacobian (position rows: ``q <- q - sigma grad / |grad|^2``,
    forward-difference gradient); converged postures' tool points are returned. For a planar
    chain the critical values are exactly the circles ``|sum +-l_i|`` (see
    :func:`modarm.faults.planar.critical_radii`), sampled instead.

    Returns
    -------
    ndarray, shape (M, 2)
        Cross-section coordinates ``(u, v)`` of the plane (for an axisymmetric chain and the
        "xz" plane, ``u`` is the distance from the first axis).
    """
    space = space or robot_space_default(chain)
    iu, iv, _ = PLANES.get(plane, (0, 2, 1))
    rng = np.random.default_rng(rng)
    lengths = planar_lengths(chain)
    if lengths is not None and space.startswith("planar"):
        radii = P.critical_radii(lengths)
        t = np.linspace(0, 2 * np.pi, 361)
        pts = np.concatenate([np.stack([r * np.cos(t), r * np.sin(t)], -1) for r in radii])
        return pts
    rows = list(space_rows("planar-position" if space.startswith("planar") else "position"))
    base = chain.without_limits()
    q = random_q(base, (n,), rng)
    eye = np.eye(base.dof)[None]
    for _ in range(iters):
        _, s = _sigma_min(base, q, rows)
        # central differences with a step below sigma: sigma is smooth away from its zeros
        h = np.clip(0.1 * s, 1e-9, 1e-5)[:, None, None]
        _, sp = _sigma_min(base, q[:, None, :] + h * eye, rows)
        _, sm = _sigma_min(base, q[:, None, :] - h * eye, rows)
        grad = (sp - sm) / (2 * h[:, :, 0])
        g2 = np.sum(grad * grad, axis=1)
        step = np.where(g2 > 1e-18, s / np.maximum(g2, 1e-18), 0.0)
        q = q - np.clip(step, 0, 0.5)[:, None] * grad
    T, s = _sigma_min(base, q, rows)
    keep = s < tol * max(1.0, reach_bound(chain))
    p = T[keep, :3, 3]
    if is_axisymmetric(chain) and plane == "xz":
        return np.stack([np.hypot(p[:, 0], p[:, 1]), p[:, 2]], -1)
    return np.stack([p[:, iu], p[:, iv]], -1)


# ------------------------------------------------------------------------------------------
# radial monotonicity: the boundary along rays by bisection


def ray_boundary(chain: DHChain, order: int, centre, directions, r_max: float, *,
                 steps: int = 14, space: str | None = None, **check_kw) -> np.ndarray:
    """Distance from ``centre`` to the FTWS boundary along each ray, by bisection.

    Uses the monotonic nature of reach along a ray from an inside point of an FTWS without
    holes (star-shaped about ``centre``, e.g. Table 3's, Sec. 4.5): each bisection step
    classifies one point per ray, all rays in one :func:`check_points` call, so ``steps``
    calls locate every crossing to ``r_max / 2**steps``.

    Parameters
    ----------
    chain : DHChain
    order : int
    centre : array_like, shape (3,)
        An inside point (checked).
    directions : array_like, shape (D, 3)
        Ray directions (normalised here).
    r_max : float
        Search radius; rays still inside at ``r_max`` return ``inf``.
    steps : int
    space : str, optional
        A positional space ("position" or "planar-position").
    **check_kw
        Passed to :func:`check_points`.

    Returns
    -------
    ndarray, shape (D,)
    """
    space = space or robot_space_default(chain)
    if space not in ("position", "planar-position"):
        raise RequestError(f"ray_boundary works on positional spaces, got {space!r}")
    c = np.asarray(centre, dtype=float).reshape(3)
    d = np.asarray(directions, dtype=float).reshape(-1, 3)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)

    def inside(p):
        t = p if space == "position" else p[:, :2]
        return check_points(chain, t, order, space=space, **check_kw).fault_tolerant

    if not inside(c[None])[0]:
        raise RequestError(f"ray_boundary: the centre {c.tolist()} is not in the FTWS")
    lo = np.zeros(d.shape[0])
    hi = np.full(d.shape[0], float(r_max))
    out_far = ~inside(c + hi[:, None] * d)
    for _ in range(int(steps)):
        mid = 0.5 * (lo + hi)
        ok = inside(c + mid[:, None] * d)
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    return np.where(out_far, 0.5 * (lo + hi), np.inf)
