"""A design over a module database (IMPROV), rechecked from its file and the database alone.

``modarm design examples/improv-task.toml`` writes ``modarm.design/1`` with the module form
of ``assembly`` (issue 12's result contract). This test reads the result, the task (TOML,
with ``tomllib``) and ``modules.json`` (with ``json``) and uses none of modarm: its own
composition of the JSON's transforms (the connection rule ``P . C_out . Rz(360 k / R) .
Rx(180 deg) . inverse(C_in)``, each joint's ``poseParent . Rz(q) . poseChild``, the TCP as
the end effector's ``eef`` connector), its own pose error, joint limits, box distance of the
skeleton (connector and joint origins in chain order), a finite-difference Jacobian and the
isotropy measure.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from test_recheck import max_penetration

from modarm.cli import main

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "examples" / "improv-task.toml"
#: the task designed with --fault-tolerance 1 (two poses: with the modules' volume,
#: self-collision and torques required after every failure too, the four of TASK take the
#: search far longer than a test should)
FT_TASK = ROOT / "examples" / "improv-ft-task.toml"
SEEDS = (1, 2)


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def _tz(z):
    T = np.eye(4)
    T[2, 3] = z
    return T


def _pose(position, angles_deg):
    x, y, z = np.radians(angles_deg)
    T = _rz(z) @ _ry(y) @ _rx(x)
    T[:3, 3] = position
    return T


class Kit:
    """The modules of a CoBRA ``modules.json``, read with ``json`` only."""

    def __init__(self, path):
        self.modules = {m["header"]["ID"]: m for m in json.loads(Path(path).read_text())["modules"]}

    def connector(self, module, cid):
        """(body ID, 4x4 pose in the body, type) of a connector."""
        for b in self.modules[module]["bodies"]:
            for c in b["connectors"]:
                if c["ID"] == cid:
                    return b["ID"], np.array(c["pose"], float), c["type"]
        raise KeyError((module, cid))

    def connector_of_type(self, module, kind):
        found = [(b["ID"], c["ID"]) for b in self.modules[module]["bodies"]
                 for c in b["connectors"] if c["type"] == kind]
        assert len(found) == 1, (module, kind)
        return found[0][1]


def _motion(joint, q):
    return _tz(q) if joint["type"] == "prismatic" else _rz(q)


def compose(doc, kit, values):
    """TCP pose, skeleton polyline and joint axes of a module design at joint values.

    ``values`` maps (chain index, joint ID) to the joint value (radians / metres).
    Returns (tcp (4, 4), points (P, 3), axes: list of (origin, z, prismatic)).
    """
    a = doc["assembly"]
    chain = a["chain"]
    T_exit = None
    points, axes = [], []
    tcp = None
    for i, e in enumerate(chain):
        mod = kit.modules[e["module"]]
        if i == 0:  # the base body carrying the "base" connector sits at base_pose
            cin = kit.connector_of_type(e["module"], "base")
            body, C_in, _ = kit.connector(e["module"], cin)
            T = np.array(a["base_pose"], float)
        else:
            prev = chain[i - 1]
            _, C_out, _ = kit.connector(prev["module"], prev["out"])
            body, C_in, _ = kit.connector(e["module"], e["in"])
            k, R = e["orientation"], e["symmetry"]
            T = T_exit @ C_out @ _rz(2 * math.pi * k / R) @ _rx(math.pi) @ np.linalg.inv(C_in)
        points.append((T @ C_in)[:3, 3])
        out = e["out"] if e["out"] is not None else kit.connector_of_type(e["module"], "eef")
        out_body, C_o, _ = kit.connector(e["module"], out)
        # walk the module's joints from the entry body to the exit body (a tree: search it)
        pose = {body: T}
        path = _path(mod, body, out_body)
        for j, forward in path:
            src = j["parent"] if forward else j["child"]
            P, Cp = np.array(j["poseParent"], float), np.array(j["poseChild"], float)
            q = values.get((i, j["ID"]), 0.0) if j["type"] != "fixed" else 0.0
            if forward:
                F = pose[src] @ P
                pose[j["child"]] = F @ _motion(j, q) @ Cp
            else:
                F = pose[src] @ np.linalg.inv(Cp)
                pose[j["parent"]] = F @ np.linalg.inv(_motion(j, q)) @ np.linalg.inv(P)
            points.append(F[:3, 3])
            if j["type"] != "fixed":
                z = F[:3, 2] if forward else -F[:3, 2]
                axes.append((F[:3, 3], z, j["type"] == "prismatic"))
        T_exit = pose[out_body]
        points.append((T_exit @ C_o)[:3, 3])
        if e["out"] is None:
            tcp = T_exit @ C_o
    return tcp, np.array(points), axes


def _path(mod, start, goal):
    """The joints from body ``start`` to body ``goal`` as (joint, forward) pairs."""
    frontier, seen = [(start, [])], {start}
    while frontier:
        b, path = frontier.pop(0)
        if b == goal:
            return path
        for j in mod["joints"]:
            for here, there, fwd in ((j["parent"], j["child"], True),
                                     (j["child"], j["parent"], False)):
                if here == b and there not in seen:
                    seen.add(there)
                    frontier.append((there, path + [(j, fwd)]))
    raise AssertionError(f"no way from {start} to {goal}")


def _joint(kit, module, jid):
    return next(j for j in kit.modules[module]["joints"] if j["ID"] == jid)


def recheck(doc, task, kit):
    """Every requirement of every task point from the file, the task and the database."""
    o = task.get("options", {})
    tol_p = o.get("tolerance_position", 1e-3)
    tol_r = math.radians(o.get("tolerance_angle_deg", 0.5))
    Lc = o.get("characteristic_length", 1.0)
    mi_min = task["task"]["mi_min"]
    chain = doc["assembly"]["chain"]
    boxes = [type("Box", (), {"center": b["center"], "rotation_deg": b["rotation_deg"],
                              "size": b["size"]}) for b in task.get("obstacles", [])]
    mis = []
    assert len(doc["postures"]) == len(task["points"])
    for post, point in zip(doc["postures"], task["points"]):
        values = {}
        for (i, jid), v in zip(post["joints"], post["joint_values"]):
            j = _joint(kit, chain[i]["module"], jid)
            q = v if j["type"] == "prismatic" else math.radians(v)
            lim = j["limits"]
            assert lim["positionLower"] - 1e-9 <= q <= lim["positionUpper"] + 1e-9
            values[(i, jid)] = q
        tcp, pts, _ = compose(doc, kit, values)
        goal = _pose(point["position"], point["rotation_deg"])
        assert np.linalg.norm(tcp[:3, 3] - goal[:3, 3]) <= tol_p
        Rd = goal[:3, :3] @ tcp[:3, :3].T
        assert math.acos(np.clip((np.trace(Rd) - 1) / 2, -1, 1)) <= tol_r
        assert max_penetration(pts, boxes) <= 1e-6
        # isotropy of the geometric Jacobian at the TCP, by central differences
        keys = list(values)
        cols = []
        h = 1e-6
        for key in keys:
            plus, minus = dict(values), dict(values)
            plus[key] += h
            minus[key] -= h
            Tp, Tm = compose(doc, kit, plus)[0], compose(doc, kit, minus)[0]
            v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ tcp[:3, :3].T
            w = np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2
            cols.append(np.concatenate([v / Lc, w]))
        J = np.array(cols).T
        ev = np.linalg.eigvalsh(J @ J.T)
        mi = float(np.prod(ev / ev.mean()) ** (1 / 6))
        assert mi >= mi_min - 1e-6
        assert mi == pytest.approx(post["isotropy"], abs=1e-5)
        mis.append(mi)
    return mis


def dh_tool(doc, values_deg_or_len):
    """The tool pose from the file's own D-H rows (standard convention, prismatic rows add
    their value to d)."""
    T = np.array(doc["base"], float)
    for row, v in zip(doc["dh"]["rows"], values_deg_or_len):
        if row.get("prismatic"):
            th, d = math.radians(row["theta_offset_deg"]), row["d"] + v
        else:
            th, d = math.radians(v + row["theta_offset_deg"]), row["d"]
        # Rz(theta) Tz(d) Tx(a) Rx(alpha), multiplied out (one product a row: the bounded
        # least squares below evaluates this tens of thousands of times)
        ct, st = math.cos(th), math.sin(th)
        alpha = math.radians(row["alpha_deg"])
        ca, sa, a = math.cos(alpha), math.sin(alpha), row["a"]
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                          [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])
    return T @ np.array(doc["tool"], float)


def _rotvec(R):
    """The rotation vector of the rotation matrix ``R`` (axis times angle in [0, pi]), by
    its unit quaternion (Shepperd's choice of the largest component)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    k = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        w = math.sqrt(max(1.0 + tr, 0.0)) / 2
        x, y, z = (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), \
            (R[1, 0] - R[0, 1]) / (4 * w)
    elif k == 1:
        x = math.sqrt(max(1.0 + 2 * R[0, 0] - tr, 0.0)) / 2
        w, y, z = (R[2, 1] - R[1, 2]) / (4 * x), (R[0, 1] + R[1, 0]) / (4 * x), \
            (R[0, 2] + R[2, 0]) / (4 * x)
    elif k == 2:
        y = math.sqrt(max(1.0 + 2 * R[1, 1] - tr, 0.0)) / 2
        w, x, z = (R[0, 2] - R[2, 0]) / (4 * y), (R[0, 1] + R[1, 0]) / (4 * y), \
            (R[1, 2] + R[2, 1]) / (4 * y)
    else:
        z = math.sqrt(max(1.0 + 2 * R[2, 2] - tr, 0.0)) / 2
        w, x, y = (R[1, 0] - R[0, 1]) / (4 * z), (R[0, 2] + R[2, 0]) / (4 * z), \
            (R[1, 2] + R[2, 1]) / (4 * z)
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-300:
        return np.zeros(3)
    angle = 2 * math.atan2(s, w)
    return np.array([x, y, z]) * (angle / s)


def test_rotvec_is_scipys():
    """The least squares' rotation error: scipy's rotation vector, near 0 and pi too."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(3)
    vecs = [rng.normal(size=3) for _ in range(50)]
    vecs = [v / np.linalg.norm(v) * a for v, a in zip(vecs, rng.uniform(0, math.pi, 50))]
    axis = np.array([0.6, -0.8, 0.0])
    vecs += [np.zeros(3), 1e-9 * axis, 1e-5 * axis, (math.pi - 1e-7) * axis, 0.5 * axis]
    for v in vecs:
        R = Rotation.from_rotvec(v).as_matrix()
        np.testing.assert_allclose(_rotvec(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-9)
    with pytest.raises(AssertionError):  # the check can fail: the angle is wrong
        np.testing.assert_allclose(_rotvec(_rz(0.3)), [0, 0, 0.31], atol=1e-9)


@pytest.fixture(scope="module")
def task():
    return tomllib.loads(TASK.read_text())


@pytest.fixture(scope="module")
def kit(task):
    return Kit((TASK.parent / task["catalog"]["modules"]).resolve())


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    """``design(seed)``: the text of ``modarm design TASK --seed SEED``'s file, run once per
    seed for the module (the recheck test and the vacuity test read the same seed-1 design;
    each test parses its own copy)."""
    folder = tmp_path_factory.mktemp("improv")
    texts = {}

    def design(seed):
        if seed not in texts:
            out = folder / f"improv-{seed}.json"
            assert main(["design", str(TASK), "--seed", str(seed), "-o", str(out),
                         "--quiet"]) == 0
            texts[seed] = out.read_text()
        return texts[seed]

    return design


@pytest.mark.parametrize("seed", SEEDS)
def test_improv_design_passes_independent_recheck(seed, task, kit, designed):
    doc = json.loads(designed(seed))
    assert doc["schema"] == "modarm.design/1" and doc["success"] is True
    a = doc["assembly"]
    assert a["catalog"] == "modules" and Path(a["modules_file"]).resolve() == (
        TASK.parent / task["catalog"]["modules"]).resolve()
    assert len(a["chain"]) >= 3 and a["chain"][0]["in"] is None and a["chain"][-1]["out"] is None
    recheck(doc, task, kit)
    # the file's D-H rows are the same robot: their tool pose equals the composition
    rng = np.random.default_rng(seed)
    post = doc["postures"][0]
    for _ in range(3):
        values, file_values = {}, []
        for (i, jid), row in zip(post["joints"], doc["dh"]["rows"]):
            j = _joint(kit, a["chain"][i]["module"], jid)
            lo, hi = j["limits"]["positionLower"], j["limits"]["positionUpper"]
            q = float(rng.uniform(lo, hi))
            values[(i, jid)] = q
            file_values.append(q if row.get("prismatic") else math.degrees(q))
        np.testing.assert_allclose(dh_tool(doc, file_values), compose(doc, kit, values)[0],
                                   atol=1e-9)


def test_recheck_is_not_vacuous(task, kit, designed):
    """A design file whose posture is moved off its task point fails the recheck."""
    doc = json.loads(designed(1))
    recheck(doc, task, kit)
    doc["postures"][0]["joint_values"][0] += 5.0
    with pytest.raises(AssertionError):
        recheck(doc, task, kit)


class _Reached(Exception):
    """Raised by the residual of :func:`_reaches_with_frozen` at a witness posture."""


def _reaches_with_frozen(doc, goal, frozen, q_frozen_deg, warm_deg, starts, rng, tol_p, tol_r):
    """Whether the file's D-H robot (:func:`dh_tool`) with joint ``frozen`` fixed at
    ``q_frozen_deg`` reaches ``goal`` within the other joints' limits: scipy's bounded least
    squares from the posture and random starts (none of modarm's IK or fault tolerance).
    A start stops at the first posture it evaluates that is within the limits and the
    tolerances (a witness: the answer is True); it need not converge to 1e-12 beyond."""
    from scipy.optimize import least_squares

    rows = doc["dh"]["rows"]
    free = [i for i in range(len(rows)) if i != frozen]
    lo = np.array([rows[i]["theta_min_deg"] for i in free])
    hi = np.array([rows[i]["theta_max_deg"] for i in free])

    def full(x):
        q = np.empty(len(rows))
        q[free], q[frozen] = x, q_frozen_deg
        return q

    def errors(x):
        T = dh_tool(doc, full(x))
        return T[:3, 3] - goal[:3, 3], _rotvec(goal[:3, :3].T @ T[:3, :3])

    def within(x, dp, dr):
        return bool(np.all((lo <= x) & (x <= hi)) and np.linalg.norm(dp) <= tol_p
                    and np.linalg.norm(dr) <= tol_r)

    def residual(x):
        dp, dr = errors(x)
        if within(x, dp, dr):
            raise _Reached
        return np.concatenate((dp, dr))

    x0s = [np.clip(np.asarray(warm_deg)[free], lo, hi)]
    x0s += [rng.uniform(lo, hi) for _ in range(starts)]
    for x0 in x0s:
        try:
            sol = least_squares(residual, x0, bounds=(lo, hi), xtol=1e-12, ftol=1e-12,
                                gtol=1e-12, max_nfev=300)
        except _Reached:
            return True
        if within(sol.x, *errors(sol.x)):
            return True
    return False


def _assert_frozen_cases_reach(doc, task, cases):
    """Every point's worst failure in the file, and each ``(point index, joint index,
    frozen angle in degrees)`` of ``cases``, re-solved by bounded least squares over the
    file's D-H rows within the task's tolerances."""
    o = task["options"]
    tol_p, tol_r = o["tolerance_position"], math.radians(o["tolerance_angle_deg"])
    rng = np.random.default_rng(0)
    worst = [(k, p["worst_failure"]["joints"][0] - 1, p["worst_failure"]["angles_deg"][0])
             for k, p in enumerate(doc["fault_tolerance"]["points"])]
    for k, j, angle in worst + list(cases):
        point = task["points"][k]
        goal = _pose(point["position"], point["rotation_deg"])
        assert _reaches_with_frozen(doc, goal, j, angle, doc["postures"][k]["joint_values"], 20,
                                    rng, tol_p, tol_r), (k, j, angle)


def test_improv_fault_tolerant_design_is_rechecked_and_confirmed_by_ft_check(kit, tmp_path,
                                                                              capsys):
    """Issue 12's acceptance: the IMPROV task designed with ``--fault-tolerance 1`` grows to
    8 DOF (IMPROV's joint modules hold two joints), passes the same recheck, and ``ft-check``
    on the result confirms it, while the fault-free 6-DOF design fails ``ft-check``. The
    file's worst failure per point, and every joint frozen at its upper limit at point 1, are
    rechecked by bounded least squares over the file's D-H rows."""
    task = tomllib.loads(FT_TASK.read_text())
    points = ROOT / "examples" / "improv-ft-task.points.csv"
    out, plain = tmp_path / "ft.json", tmp_path / "plain.json"
    # seed 2 (375 evaluations): with timor's self-collision pairs seed 1 takes 891
    assert main(["design", str(FT_TASK), "--seed", "2", "--fault-tolerance", "1", "-o", str(out),
                 "--quiet"]) == 0
    doc = json.loads(out.read_text())
    ft = doc["fault_tolerance"]
    assert doc["success"] is True and ft["achieved"] == 1 and ft["confirmed"] is True
    assert len(doc["dh"]["rows"]) == 8 and all(len(p["joints"]) == 8 for p in doc["postures"])
    recheck(doc, task, kit)
    # the D-H rows are the module composition's robot at the file's postures
    for post in doc["postures"]:
        values = {}
        for (i, jid), v in zip(post["joints"], post["joint_values"]):
            values[(i, jid)] = math.radians(v)
        np.testing.assert_allclose(dh_tool(doc, post["joint_values"]),
                                   compose(doc, kit, values)[0], atol=1e-9)
    _assert_frozen_cases_reach(doc, task, [(0, j, row["theta_max_deg"])
                                           for j, row in enumerate(doc["dh"]["rows"])])
    capsys.readouterr()
    assert main(["ft-check", str(out), str(points), "--order", "1", "--joint-limits"]) == 0
    assert ("2 of 2 points fault tolerant (order 1, pose; in the task's world: obstacles "
            "(module bodies), self-collision") in capsys.readouterr().out
    assert main(["design", str(FT_TASK), "--seed", "1", "-o", str(plain), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["ft-check", str(plain), str(points), "--order", "1", "--joint-limits"]) == 1


#: issue 12's acceptance task itself (the four poses of TASK) designed with
#: ``modarm design examples/improv-task.toml --seed 1 --fault-tolerance 1``: 17,811
#: evaluations, 805 s on the 2-core development machine (2026-12-17), too long for a test;
#: the command's output is shipped without its 17,811-step ``history``
FT_DESIGN_OF_TASK = ROOT / "examples" / "improv-task-ft.json"


def test_the_four_pose_improv_task_fault_tolerant_design_is_rechecked_and_confirmed(
        task, kit, capsys):
    """The shipped result of the FT design of TASK (not a smaller task) passes the
    independent recheck from the file, every point's worst failure and every joint frozen
    at both limits at every point are re-solved by bounded least squares over the file's
    D-H rows, and ``ft-check`` confirms (and certifies) all four points."""
    doc = json.loads(FT_DESIGN_OF_TASK.read_text())
    ft = doc["fault_tolerance"]
    assert doc["task"] == "examples/improv-task.toml" and doc["inputs"]["fault_tolerance"] == 1
    assert doc["success"] is True and ft["achieved"] == 1 and ft["confirmed"] is True
    assert len(doc["dh"]["rows"]) == 8 and len(doc["postures"]) == len(task["points"]) == 4
    recheck(doc, task, kit)
    _assert_frozen_cases_reach(doc, task, [
        (k, j, row[end]) for k in range(4) for j, row in enumerate(doc["dh"]["rows"])
        for end in ("theta_min_deg", "theta_max_deg")])
    capsys.readouterr()
    points = ROOT / "examples" / "improv-task.points.csv"
    assert main(["ft-check", str(FT_DESIGN_OF_TASK), str(points), "--order", "1",
                 "--joint-limits"]) == 0
    out = capsys.readouterr().out
    assert ("4 of 4 points fault tolerant (order 1, pose; in the task's world: obstacles "
            "(module bodies), self-collision, holding torques)") in out
    assert "reach certified for every frozen value: 4 of 4 fault tolerant points" in out
    # the paper's kinematic check certifies all four
    assert main(["ft-check", str(FT_DESIGN_OF_TASK), str(points), "--order", "1",
                 "--joint-limits", "--kinematic"]) == 0
    out = capsys.readouterr().out
    assert "4 of 4 points fault tolerant (order 1, pose)\n" in out
    assert "certified for every frozen value: 4 of 4 fault tolerant points" in out
