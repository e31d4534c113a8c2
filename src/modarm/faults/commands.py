"""``modarm ftws``, ``modarm ft-check`` and ``modarm template``: fault tolerance commands.

``ROBOT`` is a built-in (``planar:1,1,1,1``, ``template:5dof?a=0.3&b=0.2``, ``template:8dof``)
or a ``modarm.robot/1`` / ``modarm.design/1`` file (:func:`modarm.load_robot`); each command calls
the library (:mod:`modarm.api`) and prints its result.
Joints are numbered from 1 on the command line and in files (the paper's DOF numbers);
angles are degrees.
"""

from __future__ import annotations

import argparse

SPACE_CHOICES = ("position", "pose", "planar-position", "planar-pose")


def _check_common(args) -> None:
    """The numeric options of ftws / ft-check within :mod:`modarm.limits` (one line each)."""
    from modarm import limits as L
    from modarm.cli_inputs import SEED, WORKERS, Bound, check_bounds

    check_bounds(args, {"order": Bound(0, L.MAX_DOF - 1), "angles": Bound(1, L.MAX_ANGLES),
                        "starts": Bound(1, L.MAX_STARTS), "seed": SEED, "workers": WORKERS,
                        "grid": Bound(2, L.MAX_GRID), "orientations": Bound(1, L.MAX_STARTS),
                        "offset": Bound(), "bounds": Bound()})


def _robot_input(spec: str) -> list[tuple[str, str]]:
    """The ROBOT argument as an input file for :func:`modarm._io.check_outputs` (none for
    a built-in)."""
    from modarm.cli_inputs import is_builtin

    return [] if is_builtin(spec) else [("ROBOT", spec)]


def _world_args(args) -> dict:
    """``task`` / ``physical`` of :func:`modarm.api.ft_check` and :func:`modarm.api.ftws`:
    a design is checked in its task's world unless ``--kinematic``; ``--task`` requires it."""
    if args.kinematic:
        return {"physical": False}
    if args.task is not None:
        return {"task": args.task, "physical": True}
    return {}


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--order", "-k", type=int, default=1, help="fault tolerance order k (default 1)")
    p.add_argument("--space", default=None,
                   help="task space: position, pose, planar-position, planar-pose "
                        "(default: planar-position for planar chains, position below 6 DOF, "
                        "else pose)")
    p.add_argument("--joint-limits", action="store_true",
                   help="respect joint limits (off by default: the paper's theory has none)")
    p.add_argument("--angles", type=int, default=None,
                   help="frozen angle samples per joint (default 72 for k=1, 24 for k=2)")
    p.add_argument("--starts", type=int, default=8, help="random IK starts (default 8)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="cores: threads of this process (processes for a check in a task's "
                        "world), or with --executor the processes or dask://local workers "
                        "(default: one per core, for large grids and for dask://local; same "
                        "result)")
    p.add_argument("--executor", default=None, metavar="SPEC",
                   help="where sample blocks run: local, process, dask://HOST:PORT or "
                        "dask://local (default $MODARM_EXECUTOR, else --workers threads)")
    p.add_argument("--method", choices=("auto", "numeric", "closed-form"), default="auto",
                   help="closed form for planar positional chains without limits (auto)")
    w = p.add_mutually_exclusive_group()
    w.add_argument("--task", default=None, metavar="TASK",
                   help="a design's task file (default: the one the design names): every "
                        "ROD posture must also avoid its obstacles and itself and hold the "
                        "load")
    w.add_argument("--kinematic", action="store_true",
                   help="the paper's kinematic check only, even for a design in its task "
                        "(no obstacles, self-collision or torques)")


def register(subparsers) -> None:
    """Add ``ftws``, ``ft-check`` and ``template``."""
    from modarm.cli_inputs import ROBOT_HELP, InputFile, epilog

    p = subparsers.add_parser(
        "ftws", help="fault tolerant workspace cross-section (paper Secs. 3-4)",
        description="Classify a grid over a plane cross-section as inside or outside the k-th "
                    "order fault tolerant workspace (every k-ROD, every frozen angle, still "
                    "reaches the point) and write modarm.ftws/1 JSON. Joints are numbered from "
                    "1, angles in degrees.",
        **epilog("modarm ftws planar:1,1,1,0.5 --order 1 --png out/annulus.png   # closed "
                 "form: [0.5, 1.5]",
                 "modarm ftws template:5dof --plane xz --grid 101 --bounds 0 3 -3 3 "
                 "--png out/fig8.png",
                 "modarm ftws 'template:5dof?a=0.3&b=0.2&scale=1.25' --grid 31   # Table 3, "
                 "scaled"))
    p.add_argument("robot", metavar="ROBOT", type=InputFile("robot"), help=ROBOT_HELP)
    _common(p)
    p.add_argument("--plane", default=None,
                   help="cross-section plane: xz (default for spatial), xy (planar), yz")
    p.add_argument("--offset", type=float, default=0.0, help="third coordinate of the plane")
    p.add_argument("--grid", type=int, default=None,
                   help="samples per axis (default 101 for positions, 25 for poses: every "
                        "sample is checked in --orientations orientations)")
    p.add_argument("--bounds", type=float, nargs=4, metavar=("U0", "U1", "V0", "V1"),
                   default=None, help="plane ranges (default: the reach)")
    p.add_argument("--orientations", type=int, default=8,
                   help="orientations per point for pose spaces (default 8)")
    p.add_argument("--no-critical", action="store_true",
                   help="do not compute critical values for the picture")
    p.add_argument("--certify", action="store_true",
                   help="also prove every cell the sampling calls fault tolerant for every "
                        "frozen value (order 1; several times the sampled grid's time): each "
                        "cell certified, sampled (not certified) or failing between the "
                        "samples (then outside)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress line on stderr (--certify)")
    p.add_argument("-o", "--output", default=None, help="write modarm.ftws/1 JSON here")
    p.add_argument("--png", default=None, help="draw the cross-section (like the paper's Fig. 8)")
    p.set_defaults(run=run_ftws)

    c = subparsers.add_parser(
        "ft-check", help="is each given point fault tolerant? (exit 1 if not all)",
        description="For each point of a CSV file (x,y,z for positions; x,y,z,Xrot,Yrot,Zrot "
                    "degrees for poses; x,y,heading_deg for planar poses) print 'fault "
                    "tolerant' or the failing frozen joint(s) and angle(s). Exit 0 when all "
                    "are fault tolerant, 1 otherwise. Points and joints are numbered from 1, "
                    "angles in degrees.",
        **epilog("modarm ft-check template:5dof examples/template5-points.csv --order 1   # "
                 "exit 1 here",
                 "modarm ft-check out/ft.json ft-task-points --order 1 --joint-limits   # a "
                 "design, an example CSV",
                 "modarm ft-check 'template:5dof?scale=1.3' template5-points   # exit 0: "
                 "scaled by 1.3"))
    c.add_argument("robot", metavar="ROBOT", type=InputFile("robot"), help=ROBOT_HELP)
    c.add_argument("points", metavar="POINTS", type=InputFile("points"),
                   help="CSV file of points, one per row (or an example's name)")
    _common(c)
    c.set_defaults(run=run_ft_check)

    t = subparsers.add_parser(
        "template", help="fault tolerant design templates (Tables 3, 4)",
        description="Sec. 4.5 design templates. 'scale NAME POINTS': the smallest scale factor "
                    "that puts every point (CSV x,y,z, base frame) in the FTWS of the scaled "
                    "template. 'show NAME': the D-H table (optionally written as a "
                    "modarm.robot/1 file with -o).",
        **epilog("modarm template scale 5dof examples/template5-points.csv   # 1.25 here",
                 "modarm template show 8dof --a 0.3 --b 0.2   # Table 4's D-H table",
                 "modarm template show 5dof --scale 1.25 -o out/t5.json   # as a robot file"))
    t.add_argument("action", metavar="ACTION", choices=("scale", "show"),
                   help="scale: the smallest scale factor putting POINTS in the FTWS; show: "
                        "the D-H table")
    t.add_argument("name", metavar="NAME", choices=("5dof", "8dof"),
                   help="the template: 5dof (Table 3, positions) or 8dof (Table 4, poses)")
    t.add_argument("points", nargs="?", default=None, metavar="POINTS",
                   type=InputFile("points"),
                   help="scale: CSV file of x,y,z points in the base frame (or an example's "
                        "name)")
    t.add_argument("--a", type=float, default=0.3, help="offset a (default 0.3)")
    t.add_argument("--b", type=float, default=0.2, help="offset b (default 0.2)")
    t.add_argument("--scale", type=float, default=1.0, help="for show: scale factor")
    t.add_argument("--numeric", action="store_true",
                   help="scale: bisection with the numerical FTWS instead of the analytic region")
    t.add_argument("-o", "--output", default=None, help="show: write a modarm.robot/1 file")
    t.set_defaults(run=run_template)


# ------------------------------------------------------------------------------------------
# shared


def read_points(path, space: str):
    """:func:`modarm.api.read_points` (targets and the rows as read)."""
    from modarm.api import read_points as read

    return read(path, space)


# ------------------------------------------------------------------------------------------
# ftws


def run_ftws(args) -> int:
    from modarm import api
    from modarm._io import atomic_path, check_outputs
    from modarm.cli_inputs import load_robot_spec
    from modarm.errors import RequestError
    from modarm.scale.executor import cli_spec

    _check_common(args)
    if args.png:
        from modarm.cli_inputs import check_picture_suffix

        check_picture_suffix(args.png, "--png")
    check_outputs(_robot_input(args.robot) + ([("--task", args.task)] if args.task else []),
                  [("-o", args.output, "json"), ("--png", args.png, "picture")])
    if args.output and args.png and _same_target(args.output, args.png):
        raise RequestError(f"-o and --png: expected two different files, got {args.png} twice")
    robot = load_robot_spec(args.robot)
    if args.output:
        args.result_file = (args.output, "modarm.ftws/1")  # what a bug below still writes
    bounds = None
    if args.bounds is not None:
        u0, u1, v0, v1 = args.bounds
        bounds = ((u0, u1), (v0, v1))
    progress = CertifyProgress() if args.certify and not args.quiet else None
    try:
        result = api.ftws(robot, order=args.order, plane=args.plane, grid=args.grid,
                          bounds=bounds, offset=args.offset, space=args.space,
                          joint_limits=args.joint_limits, n_angles=args.angles,
                          n_starts=args.starts, n_orientations=args.orientations,
                          seed=args.seed, method=args.method, workers=args.workers,
                          executor=cli_spec(args.executor),
                          critical=bool(args.png) and not args.no_critical,
                          certify=args.certify, progress=progress, **_world_args(args))
    finally:
        if progress is not None:
            progress.close()
    lines = result.lines()
    print(f"{args.robot}: {lines[0]}")
    for line in lines[1:]:
        print(line)
    if args.output:
        result.write(args.output)
        args.result_file = None  # written: a later failure must not replace it
        print(f"  wrote {args.output}")
    if args.png:
        from modarm.render.ftws import render_ftws

        g, chain = result.grid, result.chain
        overlay = None
        if (args.robot.startswith("template:") and g.plane == "xz"
                and result.space in ("position", "pose")):
            overlay = ("table3", float(chain.a[0]))  # the template's scale: a_1 = scale
        with atomic_path(args.png) as tmp:  # the picture appears whole or not at all
            render_ftws(g, tmp, critical=result.critical, overlay=overlay,
                        title=f"{args.robot}  order {args.order}  ({result.space})")
        print(f"  wrote {args.png}")
    return 0


class CertifyProgress:
    """The certification's progress line on stderr: targets certified of all, elapsed time
    and an estimate of the rest (redrawn in place on a terminal, else a line every few
    seconds)."""

    def __init__(self, stream=None, interval: float = 5.0):
        import sys
        import time

        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = 0.2 if self.tty else interval
        self.clock = time.perf_counter
        self.t0 = self.clock()
        self.last: float | None = None
        self.info = None

    def line(self, info) -> str:
        done, total = info["done"], info["total"]
        t = self.clock() - self.t0
        eta = f", about {t * (total - done) / done:.0f} s left" if 0 < done < total else ""
        return f"certifying: {done}/{total} targets, {t:.0f} s{eta}"

    def __call__(self, info) -> None:
        self.info = info
        now = self.clock()
        if self.last is not None and now - self.last < self.interval \
                and info["done"] < info["total"]:
            return
        self.last = now
        self.stream.write(("\r" + self.line(info).ljust(72)) if self.tty
                          else self.line(info) + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self.info is not None:
            self.stream.write("\n")
            self.stream.flush()


def _same_target(a, b) -> bool:
    import os

    return os.path.realpath(a) == os.path.realpath(b)


# ------------------------------------------------------------------------------------------
# ft-check


def run_ft_check(args) -> int:
    from modarm import api
    from modarm.cli_inputs import load_robot_spec
    from modarm.scale.executor import cli_spec

    _check_common(args)
    result = api.ft_check(load_robot_spec(args.robot), args.points, order=args.order,
                          space=args.space, joint_limits=args.joint_limits,
                          n_angles=args.angles, n_starts=args.starts, seed=args.seed,
                          method=args.method, workers=args.workers,
                          executor=cli_spec(args.executor), **_world_args(args))
    for line in result.lines():
        print(line)
    return result.status


# ------------------------------------------------------------------------------------------
# template


def run_template(args) -> int:
    import numpy as np

    from modarm import limits as L
    from modarm._io import check_outputs
    from modarm.cli_inputs import Bound, check_bounds
    from modarm.errors import RequestError
    from modarm.faults.templates import TEMPLATES, template_scale

    check_bounds(args, {"a": Bound(0.0, L.MAX_MAGNITUDE), "b": Bound(0.0, L.MAX_MAGNITUDE),
                        "scale": Bound(0.0, L.MAX_MAGNITUDE, above=True)})
    check_outputs([("POINTS", args.points)], [("-o", args.output)])
    if args.action == "show":
        chain = TEMPLATES[args.name](args.a, args.b, args.scale)
        print(f"template {args.name} (paper Table {3 if args.name == '5dof' else 4}), "
              f"a={args.a:g}, b={args.b:g}, scale={args.scale:g}")
        print("  DOF        d        a   alpha_deg")
        for i in range(chain.n):
            print(f"  {i + 1:3d} {chain.d[i]:8.4g} {chain.a[i]:8.4g} "
                  f"{np.degrees(chain.alpha[i]):11.4g}")
        if args.output:
            from modarm.export.results import robot_payload, write_json_atomic
            write_json_atomic(args.output, robot_payload(chain, name=chain.name))
            print(f"  wrote {args.output}")
        return 0
    if args.points is None:
        raise RequestError("template scale: expected a POINTS file (CSV x,y,z), got none")
    pts, _ = read_points(args.points, "position")
    lam = template_scale(args.name, pts, numeric=args.numeric)
    print(f"smallest scale factor for template {args.name}: {lam:.6g}"
          f" ({len(pts)} points; FTWS of the unit template scaled by it contains them all)")
    return 0
