"""``modarm trajectory``: a fault tolerant joint trajectory for a closed path (paper Sec. 5).

::

    modarm trajectory ROBOT PATH --order 1 [--grid NA,NB] -o traj.json [--png DIR]
                      [--sigma-tol S] [--window W] [--fail J:I] [--seed N]

ROBOT as for ``modarm ftws`` (``planar:1,1,1``, ``template:...``, a ``modarm.robot/1`` file or a
design result). PATH is a CSV of the points of a closed path, ``x,y`` (planar robot) or
``x,y,z``, optional header row, the first point not repeated at the end. The path is resampled
to NA points equally spaced in arc length (sample 0 = the first point).

Exit status: 0 a fault tolerant trajectory was found and written; 1 none exists on the grid
(the file is still written, with ``"fault_tolerant": false`` and the reason); 2 bad input.
"""

from __future__ import annotations

import os
import time


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "trajectory", help="fault tolerant joint trajectory for a closed path (Sec. 5)",
        description="Find a joint trajectory along a closed, repeated path such that after any "
                    "one joint freezes the remaining arm can still finish the task (paper Sec. "
                    "5), or prove on the (alpha, beta) grid that none exists (exit 1).")
    p.add_argument("robot", metavar="ROBOT",
                   help="planar:L1,L2,L3, template:..., a modarm.robot/1 file or a design result")
    p.add_argument("path", metavar="PATH", help="CSV of x,y[,z] points of a closed path")
    p.add_argument("--order", type=int, default=1, help="order of fault tolerance (only 1)")
    p.add_argument("--grid", default=None, metavar="NA,NB",
                   help="path samples and beta samples (default 360,360 planar, 48,48 spatial)")
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="result file (modarm.trajectory/1 JSON)")
    p.add_argument("--png", default=None, metavar="DIR",
                   help="also draw the preimage, the acceptable set and beta(alpha) (Figs. 10-12)")
    p.add_argument("--sigma-tol", type=float, default=1e-3,
                   help="a ROD with sigma_min <= this counts as singular (default 1e-3)")
    p.add_argument("--window", type=int, default=3,
                   help="largest beta index step between path samples (default 3)")
    p.add_argument("--fail", default=None, metavar="J:I",
                   help="also write the alternate trajectory when joint J (1-based) freezes at "
                        "path sample I (0-based)")
    p.add_argument("--seed", type=int, default=0, help="seed of the numerical preimage's starts")
    p.set_defaults(run=run)


def _parse_grid(text, spatial: bool):
    from modarm.errors import RequestError
    if text is None:
        return (48, 48) if spatial else (360, 360)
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
        raise RequestError(f"--fail: expected J:I (joint 1..{n}, sample 0..{na - 1}), "
                           f"got {text!r}") from None
    if not (1 <= j <= n and 0 <= i < na):
        raise RequestError(f"--fail: expected joint 1..{n} and sample 0..{na - 1}, got {text!r}")
    return j - 1, i


def check_reach(chain, points, lines, file: str, space: str, rng=0) -> None:
    """Raise PathFileError naming the first line whose point the full arm cannot reach."""
    import numpy as np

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
    import numpy as np

    from modarm._io import check_outputs
    from modarm.cli_inputs import SEED, Bound, check_bounds, is_builtin, load_robot
    from modarm.errors import RequestError
    from modarm.export.results import chain_to_dict, write_json_atomic
    from modarm.faults import trajectory as T
    from modarm.task.tables import read_path

    check_bounds(args, {"seed": SEED, "order": Bound(0, 31), "window": Bound(1, 10**6),
                        "sigma_tol": Bound(0.0, 1e6, above=True)})
    inputs = [("PATH", args.path)] + ([] if is_builtin(args.robot) else [("ROBOT", args.robot)])
    pngs_out = [("--png", os.path.join(args.png, f)) for f in FIGURES] if args.png else []
    check_outputs(inputs, [("-o", args.output)] + pngs_out)
    t0 = time.perf_counter()
    chain = load_robot(args.robot).without_limits()
    args.result_file = (args.output, "modarm.trajectory/1")  # what a bug below still writes
    if args.order != 1:
        raise RequestError(f"--order: task specific fault tolerance is implemented for order 1, "
                           f"got {args.order}")
    space = T.task_space(chain)
    m = 2 if space == "planar-position" else 3
    na, nb = _parse_grid(args.grid, spatial=m == 3)
    if args.window < 1:
        raise RequestError(f"--window: expected an integer >= 1, got {args.window}")
    if not args.sigma_tol > 0:
        raise RequestError(f"--sigma-tol: expected a number > 0, got {args.sigma_tol}")
    if chain.dof != m + 1:
        raise RequestError(f"robot {args.robot!r} has n = {chain.dof} joints; a task specific "
                           f"fault tolerant trajectory needs one redundant DOF: n = m + 1 = "
                           f"{m + 1} for {space}")
    fail = _parse_fail(args.fail, chain.dof, na)
    points, lines = read_path(args.path, dim=m, error=T.PathFileError)
    T.check_closed_path(points, lines, str(args.path))
    check_reach(chain, points, lines, str(args.path), space, rng=args.seed)
    path = T.resample_closed(points, na)
    try:
        res = T.fault_tolerant_trajectory(chain, path, order=args.order, nb=nb,
                                          sigma_tol=args.sigma_tol, window=args.window,
                                          rng=args.seed)
    except T.PathFileError as exc:  # a resampled point between reachable ones
        raise T.PathFileError(str(args.path), None, exc.expected,
                              exc.got + " (between listed points)") from None
    payload = trajectory_payload(res, chain_to_dict(chain))
    payload["inputs"] = {"robot": args.robot, "path": str(args.path), "order": args.order,
                         "grid": [na, nb], "sigma_tol": args.sigma_tol, "window": args.window,
                         "fail": args.fail}
    payload["seed"] = args.seed
    if fail is not None and res.fault_tolerant:
        j, i = fail
        q_alt, sig = T.alternate_trajectory(chain, path, res.q, j, i)
        payload["alternate"] = {"joint": j + 1, "sample": i, "frozen_deg": float(np.degrees(res.q[i, j])),
                                "samples": [(i + k) % na for k in range(na + 1)],
                                "theta_deg": np.degrees(q_alt), "min_sigma": sig}
    pngs = []
    if args.png:
        pngs = _save_pictures(res, args.png, chain)
    payload["wall_s"] = time.perf_counter() - t0
    write_json_atomic(args.output, payload)
    args.result_file = None  # written: a later failure must not replace it
    print(summary(res))
    for p in pngs:
        print(f"  picture: {p}")
    if "alternate" in payload:
        a = payload["alternate"]
        print(f"  joint {a['joint']} frozen at sample {a['sample']} ({a['frozen_deg']:.2f} deg): "
              f"the remaining arm follows the path, min sigma {a['min_sigma']:.4g}")
    print(f"  written: {args.output}")
    return 0 if res.fault_tolerant else 1


def trajectory_payload(res, robot: dict) -> dict:
    """DESIGN.md's ``modarm.trajectory/1`` document (without inputs, seed and timing)."""
    import numpy as np
    na, S, nb = res.pre.shape
    out = {
        "schema": "modarm.trajectory/1",
        "robot": robot,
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
    return out


def summary(res) -> str:
    """One or two human-readable lines."""
    na, S, nb = res.pre.shape
    grid = f"{na} x {nb}" + (f" x {S} sheets" if S > 1 else "")
    acc = f"{100 * res.acc.fraction:.1f}% of postures acceptable"
    if res.fault_tolerant:
        return (f"fault tolerant trajectory found ({grid} grid, {acc}): every ROD keeps "
                f"sigma_min >= {res.margin:.4g} along the path; largest joint step "
                f"{180 / 3.141592653589793 * res.max_step:.3f} deg")
    return f"no fault tolerant trajectory on the {grid} grid: {res.reason}"
