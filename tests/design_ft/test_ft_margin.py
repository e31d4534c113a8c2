"""The fault tolerance margin (issue 17, "thin margins"): ``--ft-margin S`` asks every
surviving ROD posture for ``sigma_min(J_c) >= S`` inside the fifth penalty term, and the
confirmation for certified margins >= S.

Oracles independent of the kernel: the ROD's Jacobian by central differences of the NumPy
reference FK (:func:`modarm.kinematics.reference.fk_ref`), its sigma_min by ``numpy.linalg.svd``,
the reach by :func:`modarm.design.ft_penalty.rod_score_ref`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from modarm.cli import main
from modarm.design.ft_penalty import (
    FTSettings,
    failure_postures,
    fault_joint_sets,
    frozen_angles,
    ft_penalty,
    rod_score_ref,
)
from modarm.design.penalty import Problem
from modarm.faults.robots import template_8dof
from modarm.kinematics.reference import fk_ref
from modarm.task import load_task

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "examples" / "ft-task.toml"
TOL_P, TOL_R = 1e-3, math.radians(0.5)


def _problem(targets, char_length=1.0):
    return Problem(targets=np.ascontiguousarray(targets, dtype=float),
                   boxes_T=np.zeros((0, 4, 4)), boxes_half=np.zeros((0, 3)), radius=0.0,
                   tol_pos=TOL_P, tol_rot=TOL_R, char_length=char_length, mi_min=0.0,
                   measure=0, world_T_base=np.eye(4))


def _origins(chain):
    return np.arange(chain.n + 1, dtype=np.int64), np.zeros((chain.n + 1, 3))


def _log_so3(R):
    """Rotation vector of R (angle below pi)."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    th = math.acos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    return w if th < 1e-12 else w * th / math.sin(th)


def sigma_oracle(rod, q, char_length=1.0, h=1e-6):
    """sigma_min of the ROD's 6 x dof Jacobian (position rows / L_c), by central differences
    of the reference FK and numpy's SVD (no modarm Jacobian or singular value code)."""
    q = np.asarray(q, dtype=float)
    J = np.empty((6, q.size))
    for i in range(q.size):
        dq = np.zeros(q.size)
        dq[i] = h
        Tp, Tm = fk_ref(rod, q + dq), fk_ref(rod, q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h) / char_length
        J[3:, i] = _log_so3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
    return float(np.linalg.svd(J, compute_uv=False)[-1])


def _case(seed=7, K=2):
    """An 8-joint chain with limits, K reached poses and their postures."""
    chain = template_8dof().replace(q_min=np.full(8, -2.6), q_max=np.full(8, 2.6))
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.2, 1.2, (K, chain.dof))
    return chain, fk_ref(chain, q), q


def test_term_is_zero_iff_every_sampled_rod_posture_meets_the_margin():
    """Task mode with one sample per joint (each joint frozen at its smallest angle over the
    points' postures): the term is the mean over failures of min(cap, reach + obstacles +
    max(0, S - sigma_min)) of each failure's ROD posture, recomputed here by the oracles, and
    it is zero exactly when every posture reaches with sigma_min >= S; S below, between and
    above the oracle's sigma values."""
    chain, T, q = _case()
    K, n = q.shape
    pr = _problem(T)
    st = FTSettings(n_angles=1, n_starts=4, cap=1.0)
    sets = fault_joint_sets(n, 1)
    ang = frozen_angles(chain, sets, 1, "task", q)[:, 0, 0]  # (n,) one value per joint
    base = ft_penalty(chain, _origins(chain), pr, q, np.ones(K, bool), 1, "task", st,
                      detail=True)
    assert base.total == 0.0 and base.margin_required == 0.0
    sig0 = np.array([[sigma_oracle(chain.lock([j], [ang[j]]),
                                   np.delete(failure_postures(chain, _origins(chain), pr, q,
                                                              [j], [ang[j]], n_starts=4)[0][p],
                                             j)) for j in range(n)] for p in range(K)])
    # the term's reported margin is the smallest ROD sigma_min (same normalisation)
    np.testing.assert_allclose(base.margin, sig0.min(axis=1), rtol=1e-6, atol=1e-8)
    lo, hi = float(sig0.min()), float(sig0.max())
    seen_zero = seen_positive = False
    for S in (0.5 * lo, 0.5 * (lo + hi), 0.5 * (lo + np.median(sig0)), 1.5 * hi):
        res = ft_penalty(chain, _origins(chain), pr, q, np.ones(K, bool), 1, "task", st,
                         detail=True, margin=S)
        ok_all = True
        for p in range(K):
            scores = []
            for j in range(n):
                qf, sc = failure_postures(chain, _origins(chain), pr, q, [j], [ang[j]],
                                          n_starts=4, margin=S)
                qfree = np.delete(qf[p], j)
                reach, _, _ = rod_score_ref(chain, _origins(chain), T[p], [j], [ang[j]],
                                            qfree, TOL_P, TOL_R, 1.0, pr.boxes_T,
                                            pr.boxes_half)
                sg = sigma_oracle(chain.lock([j], [ang[j]]), qfree)
                assert abs(sg - S) > 1e-5  # no threshold case within the oracle's accuracy
                want = reach + max(0.0, S - sg)
                assert sc[p] == pytest.approx(want, abs=1e-7)
                scores.append(min(want, st.cap))
                ok_all &= reach == 0.0 and sg >= S
            assert res.point[p] == pytest.approx(np.mean(scores), abs=1e-7)
        assert (res.total == 0.0) == ok_all
        seen_zero |= ok_all
        seen_positive |= not ok_all
        if ok_all:  # every survived posture has at least the margin
            assert np.all(res.margin >= S)
    assert seen_zero and seen_positive


def test_shortfall_is_proportional():
    """With the same ROD postures (no fallback start: each failure keeps the posture of its
    first IK solve) and S above every sigma_min (which is at most sqrt(7) for a 7-joint ROD:
    its rotation rows have unit columns), raising S by d raises each failure's score, so
    the term, by exactly d (below the cap)."""
    chain, T, q = _case(seed=11, K=1)
    pr = _problem(T)
    st = FTSettings(n_angles=1, n_starts=0, cap=10.0)
    a = ft_penalty(chain, _origins(chain), pr, q, np.ones(1, bool), 1, "task", st, margin=3.0)
    b = ft_penalty(chain, _origins(chain), pr, q, np.ones(1, bool), 1, "task", st, margin=3.25)
    z = ft_penalty(chain, _origins(chain), pr, q, np.ones(1, bool), 1, "task", st)
    assert z.total == 0.0 and a.total > 0.0
    np.testing.assert_array_equal(a.worst_q, b.worst_q)
    assert b.total - a.total == pytest.approx(0.25, abs=1e-12)


def test_margin_zero_is_the_term_without_it_bit_for_bit():
    """On random assemblies of the example task, the P_conf + P_ft model with margin 0 and
    with a margin too small to bind (1e-300: the new code path computes every posture's
    sigma_min and adds nothing) give identical totals, postures and records; the design
    record of a margin-0 task has none of the margin's keys. (That margin 0 equals the code
    before the option is benchmarks/ftdesign.py --baseline: identical designs.)"""
    from modarm.design.ft_penalty import FTPenaltyModel, ft_summary
    from modarm.design.search import SearchOptions, move_space

    task = load_task(TASK)
    t0 = dataclasses.replace(task, options=dataclasses.replace(task.options,
                                                               fault_tolerance=1))
    t1 = dataclasses.replace(t0, options=dataclasses.replace(t0.options,
                                                             fault_tolerance_margin=1e-300))
    space = move_space(t0, SearchOptions())
    rng = np.random.default_rng(5)
    m0 = FTPenaltyModel(t0, confirm_solutions=False)
    m1 = FTPenaltyModel(t1, confirm_solutions=False)
    for _ in range(6):
        a = space.random(rng)
        assert m0(a) == m1(a)
        f0, f1 = m0.ft_term(a), m1.ft_term(a)
        for name in ("point", "worst_score", "margin", "worst_q", "worst_angles"):
            np.testing.assert_array_equal(getattr(f0, name), getattr(f1, name))
        r0 = ft_summary(f0, False)
        assert "margin_required" not in r0
        assert all("margin_met" not in p for p in r0["points"])
        assert ft_summary(f1, False)["margin_required"] == 1e-300


@pytest.fixture(scope="module")
def margin_result():
    from modarm.design.search import SearchOptions, design

    task = load_task(TASK)
    task = dataclasses.replace(task, options=dataclasses.replace(
        task.options, fault_tolerance=1, fault_tolerance_margin=MARGIN))
    return task, design(task, seed=MARGIN_SEED, budget=20_000,
                        options=SearchOptions(max_dof=task.dof + 2))


MARGIN, MARGIN_SEED = 0.06, 5


def test_design_with_a_margin_has_certified_margins_above_it(margin_result):
    """``--ft-margin 0.06`` on the example task (seed 5): a confirmed design whose every
    point is certified (modarm.faults.certify, independent of the search's kernel) with a
    sigma margin >= 0.06; the search's own sampled margins meet it too."""
    from modarm.faults.certify import certify_points

    task, r = margin_result
    assert r.success
    ft = r.fault_tolerance
    assert ft["confirmed"] and ft["achieved"] == 1 and ft["margin_required"] == MARGIN
    targets = np.stack([p.world_T_point for p in task.points])
    cert = certify_points(r.chain, targets, space="pose", joint_limits=True,
                          Lc=task.options.characteristic_length)
    for i, p in enumerate(ft["points"]):
        assert p["margin_met"] and p["margin"] >= MARGIN
        if p["certified"]:
            assert p["certified_margin"] >= MARGIN
            assert cert.certified[i] and cert.margin[i] >= MARGIN
    assert r.inputs["ft_margin"] == MARGIN


def test_confirmation_refuses_a_design_below_the_margin(margin_result):
    """The same design asked for a margin above its certified one is not confirmed (its
    margins fall short), and the model's penalty of it is that shortfall, not zero."""
    from modarm.design.ft_model import FTPenaltyModel, confirm

    task, r = margin_result
    pts = r.fault_tolerance["points"]
    assert all(p["certified"] for p in pts)  # so the certificate fixes the margins
    ask = min(p["certified_margin"] for p in pts) + 0.5 * MARGIN
    higher = dataclasses.replace(task, options=dataclasses.replace(
        task.options, fault_tolerance_margin=ask))
    c = confirm(higher, r.assembly)
    assert not c.fault_tolerant
    from modarm.design.ft_penalty import ft_summary
    from modarm.design.result import ft_failures

    rec = ft_summary(c.dense, False)
    assert not rec["confirmed"] and rec["margin_required"] == ask
    if c.dense.total == 0.0:  # the dense sampled term passed: the certificate refuses it
        assert c.shortfall > 0.0 and not all(c.dense.extra["margin_met"])
        short = [p for p in rec["points"] if not p["margin_met"]]
        said = ft_failures(rec)
        assert len(said) == len(short)
        assert all("fault tolerance margin (certified" in t and f"< {ask:g} required" in t
                   for t in said)
    m = FTPenaltyModel(higher)
    assert m(r.assembly) > 0.0


def test_cli_ft_margin_validation(tmp_path, capsys):
    out = tmp_path / "x.json"
    for bad in (["--fault-tolerance", "1", "--ft-margin", "-0.1"],
                ["--fault-tolerance", "1", "--ft-margin", "nan"],
                ["--ft-margin", "0.05"]):  # a margin without fault tolerance
        capsys.readouterr()
        assert main(["design", str(TASK), *bad, "-o", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "--ft-margin" in err and "Traceback" not in err
    assert not out.exists()


def test_task_file_option_round_trips_and_is_validated(tmp_path):
    """``fault_tolerance_margin`` in a TOML task: read, written back, and refused (FILE:LINE:
    expected ..., got ...) when negative; the CoBRA settings document carries it too."""
    from modarm.errors import TaskFileError
    from modarm.task import format_toml, parse_toml

    text = TASK.read_text()
    assert "fault_tolerance_margin" not in text
    good = text.replace('fault_tolerance_mode = "general"',
                        'fault_tolerance_mode = "general"\nfault_tolerance_margin = 0.06')
    task = parse_toml(good, "t.toml")
    assert task.options.fault_tolerance_margin == 0.06
    assert parse_toml(format_toml(task)) == task
    bad = good.replace("fault_tolerance_margin = 0.06", "fault_tolerance_margin = -1")
    with pytest.raises(TaskFileError) as err:
        parse_toml(bad, "t.toml")
    line = next(i for i, t in enumerate(bad.split("\n"), 1)
                if t.startswith("fault_tolerance_margin = -1"))
    msg = str(err.value)
    assert msg.startswith(f"t.toml:{line}:") and "expected" in msg and "got -1" in msg
    from modarm.task.cobra_format import _options_from_json, _options_to_json

    d = json.loads(json.dumps(_options_to_json(task.options)))
    assert d["fault_tolerance_margin"] == 0.06
    assert _options_from_json(d, lambda *a: pytest.fail(str(a))) == dataclasses.replace(
        task.options, base_pose=(0.0,) * 6)
