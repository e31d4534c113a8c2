"""Certified FTWS grids (modarm.faults.workspace.certify_cells, ``modarm ftws --certify``).

Oracles independent of the certifier: the planar closed form (modarm.faults.planar: the
first-order FTWS of the planar 4R (1.5, 1, 1, 1) is the annulus 0.5 <= r <= 1.5, and a ROD's
reach is an annulus too), the Table 3 template's analytic region (paper Sec. 4.5), and
certify_points called on the same targets one by one.
"""

import json
import math

import numpy as np

from modarm.faults import planar
from modarm.faults.certify import certify_points
from modarm.faults.robots import planar_chain, template_5dof
from modarm.faults.templates import in_table3_ftws, table3_boundary_distance
from modarm.faults.workspace import (
    CERT_CERTIFIED,
    CERT_FAILS,
    CERT_SAMPLED,
    OUTSIDE,
    ftws_grid,
)

LENGTHS = [1.5, 1.0, 1.0, 1.0]


def _counterexample():
    """A point just outside the 4R's FTWS (radius 1.5 + 1e-4) whose failing band of frozen
    base angles lies between the sampled check's 5 degree samples (tests/faults/
    test_certify.py constructs it)."""
    R, psi = 1.5 + 1e-4, math.radians(1.2)
    return R * math.cos(psi), R * math.sin(psi)


def test_planar_grid_certificate_matches_the_closed_form():
    assert planar.ftws_radii(LENGTHS, 1) == [(0.5, 1.5)]
    g = ftws_grid(planar_chain(LENGTHS), 1, plane="xy", grid=9,
                  bounds=((-1.7, 1.7), (-1.7, 1.7)), method="numeric", certify=True,
                  workers=1)
    c = g.certificate
    r = np.linalg.norm(g.points[..., :2], axis=-1)
    exact = (r >= 0.5) & (r <= 1.5)
    far = np.abs(np.abs(r - 1.0) - 0.5) > 0.05
    assert far.sum() > 60 and (exact & far).sum() > 20
    # every cell certified is inside by the closed form, every cell found failing (sampled
    # or certified) outside it, at the joint and frozen value given; off the circles the
    # certificate decides every cell
    assert np.all(exact[c.status == CERT_CERTIFIED])
    np.testing.assert_array_equal(g.fault_tolerant, c.status == CERT_CERTIFIED)
    np.testing.assert_array_equal((c.status == CERT_CERTIFIED)[far], exact[far])
    assert c.n_sampled == 0
    pts = g.points[..., :2]
    for i, j in zip(*np.nonzero(~g.fault_tolerant)):
        fj, fa = g.failing_joints[i, j], g.failing_angles[i, j]
        assert not planar.planar_rod_reaches(LENGTHS, fj, fa, pts[i, j][None])[0]
    ok = c.status == CERT_CERTIFIED
    assert np.all(c.margin[ok] > 0) and np.all(np.isnan(c.margin[~ok]))
    n = c.n_certified
    assert c.summary() == (f"certified for every frozen value: {n} of {c.n_checked} fault "
                           f"tolerant cells; 0 sampled, not certified; {c.n_failed} fail "
                           "between samples")


def test_sampled_grid_passes_a_cell_the_certified_grid_fails():
    x0, y0 = _counterexample()
    # a 2 x 2 grid with the counterexample at (u1, v0); the other cells at radii 1.0005,
    # 1.118 (inside) and 1.58 (outside)
    kw = dict(plane="xy", grid=2, bounds=((x0 - 0.5, x0), (y0, y0 + 0.5)), method="numeric",
              workers=1)
    chain = planar_chain(LENGTHS)
    sampled = ftws_grid(chain, 1, **kw)
    assert sampled.certificate is None
    assert sampled.fault_tolerant.tolist() == [[True, True], [True, False]]
    g = ftws_grid(chain, 1, certify=True, **kw)
    c = g.certificate
    assert g.fault_tolerant.tolist() == [[True, False], [True, False]]
    assert c.status.tolist() == [[CERT_CERTIFIED, CERT_FAILS], [CERT_CERTIFIED, OUTSIDE]]
    assert (c.n_checked, c.n_certified, c.n_sampled, c.n_failed) == (3, 2, 0, 1)
    assert c.verdicts[1].startswith("fails: joint 1 frozen at")
    # the failure it reports is one by the closed form: base frozen there, the 3R misses
    assert g.failing_joints[0, 1, 0] == 0
    th = float(g.failing_angles[0, 1, 0])
    assert not planar.planar_rod_reaches(LENGTHS, [0], [th], np.array([[x0, y0]]))[0]
    assert "1 fail between samples" in c.summary()
    # the boundary and margins are of the certified classification
    assert g.margin[0, 1] < 0 and g.margin[0, 0] > 0


def test_spatial_grid_certificate_agrees_with_the_table3_region():
    chain = template_5dof(0.3, 0.2)
    # generic positions: on the first axis or at (1, 0, 0) a ROD is singular at some frozen
    # value (reachable, not certifiable: "sampled, not certified" is the right answer there)
    g = ftws_grid(chain, 1, plane="xz", grid=7, bounds=((0.1, 2.9), (-2.9, 2.9)),
                  certify=True, workers=1)
    c = g.certificate
    X, Z = g.points[..., 0], g.points[..., 2]
    ana = in_table3_ftws(g.points)
    far = table3_boundary_distance(X, Z) > 0.01
    # proved cells are inside the paper's region; none fails; inside, off the boundary,
    # every cell is certified
    assert np.all(ana[c.status == CERT_CERTIFIED])
    assert c.n_failed == 0
    assert np.all(c.status[ana & far] == CERT_CERTIFIED)
    assert np.all(c.status[~ana & far] == OUTSIDE)
    assert c.n_certified > 0 and np.all(c.margin[c.status == CERT_CERTIFIED] > 0)


def test_grid_certificate_is_the_points_certificate_per_cell():
    """Cells of a pose grid (3 headings each) are certified iff each heading is, with the
    smallest margin: the same targets given to certify_points directly."""
    chain = planar_chain([1.0] * 5)
    g = ftws_grid(chain, 1, plane="xy", space="planar-pose", grid=5,
                  bounds=((-2.0, 2.0), (-2.0, 2.0)), n_orientations=3, certify=True,
                  workers=1)
    c = g.certificate
    assert g.settings["orientations"] == 3
    from modarm.faults.workspace import _grid_targets
    targets, n_or = _grid_targets(g.points.reshape(-1, 3), "planar-pose", 3, None)
    direct = certify_points(chain, targets, space="planar-pose")
    cells = direct.certified.reshape(-1, n_or).all(axis=1).reshape(c.status.shape)
    checked = c.status != OUTSIDE
    assert c.n_certified and c.n_sampled     # both kinds occur here
    np.testing.assert_array_equal(c.status[checked] == CERT_CERTIFIED, cells[checked])
    m = direct.margin.reshape(-1, n_or).min(axis=1).reshape(c.status.shape)
    np.testing.assert_array_equal(c.margin[c.status == CERT_CERTIFIED],
                                  m[c.status == CERT_CERTIFIED])


def test_grid_certificate_does_not_depend_on_the_workers():
    chain = planar_chain(LENGTHS)
    kw = dict(plane="xy", grid=11, bounds=((-1.6, 1.6), (-1.6, 1.6)), method="numeric",
              certify=True)
    seen = []
    one = ftws_grid(chain, 1, workers=1, progress=seen.append, **kw)
    two = ftws_grid(chain, 1, workers=2, **kw)
    assert one.certificate.n_checked > 32     # more than one chunk: two processes work
    for a, b in ((one.certificate.status, two.certificate.status),
                 (one.certificate.margin, two.certificate.margin),
                 (one.fault_tolerant, two.fault_tolerant)):
        np.testing.assert_array_equal(a, b)
    assert one.certificate.verdicts == two.certificate.verdicts
    # progress: certification phase, increasing, ending at the total
    assert all(s["phase"] == "certify" for s in seen)
    done = [s["done"] for s in seen]
    assert done == sorted(done) and done[-1] == seen[-1]["total"] == one.certificate.n_checked


def test_order_two_and_closed_form_are_not_certified():
    chain = planar_chain([1.0, 1.0, 1.0, 1.0, 1.0])
    g = ftws_grid(chain, 2, plane="xy", grid=3, bounds=((0.5, 1.5), (0.0, 1.0)),
                  method="numeric", n_angles=8, certify=True, workers=1)
    c = g.certificate
    assert c.n_checked > 0 and c.n_certified == 0 and c.n_sampled == c.n_checked
    assert all(v == "sampled, not certified: order k != 1"
               for v, s in zip(c.verdicts, c.status.reshape(-1)) if s == CERT_SAMPLED)
    exact = ftws_grid(chain, 1, plane="xy", grid=5, certify=True)
    assert exact.method == "closed-form" and exact.certificate is None
    assert exact.settings["certificate"].startswith("exact (closed form)")


def test_cli_certify_prints_the_summary_and_writes_the_cells(tmp_path, capsys):
    from modarm.cli import main
    x0, y0 = _counterexample()
    out = tmp_path / "g.json"
    rc = main(["ftws", "planar:1.5,1,1,1", "--method", "numeric", "--grid", "2", "--bounds",
               repr(x0 - 0.5), repr(x0), repr(y0), repr(y0 + 0.5), "--certify",
               "--workers", "1", "-o", str(out), "--png", str(tmp_path / "g.png")])
    cap = capsys.readouterr()
    assert rc == 0
    assert ("certified for every frozen value: 2 of 3 fault tolerant cells; 0 sampled, not "
            "certified; 1 fail between samples") in cap.out
    assert "2 of 4 samples fault tolerant" in cap.out
    assert "1 cell(s) the sampled check passed fail between the samples" in cap.out
    assert "certifying: 3/3 targets" in cap.err   # progress on stderr
    assert (tmp_path / "g.png").stat().st_size > 0   # the picture with its certified cells
    doc = json.loads(out.read_text())
    cert = doc["certificate"]
    assert cert["status"] == ["certified", "fails", "certified", None]
    assert cert["margin"][0] > 0 and cert["margin"][1] is None and cert["margin"][3] is None
    assert cert["verdict"][1].startswith("fails: joint 1 frozen at")
    assert cert["summary"] == {"fault_tolerant_sampled": 3, "certified": 2, "sampled": 0,
                               "fails": 1}
    assert doc["fault_tolerant"] == [True, False, True, False]
    assert doc["failing"][1]["joints"] == [1]
    # without --certify: no certificate, no progress, the cell passes at the samples, and
    # the output says that it was only sampled
    rc = main(["ftws", "planar:1.5,1,1,1", "--method", "numeric", "--grid", "2", "--bounds",
               repr(x0 - 0.5), repr(x0), repr(y0), repr(y0 + 0.5), "-o", str(out)])
    cap = capsys.readouterr()
    assert "certified for every frozen value" not in cap.out and cap.err == ""
    assert "sampled at the frozen values, not certified (--certify" in cap.out
    assert "certificate" not in json.loads(out.read_text())


def test_cli_certify_quiet_has_no_progress(capsys):
    from modarm.cli import main
    rc = main(["ftws", "planar:1.5,1,1,1", "--method", "numeric", "--grid", "3", "--certify",
               "-q", "--workers", "1"])
    cap = capsys.readouterr()
    assert rc == 0 and cap.err == ""
    assert "certified for every frozen value:" in cap.out


def test_in_the_task_world_only_the_reach_is_certified():
    """A design in its task's world: obstacles, self-collision and loads are checked at the
    samples only, so no cell is "certified"; the reach is, and is counted as such."""
    from pathlib import Path

    from modarm import api
    root = Path(__file__).resolve().parents[2]
    robot = api.load_robot(root / "examples" / "improv-task-ft.json")
    r = api.ftws(robot, order=1, plane="xy", offset=0.15, grid=2, joint_limits=True,
                 bounds=((0.3, 0.5), (-0.1, 0.1)), space="position", n_starts=4,
                 n_angles=6, workers=1, certify=True)   # 6 samples: the world is costly
    c = r.grid.certificate
    assert c.n_checked == 2 and c.n_certified == 0
    assert c.n_sampled + c.n_failed == c.n_checked
    assert c.settings["physical"] and 0 <= c.settings["reach_certified"] <= c.n_sampled
    assert c.summary().startswith("reach certified for every frozen value: ")
    assert "checked at the sampled values only" in c.summary()
    doc = r.to_dict()["certificate"]
    assert doc["summary"]["reach_certified"] == c.settings["reach_certified"]
    assert "certified" not in doc["status"]
