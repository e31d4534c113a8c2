"""Designs for the paper's Fig. 4 task, rechecked from the JSON alone.

The recheck uses none of the search's code: its own D-H product from the JSON rows, its own
composition of DESIGN.md's module transforms for the skeleton (from the JSON's assembly and
the task's catalog), its own box signed distance and its own Jacobian and isotropy measure.
The full 20-seed run is ``benchmarks/design.py``.
"""

import itertools
import json
import math
import os

import numpy as np
import pytest

from modarm.cli import main

# CI rechecks a few seeds; the full acceptance (every seed 1..20) is run by hand with
# MODARM_RECHECK_SEEDS=1-20 (about 2 minutes on 2 cores).
_spec = os.environ.get("MODARM_RECHECK_SEEDS", "")
if _spec:
    _lo, _, _hi = _spec.partition("-")
    SEEDS = list(range(int(_lo), int(_hi or _lo) + 1))
else:
    SEEDS = (1, 2, 3)  # not chosen for speed: the first three seeds


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _t(x=0.0, y=0.0, z=0.0):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


S = np.array([[0, 0, 1, 0], [0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1.0]])


def _pose(position, angles_deg):
    x, y, z = np.radians(angles_deg)
    return _t(*position) @ _rz(z) @ _ry(y) @ _rx(x)


def dh_frames(doc, q_deg):
    """World frames 0..n and tool pose from the JSON's D-H rows (standard convention)."""
    T = np.array(doc["base"], dtype=float)
    frames = [T]
    for row, q in zip(doc["dh"]["rows"], q_deg):
        th = math.radians(q + row["theta_offset_deg"])
        T = T @ _rz(th) @ _t(z=row["d"]) @ _t(x=row["a"]) @ _rx(math.radians(row["alpha_deg"]))
        frames.append(T)
    return frames, T @ np.array(doc["tool"], dtype=float)


def module_skeleton(doc, catalog, world_T_base, q_deg):
    """Skeleton points (after every translation) and the tool pose, composed from DESIGN.md."""
    q = iter(np.radians(q_deg))
    M = world_T_base.copy()
    pts = [M[:3, 3].copy()]

    def tz(L):
        nonlocal M
        M = M @ _t(z=L)
        if L != 0.0:
            pts.append(M[:3, 3].copy())

    def op(T):
        nonlocal M
        M = M @ T

    R = catalog.orientations
    for row in doc["assembly"]:
        tz(catalog.link(row["link"]).length)
        op(_rz(2 * math.pi * row["orientation"] / R))
        if row["joint"] == "wrist":
            w = catalog.wrist(row.get("wrist", 0))
            tz(w.l1)
            op(_rz(next(q)))
            op(S)
            op(_rz(next(q)))
            op(S)
            op(_rz(next(q)))
            tz(w.l2)
            continue
        m = catalog.joint(row["joint"])
        if m.type == 0:
            tz(m.l1), op(_rz(next(q))), tz(m.d + m.l2)
        elif m.type == 1:
            op(_rz(next(q))), tz(m.d), op(S), tz(m.l1 + m.l2)
        elif m.type == 2:
            tz(m.l1), op(S), op(_rz(next(q))), tz(m.d + m.l2)
        else:
            tz(m.l1), op(S), op(_rz(next(q))), tz(m.d), op(S), tz(m.l2)
    return np.array(pts), M


def box_sdf(p, box):
    """Signed distance of points p (..., 3) to a task box (own implementation)."""
    B = _pose(box.center, box.rotation_deg)
    R, c = B[:3, :3], B[:3, 3]
    x = (np.asarray(p) - c) @ R  # box coordinates
    d = np.abs(x) - 0.5 * np.asarray(box.size)
    return np.linalg.norm(np.maximum(d, 0), axis=-1) + np.minimum(d.max(-1), 0.0)


def max_penetration(points, obstacles):
    """Deepest point of the polyline inside any box (dense sampling, then golden section)."""
    worst = 0.0
    ts = np.linspace(0, 1, 401)
    g = (math.sqrt(5) - 1) / 2
    for p0, p1 in itertools.pairwise(points):
        for b in obstacles:
            vals = box_sdf(p0 + ts[:, None] * (p1 - p0), b)
            i = int(np.argmin(vals))
            lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
            for _ in range(60):
                a, c = hi - g * (hi - lo), lo + g * (hi - lo)
                fa, fc = box_sdf(p0 + a * (p1 - p0), b), box_sdf(p0 + c * (p1 - p0), b)
                if fa < fc:
                    hi = c
                else:
                    lo = a
            t = 0.5 * (lo + hi)
            worst = max(worst, -min(vals[i], box_sdf(p0 + t * (p1 - p0), b)))
    return worst


def recheck(doc, task):
    """All four requirements of every task point from the JSON alone; returns the isotropies."""
    tol_p = task.options.tolerance_position
    tol_r = math.radians(task.options.tolerance_angle_deg)
    Lc = task.options.characteristic_length
    base = _pose(task.options.base_pose[:3], task.options.base_pose[3:])
    assert len(doc["postures"]) == len(task.points)
    mis = []
    for post, point in zip(doc["postures"], task.points):
        q = np.array(post["theta_deg"], dtype=float)
        # joint limits: the JSON rows and the catalog modules agree and hold
        for qi, row in zip(q, doc["dh"]["rows"]):
            assert row["theta_min_deg"] - 1e-9 <= qi <= row["theta_max_deg"] + 1e-9
        frames, T = dh_frames(doc, q)
        pts, M = module_skeleton(doc, task.catalog, base, q)
        np.testing.assert_allclose(M, T, atol=1e-9)  # module chain == D-H chain
        # reachability
        Tt = _pose(point.position, point.rotation_deg)
        assert np.linalg.norm(T[:3, 3] - Tt[:3, 3]) <= tol_p
        Rd = Tt[:3, :3] @ T[:3, :3].T
        assert math.acos(np.clip((np.trace(Rd) - 1) / 2, -1, 1)) <= tol_r
        # obstacles: touching allowed (to a numerical contact tolerance), entering not
        assert max_penetration(pts, task.obstacles) <= 1e-6
        # isotropy
        p = T[:3, 3]
        cols = [np.concatenate([np.cross(F[:3, 2], p - F[:3, 3]) / Lc, F[:3, 2]])
                for F in frames[:-1]]
        J = np.array(cols).T
        ev = np.linalg.eigvalsh(J @ J.T)
        mi = float(np.prod(ev / ev.mean()) ** (1 / 6))
        assert mi >= task.mi_min
        assert mi == pytest.approx(post["isotropy"], abs=1e-6)
        mis.append(mi)
    return mis


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_fig4_design_passes_independent_recheck(seed, fig4_path, fig4_task, tmp_path, capsys):
    out = tmp_path / f"design-{seed}.json"
    rc = main(["design", str(fig4_path), "--seed", str(seed), "-o", str(out), "--quiet"])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["schema"] == "modarm.design/1" and doc["success"] is True
    assert doc["penalty"] == 0.0 and doc["seed"] == seed
    # it stopped because the penalty reached zero, within the budget, and the history agrees
    assert doc["stop_reason"] == "zero penalty"
    assert doc["history"]["evaluation"][-1] == doc["evaluations"] <= 20_000
    assert doc["history"]["best"][-1] == 0.0
    recheck(doc, fig4_task)
    printed = capsys.readouterr().out
    assert "Table 1" in printed and "Table 2" in printed


@pytest.mark.slow
def test_fast_search_design_passes_independent_and_reference_recheck(fig4_path, fig4_task,
                                                                     tmp_path, capsys):
    """Issue 16's fast profile (``--search fast``) searches less per evaluation; what it calls a
    solution is still one: the independent recheck above, and the reference penalty (plain
    NumPy terms, :func:`modarm.design.penalty.posture_terms_ref`) zero at every posture."""
    from modarm.assembly import assembly_from_json
    from modarm.design.penalty import PenaltyModel, posture_terms_ref

    out = tmp_path / "fast.json"
    rc = main(["design", str(fig4_path), "--search", "fast", "--seed", "1", "-o", str(out),
               "--quiet"])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["success"] is True and doc["penalty"] == 0.0
    assert doc["inputs"]["search"] == "fast"
    recheck(doc, fig4_task)
    model = PenaltyModel(fig4_task)          # the default (reference) settings
    chain, anchors = model.compiled(assembly_from_json(doc["assembly"]))
    q = np.radians([p["theta_deg"] for p in doc["postures"]])
    for k in range(len(fig4_task.points)):
        terms = posture_terms_ref(chain, anchors, model.problem, k, q[k])
        assert terms.tolist() == [0.0] * 6, (k, terms)
    capsys.readouterr()


def test_recheck_rejects_paper_table1(fig4_task):
    """The recheck is not vacuous: Table 1's own postures found by the search's penalty fail it."""
    from modarm.assembly import parse_assembly
    from modarm.design.penalty import PenaltyModel
    from modarm.export.results import chain_to_dict

    model = PenaltyModel(fig4_task)
    a = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    bd = model.breakdown(a)
    doc = {"assembly": a.to_json(), **chain_to_dict(model.chain(a)),
           "postures": [{"theta_deg": np.degrees(q).tolist(), "isotropy": float(mi)}
                        for q, mi in zip(bd.q, bd.isotropy)]}
    with pytest.raises(AssertionError):
        recheck(doc, fig4_task)
    base = np.eye(4)
    pts, _ = module_skeleton(doc, fig4_task.catalog, base, doc["postures"][0]["theta_deg"])
    assert max_penetration(pts, fig4_task.obstacles) > 0.1  # the link at height 1.1
