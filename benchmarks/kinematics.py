"""Kinematics benchmark: batched FK + Jacobian throughput and multi-start IK, on one core.

Run by hand (not part of the tests)::

    .venv/bin/python benchmarks/kinematics.py [--quick]

Prints, all measured in this run on one thread (``NUMBA_NUM_THREADS=1``):

- FK + Jacobian postures per second: the numba kernel (one kernel model per chain) vs the
  kernels before the model (``_kernels_before_model.py``, commit ffc4c33, revolute only; the
  baseline, timed alternately with the current kernel in this run), vs the batched NumPy
  reference (:mod:`modarm.kinematics.reference`, one frames pass per batch) and vs pinocchio
  called per posture (if ``import pinocchio`` works), with the ratios; the same chain with
  joint 3 prismatic (the cost of prismatic support);
- IK on 1,000 random reachable poses of the paper's Table 2 chain (Fig. 4 joint limits):
  success rate at 1e-6 position / 1e-5 rad and the time per solve, a solve being the whole
  multi-start call for one target (starts tried in order, first success stops), for the
  current kernel and the baseline (alternating per target; their answers must be identical).

Targets (issue 2): >= 2 M FK+Jacobian postures/s, >= 99.5 % IK success, median < 0.1 ms;
and (WP-B) no slower than the baseline: ratios current / baseline >= 1 within noise.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported: one core

import argparse
import time

import _kernels_before_model as OLD  # benchmarks/, the baseline kernels
import numpy as np
from _timing import best_time  # benchmarks/_timing.py, beside this script

from modarm.kinematics import DHChain, fk, fk_frames_ref, random_q
from modarm.kinematics import _kernels as K
from modarm.kinematics.fk import chain_arrays
from modarm.kinematics.jacobian import fk_jacobian, space_rows


def table2_chain() -> DHChain:
    """The paper's Table 2 7-DOF design with the Fig. 4 joint and wrist limits."""
    return DHChain(d=[1.1, 0.1, 1.8, 0.1, 1.6, 0.0, 0.05], a=[1.6, 0, 0, 0, 0, 0, 0],
                   alpha=np.radians([180, 90, -90, 90, 90, -90, 0]), theta_offset=np.zeros(7),
                   q_min=np.radians([-150, -150, -150, -150, -100, -150, -266]),
                   q_max=np.radians([150, 150, 150, 150, 100, 150, 266]))


def numpy_fk_jac(chain: DHChain, q: np.ndarray):
    """Batched NumPy reference: one frames pass, then tool pose and Jacobian (as jacobian_ref)."""
    F = fk_frames_ref(chain, q)
    T = F[..., -1, :, :] @ chain.n_T_tool
    Fj = F[..., chain.free, :, :]
    z, o = Fj[..., :3, 2], Fj[..., :3, 3]
    v = np.cross(z, T[..., None, :3, 3] - o)
    return T, np.swapaxes(np.concatenate([v, z], -1), -1, -2)


def pinocchio_model(chain: DHChain):
    """A pinocchio model of the D-H chain: a revolute-z joint per D-H row, placed at
    ``Tz(d) Tx(a) Rx(alpha)`` of the previous row times ``Rz(theta_offset)``, and a tool frame."""
    import pinocchio as pin

    def tz_tx_rx(d, a, alpha):
        c, s = np.cos(alpha), np.sin(alpha)
        R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        return pin.SE3(R, np.array([a, 0.0, d]))

    def rz(t):
        c, s = np.cos(t), np.sin(t)
        return pin.SE3(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.zeros(3))

    model = pin.Model()
    parent = 0
    place = pin.SE3(chain.world_T_base[:3, :3].copy(), chain.world_T_base[:3, 3].copy())
    for i in range(chain.n):
        parent = model.addJoint(parent, pin.JointModelRZ(), place * rz(chain.theta_offset[i]),
                                f"j{i + 1}")
        place = tz_tx_rx(chain.d[i], chain.a[i], chain.alpha[i])
    tool = place * pin.SE3(chain.n_T_tool[:3, :3].copy(), chain.n_T_tool[:3, 3].copy())
    fid = model.addFrame(pin.Frame("tool", parent, 0, tool, pin.FrameType.OP_FRAME))
    return model, fid


def _alternating_best(fns, repeat):
    """Best wall time of each function over ``repeat`` rounds, the functions alternating
    within each round (so a change of load hits both alike)."""
    best = [np.inf] * len(fns)
    for _ in range(repeat):
        for i, fn in enumerate(fns):
            best[i] = min(best[i], best_time(fn, 1))
    return best


def bench_fk_jac(chain: DHChain, n_numba: int, n_numpy: int, n_pin: int, repeat: int,
                 rec=None):
    rng = np.random.default_rng(0)
    model = chain.kernel_model()
    params, locked, locked_q, base, tool = chain_arrays(chain)
    q = random_q(chain, n_numba, rng)
    T_out = np.empty((n_numba, 4, 4))
    J_out = np.empty((n_numba, 6, chain.dof))
    T_old = np.empty((n_numba, 4, 4))
    J_old = np.empty((n_numba, 6, chain.dof))
    K.fk_jac_into(model, q[:10], T_out[:10], J_out[:10])  # JIT
    OLD.fk_jac_into(params, locked, locked_q, base, tool, q[:10], T_old[:10], J_old[:10])
    t_nb, t_old = _alternating_best(
        [lambda: K.fk_jac_into(model, q, T_out, J_out),
         lambda: OLD.fk_jac_into(params, locked, locked_q, base, tool, q, T_old, J_old)],
        repeat)
    same = np.array_equal(T_out, T_old) and np.array_equal(J_out, J_old)
    pr_chain = chain.replace(prismatic=np.arange(chain.n) == 2,
                             q_min=np.where(np.arange(chain.n) == 2, -0.5, chain.q_min),
                             q_max=np.where(np.arange(chain.n) == 2, 0.5, chain.q_max))
    pr_model = pr_chain.kernel_model()
    qp = random_q(pr_chain, n_numba, rng)
    K.fk_jac_into(pr_model, qp[:10], T_out[:10], J_out[:10])
    t_pr = best_time(lambda: K.fk_jac_into(pr_model, qp, T_out, J_out), repeat)
    K.fk_jac_into(model, q, T_out, J_out)
    t_pub = best_time(lambda: fk_jacobian(chain, q), repeat)
    qn = q[:n_numpy]
    Tn, Jn = numpy_fk_jac(chain, qn)
    assert np.allclose(Tn, T_out[:n_numpy], atol=1e-12) and np.allclose(Jn, J_out[:n_numpy],
                                                                         atol=1e-12)
    t_np = best_time(lambda: numpy_fk_jac(chain, qn), repeat)
    rate_nb = n_numba / t_nb
    rate_np = n_numpy / t_np
    print(f"FK+Jacobian, {chain.dof}-DOF, batch of {n_numba:,} (best of {repeat}):")
    print(f"  numba kernel (preallocated)  {rate_nb / 1e6:8.3f} M postures/s")
    print(f"  baseline kernel (ffc4c33)    {n_numba / t_old / 1e6:8.3f} M postures/s   "
          f"current / baseline = {t_old / t_nb:.3f}x; identical results: {same}")
    print(f"  joint 3 prismatic            {n_numba / t_pr / 1e6:8.3f} M postures/s   "
          f"prismatic / revolute = {t_nb / t_pr:.3f}x")
    print(f"  numba via fk_jacobian()      {n_numba / t_pub / 1e6:8.3f} M postures/s")
    print(f"  NumPy reference (batch {n_numpy:,}) {rate_np / 1e6:8.3f} M postures/s   "
          f"numba / NumPy = {rate_nb / rate_np:.1f}x")
    row = (f"**{rate_nb / 1e6:.2f} M postures/s**, {t_old / t_nb:.2f}x the kernel before the "
           f"`KernelModel` refactor; {rate_nb / rate_np:.1f}x the NumPy reference")
    what = f"FK + Jacobian, {chain.dof}-DOF, numba, one core"
    try:
        import pinocchio as pin
    except ImportError:
        print("  pinocchio: not installed (pip install pin), skipped")
        if rec is not None:
            rec.row(what, row, ">= 2 M/s")
        return
    model, fid = pinocchio_model(chain)
    data = model.createData()
    qp = q[:n_pin]
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def run_pin():
        for k in range(n_pin):
            Jp = pin.computeFrameJacobian(model, data, qp[k], fid, frame)  # runs FK too
            Mp = pin.updateFramePlacement(model, data, fid)
        return Mp, Jp

    Mp, Jp = run_pin()
    err = max(np.abs(Mp.homogeneous - T_out[n_pin - 1]).max(),
              np.abs(Jp - J_out[n_pin - 1]).max())
    t_pin = best_time(run_pin, repeat)
    rate_pin = n_pin / t_pin
    print(f"  pinocchio {pin.__version__} per posture      {rate_pin / 1e6:8.3f} M postures/s   "
          f"numba / pinocchio = {rate_nb / rate_pin:.1f}x   (max |diff| {err:.1e})")
    if rec is not None:
        rec.row(what, f"{row}, {rate_nb / rate_pin:.1f}x pinocchio {pin.__version__} called per "
                      "posture", ">= 2 M/s")


def bench_ik(chain: DHChain, n_targets: int, n_starts: int, max_iter: int, rec=None):
    rng = np.random.default_rng(1)
    target = fk(chain, random_q(chain, n_targets, rng))
    q0 = random_q(chain, (n_targets, n_starts), rng)  # fresh random starts for every target
    model = chain.kernel_model()
    params, locked, locked_q, base, tool = chain_arrays(chain)
    q_min = np.ascontiguousarray(chain.free_q_min)
    q_max = np.ascontiguousarray(chain.free_q_max)
    rows = space_rows("pose")
    S, dof = n_starts, chain.dof

    def outs(T):
        return (np.empty((T, S, dof)), np.empty((T, S), np.bool_), np.empty((T, S)),
                np.empty((T, S)), np.empty((T, S), np.int64))

    new_out, old_out = outs(1) + (np.empty((1, S), np.int64),), outs(1)
    old_args = (params, locked, locked_q, base, tool, q_min, q_max)
    K.ik_solve_flat(model, target[:1], q0[:1], rows, max_iter, 1e-6, 1e-5, True, *new_out)  # JIT
    OLD.ik_solve_flat(*old_args, target[:1], q0[:1], rows, max_iter, 1e-6, 1e-5, True, *old_out)
    times = np.empty(n_targets)
    times_old = np.empty(n_targets)
    ok = np.empty(n_targets, bool)
    starts_used = np.empty(n_targets, int)
    iters = np.empty(n_targets, int)
    same = True
    for t in range(n_targets):
        Tt, qt = target[t:t + 1], q0[t:t + 1]
        for which in ((0, 1) if t % 2 == 0 else (1, 0)):  # alternate who runs first
            t0 = time.perf_counter()
            if which == 0:
                K.ik_solve_flat(model, Tt, qt, rows, max_iter, 1e-6, 1e-5, True, *new_out)
                times[t] = time.perf_counter() - t0
            else:
                OLD.ik_solve_flat(*old_args, Tt, qt, rows, max_iter, 1e-6, 1e-5, True, *old_out)
                times_old[t] = time.perf_counter() - t0
        same = same and all(np.array_equal(a, b) for a, b in zip(new_out[:5], old_out))
        ok[t] = new_out[1].any()
        starts_used[t] = np.argmax(new_out[1][0]) + 1 if ok[t] else S
        iters[t] = new_out[4].sum()
    # the whole batch in one call (per-call overhead amortised), current and baseline
    big = outs(n_targets) + (np.empty((n_targets, S), np.int64),)
    big_old = outs(n_targets)
    t_batch, t_batch_old = _alternating_best(
        [lambda: K.ik_solve_flat(model, target, q0, rows, max_iter, 1e-6, 1e-5, True, *big),
         lambda: OLD.ik_solve_flat(*old_args, target, q0, rows, max_iter, 1e-6, 1e-5, True,
                                   *big_old)], 3)
    ms = times * 1e3
    ms_old = times_old * 1e3
    print(f"IK, paper Table 2 chain (Fig. 4 limits), {n_targets:,} random reachable poses, "
          f"up to {S} random starts, max_iter {max_iter}, tol 1e-6 / 1e-5 rad:")
    print(f"  success {ok.mean() * 100:.2f} %  ({ok.sum()}/{n_targets})")
    print(f"  time per solve (one kernel call per target): median {np.median(ms):.4f} ms, "
          f"mean {ms.mean():.4f} ms, p95 {np.percentile(ms, 95):.4f} ms, max {ms.max():.3f} ms")
    print(f"  baseline kernel (ffc4c33): median {np.median(ms_old):.4f} ms, mean "
          f"{ms_old.mean():.4f} ms; current / baseline speed = "
          f"{ms_old.sum() / ms.sum():.3f}x (total), {np.median(ms_old / ms):.3f}x (median "
          f"per target); identical answers: {same}")
    print(f"  FK+Jacobian evaluations per solve: median {np.median(iters):.0f}, "
          f"mean {iters.mean():.1f}; starts used: median {np.median(starts_used):.0f}, "
          f"mean {starts_used.mean():.2f}")
    print(f"  all {n_targets:,} targets in one call: {t_batch * 1e3:.1f} ms "
          f"({t_batch / n_targets * 1e3:.4f} ms per target), success "
          f"{big[1].any(1).mean() * 100:.2f} %; baseline {t_batch_old * 1e3:.1f} ms: "
          f"current / baseline speed = {t_batch_old / t_batch:.3f}x (best of 3)")
    if rec is not None:
        rec.row(f"IK, Table 2 chain with Fig. 4 limits, {n_targets:,} random reachable poses, "
                "1e-6 / 1e-5 rad",
                f"**{ok.mean() * 100:.1f} %** success, median **{np.median(ms):.3f} ms** per "
                f"solve (p95 {np.percentile(ms, 95):.2f} ms); all {n_targets:,} in one call "
                f"{t_batch * 1e3:.1f} ms, {t_batch_old / t_batch:.2f}x the kernel before the "
                f"refactor (its per-call median {np.median(ms_old / ms):.2f}x: unboxing one "
                "`KernelModel` from Python)", ">= 99.5 %, < 0.1 ms")
    print("  (a call from Python passes the chain as one KernelModel, which numba's dispatcher "
          "unboxes a few us slower than the former separate arrays: the per-target median shows "
          "that fixed cost, the batch the kernel itself)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller batches (smoke run)")
    ap.add_argument("--starts", type=int, default=20, help="IK starts per target (default 20)")
    ap.add_argument("--max-iter", type=int, default=100, help="IK iterations per start")
    ap.add_argument("--record", action="store_true",
                    help="save the performance table's rows (benchmarks/results/)")
    args = ap.parse_args(argv)
    from _record import Recorder

    rec = Recorder("kinematics") if args.record else None
    import numba

    print(f"load average before: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
          f"{os.getloadavg()[2]:.2f}; numba {numba.__version__}, threads "
          f"{numba.get_num_threads()}, numpy {np.__version__}")
    chain = table2_chain()
    if args.quick:
        bench_fk_jac(chain, 20_000, 5_000, 500, 2)
        bench_ik(chain, 100, args.starts, args.max_iter)
    else:
        bench_fk_jac(chain, 400_000, 50_000, 20_000, 9, rec)
        bench_ik(chain, 1000, args.starts, args.max_iter, rec)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    if rec is not None:
        rec.save()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
