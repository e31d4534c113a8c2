"""Pictures of fault tolerant workspaces (the paper's Fig. 8): inside region, its boundary,
the critical values (where the full Jacobian is singular) and, for a certified grid, which
cells are only sampled and which fail between the samples. matplotlib is imported inside
the functions only; figures use the Agg canvas, never pyplot windows.

The boundary is drawn as a smooth curve, not along the sample cells' edges: with the
closed form it is the zero level of the exact signed margin; for a sampled grid it is the
0.5 level of the inside/outside field smoothed over about one cell (:func:`boundary_field`),
which passes midway between unlike neighbours on a straight boundary and follows a curved
one to within a fraction of a cell (the grid's own resolution) instead of stair-stepping.
"""

from __future__ import annotations

import numpy as np

#: Gaussian width of the smoothing of a sampled inside/outside field, in grid cells
SMOOTH_CELLS = 1.5


def boundary_field(grid) -> tuple[np.ndarray, float, str]:
    """The field whose ``level`` contour is the FTWS boundary drawn, and how it was made.

    Returns
    -------
    field : ndarray, shape (Nv, Nu)
        The exact signed margin (closed form: > 0 inside), or the 0/1 inside field smoothed
        with a Gaussian of :data:`SMOOTH_CELLS` cells (sampled grids).
    level : float
        0.0 for the margin, 0.5 for the smoothed field.
    kind : str
        ``"exact"`` or ``"smoothed"``.
    """
    inside = np.asarray(grid.fault_tolerant, dtype=float)
    margin = np.asarray(grid.margin, dtype=float)
    if grid.method == "closed-form" and np.all(np.isfinite(margin)):
        return margin, 0.0, "exact"
    from scipy.ndimage import gaussian_filter

    return gaussian_filter(inside, SMOOTH_CELLS, mode="nearest"), 0.5, "smoothed"


def smooth_boundary(grid, tolerance: float = 0.3) -> list[np.ndarray]:
    """The FTWS boundary as smooth curves in plane coordinates, each of shape (P, 2).

    Closed form: the zero level of the exact margin. A sampled grid: the 0.5 level of the
    0/1 inside field (marching squares: the midpoints between unlike neighbours, a
    staircase), then per curve the smoothest parametric spline within ``tolerance`` cells
    (RMS) of those midpoints (:func:`scipy.interpolate.splprep`, periodic for closed
    curves). The samples locate the boundary only to within a cell, so the curve drawn
    is never farther than that from where they put it, but it does not follow the cells'
    edges.
    """
    import contourpy

    u, v = np.asarray(grid.u, float), np.asarray(grid.v, float)
    if u.size < 2 or v.size < 2:
        return []
    margin = np.asarray(grid.margin, float)
    if grid.method == "closed-form" and np.all(np.isfinite(margin)):
        return [ln for ln in contourpy.contour_generator(u, v, margin).lines(0.0)
                if len(ln) > 1]
    from scipy.interpolate import splev, splprep

    du, dv = u[1] - u[0], v[1] - v[0]
    inside = np.asarray(grid.fault_tolerant, float)
    out = []
    for ln in contourpy.contour_generator(u, v, inside).lines(0.5):
        if len(ln) < 2:
            continue
        closed = len(ln) > 3 and np.allclose(ln[0], ln[-1])
        cells = np.column_stack([(ln[:, 0] - u[0]) / du, (ln[:, 1] - v[0]) / dv])
        if closed:
            cells = cells[:-1]
        keep = np.r_[True, np.any(np.abs(np.diff(cells, axis=0)) > 1e-9, axis=1)]
        cells = cells[keep]
        m = len(cells)
        if m < 6:
            out.append(ln)
            continue
        try:
            tck, _ = splprep([cells[:, 0], cells[:, 1]], s=m * tolerance ** 2,
                             per=1 if closed else 0, k=3, quiet=1)
        except (ValueError, TypeError):
            out.append(ln)
            continue
        x, y = splev(np.linspace(0.0, 1.0, 8 * m + 1), tck)
        out.append(np.column_stack([u[0] + du * np.asarray(x), v[0] + dv * np.asarray(y)]))
    return out


def filter_critical(critical, lo, hi, *, radius: float | None = None,
                    min_size: int | None = None) -> tuple[np.ndarray, int]:
    """The critical values worth drawing: inside the view ``lo..hi`` (u, v) and on a
    well sampled curve.

    The samples (tool points of random postures driven to the singular set) are dense on
    some curves and a few scattered dots on others. Samples closer than ``radius``
    (default 2 % of the view's diagonal) are linked; a connected group of fewer than
    ``min_size`` samples (default 12, or 0.5 % of those in view) is a curve too sparsely
    sampled to be read as one, and is left out (and counted).

    Returns
    -------
    kept : ndarray, shape (M, 2)
    dropped : int
        Samples in view that were left out.
    """
    c = np.asarray(critical, dtype=float).reshape(-1, 2)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = c[np.all(np.isfinite(c), axis=1) & np.all((c >= lo) & (c <= hi), axis=1)]
    if len(c) == 0:
        return c, 0
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    r = 0.02 * float(np.hypot(*(hi - lo))) if radius is None else float(radius)
    k = max(12, int(0.005 * len(c))) if min_size is None else int(min_size)
    pairs = cKDTree(c).query_pairs(r, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                       shape=(len(c), len(c)))
    _, label = connected_components(graph, directed=False)
    keep = np.bincount(label)[label] >= k
    return c[keep], int((~keep).sum())


def describe_robot(spec: str) -> str:
    """A robot spec as a title: a template with its offsets and scale spelled out
    (``template:5dof`` -> "Table 3 template (5 DOF), a = 0.3, b = 0.2, scale 1"), anything
    else as given."""
    if not spec.startswith("template:"):
        return spec
    from urllib.parse import parse_qsl

    from modarm.faults.robots import TEMPLATE_DEFAULTS

    name, _, query = spec[len("template:"):].partition("?")
    if name not in ("5dof", "8dof"):
        return spec
    params = dict(TEMPLATE_DEFAULTS)
    for key, value in parse_qsl(query):
        try:
            params[key] = float(value)
        except ValueError:
            return spec
    table = "Table 3" if name == "5dof" else "Table 4"
    return (f"{table} template ({name[0]} DOF), a = {params['a']:g}, b = {params['b']:g}, "
            f"scale {params['scale']:g}")


def _title_text(title: str | None) -> str | None:
    """The caller's title with a leading robot spec described (:func:`describe_robot`)."""
    if not title:
        return title
    head, sep, rest = title.partition(" ")
    return describe_robot(head) + sep + rest


def render_ftws(grid, path, *, critical=None, overlay=None, title: str | None = None,
                dpi: int = 130):
    """Draw an :class:`modarm.faults.workspace.FTWSGrid` to a PNG.

    Parameters
    ----------
    grid : FTWSGrid
        With a ``certificate``: the sampled, not certified cells are shaded orange, the
        cells failing between the samples crossed.
    path : str or Path
    critical : ndarray, shape (M, 2), optional
        Critical values in plane coordinates (dots; isolated samples are left out and
        counted, :func:`filter_critical`).
    overlay : tuple, optional
        ``("table3", scale)``: the paper's analytic Table 3 boundary (two arcs of radius 2
        about (1, 0) and the line x = 2), scaled, dashed.
    title : str, optional
        A leading robot spec (``template:5dof?a=0.3&b=0.2``) is spelled out with its
        offsets a and b.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 6.4 * _aspect(grid)))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    u, v = grid.u, grid.v
    du = (u[1] - u[0]) / 2 if u.size > 1 else 0.5
    dv = (v[1] - v[0]) / 2 if v.size > 1 else 0.5
    lo, hi = (u[0] - du, v[0] - dv), (u[-1] + du, v[-1] + dv)
    inside = np.asarray(grid.fault_tolerant, bool)
    kind = None
    if inside.any() and not inside.all() and u.size > 1 and v.size > 1:
        field, level, kind = boundary_field(grid)
        top = max(float(np.nanmax(field)), level) + 1.0
        ax.contourf(u, v, field, levels=[level, top], colors=["#bcd7f0"], zorder=0)
        for line in smooth_boundary(grid):
            ax.plot(line[:, 0], line[:, 1], color="#0b3d91", lw=2.2, zorder=3)
        ax.plot([], [], color="#0b3d91", lw=2.2,
                label="FTWS boundary" + (" (smoothed samples)" if kind == "smoothed" else ""))
    elif inside.all():
        ax.axhspan(lo[1], hi[1], color="#bcd7f0", zorder=0)
    cert = getattr(grid, "certificate", None)
    if inside.any():
        what = "fault tolerant (inside)"
        if cert is not None:
            what = f"fault tolerant, certified for every frozen value ({cert.n_certified} cells)"
        ax.fill_between([], [], color="#bcd7f0", label=what)
    if cert is not None:
        _draw_certificate(ax, grid, cert, du, dv)
    if critical is not None and len(critical):
        kept, isolated = filter_critical(critical, lo, hi)
        if len(kept):
            note = f"; {isolated} scattered ones not drawn" if isolated else ""
            ax.plot(kept[:, 0], kept[:, 1], ".", ms=1.6, color="0.3", zorder=1,
                    label=f"critical values: full J singular ({len(kept)} samples{note})")
    if overlay is not None and overlay[0] == "table3":
        s = float(overlay[1])
        t = np.linspace(np.pi / 3, 2 * np.pi / 3, 100)
        for sign in (1, -1):
            ax.plot(s * (1 + 2 * np.cos(t)), sign * s * 2 * np.sin(t), "--", color="#d95f02",
                    lw=1.3, zorder=4)
        ax.plot([2 * s, 2 * s], [-np.sqrt(3) * s, np.sqrt(3) * s], "--", color="#d95f02",
                lw=1.3, zorder=4, label="paper: arcs r=2 about (1,0), x=2")
    if grid.annulus is not None:
        t = np.linspace(0, 2 * np.pi, 400)
        first = True
        for r in grid.annulus:
            if r > 0:
                ax.plot(r * np.cos(t), r * np.sin(t), "--", color="#d95f02", lw=1.0, zorder=4,
                        label="closed form: R_min, R_max" if first else None)
                first = False
    names = {"xz": ("x", "z"), "xy": ("x", "y"), "yz": ("y", "z")}[grid.plane]
    xl = "distance from the first axis" if (grid.axisymmetric and grid.plane == "xz") else names[0]
    ax.set_xlabel(xl if xl == names[0] else f"{names[0]} ({xl})")
    ax.set_ylabel(names[1])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    n_in = int(inside.sum())
    sub = f"{n_in}/{inside.size} samples inside, {grid.method}"
    if cert is not None:
        sub += f", {cert.n_certified} certified"
    if grid.annulus is not None:
        sub += f", annulus [{grid.annulus[0]:.4g}, {grid.annulus[1]:.4g}]"
    title = _title_text(title)
    ax.set_title((title + "\n" if title else "") + sub, fontsize=9)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), fontsize=8, frameon=False,
              markerscale=5, ncols=1)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path


def _draw_certificate(ax, grid, cert, du, dv) -> None:
    """The certificate's cells on the picture: sampled, not certified cells shaded (orange,
    translucent, over the inside colour), cells failing between the samples crossed."""
    from matplotlib.colors import ListedColormap

    status = np.asarray(cert.status)
    u, v = np.asarray(grid.u, float), np.asarray(grid.v, float)
    sampled = status == 1
    if sampled.any():
        ue = np.r_[u - du, u[-1] + du]
        ve = np.r_[v - dv, v[-1] + dv]
        ax.pcolormesh(ue, ve, np.ma.masked_where(~sampled, np.ones(status.shape)),
                      cmap=ListedColormap(["#f4a259"]), alpha=0.75, shading="flat",
                      zorder=2, edgecolors="none")
        ax.fill_between([], [], color="#f4a259", alpha=0.75,
                        label=f"sampled, not certified ({int(sampled.sum())} cells)")
    fails = status == 2
    if fails.any():
        U, V = np.meshgrid(u, v)
        ax.plot(U[fails], V[fails], "x", color="#c0392b", ms=4, mew=1.2, zorder=5,
                label=f"passed at the samples, fails between them ({int(fails.sum())})")


def _aspect(grid) -> float:
    w = float(grid.u[-1] - grid.u[0]) or 1.0
    h = float(grid.v[-1] - grid.v[0]) or 1.0
    return min(1.6, max(0.6, h / w)) + 0.12  # room for the legend below
