"""``modarm trajectory``: a fault tolerant joint trajectory for a closed path (paper Sec. 5).

::

    modarm trajectory ROBOT PATH --order 1 [--grid NA,NB] -o traj.json [--png DIR]
                      [--sigma-tol S] [--window W] [--fail J:I] [--seed N]

``--fail J:I``: joint J (1..n) freezes at path sample I (1..NA), both numbered from 1 as
everywhere on the command line; the library's ``fail=`` takes a 0-based sample.

``--order 2`` (a planar revolute 4R, two redundant DOFs for planar positions): a trajectory
that survives any two successive joint failures
(:mod:`modarm.faults.trajectory.order2`), then verified by simulating every failure
sequence at the path samples; exit 0 only when it is found and the verification passes.

ROBOT as for ``modarm ftws`` (``planar:1,1,1``, ``template:...``, a ``modarm.robot/1`` file or a
design result). PATH is a CSV of the points of a closed path, ``x,y`` (planar robot) or
``x,y,z``, optional header row, the first point not repeated at the end. The path is resampled
to NA points equally spaced in arc length (sample 1 = the first point, alpha = 0).

Exit status: 0 a fault tolerant trajectory was found and written; 1 none exists on the grid
(the file is still written, with ``"fault_tolerant": false`` and the reason); 2 bad input.
"""

from __future__ import annotations

import os


def register(subparsers) -> None:
    from modarm.cli_inputs import ROBOT_HELP, InputFile, epilog

    p = subparsers.add_parser(
        "trajectory", help="fault tolerant joint trajectory for a closed path (Sec. 5)",
        description="Find a joint trajectory along a closed, repeated path such that after any "
                    "one joint freezes the remaining arm can still finish the task (paper Sec. "
                    "5), or prove on the (alpha, beta) grid that none exists (exit 1). alpha "
                    "is the fraction of the path's length from its first point (0 to 1); "
                    "path samples and joints are numbered from 1, angles in degrees.",
        **epilog("modarm trajectory planar:1,1,1 planar-circle-ok -o out/traj.json --png "
                 "out/traj/",
                 "modarm trajectory spatial4-robot spatial4-circle-ok --grid 48,48 --fail 3:11 "
                 "-o out/sp.json",
                 "modarm trajectory planar:1,1,1,1 planar4r-circle-ok --order 2 -o out/t2.json  "
                 "# any 2 failures"))
    p.add_argument("robot", metavar="ROBOT", type=InputFile("robot"), help=ROBOT_HELP)
    p.add_argument("path", metavar="PATH", type=InputFile("path"),
                   help="CSV of x,y[,z] points of a closed path (or an example's name)")
    p.add_argument("--order", type=int, default=1,
                   help="order of fault tolerance: 1 (n = m + 1), or 2 for a planar 4R "
                        "(n = m + 2; the trajectory found is verified by simulating failure "
                        "sequences; no --png, no --fail)")
    p.add_argument("--grid", default=None, metavar="NA,NB",
                   help="path samples and beta samples (default 360,360 planar, 48,48 spatial, "
                        "36,36 for --order 2)")
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="result file (modarm.trajectory/1 JSON)")
    p.add_argument("--png", default=None, metavar="DIR",
                   help="also draw the preimage, the acceptable set and beta(alpha) (Figs. 10-12)")
    p.add_argument("--sigma-tol", type=float, default=1e-3,
                   help="a ROD with sigma_min <= this counts as singular (default 1e-3)")
    p.add_argument("--window", type=int, default=3,
                   help="largest beta index step between path samples (default 3)")
    p.add_argument("--fail", default=None, metavar="J:I",
                   help="also write the alternate trajectory when joint J freezes at path "
                        "sample I (both numbered from 1: J in 1..DOF, I in 1..NA)")
    p.add_argument("--seed", type=int, default=0, help="seed of the numerical preimage's starts")
    p.set_defaults(run=run)


def _parse_grid(text, spatial: bool, order: int = 1):
    from modarm.errors import RequestError
    if text is None:
        return (48, 48) if spatial else (36, 36) if order == 2 else (360, 360)
    try:
        na, nb = (int(v) for v in text.split(","))
    except ValueError:
        raise RequestError(f"--grid: expected NA,NB (two integers), got {text!r}") from None
    from modarm.limits import MAX_TRAJECTORY_GRID as most
    if not (3 <= na <= most and 8 <= nb <= most):
        raise RequestError(f"--grid: expected 3 <= NA <= {most} and 8 <= NB <= {most}, "
                           f"got {text!r}")
    return na, nb


def _parse_fail(text, n: int, na: int):
    from modarm.errors import RequestError
    if text is None:
        return None
    try:
        j, i = (int(v) for v in text.split(":"))
    except ValueError:
        raise RequestError(f"--fail: expected J:I (joint 1..{n}, path sample 1..{na}), "
                           f"got {text!r}") from None
    if not (1 <= j <= n and 1 <= i <= na):
        raise RequestError(f"--fail: expected joint 1..{n} and path sample 1..{na}, "
                           f"got {text!r}")
    return j - 1, i - 1  # 0-based


#: the pictures ``--png DIR`` writes (:func:`modarm.render.trajectory.save_figures`)
FIGURES = ("path.png", "preimage.png", "acceptable.png", "beta.png")


def _save_pictures(res, directory, chain) -> list:
    """The four pictures, each appearing whole or not at all (drawn in a temporary folder
    beside DIR, then renamed into it)."""
    import os
    import shutil
    import tempfile
    from pathlib import Path

    from modarm._io import deferred_sigint
    from modarm.render.trajectory import save_figures

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".modarm-png-", dir=d))
    try:
        made = save_figures(res, tmp, chain=chain)
        out = []
        with deferred_sigint():
            for p in made:
                os.chmod(p, 0o666 & ~_umask())
                os.replace(p, d / p.name)
                out.append(d / p.name)
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def run(args) -> int:
    from modarm import api
    from modarm._io import check_outputs
    from modarm.cli_inputs import SEED, Bound, check_bounds, is_builtin, load_robot_spec
    from modarm.faults import trajectory as T

    check_bounds(args, {"seed": SEED, "order": Bound(0, 31), "window": Bound(1, 10**6),
                        "sigma_tol": Bound(0.0, 1e6, above=True)})
    inputs = [("PATH", args.path)] + ([] if is_builtin(args.robot) else [("ROBOT", args.robot)])
    pngs_out = [("--png", os.path.join(args.png, f)) for f in FIGURES] if args.png else []
    check_outputs(inputs, [("-o", args.output)] + pngs_out)
    robot = load_robot_spec(args.robot)
    args.result_file = (args.output, "modarm.trajectory/1")  # what a bug below still writes
    chain = robot.chain
    spatial = T.task_space(chain) != "planar-position"
    grid = _parse_grid(args.grid, spatial=spatial, order=args.order)
    if args.order not in (1, 2):
        from modarm.errors import RequestError

        raise RequestError(f"--order: task specific fault tolerance is implemented for order 1 "
                           f"and, for a planar 4R, order 2, got {args.order}")
    if args.order == 2 and args.png:
        from modarm.errors import RequestError

        raise RequestError("--png: the pictures are drawn for order 1 only (order 2's "
                           "preimage is 2-D per path point)")
    fail = _parse_fail(args.fail, chain.dof, grid[0])
    result = api.trajectory(robot, args.path, order=args.order, grid=grid,
                            sigma_tol=args.sigma_tol, window=args.window,
                            fail=None if fail is None else (fail[0] + 1, fail[1]),
                            seed=args.seed)
    pngs = _save_pictures(result.analysis, args.png, result.chain) if args.png else []
    result.write(args.output)
    args.result_file = None  # written: a later failure must not replace it
    print(result.message)
    for p in pngs:
        print(f"  picture: {p}")
    a = result.alternate
    if a is not None:
        print(f"  joint {a['joint']} frozen at path sample {a['sample'] + 1} of {grid[0]} "
              f"({a['frozen_deg']:.2f} deg): the remaining arm follows the path, min sigma "
              f"{a['min_sigma']:.4g}")
    print(f"  written: {args.output}")
    return result.status
