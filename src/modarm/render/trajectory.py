"""Pictures of task specific fault tolerance, like the paper's Figs. 9-12.

- :func:`figure_preimage`: the preimage surface ``theta = f(p(alpha), beta)`` in joint space
  (Fig. 10), unacceptable postures in gray, the chosen trajectory as a line;
- :func:`figure_acceptable`: only the acceptable postures in joint space (Fig. 11);
- :func:`figure_beta`: the (alpha, beta) plane, unacceptable postures in gray, the chosen
  ``beta(alpha)`` dashed (Fig. 12);
- :func:`figure_path`: the path (Fig. 9) with the arm drawn at a few samples (planar robots);
- :func:`save_figures`: all of them as PNG files in a directory.

matplotlib is imported inside the functions; figures are Agg :class:`matplotlib.figure.Figure`
objects, never pyplot windows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

_MAX_POINTS = 40000


def _figure(size=(6.4, 5.2)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=110)
    FigureCanvasAgg(fig)
    return fig


def _subsample(n_total: int, rng=0) -> np.ndarray:
    if n_total <= _MAX_POINTS:
        return np.arange(n_total)
    return np.sort(np.random.default_rng(rng).choice(n_total, _MAX_POINTS, replace=False))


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


def _joint_axes(fig, res, title):
    ax = fig.add_subplot(111, projection="3d", computed_zorder=False)
    ax.set_xlabel(r"$\theta_1$ (deg)")
    ax.set_ylabel(r"$\theta_2$ (deg)")
    ax.set_zlabel(r"$\theta_3$ (deg)")
    for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        setter(-180, 180)
    ax.set_title(title, fontsize=10)
    return ax


def figure_preimage(res):
    """Fig. 10: the preimage surface in joint space (first three joints), gray = unacceptable."""
    fig = _figure()
    ax = _joint_axes(fig, res, "Preimage of the path (gray: unacceptable postures)")
    q = np.degrees(res.pre.q.reshape(-1, res.pre.q.shape[-1]))
    acc = res.acc.accept.ravel()
    alpha = np.repeat(res.alpha, res.pre.shape[1] * res.pre.shape[2])
    v = res.pre.valid.ravel()
    q, acc, alpha = q[v], acc[v], alpha[v]
    idx = _subsample(len(q))
    q, acc, alpha = q[idx], acc[idx], alpha[idx]
    ax.scatter(q[~acc, 0], q[~acc, 1], q[~acc, 2], s=0.3, c="0.6", alpha=0.35, linewidths=0)
    sc = ax.scatter(q[acc, 0], q[acc, 1], q[acc, 2], s=0.6, c=alpha[acc], cmap="viridis",
                    vmin=0, vmax=1, linewidths=0)
    fig.colorbar(sc, ax=ax, shrink=0.6, pad=0.12, label=r"$\alpha$")
    if res.q is not None:
        t = _break_wraps(np.vstack([res.q, res.q[:1]]))
        ax.plot(t[:, 0], t[:, 1], t[:, 2], "r-", lw=2.8, label="fault tolerant trajectory", zorder=10)
        ax.legend(loc="upper left", fontsize=8)
    return fig


def figure_acceptable(res):
    """Fig. 11: the acceptable postures alone, in joint space (first three joints)."""
    fig = _figure()
    ax = _joint_axes(fig, res, f"Acceptable postures ({100 * res.acc.fraction:.1f}% of the grid)")
    q = np.degrees(res.pre.q.reshape(-1, res.pre.q.shape[-1]))
    acc = res.acc.accept.ravel()
    margin = res.acc.margin.ravel()
    q, margin = q[acc], margin[acc]
    idx = _subsample(len(q))
    if len(idx):
        sc = ax.scatter(q[idx, 0], q[idx, 1], q[idx, 2], s=0.6, c=margin[idx], cmap="magma",
                        linewidths=0)
        fig.colorbar(sc, ax=ax, shrink=0.6, pad=0.12,
                     label=r"margin: min ROD $\sigma_{min}$")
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
    ax.set_xlabel(r"$\alpha$ (path parameter)")
    ax.set_ylabel(r"$\beta$ (deg)" + (" per sheet" if S > 1 else ""))
    title = ("fault tolerant trajectory found" if res.fault_tolerant
             else "no fault tolerant trajectory")
    absent = "; dark: no such loop" if not valid.all() else ""
    ax.set_title(f"Acceptable postures (white), unacceptable (gray){absent}:\n{title}",
                 fontsize=10)
    return fig


def figure_path(res, chain=None, n_arms: int = 8):
    """Fig. 9: the path, with the arm drawn along the trajectory (planar robots)."""
    fig = _figure((5.6, 5.2))
    p = np.asarray(res.path)
    if p.shape[1] == 3:
        ax = fig.add_subplot(111, projection="3d")
        ax.plot(*np.vstack([p, p[:1]]).T, "b-", lw=1.5)
    else:
        ax = fig.add_subplot(111)
        ax.set_aspect("equal")
        ax.plot(*np.vstack([p, p[:1]]).T, "b-", lw=1.5, label="path")
        ax.plot(*p[0], "bo")
        if chain is not None and res.q is not None:
            from modarm.kinematics import fk_frames
            F = fk_frames(chain, res.q[np.linspace(0, len(res.q) - 1, n_arms).astype(int)])
            pts = F[..., :2, 3]
            tool = (F[:, -1] @ np.asarray(chain.n_T_tool))[:, :2, 3]
            for k in range(len(pts)):
                xy = np.vstack([pts[k], tool[k]])
                ax.plot(xy[:, 0], xy[:, 1], "-o", color="0.3", lw=1, ms=2.5)
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper left", fontsize=8)
    ax.set_title("Path" + (" and the arm along the trajectory" if res.q is not None else ""),
                 fontsize=10)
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
