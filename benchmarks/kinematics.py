"""Kinematics benchmark: batched FK + Jacobian throughput and multi-start IK, on one core.

Run by hand (not part of the tests)::

    .venv/bin/python benchmarks/kinematics.py [--quick]

Prints, all measured in this run on one thread (``NUMBA_NUM_THREADS=1``):

- FK + Jacobian postures per second: the numba kernel vs the batched NumPy reference
  (:mod:`modarm.kinematics.reference`, one frames pass per batch) and vs pinocchio called
  per posture (if ``import pinocchio`` works), with the ratios;
- IK on 1,000 random reachable poses of the paper's Table 2 chain (Fig. 4 joint limits):
  success rate at 1e-6 position / 1e-5 rad and the time per solve, a solve being the whole
  multi-start call for one target (starts tried in order, first success stops).

Targets (issue 2): >= 2 M FK+Jacobian postures/s, >= 99.5 % IK success, median < 0.1 ms.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported: one core

import argparse
import time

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


def bench_fk_jac(chain: DHChain, n_numba: int, n_numpy: int, n_pin: int, repeat: int):
    rng = np.random.default_rng(0)
    params, locked, locked_q, base, tool = chain_arrays(chain)
    q = random_q(chain, n_numba, rng)
    T_out = np.empty((n_numba, 4, 4))
    J_out = np.empty((n_numba, 6, chain.dof))
    K.fk_jac_into(params, locked, locked_q, base, tool, q[:10], T_out[:10], J_out[:10])  # JIT
    t_nb = best_time(lambda: K.fk_jac_into(params, locked, locked_q, base, tool, q, T_out,
                                           J_out), repeat)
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
    print(f"  numba via fk_jacobian()      {n_numba / t_pub / 1e6:8.3f} M postures/s")
    print(f"  NumPy reference (batch {n_numpy:,}) {rate_np / 1e6:8.3f} M postures/s   "
          f"numba / NumPy = {rate_nb / rate_np:.1f}x")
    try:
        import pinocchio as pin
    except ImportError:
        print("  pinocchio: not installed (pip install pin), skipped")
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


def bench_ik(chain: DHChain, n_targets: int, n_starts: int, max_iter: int):
    rng = np.random.default_rng(1)
    target = fk(chain, random_q(chain, n_targets, rng))
    q0 = random_q(chain, (n_targets, n_starts), rng)  # fresh random starts for every target
    params, locked, locked_q, base, tool = chain_arrays(chain)
    q_min = np.ascontiguousarray(chain.free_q_min)
    q_max = np.ascontiguousarray(chain.free_q_max)
    rows = space_rows("pose")
    S, dof = n_starts, chain.dof
    outs = (np.empty((1, S, dof)), np.empty((1, S), np.bool_), np.empty((1, S)),
            np.empty((1, S)), np.empty((1, S), np.int64))
    args = (params, locked, locked_q, base, tool, q_min, q_max)
    K.ik_solve_flat(*args, target[:1], q0[:1], rows, max_iter, 1e-6, 1e-5, True, *outs)  # JIT
    times = np.empty(n_targets)
    ok = np.empty(n_targets, bool)
    starts_used = np.empty(n_targets, int)
    iters = np.empty(n_targets, int)
    for t in range(n_targets):
        Tt, qt = target[t:t + 1], q0[t:t + 1]
        t0 = time.perf_counter()
        K.ik_solve_flat(*args, Tt, qt, rows, max_iter, 1e-6, 1e-5, True, *outs)
        times[t] = time.perf_counter() - t0
        ok[t] = outs[1].any()
        starts_used[t] = np.argmax(outs[1][0]) + 1 if ok[t] else S
        iters[t] = outs[4].sum()
    # the whole batch in one call (per-call overhead amortised)
    q_out = np.empty((n_targets, S, dof))
    big = (q_out, np.empty((n_targets, S), np.bool_), np.empty((n_targets, S)),
           np.empty((n_targets, S)), np.empty((n_targets, S), np.int64))
    t0 = time.perf_counter()
    K.ik_solve_flat(*args, target, q0, rows, max_iter, 1e-6, 1e-5, True, *big)
    t_batch = time.perf_counter() - t0
    ms = times * 1e3
    print(f"IK, paper Table 2 chain (Fig. 4 limits), {n_targets:,} random reachable poses, "
          f"up to {S} random starts, max_iter {max_iter}, tol 1e-6 / 1e-5 rad:")
    print(f"  success {ok.mean() * 100:.2f} %  ({ok.sum()}/{n_targets})")
    print(f"  time per solve (one kernel call per target): median {np.median(ms):.4f} ms, "
          f"mean {ms.mean():.4f} ms, p95 {np.percentile(ms, 95):.4f} ms, max {ms.max():.3f} ms")
    print(f"  FK+Jacobian evaluations per solve: median {np.median(iters):.0f}, "
          f"mean {iters.mean():.1f}; starts used: median {np.median(starts_used):.0f}, "
          f"mean {starts_used.mean():.2f}")
    print(f"  all {n_targets:,} targets in one call: {t_batch * 1e3:.1f} ms "
          f"({t_batch / n_targets * 1e3:.4f} ms per target), success "
          f"{big[1].any(1).mean() * 100:.2f} %")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller batches (smoke run)")
    ap.add_argument("--starts", type=int, default=20, help="IK starts per target (default 20)")
    ap.add_argument("--max-iter", type=int, default=100, help="IK iterations per start")
    args = ap.parse_args(argv)
    import numba

    print(f"load average before: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
          f"{os.getloadavg()[2]:.2f}; numba {numba.__version__}, threads "
          f"{numba.get_num_threads()}, numpy {np.__version__}")
    chain = table2_chain()
    if args.quick:
        bench_fk_jac(chain, 20_000, 5_000, 500, 2)
        bench_ik(chain, 100, args.starts, args.max_iter)
    else:
        bench_fk_jac(chain, 400_000, 50_000, 20_000, 5)
        bench_ik(chain, 1000, args.starts, args.max_iter)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
