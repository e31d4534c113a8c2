"""The results of the fault tolerance analyses as the library returns them and files hold them.

- :class:`FTCheckResult` (``modarm.ft_check``, ``modarm ft-check``; file ``modarm.ftcheck/1``):
  per point k-fault tolerant, or the failing frozen joints and values;
- :class:`FTWSResult` (``modarm.ftws``, ``modarm ftws``; file ``modarm.ftws/1``): a
  classified cross-section of the fault tolerant workspace;
- :class:`FTTrajectoryResult` (``modarm.trajectory``, ``modarm trajectory``; file
  ``modarm.trajectory/1``): a fault tolerant joint trajectory for a closed path, or the
  proof on the grid that none exists.

Each has scipy's ``success``, ``status`` and ``message``, ``to_dict()`` (the file contract of
docs/DESIGN.md) and ``write(path)`` (atomic). Joints are numbered from 1 in files and text
(the paper's DOF numbers), angles are degrees, a prismatic joint's values lengths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from modarm.export.results import chain_to_dict, write_json_atomic
from modarm.kinematics.dh import DHChain

FTCHECK_SCHEMA = "modarm.ftcheck/1"
FTWS_SCHEMA = "modarm.ftws/1"
TRAJECTORY_SCHEMA = "modarm.trajectory/1"


def _value_deg(chain: DHChain, j: int, value: float) -> float:
    """A joint value as files write it: degrees, or the length of a prismatic joint."""
    return float(value) if bool(chain.prismatic[j]) else math.degrees(value)


def failing_list(chain: DHChain, joints, values) -> list:
    """Per sample: None (fault tolerant) or ``{"joints": [1-based], "angles_deg": [...]}``
    (a prismatic joint's frozen value is a length)."""
    joints = np.asarray(joints)
    values = np.asarray(values)
    k = joints.shape[-1] if joints.ndim else 0
    out = []
    for js, vs in zip(joints.reshape(-1, max(k, 1)), values.reshape(-1, max(k, 1))):
        if k == 0 or js[0] < 0:
            out.append(None)
        else:
            out.append({"joints": [int(j) + 1 for j in js],
                        "angles_deg": [_value_deg(chain, int(j), v) for j, v in zip(js, vs)]})
    return out


def describe_failure(chain: DHChain, joints, values) -> str:
    """``"joint 2 frozen at 35.0 deg and joint 5 frozen at 0.12"``."""
    parts = []
    for j, v in zip(joints, values):
        j = int(j)
        what = (f"{float(v):.4g}" if bool(chain.prismatic[j])
                else f"{math.degrees(v):.1f} deg")
        parts.append(f"joint {j + 1} frozen at {what}")
    return " and ".join(parts)


@dataclass(frozen=True)
class FTCheckResult:
    """Outcome of :func:`modarm.ft_check`: which points are k-fault tolerant (paper Sec. 4).

    Attributes
    ----------
    robot : str
        The robot's spec (built-in name or file).
    chain : DHChain
    order : int
        k: every k joints frozen at any value in their range (joint limits only with
        ``joint_limits``).
    space : str
        ``"position"``, ``"pose"``, ``"planar-position"`` or ``"planar-pose"``.
    method : str
        ``"closed-form"`` (planar positional chains without limits) or ``"numeric"``.
    rows : ndarray, shape (P, c)
        The points as given (degrees for orientations).
    fault_tolerant : ndarray of bool, shape (P,)
    failing_joints : ndarray of int, shape (P, k)
        0-based; -1 where fault tolerant.
    failing_values : ndarray, shape (P, k)
        The frozen values (radians; lengths for prismatic joints); nan where fault tolerant.
    miss : ndarray, shape (P,)
        How far the failing ROD misses the point (nan where fault tolerant).
    settings : dict
    seed : int
    wall_s : float
    check : modarm.faults.ftcheck.FaultCheck or None
        The numeric check with its certification (``certified``, ``margin``, ``verdicts``
        per point: :mod:`modarm.faults.certify`); None for the closed form.
    """

    robot: str
    chain: DHChain = field(repr=False)
    order: int
    space: str
    method: str
    rows: np.ndarray = field(repr=False)
    fault_tolerant: np.ndarray
    failing_joints: np.ndarray = field(repr=False)
    failing_values: np.ndarray = field(repr=False)
    miss: np.ndarray = field(repr=False)
    settings: dict = field(default_factory=dict, repr=False)
    seed: int = 0
    wall_s: float = 0.0
    check: object = field(default=None, repr=False)

    @property
    def success(self) -> bool:
        """Every point is k-fault tolerant."""
        return bool(np.all(self.fault_tolerant))

    @property
    def status(self) -> int:
        """0 when every point is fault tolerant, 1 when some are not."""
        return 0 if self.success else 1

    @property
    def n_tolerant(self) -> int:
        return int(np.sum(self.fault_tolerant))

    @property
    def message(self) -> str:
        """``"3 of 4 points fault tolerant (order 1, position)"``."""
        how = ", closed form" if self.method == "closed-form" else ""
        world = self.settings.get("physical")
        how += f"; in the task's world: {world}" if world else ""
        return (f"{self.n_tolerant} of {len(self.fault_tolerant)} points fault tolerant "
                f"(order {self.order}, {self.space}{how})")

    def lines(self) -> list[str]:
        """One line per point (fault tolerant, or the failure and the miss), then
        :attr:`message`: what ``modarm ft-check`` prints."""
        from modarm.faults.certify import cert_note, cert_summary

        out = [f"points: {_COLUMNS.get(self.space, 'values')}; miss: the best residual "
               "(length units, plus radians of orientation)"]
        for i, row in enumerate(self.rows):
            where = ", ".join(f"{v:g}" for v in row)
            note = "" if self.check is None else cert_note(self.check, i)
            if self.fault_tolerant[i]:
                out.append(f"point {i + 1} ({where}): fault tolerant{note}")
                continue
            fj = self.failing_joints[i]
            why = (describe_failure(self.chain, fj, self.failing_values[i])
                   if fj.size and fj[0] >= 0 else "outside the FTWS")
            out.append(f"point {i + 1} ({where}): NOT fault tolerant: {why} (misses by "
                       f"{self.miss[i]:.3g}){note}")
        out.append(self.message)
        if self.check is not None and getattr(self.check, "certified", None) is not None:
            out.append(cert_summary(self.check))
        return out

    def to_dict(self) -> dict:
        """The ``modarm.ftcheck/1`` document."""
        return {
            "schema": FTCHECK_SCHEMA,
            "success": self.success,
            "message": self.message,
            "robot": {"spec": self.robot, **chain_to_dict(self.chain)},
            "order": int(self.order),
            "space": self.space,
            "method": self.method,
            "seed": int(self.seed),
            "settings": dict(self.settings),
            "wall_s": float(self.wall_s),
            "points": [{"point": i + 1, "values": [float(v) for v in row],
                        "fault_tolerant": bool(self.fault_tolerant[i]),
                        "failing": f,
                        "miss": None if self.fault_tolerant[i] else float(self.miss[i]),
                        **self._certificate(i)}
                       for i, (row, f) in enumerate(zip(self.rows, failing_list(
                           self.chain, self.failing_joints, self.failing_values)))],
            "summary": {"fault_tolerant": self.n_tolerant, "total": len(self.fault_tolerant)},
        }

    def _certificate(self, i: int) -> dict:
        """Point i's certification keys (none for the closed form, exact anyway)."""
        c = self.check
        if c is None or getattr(c, "certified", None) is None:
            return {}
        m = float(c.margin[i])
        return {"certified": bool(c.certified[i]),
                "certified_margin": m if np.isfinite(m) else None,
                "certificate": c.verdicts[i] if c.verdicts else None}

    def write(self, path) -> Path:
        """Write :meth:`to_dict` atomically; returns the path."""
        return write_json_atomic(path, self.to_dict())


#: the point columns ft-check prints, with their units, by space
_COLUMNS = {"position": "x, y, z (length units of the robot)",
            "pose": "x, y, z (length units of the robot), Xrot, Yrot, Zrot (deg)",
            "planar-position": "x, y (length units of the robot)",
            "planar-pose": "x, y (length units of the robot), heading (deg)"}


@dataclass(frozen=True)
class FTWSResult:
    """Outcome of :func:`modarm.ftws`: a classified cross-section of the k-th order fault
    tolerant workspace (paper Secs. 3-4).

    Attributes
    ----------
    robot : str
    chain : DHChain
    order : int
    space : str
    grid : FTWSGrid
        The samples, their classification, margins, failing (joint, value) pairs, the traced
        boundary and (planar closed form) the annulus (:mod:`modarm.faults.workspace`).
    n : int
        Samples per axis.
    seed : int
    wall_s : float
    critical : ndarray, shape (C, 3) or None
        Critical values (tool positions at singular postures), when asked for.
    """

    robot: str
    chain: DHChain = field(repr=False)
    order: int
    space: str
    grid: object = field(repr=False)
    n: int
    seed: int = 0
    wall_s: float = 0.0
    critical: np.ndarray | None = field(default=None, repr=False)

    success = True  #: the cross-section was computed
    status = 0

    @property
    def plane(self) -> str:
        return self.grid.plane

    @property
    def n_inside(self) -> int:
        return int(self.grid.fault_tolerant.sum())

    @property
    def message(self) -> str:
        """``"order-1 FTWS (position, plane xz, numeric): 512 of 10201 samples fault
        tolerant"``."""
        g = self.grid
        return (f"order-{self.order} FTWS ({self.space}, plane {g.plane}, {g.method}): "
                f"{self.n_inside} of {g.fault_tolerant.size} samples fault tolerant")

    def lines(self) -> list[str]:
        """What ``modarm ftws`` prints (after the robot's name)."""
        g = self.grid
        rate = g.fault_tolerant.size / max(self.wall_s, 1e-9)
        out = [f"{self.message}, {self.wall_s:.1f} s ({rate:.0f} points/s)"]
        if g.annulus is not None:
            out.append(f"  annulus R_min = {g.annulus[0]:.6g}, R_max = {g.annulus[1]:.6g}")
        elif g.settings.get("radii"):
            out.append(f"  radii {g.settings['radii']}")
        if g.axisymmetric and g.plane == "xz":
            out.append("  symmetric about the first joint axis: the x >= 0 half-section "
                       "determines it")
        if g.settings.get("physical"):
            out.append(f"  in the task's world: every ROD posture also meets "
                       f"{g.settings['physical']}")
        c = getattr(g, "certificate", None)
        if c is not None:
            out.append(f"  {c.summary()}")
            if c.n_failed:
                out.append(f"  {c.n_failed} cell(s) the sampled check passed fail between the "
                           "samples: not fault tolerant (outside in the count above)")
            m = c.margin[np.isfinite(c.margin)]
            if m.size:
                out.append(f"  certified sigma margin: min {m.min():.3g}, median "
                           f"{np.median(m):.3g} over the certified cells")
        elif g.settings.get("certificate"):
            out.append(f"  {g.settings['certificate']}")
        return out

    def to_dict(self) -> dict:
        """The ``modarm.ftws/1`` document."""
        g = self.grid
        doc = {
            "schema": FTWS_SCHEMA,
            "robot": {"spec": self.robot, **chain_to_dict(self.chain)},
            "order": int(self.order),
            "space": self.space,
            "seed": self.seed,
            "sampling": {**g.settings, "grid": self.n, "plane": g.plane},
            "method": g.method,
            "axisymmetric": g.axisymmetric,
            "wall_s": self.wall_s,
            "points": g.points.reshape(-1, 3),
            "fault_tolerant": g.fault_tolerant.reshape(-1),
            "margin": g.margin.reshape(-1),
            "failing": failing_list(self.chain, g.failing_joints, g.failing_angles),
            "boundary": g.boundary,
            "summary": {"inside": self.n_inside, "total": int(g.fault_tolerant.size)},
        }
        if g.annulus is not None:
            doc["annulus"] = list(g.annulus)
        c = getattr(g, "certificate", None)
        if c is not None:
            doc["certificate"] = self._certificate(c)
        return doc

    @staticmethod
    def _certificate(c) -> dict:
        """The ``certificate`` record: per cell (row-major, like ``points``) its status and
        certified margin, the verdict where not certified, and the counts."""
        from modarm.faults.workspace import STATUS_NAMES

        status = c.status.reshape(-1)
        margin = c.margin.reshape(-1)
        return {
            "status": [STATUS_NAMES[int(s)] for s in status],
            "margin": [float(m) if np.isfinite(m) else None for m in margin],
            "verdict": [v or None for v in c.verdicts],
            "summary": {"fault_tolerant_sampled": c.n_checked, "certified": c.n_certified,
                        "sampled": c.n_sampled, "fails": c.n_failed,
                        **({"reach_certified": int(c.settings["reach_certified"])}
                           if "reach_certified" in c.settings else {})},
            "settings": {k: v for k, v in c.settings.items() if k != "reach_certified"},
            "message": c.summary(),
        }

    def write(self, path) -> Path:
        """Write :meth:`to_dict` atomically; returns the path."""
        return write_json_atomic(path, self.to_dict())


@dataclass(frozen=True)
class FTTrajectoryResult:
    """Outcome of :func:`modarm.trajectory` (paper Sec. 5).

    Attributes
    ----------
    robot : str
    chain : DHChain
        The robot without joint limits (the paper's Sec. 5 assumes none).
    analysis : TrajectoryResult
        :func:`modarm.faults.trajectory.fault_tolerant_trajectory`'s result: the preimage,
        the acceptable set, the trajectory or the reason there is none.
    inputs : dict
        The path file and the settings (order, grid, sigma_tol, window, fail).
    seed : int
    alternate : dict or None
        With ``fail=(joint, sample)`` and a trajectory: the alternate trajectory after that
        joint freezes there (``joint`` 1-based, ``sample``, ``frozen_deg``, ``samples``,
        ``theta_deg`` (NA + 1, n), ``min_sigma``).
    wall_s : float
    """

    robot: str
    chain: DHChain = field(repr=False)
    analysis: object = field(repr=False)
    inputs: dict = field(default_factory=dict)
    seed: int = 0
    alternate: dict | None = field(default=None, repr=False)
    wall_s: float = 0.0

    @property
    def success(self) -> bool:
        """A fault tolerant trajectory was found."""
        return bool(self.analysis.fault_tolerant)

    @property
    def status(self) -> int:
        """0: found; 1: none exists on the grid (proved by exhaustion)."""
        return 0 if self.success else 1

    @property
    def message(self) -> str:
        """One line: the trajectory's margin and largest step, or why there is none."""
        res = self.analysis
        na, S, nb = res.pre.shape
        grid = f"{na} x {nb}" + (f" x {S} sheets" if S > 1 else "")
        acc = f"{100 * res.acc.fraction:.1f}% of postures acceptable"
        if res.fault_tolerant:
            return (f"fault tolerant trajectory found ({grid} grid, {acc}): every ROD keeps "
                    f"sigma_min >= {res.margin:.4g} along the path; largest joint step "
                    f"{math.degrees(res.max_step):.3f} deg")
        return f"no fault tolerant trajectory on the {grid} grid: {res.reason}"

    def to_dict(self) -> dict:
        """The ``modarm.trajectory/1`` document."""
        res = self.analysis
        na, S, nb = res.pre.shape
        out = {
            "schema": TRAJECTORY_SCHEMA,
            "robot": chain_to_dict(self.chain),
            "space": res.space,
            "order": 1,
            "grid": [na, nb],
            "sheets": S,
            "preimage": res.pre.method,
            "alpha": res.alpha,
            "path": res.path,
            "fault_tolerant": bool(res.fault_tolerant),
            "reason": res.reason,
            "blocking_joints": [j + 1 for j in res.blocking_joints],
            "empty_sample": res.empty_column,
            "acceptable_fraction": float(res.acc.fraction),
            "acceptable_fraction_per_joint": [
                float(a[res.pre.valid].mean()) for a in res.acc.accept_joint],
            "sigma_tol": res.acc.sigma_tol,
            "step_bound_deg": float(np.degrees(res.threshold)),
            "theta_deg": [] if res.q is None else np.degrees(res.q),
        }
        if res.fault_tolerant:
            out.update({
                "beta_deg": np.degrees(res.beta), "sheet": res.sheet,
                "margin": res.margin, "max_step_deg": float(np.degrees(res.max_step)),
                "smoothed": res.smoothed, "rod_sigma": res.rod_sigma,
            })
        out["inputs"] = {"robot": self.robot, **self.inputs}
        out["seed"] = self.seed
        if self.alternate is not None:
            out["alternate"] = self.alternate
        out["wall_s"] = self.wall_s
        return out

    def write(self, path) -> Path:
        """Write :meth:`to_dict` atomically; returns the path."""
        return write_json_atomic(path, self.to_dict())


__all__ = ["FTCHECK_SCHEMA", "FTWS_SCHEMA", "TRAJECTORY_SCHEMA", "FTCheckResult",
           "FTTrajectoryResult", "FTWSResult", "describe_failure", "failing_list"]
