"""The FTWS picture (the paper's Fig. 8): a smooth boundary instead of the cells' edges,
critical values without scattered strays, and a template's a and b in the title."""

from __future__ import annotations

import numpy as np
import pytest

from modarm.faults.workspace import FTWSGrid, trace_boundary
from modarm.render.ftws import (
    _title_text,
    describe_robot,
    filter_critical,
    render_ftws,
    smooth_boundary,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def sampled_disc(radius=0.77, n=41, centre=(0.1, -0.05)) -> FTWSGrid:
    """A "numeric" grid whose inside is a disc: what a sampled FTWS looks like."""
    u = v = np.linspace(-1.0, 1.0, n)
    U, V = np.meshgrid(u, v)
    inside = np.hypot(U - centre[0], V - centre[1]) <= radius
    pts = np.stack([U, V, np.zeros_like(U)], -1)
    return FTWSGrid(plane="xy", u=u, v=v, points=pts, fault_tolerant=inside,
                    failing_joints=np.full(U.shape + (1,), -1),
                    failing_angles=np.full(U.shape + (1,), np.nan),
                    margin=np.zeros(U.shape), boundary=trace_boundary(u, v, inside),
                    annulus=None, axisymmetric=False, method="numeric")


def _turns(line: np.ndarray) -> np.ndarray:
    """Signed turn (z of the cross product) at each vertex of a closed polyline."""
    d = np.diff(np.vstack([line, line[1:2]]), axis=0)
    d = d[np.linalg.norm(d, axis=1) > 1e-12]
    return d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]


def test_sampled_boundary_is_smooth_and_where_the_samples_put_it():
    """A disc sampled on a 41 x 41 grid: the boundary drawn is one closed curve within a
    cell of the true circle, and convex (every turn the same way), where the midpoints
    between unlike samples (a staircase) turn both ways."""
    import contourpy

    g = sampled_disc()
    cell = g.u[1] - g.u[0]
    (line,) = smooth_boundary(g)
    r = np.hypot(line[:, 0] - 0.1, line[:, 1] + 0.05)
    assert np.abs(r - 0.77).max() < cell
    turns = _turns(line)
    assert np.all(turns > 0) or np.all(turns < 0)
    (raw,) = contourpy.contour_generator(g.u, g.v, g.fault_tolerant.astype(float)).lines(0.5)
    raw_turns = _turns(raw[:-1])
    significant = raw_turns[np.abs(raw_turns) > 1e-9 * cell ** 2]
    assert (significant > 0).any() and (significant < 0).any()  # the staircase


def test_closed_form_boundary_is_the_exact_annulus():
    """Planar closed form: the boundary drawn is the zero level of the exact margin, on
    the circles R_min and R_max."""
    from modarm.faults.robots import planar_chain
    from modarm.faults.workspace import ftws_grid

    g = ftws_grid(planar_chain([1, 1, 1, 0.5]), 1, plane="xy", grid=41)
    assert g.method == "closed-form"
    lines = smooth_boundary(g)
    radii = sorted(float(np.median(np.hypot(*ln.T))) for ln in lines)
    np.testing.assert_allclose(radii, list(g.annulus), atol=2e-3)
    for ln in lines:
        assert np.ptp(np.hypot(*ln.T)) < 0.01


def test_scattered_critical_values_are_left_out_and_counted():
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 2 * np.pi, 400)
    circle = np.c_[np.cos(t), np.sin(t)]
    strays = np.array([[0.1, 0.2], [-0.3, 0.05], [0.9, -0.95], [5.0, 5.0]])  # last: off view
    kept, dropped = filter_critical(np.vstack([circle, strays]), (-1.2, -1.2), (1.2, 1.2))
    assert len(kept) == 400 and dropped == 3
    np.testing.assert_allclose(np.hypot(*kept.T), 1.0)


@pytest.mark.parametrize("spec,expected", [
    ("template:5dof", "Table 3 template (5 DOF), a = 0.3, b = 0.2, scale 1"),
    ("template:5dof?a=0.25&b=0.1", "Table 3 template (5 DOF), a = 0.25, b = 0.1, scale 1"),
    ("template:8dof?scale=2", "Table 4 template (8 DOF), a = 0.3, b = 0.2, scale 2"),
    ("planar:1,1,1", "planar:1,1,1"),
])
def test_template_titles_give_a_and_b(spec, expected):
    assert describe_robot(spec) == expected
    assert _title_text(f"{spec}  order 1  (position)") == f"{expected}  order 1  (position)"


def test_render_ftws_writes_a_picture(tmp_path):
    out = render_ftws(sampled_disc(), tmp_path / "f.png", critical=np.zeros((0, 2)),
                      title="template:5dof  order 1  (position)", dpi=50)
    assert out.read_bytes()[:8] == PNG_MAGIC
