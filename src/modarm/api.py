"""modarm's public functions: what every command line does, as library calls.

::

    import modarm

    task = modarm.load_task("examples/paper-fig4.task")
    result = modarm.design(task, seed=1)            # DesignResult
    result.write("design.json")                      # modarm.design/1
    robot = modarm.load_robot("design.json")         # Robot
    check = modarm.ft_check("template:5dof", "examples/template5-points.csv")
    ws = modarm.ftws("planar:1,1,1,0.5", order=1)    # FTWSResult (modarm.ftws/1)
    traj = modarm.trajectory("planar:1,1,1", "examples/paths/planar-circle-ok.csv")
    runs = modarm.sweep(["examples/paper-fig4.task"], [1, 2], "runs/")

Every result has scipy's ``success``, ``status`` and ``message``, its counts, ``to_dict()``
(the file contract of docs/DESIGN.md) and ``write(path)``. The ``modarm`` commands parse
their arguments, call these and print; a script never needs a command module.

Robots may be given as a :class:`~modarm.robot.Robot`, a :class:`~modarm.kinematics.dh.DHChain`
or a spec (``planar:...``, ``template:...``, a robot or design file). Executors are a spec
(``"local"``, ``"process"``, ``"dask://HOST:PORT"``, ``"dask://local"``) or a
``concurrent.futures.Executor``; the environment variable ``MODARM_EXECUTOR`` is read by the
command line only.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time
from pathlib import Path

import numpy as np

from modarm.errors import RequestError

#: task spaces of the fault tolerance analyses
SPACES = ("position", "pose", "planar-position", "planar-pose")


# --------------------------------------------------------------------------- tasks and robots

def load_task(path, *, modules=None, base: str | None = None, end_effector: str | None = None,
              symmetry: dict | None = None, max_modules: int | None = None):
    """Load a task file (the paper's Fig. 4 format or TOML) into a validated Task.

    Parameters
    ----------
    path : str or path
    modules : str or path, optional
        A module database (CoBRA/timor ``modules.json``) that replaces the task's catalog:
        the design then searches chains of its modules (``modarm design --modules``).
    base, end_effector : str, optional
        Module IDs of the base and the end effector of a module-database task (default: the
        task's choice, else any the database has).
    symmetry : dict of str to int, optional
        Mounting orientations per connector type (R: 360/R degrees apart).
    max_modules : int, optional
        Most modules in a chain, base and end effector included.

    Raises
    ------
    TaskFileError, ModuleDBError
        A malformed file (one line naming the file and the line or JSON path).
    """
    from modarm.task import load_task as load
    from modarm.task.model import ModuleCatalog, load_module_catalog

    task = load(path)
    cat = task.catalog
    if modules is None and not isinstance(cat, ModuleCatalog):
        if any(v is not None for v in (base, end_effector, symmetry, max_modules)):
            raise RequestError(f"{task.source}: base, end effector, symmetry and max modules "
                               "apply to a module database (give modules=, --modules)")
        return task
    if modules is None:  # the task's own database, with some choices changed
        modules = cat.file
        base = cat.base if base is None else base
        end_effector = cat.end_effector if end_effector is None else end_effector
        symmetry = dict(cat.symmetry) if symmetry is None else symmetry
        max_modules = cat.max_modules if max_modules is None else max_modules
    catalog = load_module_catalog(os.fspath(modules), base=base, end_effector=end_effector,
                                  symmetry=symmetry, max_modules=max_modules)
    check_module_catalog(catalog, task.source)
    return dataclasses.replace(task, catalog=catalog)


def check_module_catalog(catalog, source: str) -> None:
    """The base and end effector a module catalog names exist and are of their kind."""
    from modarm.errors import RequestError

    db = catalog.db
    for want, kind, ids in ((catalog.base, "a base", {m.id for m in db.bases}),
                            (catalog.end_effector, "an end effector",
                             {m.id for m in db.end_effectors})):
        if want is None:
            continue
        if want not in db:
            raise RequestError(f"{source}: expected a module ID of {db.source}, got {want!r}")
        if want not in ids:
            raise RequestError(f"{source}: module {want!r} of {db.source} is not {kind} "
                               f"(those are {', '.join(sorted(ids)) or 'none'})")


def load_robot(spec):
    """The robot a spec names: :func:`modarm.robot.load_robot` (a built-in, a robot file, a
    design result)."""
    from modarm.robot import load_robot as load

    return load(spec)


def _as_task(task):
    return load_task(task) if isinstance(task, (str, os.PathLike)) else task


def _robot(robot):
    """(spec text, chain) of a Robot, a DHChain or a spec."""
    from modarm.kinematics.dh import DHChain
    from modarm.robot import Robot

    if isinstance(robot, DHChain):
        return robot.name or "chain", robot
    r = robot if isinstance(robot, Robot) else load_robot(robot)
    return r.source, r.chain


def _loaded(robot):
    """A spec or path loaded once (:func:`load_robot`); a Robot or DHChain as given."""
    return load_robot(robot) if isinstance(robot, (str, os.PathLike)) else robot


def _world(robot, task, physical):
    """The posture check of a robot in its task's world (:mod:`modarm.design.posture_check`),
    or None.

    ``physical`` None (auto): on for a design result whose task is found (``task``, else
    the file it names), off otherwise; True: required (a one-line error when the robot is
    not a design or no task is found); False: the paper's kinematic check."""
    from modarm.kinematics.dh import DHChain
    from modarm.robot import Robot

    if physical is False:
        return None
    if isinstance(robot, DHChain):
        if physical:
            raise RequestError("physical check: a DHChain has no task world; pass a design "
                               "result (modarm.design/1)")
        return None
    r = robot if isinstance(robot, Robot) else load_robot(robot)
    if r.kind != "design" or r.assembly is None:
        if physical:
            what = r.kind if r.kind != "design" else "design without an assembly"
            raise RequestError(f"{r.source}: physical check: expected a design result "
                               f"(modarm.design/1) with an assembly, got a {what}")
        return None
    t = r.load_task(task)
    if t is None:
        if physical:
            raise RequestError(f"{r.source}: physical check: its task file "
                               f"{r.task_name!r} is not found (pass --task)")
        return None
    from modarm.design.posture_check import posture_check

    pc = posture_check(t, r.assembly)
    m = r.chain.kernel_model()
    if not (m.params.shape == pc.model.params.shape and np.allclose(m.params, pc.model.params)
            and np.allclose(m.base, pc.model.base) and np.allclose(m.tool, pc.model.tool)):
        raise RequestError(f"{r.source}: its D-H chain differs from its assembly compiled in "
                           f"{t.source} (a design of another task?)")
    return pc


@contextlib.contextmanager
def _executor(spec, workers):
    """An Executor for a spec or instance; None (the callee's own processes) without one."""
    if spec is None:
        yield None
        return
    from modarm.scale.executor import get_executor

    if workers is None:  # one per usable core for a cluster started here
        workers = len(os.sched_getaffinity(0)) if spec == "dask://local" else 1
    with get_executor(spec, workers) as ex:
        yield ex


# --------------------------------------------------------------------------- design

def design(task, *, seed: int = 0, budget: int = 20_000, workers: int = 1, executor=None,
           fault_tolerance: int | None = None, ft_mode: str | None = None,
           max_dof: int | None = None, options=None, progress=None,
           ft_margin: float | None = None, search: str | None = None):
    """Design an assembly for a task by simulated annealing on the penalty (paper Sec. 2).

    Parameters
    ----------
    task : Task or path
        A 3-D task; its catalog is the paper's module catalog or a module database.
    seed : int
        The result is a function of the task, seed, budget and options alone.
    budget : int
        Penalty evaluations allowed (one P_conf of one new assembly).
    workers : int
        Annealing chains run at once in local processes (the same result for any number).
    executor : str or Executor, optional
        Where the chains run (``"dask://HOST:PORT"`` ...); the same result.
    fault_tolerance, ft_mode : optional
        Require k-fault tolerance at every task point (``"general"``: frozen at any value in
        the joint's range; ``"task"``: at any value the fault-free motion passes through);
        default: the task's options.
    ft_margin : float, optional
        The margin asked of every surviving ROD posture: sigma_min of the ROD Jacobian
        (position rows / characteristic length) at least this, in the fifth penalty term and
        in the confirmation (certified margins); default: the task's
        ``fault_tolerance_margin`` (0: none).
    max_dof : int, optional
        Let the DOF grow up to this (default with fault tolerance: dof + 2k general,
        dof + k task).
    options : SearchOptions, optional
        Tuning of the annealing chains (:class:`modarm.design.search.SearchOptions`).
    search : str, optional
        The search profile: ``"default"`` (the reference search) or ``"fast"`` (cheaper
        penalty settings, :data:`modarm.design.search.FAST_SETTINGS`); default: the task's
        ``options.search``. Not together with ``options``.
    progress : callable, optional
        Called with ``{"chain", "evaluations", "best", "current", "temperature"}``.

    Returns
    -------
    DesignResult
        ``success``, ``status``/``message`` (stop reason), ``assembly``, ``penalty``,
        ``evaluations``, ``to_dict()`` / ``write(path)`` giving ``modarm.design/1``.
    """
    from modarm.design import search as search_mod
    from modarm.scale.executor import stop_now

    task = task_with_fault_tolerance(_as_task(task), fault_tolerance, ft_mode, ft_margin)
    if max_dof is not None and max_dof < task.dof:
        raise RequestError(f"max_dof: expected at least the task's dof {task.dof}, "
                           f"got {max_dof}")
    if options is not None and search is not None:
        raise RequestError("search: give a search profile or options, not both")
    opts = options or search_mod.profile_options(search or task.options.search)
    if max_dof is not None:
        opts = dataclasses.replace(opts, max_dof=int(max_dof))
    if executor is None and workers == 1:
        return search_mod.design(task, seed=seed, budget=budget, workers=1, options=opts,
                                 progress=progress)
    from modarm.scale.executor import get_executor

    with get_executor(executor, workers) as ex:
        result = search_mod.design(task, seed=seed, budget=budget, workers=workers,
                                   options=opts, progress=progress, executor=ex)
        if result.message == "interrupted":
            stop_now(ex)  # Ctrl-C: the speculative chains still running are not waited for
    return result


def task_with_fault_tolerance(task, order, mode, margin=None):
    """The task with fault tolerance options applied (validated); the task itself when
    none is given. ``margin`` (``--ft-margin``): a number >= 0, and only with an order
    k >= 1 when it is positive."""
    o = task.options
    k = o.fault_tolerance if order is None else int(order)
    if k < 0:
        raise RequestError(f"--fault-tolerance: expected an order k >= 0, got {k}")
    m = mode or o.fault_tolerance_mode
    s = o.fault_tolerance_margin
    if margin is not None:
        try:
            s = float(margin)
        except (TypeError, ValueError):
            s = math.nan
        if not (math.isfinite(s) and s >= 0.0):
            raise RequestError(f"--ft-margin: expected a sigma_min margin >= 0, got {margin!r}")
        if s > 0.0 and k < 1:
            raise RequestError(f"--ft-margin: expected a fault tolerance order k >= 1 with "
                               f"it (--fault-tolerance K), got k = {k}")
    if (k, m, s) == (o.fault_tolerance, o.fault_tolerance_mode, o.fault_tolerance_margin):
        return task
    return dataclasses.replace(task, options=dataclasses.replace(
        o, fault_tolerance=k, fault_tolerance_mode=m, fault_tolerance_margin=s))


# --------------------------------------------------------------------------- fault tolerance

def _space(chain, space):
    from modarm.faults.robots import robot_space_default

    space = space or robot_space_default(chain)
    if space not in SPACES:
        raise RequestError(f"unknown space {space!r}; expected one of {', '.join(SPACES)}")
    return space


def read_points(path, space: str):
    """Points of a CSV file for a task space (:func:`modarm.task.tables.read_points`).

    One point per line; ``#`` starts a comment; a first line without numbers is a header.
    Columns: ``x,y,z`` (position; ``x,y`` allowed for planar-position),
    ``x,y,z,Xrot,Yrot,Zrot`` in degrees (pose, fixed-axis X then Y then Z),
    ``x,y,heading_deg`` (planar-pose). Every problem is one TableFileError with its line.

    Returns
    -------
    targets : ndarray, (P, 3), (P, 2) or (P, 4, 4)
        As :func:`modarm.faults.workspace.check_points` takes them (headings in radians).
    rows : ndarray, shape (P, c)
        The numbers as read.
    """
    from modarm.task.tables import read_points as read_table

    arr, _ = read_table(path, space)
    return targets_of_rows(arr, space), arr


def targets_of_rows(arr, space: str):
    """Targets of :func:`read_points` from rows of numbers (degrees for orientations)."""
    from modarm.geometry.rotations import pose_matrix

    arr = np.asarray(arr, dtype=float)
    if space == "pose":
        return pose_matrix(arr[:, :3], np.radians(arr[:, 3:]))
    if space == "planar-pose":
        return np.column_stack([arr[:, :2], np.radians(arr[:, 2])])
    if space == "planar-position":
        return arr[:, :2]
    return arr


def ft_check(robot, points, *, order: int = 1, space: str | None = None,
             joint_limits: bool = False, n_angles: int | None = None, n_starts: int = 8,
             seed: int = 0, method: str = "auto", workers: int | None = None, executor=None,
             task=None, physical: bool | None = None):
    """Which points are k-fault tolerant for a robot (paper Secs. 3-4): for every k joints
    frozen at any value in their range, the rest still reach the point (for a design, with a
    posture that also avoids the task's obstacles and itself and holds its load).

    Parameters
    ----------
    robot : Robot, DHChain or spec
    points : path or array_like
        A CSV file (:func:`read_points`) or rows of numbers in the space's columns
        (``x, y, z[, Xrot, Yrot, Zrot]`` degrees...).
    order : int
    space : str, optional
        ``position``, ``pose``, ``planar-position``, ``planar-pose`` (default: planar-position
        for planar chains, position below 6 DOF, else pose).
    joint_limits : bool
        Respect joint limits (off by default: the paper's theory has none).
    n_angles, n_starts, seed : sampling of the frozen values, IK starts, randomness.
    method : str
        ``"auto"`` (the closed form for planar positional chains without limits),
        ``"numeric"``, ``"closed-form"``.
    workers, executor : where the work runs (the same answer).
    task : Task or path, optional
        The design's task (default: the task file the design names).
    physical : bool or None
        Check every ROD posture in the task's world: obstacles with the bodies' volume (or
        the task's link radius), self-collision, and the holding torques of the joints still
        free (:mod:`modarm.design.posture_check`). None (default): on for a design result
        whose task is found; False: the paper's kinematic check; True: required.

    Returns
    -------
    FTCheckResult
    """
    from modarm.faults import planar as P
    from modarm.faults.results import FTCheckResult
    from modarm.faults.rod import check_order
    from modarm.faults.workspace import check_points, planar_failing, planar_lengths

    t0 = time.perf_counter()
    robot = _loaded(robot)
    spec, chain = _robot(robot)
    space = _space(chain, space)
    k = check_order(chain, order)
    world = _world(robot, task, physical)
    if isinstance(points, (str, os.PathLike)):
        targets, rows = read_points(points, space)
    else:
        rows = np.atleast_2d(np.asarray(points, dtype=float))
        targets = targets_of_rows(rows, space)
    lengths = planar_lengths(chain)
    closed = (lengths is not None and space == "planar-position" and not joint_limits
              and method != "numeric" and world is None)
    if method == "closed-form" and not closed:
        raise RequestError("the closed form applies only to planar positional chains "
                           "without joint limits (and without a task world)")
    settings = {"order": k, "space": space, "joint_limits": bool(joint_limits),
                "n_starts": int(n_starts)}
    if closed:
        radii = P.ftws_radii(lengths, k)
        r = np.linalg.norm(targets[:, :2], axis=1)
        ft = P.contains(radii, r)
        fj, fa = planar_failing(lengths, k, targets[:, :2], ft)
        miss = -P.radial_margin(radii, r)
        settings["radii"] = [list(map(float, x)) for x in radii]
    else:
        kw = {"n_starts": n_starts, "workers": workers}
        if n_angles is not None:
            kw["n_angles"] = n_angles
        with _executor(executor, workers) as ex:
            res = check_points(chain, targets, k, space=space, joint_limits=joint_limits,
                               rng=seed, executor=ex, certify=True, posture_check=world,
                               **kw)
        ft, fj, fa, miss = res.fault_tolerant, res.failing_joints, res.failing_angles, res.miss
        check = res
        settings.update({key: v for key, v in (res.settings or {}).items()
                         if isinstance(v, (int, float, str, bool))})
    return FTCheckResult(robot=spec, chain=chain, order=k, space=space,
                         method="closed-form" if closed else "numeric", rows=rows,
                         fault_tolerant=np.asarray(ft, dtype=bool),
                         failing_joints=np.asarray(fj), failing_values=np.asarray(fa),
                         miss=np.asarray(miss, dtype=float), settings=settings, seed=seed,
                         wall_s=time.perf_counter() - t0,
                         check=None if closed else check)


def ftws(robot, *, order: int = 1, plane: str | None = None, grid: int | None = None,
         bounds=None, offset: float = 0.0, space: str | None = None,
         joint_limits: bool = False, n_angles: int | None = None, n_starts: int = 8,
         n_orientations: int = 8, seed: int = 0, method: str = "auto",
         workers: int | None = None, executor=None, critical: bool = False, task=None,
         physical: bool | None = None, certify: bool = False, progress=None):
    """A cross-section of the k-th order fault tolerant workspace (paper Secs. 3-4): a
    ``grid x grid`` sample of a plane, each point inside when every k-ROD, for every frozen
    value, still reaches it.

    Parameters
    ----------
    robot : Robot, DHChain or spec
    order : int
    plane : str, optional
        ``"xz"`` (default for spatial chains), ``"xy"`` (planar), ``"yz"``.
    grid : int, optional
        Samples per axis (default 101 for positions, 25 for poses).
    bounds : ((u0, u1), (v0, v1)), optional
        Plane ranges (default: the reach).
    offset : float
        The third coordinate of the plane.
    space, joint_limits, n_angles, n_starts, seed, method, workers, executor :
        as :func:`ft_check`; ``n_orientations`` per point for pose spaces.
    critical : bool
        Also sample the critical values (tool positions at singular postures) for pictures.
    task, physical : as :func:`ft_check`: a design's cross-section in its task's world
        (obstacles, self-collision, holding torques) by default.
    certify : bool
        Also certify every cell the sampling calls fault tolerant, for every frozen value
        (:func:`modarm.faults.workspace.certify_cells`, order 1; k >= 2 or prismatic joints:
        "sampled, not certified"): the grid's ``certificate`` has each cell's status and
        certified margin, and a cell failing between the samples is outside. Off by default:
        it costs several times the sampled grid (README, "Certified cross-sections"). Same
        result for any ``workers``/``executor``. A numeric grid only (the closed form is
        exact).
    progress : callable ``info -> None``, optional
        Called during the certification with ``{"phase": "certify", "done", "total"}``.

    Returns
    -------
    FTWSResult
    """
    from modarm.faults.results import FTWSResult
    from modarm.faults.workspace import critical_values, ftws_grid

    robot = _loaded(robot)
    spec, chain = _robot(robot)
    space = _space(chain, space)
    world = _world(robot, task, physical)
    plane = plane or ("xy" if space.startswith("planar") else "xz")
    if bounds is not None:
        (u0, u1), (v0, v1) = bounds
        if not (u1 > u0 and v1 > v0):
            raise RequestError(f"--bounds: expected U0 < U1 and V0 < V1, got "
                               f"{[u0, u1, v0, v1]}")
    n = grid or (25 if space in ("pose", "planar-pose") else 101)
    t0 = time.perf_counter()
    kw = {"n_starts": n_starts, "workers": workers}
    if n_angles is not None:
        kw["n_angles"] = n_angles
    if world is not None:
        kw["posture_check"] = world
    with _executor(executor, workers) as ex:
        g = ftws_grid(chain, order, plane=plane, grid=n, bounds=bounds, offset=offset,
                      space=space, joint_limits=joint_limits, method=method,
                      n_orientations=n_orientations, rng=seed, executor=ex,
                      certify=bool(certify), progress=progress, **kw)
    wall = time.perf_counter() - t0
    crit = critical_values(chain, space, plane=plane, rng=seed) if critical else None
    return FTWSResult(robot=spec, chain=chain, order=int(order), space=space, grid=g, n=n,
                      seed=seed, wall_s=wall, critical=crit)


# --------------------------------------------------------------------------- trajectories

def check_reach(chain, points, lines, file: str, space: str, rng=0) -> None:
    """Raise PathFileError naming the first line whose point the full arm cannot reach."""
    from modarm.faults import trajectory as T

    model = T.planar3r_of(chain)
    if model is not None:
        lo, hi = model.reach()
        r = np.linalg.norm(model.to_base(points), axis=-1)
        bad = np.flatnonzero((r < lo) | (r > hi))
        if len(bad):
            k = int(bad[0])
            raise T.PathFileError(file, int(lines[k]),
                                  f"a point within the arm's reach {lo:g} <= r <= {hi:g}",
                                  f"r = {r[k]:.6g}")
        return
    starts = 16
    rng = np.random.default_rng(rng)
    P = len(points)
    q0 = rng.uniform(-np.pi, np.pi, (P * starts, chain.dof))
    _, err = T.newton_project(chain, q0, np.repeat(points, starts, axis=0), space, iters=60)
    reach = (err.reshape(P, starts) < 1e-9).any(axis=1)
    if not reach.all():
        k = int(np.flatnonzero(~reach)[0])
        raise T.PathFileError(file, int(lines[k]), "a point within the arm's reach",
                              f"{','.join(f'{v:g}' for v in points[k])} (no inverse kinematics "
                              f"solution from {starts} starts)")


def trajectory(robot, path, *, order: int = 1, grid: tuple[int, int] | None = None,
               sigma_tol: float = 1e-3, window: int = 3, fail: tuple[int, int] | None = None,
               seed: int = 0):
    """A fault tolerant joint trajectory for a closed, repeated path (paper Sec. 5), or the
    proof on the grid that none exists.

    Parameters
    ----------
    robot : Robot, DHChain or spec
        One redundant DOF for the path: n = m + 1 (m = 2 planar, 3 spatial); for
        ``order=2`` a planar revolute 4R (n = m + 2). Joint limits are ignored (Sec. 5
        assumes none).
    path : path or array_like, shape (P, m)
        A CSV of ``x,y`` or ``x,y,z`` points (the first not repeated at the end), or the
        points; resampled to ``grid[0]`` points equally spaced in arc length.
    order : int
        1, or 2 for a planar 4R (:mod:`modarm.faults.trajectory.order2`: the frozen angles
        are sampled, 48 per joint; the trajectory found is then verified by simulating
        every first failure at every path sample with its exact angle and every second
        failure along the continuation, by Newton tracking).
    grid : (NA, NB), optional
        Path samples and beta samples (default 360 x 360 planar, 48 x 48 spatial; order 2:
        36 x 36, NB samples of the last link's angle and NB of the 3R's beta, the frozen
        3Rs' grids 2 NB and, in the verification, 4 NB).
    sigma_tol : float
        A ROD with sigma_min <= this counts as singular.
    window : int
        Largest beta index step between consecutive path samples.
    fail : (joint, sample), optional
        Also the alternate trajectory when joint (1-based) freezes at path sample (0-based).
    seed : int

    Returns
    -------
    FTTrajectoryResult, or Order2TrajectoryResult for ``order=2``
    """
    from modarm.faults import trajectory as T
    from modarm.faults.results import FTTrajectoryResult
    from modarm.limits import MAX_TRAJECTORY_GRID as most
    from modarm.task.tables import read_path

    t0 = time.perf_counter()
    spec, chain = _robot(robot)
    chain = chain.without_limits()
    if order not in (1, 2):
        raise RequestError(f"--order: task specific fault tolerance is implemented for order "
                           f"1 (n = m + 1) and 2 (planar 4R, n = m + 2), got {order}")
    space = T.task_space(chain)
    m = 2 if space == "planar-position" else 3
    if order == 2 and (space != "planar-position" or chain.dof != 4):
        raise RequestError(f"--order 2: implemented for planar revolute chains with n = m + 2 "
                           f"= 4 joints (planar positions); robot {spec!r} has n = "
                           f"{chain.dof}" + ("" if space == "planar-position" else
                                              f" and works in {space}")
                           + " (order 1 needs n = m + 1)")
    if order == 2 and fail is not None:
        raise RequestError("--fail: the alternate trajectory is written for order 1 only "
                           "(order 2 simulates every failure sequence itself)")
    na, nb = grid or ((48, 48) if m == 3 else (36, 36) if order == 2 else (360, 360))
    if not (3 <= na <= most and 8 <= nb <= most):
        raise RequestError(f"--grid: expected 3 <= NA <= {most} and 8 <= NB <= {most}, "
                           f"got {na},{nb}")
    if order == 2 and not (na <= 120 and nb <= 64):
        raise RequestError(f"--grid: order 2 expects NA <= 120 and NB <= 64 (its grid is "
                           f"NA x NB x NB per sheet, 4 x 48 frozen 3R grids of NA x 4 NB), "
                           f"got {na},{nb}")
    if window < 1:
        raise RequestError(f"--window: expected an integer >= 1, got {window}")
    if not sigma_tol > 0:
        raise RequestError(f"--sigma-tol: expected a number > 0, got {sigma_tol}")
    if order == 1 and chain.dof != m + 1:
        raise RequestError(f"robot {spec!r} has n = {chain.dof} joints; a task specific "
                           f"fault tolerant trajectory needs one redundant DOF: n = m + 1 = "
                           f"{m + 1} for {space}"
                           + (" (a planar 4R: --order 2)" if chain.dof == 4 and m == 2 else ""))
    if fail is not None:
        j, i = fail
        if not (1 <= j <= chain.dof and 0 <= i < na):
            raise RequestError(f"--fail: expected joint 1..{chain.dof} and sample "
                               f"0..{na - 1}, got {j}:{i}")
    if isinstance(path, (str, os.PathLike)):
        file = os.fspath(path)
        points, lines = read_path(file, dim=m, error=T.PathFileError)
    else:
        file = "<path>"
        points = np.asarray(path, dtype=float).reshape(-1, m)
        lines = np.arange(1, len(points) + 1)
    T.check_closed_path(points, lines, file)
    check_reach(chain, points, lines, file, space, rng=seed)
    samples = T.resample_closed(points, na)
    if order == 2:
        inputs = {"path": file, "order": 2, "grid": [na, nb], "sigma_tol": sigma_tol,
                  "window": window, "fail": None}
        try:
            res = T.fault_tolerant_trajectory_order2(chain, samples, nphi=nb, nb=nb,
                                                     nb3=2 * nb, sigma_tol=sigma_tol,
                                                     window=window)
        except T.PathFileError as exc:
            raise T.PathFileError(file, None, exc.expected,
                                  exc.got + " (between listed points)") from None
        ver = (T.verify_order2(chain, samples, res.q, sigma_tol=sigma_tol, nb3=4 * nb,
                               window=window) if res.fault_tolerant else None)
        return T.Order2TrajectoryResult(robot=spec, chain=chain, analysis=res,
                                        verification=ver, inputs=inputs, seed=seed,
                                        wall_s=time.perf_counter() - t0)
    try:
        res = T.fault_tolerant_trajectory(chain, samples, order=order, nb=nb,
                                          sigma_tol=sigma_tol, window=window, rng=seed)
    except T.PathFileError as exc:  # a resampled point between reachable ones
        raise T.PathFileError(file, None, exc.expected,
                              exc.got + " (between listed points)") from None
    alternate = None
    if fail is not None and res.fault_tolerant:
        j, i = fail[0] - 1, fail[1]
        q_alt, sig = T.alternate_trajectory(chain, samples, res.q, j, i)
        alternate = {"joint": j + 1, "sample": i, "frozen_deg": float(np.degrees(res.q[i, j])),
                     "samples": [(i + k) % na for k in range(na + 1)],
                     "theta_deg": np.degrees(q_alt), "min_sigma": sig}
    inputs = {"path": file, "order": order, "grid": [na, nb], "sigma_tol": sigma_tol,
              "window": window, "fail": None if fail is None else f"{fail[0]}:{fail[1]}"}
    return FTTrajectoryResult(robot=spec, chain=chain, analysis=res, inputs=inputs, seed=seed,
                              alternate=alternate, wall_s=time.perf_counter() - t0)


# --------------------------------------------------------------------------- sweeps

def sweep(tasks, seeds, out_dir, *, budget: int | None = None, executor=None,
          workers: int = 1, progress=None):
    """One design search per task file and seed, resumable (:func:`modarm.scale.sweep.run_sweep`).

    Writes ``out_dir/<task stem>/seed-<S>.json`` (``modarm.design/1``) as jobs finish and
    ``out_dir/summary.json`` (``modarm.sweep/1``) + ``summary.md``; a rerun keeps finished
    jobs. ``seeds`` may be a list of ints or text like ``"1-20"``.

    Returns
    -------
    SweepResult
    """
    from modarm.scale.sweep import parse_seeds, run_sweep

    if isinstance(seeds, str):
        seeds = parse_seeds(seeds)
    tasks = [tasks] if isinstance(tasks, (str, os.PathLike)) else list(tasks)
    return run_sweep(tasks, list(seeds), Path(out_dir), budget=budget, executor=executor,
                     workers=workers, progress=progress)


__all__ = ["SPACES", "check_reach", "design", "ft_check", "ftws", "load_robot", "load_task",
           "read_points", "sweep", "task_with_fault_tolerance", "trajectory"]
