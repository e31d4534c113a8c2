"""Pictures of fault tolerant workspaces (the paper's Fig. 8): inside region, its boundary,
and the critical values (where the full Jacobian is singular). matplotlib is imported inside
the functions only; figures use the Agg canvas, never pyplot windows."""

from __future__ import annotations

import numpy as np


def render_ftws(grid, path, *, critical=None, overlay=None, title: str | None = None,
                dpi: int = 130):
    """Draw an :class:`modarm.faults.workspace.FTWSGrid` to a PNG.

    Parameters
    ----------
    grid : FTWSGrid
    path : str or Path
    critical : ndarray, shape (M, 2), optional
        Critical values in plane coordinates (small dots).
    overlay : tuple, optional
        ``("table3", scale)``: the paper's analytic Table 3 boundary (two arcs of radius 2
        about (1, 0) and the line x = 2), scaled, dashed.
    title : str, optional
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.2, 6.2 * _aspect(grid)))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    u, v = grid.u, grid.v
    du = (u[1] - u[0]) / 2 if u.size > 1 else 0.5
    dv = (v[1] - v[0]) / 2 if v.size > 1 else 0.5
    ax.imshow(grid.fault_tolerant.astype(float), origin="lower", interpolation="nearest",
              extent=(u[0] - du, u[-1] + du, v[0] - dv, v[-1] + dv),
              cmap=ListedColormap(["#ffffff", "#bcd7f0"]), vmin=0, vmax=1, zorder=0)
    if critical is not None and len(critical):
        c = np.asarray(critical)
        ax.plot(c[:, 0], c[:, 1], ".", ms=1.0, color="0.35", zorder=1,
                label="critical values (J singular)")
    if grid.fault_tolerant.any() and not grid.fault_tolerant.all():
        # the signed margin (exact for closed forms, to the traced boundary otherwise) has
        # its zero level on the boundary; the 0/1 class field is the fallback
        field, level = np.asarray(grid.margin, float), 0.0
        if not np.all(np.isfinite(field)):
            field, level = grid.fault_tolerant.astype(float), 0.5
        ax.contour(u, v, field, levels=[level], colors="#0b3d91", linewidths=2.4, zorder=3)
        ax.plot([], [], color="#0b3d91", lw=2.4, label="FTWS boundary")
    if overlay is not None and overlay[0] == "table3":
        s = float(overlay[1])
        t = np.linspace(np.pi / 3, 2 * np.pi / 3, 100)
        for sign in (1, -1):
            ax.plot(s * (1 + 2 * np.cos(t)), sign * s * 2 * np.sin(t), "--", color="#d95f02",
                    lw=1.2, zorder=4)
        ax.plot([2 * s, 2 * s], [-np.sqrt(3) * s, np.sqrt(3) * s], "--", color="#d95f02",
                lw=1.2, zorder=4, label="paper: arcs r=2 about (1,0), x=2")
    if grid.annulus is not None:
        t = np.linspace(0, 2 * np.pi, 400)
        for r in grid.annulus:
            if r > 0:
                ax.plot(r * np.cos(t), r * np.sin(t), "--", color="#d95f02", lw=1.0, zorder=4)
    names = {"xz": ("x", "z"), "xy": ("x", "y"), "yz": ("y", "z")}[grid.plane]
    xl = "distance from the first axis" if (grid.axisymmetric and grid.plane == "xz") else names[0]
    ax.set_xlabel(xl if xl == names[0] else f"{names[0]} ({xl})")
    ax.set_ylabel(names[1])
    ax.set_xlim(u[0] - du, u[-1] + du)
    ax.set_ylim(v[0] - dv, v[-1] + dv)
    ax.set_aspect("equal")
    n_in = int(grid.fault_tolerant.sum())
    sub = f"{n_in}/{grid.fault_tolerant.size} samples inside, {grid.method}"
    if grid.annulus is not None:
        sub += f", annulus [{grid.annulus[0]:.4g}, {grid.annulus[1]:.4g}]"
    ax.set_title((title + "\n" if title else "") + sub, fontsize=9)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9, markerscale=6)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path


def _aspect(grid) -> float:
    w = float(grid.u[-1] - grid.u[0]) or 1.0
    h = float(grid.v[-1] - grid.v[0]) or 1.0
    return min(1.6, max(0.6, h / w))
