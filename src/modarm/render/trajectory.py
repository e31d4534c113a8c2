"""Pictures of task specific fault tolerance, like the paper's Figs. 9-12.

- :func:`figure_preimage`: the preimage surface ``theta = f(p(alpha), beta)`` in joint space
  (Fig. 10): the self-motion loops of a few path samples, coloured by alpha, unacceptable
  postures in gray, the chosen trajectory as a line, seen face on;
- :func:`figure_acceptable`: only the acceptable postures in joint space, coloured by their
  margin (Fig. 11);
- :func:`figure_beta`: the (alpha, beta) plane, unacceptable postures in gray, the chosen
  ``beta(alpha)`` dashed (Fig. 12);
- :func:`figure_path`: the path (Fig. 9), its start, direction and path fractions, with the
  arm drawn at a few samples of the trajectory;
- :func:`save_figures`: all of them as PNG files in a directory.

matplotlib is imported inside the functions; figures are Agg :class:`matplotlib.figure.Figure`
objects, never pyplot windows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: at most this many grid nodes drawn in a joint-space scatter (readable markers)
_MAX_NODES = 6000


def _figure(size=(6.4, 5.2)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _break_wraps(q):
    """Insert NaN rows where a wrapped joint trajectory jumps by more than pi (for lines)."""
    q = np.degrees(np.asarray(q))
    jump = np.any(np.abs(np.diff(q, axis=0)) > 180.0, axis=1)
    out = []
    for k in range(len(q)):
        out.append(q[k])
        if k < len(jump) and jump[k]:
            out.append(np.full(q.shape[1], np.nan))
    return np.array(out)


def _grid_subsample(shape, loops: int = 24, limit: int = _MAX_NODES) -> tuple[slice, slice]:
    """Strides over (alpha, beta) of an (NA, S, NB) grid: about ``loops`` path samples
    (each one's self-motion loop drawn densely in beta), at most ``limit`` nodes in all."""
    na, s, nb = shape
    ka = max(1, na // loops)
    n_alpha = -(-na // ka)
    kb = max(1, int(np.ceil(n_alpha * s * nb / limit)))
    return slice(None, None, ka), slice(None, None, kb)


def _view_of(q) -> tuple[float, float]:
    """(elev, azim) looking at a joint-space point cloud (N, 3) face on: along its direction
    of least spread (the normal of the preimage surface, seen from the side the first
    principal axis runs left to right)."""
    q = np.asarray(q, float)
    if len(q) < 4:
        return 25.0, -60.0
    _, _, vt = np.linalg.svd(q - q.mean(0), full_matrices=False)
    d = vt[-1] if vt[-1][2] >= 0 else -vt[-1]
    elev = float(np.degrees(np.arcsin(np.clip(d[2], -1, 1))))
    azim = float(np.degrees(np.arctan2(d[1], d[0])))
    return float(np.clip(elev, 10.0, 60.0)), azim


def _joint_axes(fig, res, title, view=None):
    from matplotlib.ticker import MultipleLocator

    ax = fig.add_subplot(111, projection="3d", computed_zorder=False)
    n = res.pre.q.shape[-1]
    if n > 3:  # the first three joints of more
        title += f" [joints 1-3 of {n}]"
    for axis, k in ((ax.xaxis, 1), (ax.yaxis, 2), (ax.zaxis, 3)):
        axis.set_label_text(rf"$\theta_{k}$ (deg)")
        axis.set_major_locator(MultipleLocator(60))
        axis.label.set_fontsize(11)
    for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        setter(-180, 180)
    ax.tick_params(labelsize=9)
    ax.set_box_aspect((1, 1, 1), zoom=0.9)
    if view is not None:
        ax.view_init(*view)
    ax.set_title(title, fontsize=11)
    return ax


def _nodes(res, sub):
    """Joint values (deg, first three joints), alpha, acceptability and margin of the grid
    nodes kept by ``sub`` (valid ones only)."""
    sa, sb = sub
    q = np.degrees(res.pre.q[sa, :, sb, :3]).reshape(-1, min(3, res.pre.q.shape[-1]))
    na, s, nb = res.pre.q[sa, :, sb].shape[:3]
    alpha = np.broadcast_to(np.asarray(res.alpha)[sa][:, None, None], (na, s, nb)).ravel()
    valid = res.pre.valid[sa, :, sb].ravel()
    acc = res.acc.accept[sa, :, sb].ravel()
    margin = res.acc.margin[sa, :, sb].ravel()
    return q[valid], alpha[valid], acc[valid], margin[valid]


def _trajectory_line(ax, res, label="fault tolerant trajectory"):
    if res.q is None:
        return
    t = _break_wraps(np.vstack([res.q, res.q[:1]]))
    ax.plot(t[:, 0], t[:, 1], t[:, 2], "-", color="#e8001c", lw=3.0, label=label, zorder=10)


def figure_preimage(res):
    """Fig. 10: the preimage surface in joint space (first three joints): every posture
    that puts the tool on the path, coloured by the path fraction alpha it serves, gray
    where unacceptable; the chosen trajectory as a red line. At most ``_MAX_NODES`` grid
    nodes are drawn (a regular subsample), seen face on (:func:`_view_of`)."""
    fig = _figure((7.2, 6.4))
    q, alpha, acc, _ = _nodes(res, _grid_subsample(res.pre.shape))
    n_loops = len(range(*_grid_subsample(res.pre.shape)[0].indices(res.pre.shape[0])))
    ax = _joint_axes(fig, res, "Preimage of the path: the self-motion loop of "
                     f"{n_loops} path samples\n"
                     "(colour: path fraction $\\alpha$; gray: unacceptable posture)",
                     view=_view_of(q))
    ax.scatter(q[~acc, 0], q[~acc, 1], q[~acc, 2], s=5, c="0.72", alpha=0.45, linewidths=0,
               depthshade=False, label="unacceptable posture")
    sc = ax.scatter(q[acc, 0], q[acc, 1], q[acc, 2], s=7, c=alpha[acc], cmap="viridis",
                    vmin=0, vmax=1, linewidths=0, depthshade=False)
    fig.colorbar(sc, ax=ax, shrink=0.6, pad=0.1,
                 label=r"path fraction $\alpha$ of an acceptable posture")
    _trajectory_line(ax, res)
    ax.legend(loc="upper left", fontsize=9, markerscale=2.5)
    return fig


def figure_acceptable(res):
    """Fig. 11: the acceptable postures alone, in joint space (first three joints),
    coloured by their margin (the smallest ROD sigma_min over the joints), with the chosen
    trajectory; subsampled and viewed as :func:`figure_preimage`."""
    fig = _figure((7.2, 6.4))
    q, _, acc, margin = _nodes(res, _grid_subsample(res.pre.shape))
    view = _view_of(q)
    q, margin = q[acc], margin[acc]
    ax = _joint_axes(fig, res, f"Acceptable postures ({100 * res.acc.fraction:.1f}% of the "
                     "grid)\n(colour: margin, the smallest ROD $\\sigma_{min}$)", view=view)
    if len(q):
        sc = ax.scatter(q[:, 0], q[:, 1], q[:, 2], s=7, c=margin, cmap="magma_r",
                        vmin=0, linewidths=0, depthshade=False)
        fig.colorbar(sc, ax=ax, shrink=0.6, pad=0.1,
                     label=r"margin: min over joints of the ROD $\sigma_{min}$")
    else:
        ax.text2D(0.5, 0.5, "no acceptable posture", transform=ax.transAxes, ha="center",
                  color="tab:red")
    _trajectory_line(ax, res)
    if res.q is not None:
        ax.legend(loc="upper left", fontsize=9)
    return fig


def figure_beta(res):
    """Fig. 12: the (alpha, beta) plane, gray = unacceptable, the chosen beta(alpha) dashed."""
    fig = _figure((7.0, 4.8))
    ax = fig.add_subplot(111)
    na, S, nb = res.pre.shape
    img = res.acc.accept.transpose(1, 2, 0).reshape(S * nb, na)  # rows: sheet-major beta
    valid = res.pre.valid.transpose(1, 2, 0).reshape(S * nb, na)
    shade = np.where(img, 1.0, np.where(valid, 0.62, 0.3))  # dark: the sheet is absent there
    ax.imshow(shade, cmap="gray", vmin=0, vmax=1, origin="lower",
              aspect="auto", extent=(0, 1, 0, 360 * S), interpolation="nearest")
    for s in range(1, S):
        ax.axhline(360 * s, color="k", lw=0.8)
    if res.q is not None and res.beta is not None:
        y = np.degrees(res.beta) + 360 * res.sheet
        y = np.append(y, y[:1])
        x = np.append(res.alpha, 1.0)
        jump = np.abs(np.diff(y)) > 90
        yy = y.astype(float).copy()
        xs, ys = [], []
        for k in range(len(x)):
            xs.append(x[k])
            ys.append(yy[k])
            if k < len(jump) and jump[k]:
                xs.append(np.nan)
                ys.append(np.nan)
        ax.plot(xs, ys, "k--", lw=1.5, label=r"fault tolerant $\beta(\alpha)$")
        ax.legend(loc="upper right", fontsize=8)
    if res.empty_column is not None:
        ax.axvline(res.empty_column / na, color="r", lw=1.2,
                   label="no acceptable posture")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel(r"$\alpha$ (fraction of the path from its start)")
    ax.set_ylabel(r"$\beta$ (deg)" + (" per sheet" if S > 1 else ""))
    title = ("fault tolerant trajectory found" if res.fault_tolerant
             else "no fault tolerant trajectory")
    absent = "; dark: no such loop" if not valid.all() else ""
    ax.set_title(f"Acceptable postures (white), unacceptable (gray){absent}:\n{title}",
                 fontsize=10)
    return fig


def _alpha_marks(ax, p, alpha, marks=(0.25, 0.5, 0.75), three_d=False):
    """Label the path at the path fractions ``marks`` (nearest samples)."""
    for m in marks:
        k = int(np.argmin(np.abs(np.asarray(alpha) - m)))
        xy = p[k]
        if three_d:
            ax.scatter(*xy, s=25, color="k", depthshade=False, zorder=6)
            ax.text(*xy, f"  $\\alpha$={m:g}", fontsize=9, zorder=6)
        else:
            ax.plot(*xy, "o", color="k", ms=4, zorder=6)
            ax.annotate(f"$\\alpha$={m:g}", xy, xytext=(6, 6), textcoords="offset points",
                        fontsize=9, zorder=6)


def figure_path(res, chain=None, n_arms: int = 8):
    """Fig. 9: the path (closed, traversed repeatedly, starting at alpha = 0), with the
    start, the direction and path fractions marked, and the arm drawn at ``n_arms``
    samples of the trajectory, coloured by their alpha (planar and spatial robots)."""
    from matplotlib import colormaps

    p = np.asarray(res.path)
    alpha = np.asarray(res.alpha, float)
    three_d = p.shape[1] == 3
    fig = _figure((6.8, 6.0))
    ax = fig.add_subplot(111, projection="3d") if three_d else fig.add_subplot(111)
    closed = np.vstack([p, p[:1]])
    ax.plot(*closed.T, "-", color="#1f4e9c", lw=2.0, label="path (closed, repeated)",
            zorder=3)
    k = max(1, len(p) // 12)  # direction of travel, just after the start
    if three_d:
        ax.scatter(*p[0], s=80, marker="*", color="#e8001c", depthshade=False, zorder=7,
                   label=r"start = end ($\alpha$ = 0)")
        ax.quiver(*p[0], *(p[k] - p[0]), color="#e8001c", lw=1.5, arrow_length_ratio=0.3)
    else:
        ax.plot(*p[0], "*", color="#e8001c", ms=13, zorder=7,
                label=r"start = end ($\alpha$ = 0)")
        ax.annotate("", xy=p[k], xytext=p[0], zorder=7,
                    arrowprops={"arrowstyle": "-|>", "color": "#e8001c", "lw": 1.8})
    _alpha_marks(ax, p, alpha, three_d=three_d)
    if chain is not None and res.q is not None:
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        from modarm.kinematics import fk_frames

        idx = np.linspace(0, len(res.q) - 1, n_arms + 1).astype(int)[:-1]
        F = fk_frames(chain, res.q[idx])
        dims = 3 if three_d else 2
        pts = F[..., :dims, 3]
        tool = (F[:, -1] @ np.asarray(chain.n_T_tool))[:, :dims, 3]
        cmap = colormaps["viridis"]
        for j, i in enumerate(idx):
            xy = np.vstack([pts[j], tool[j]])
            ax.plot(*xy.T, "-o", color=cmap(alpha[i]), lw=1.4, ms=3, alpha=0.9, zorder=4)
        ax.plot([], [], "-o", color="0.35", lw=1.4, ms=3,
                label=f"arm at {n_arms} samples of the trajectory")
        fig.colorbar(ScalarMappable(Normalize(0, 1), cmap), ax=ax, shrink=0.75,
                     label=r"path fraction $\alpha$ of the drawn arm")
    unit = "length unit of the robot"
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    if three_d:
        ax.set_zlabel(f"z ({unit})")
        drawn = np.concatenate([np.asarray(ln.get_data_3d()).T for ln in ax.lines
                                if len(ln.get_data_3d()[0])])
        lo, hi = np.nanmin(drawn, 0), np.nanmax(drawn, 0)
        mid, half = 0.5 * (lo + hi), np.maximum(0.5 * (hi - lo), 1e-3) * 1.05
        for setter, m, h in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, half):
            setter(m - h, m + h)
        ax.set_box_aspect(tuple(2 * half))  # equal scale: a circle looks round
    else:
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8, framealpha=0.9)
    what = (" and the arm along the fault tolerant trajectory" if res.q is not None
            else ": no fault tolerant trajectory")
    ax.set_title(f"Path ({len(p)} samples){what}", fontsize=10)
    return fig


def save_figures(res, directory, chain=None) -> list[Path]:
    """Write path.png, preimage.png, acceptable.png and beta.png into ``directory``."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out = []
    for name, fn in (("path", lambda r: figure_path(r, chain)), ("preimage", figure_preimage),
                     ("acceptable", figure_acceptable), ("beta", figure_beta)):
        fig = fn(res)
        path = d / f"{name}.png"
        fig.savefig(path)
        out.append(path)
    return out
