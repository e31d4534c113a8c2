"""The penalty history of a design search: reading the result's ``history`` key and drawing it.

:func:`normalize_history` accepts every shape a search may write (all JSON):

- a dict of equal-length lists, the annealer's own record
  (:class:`modarm.design.annealing.AnnealResult.history`) or the search's
  (:class:`modarm.design.search.DesignResult.history`): ``"nfev"`` (or ``"evaluation"``),
  ``"current"``, ``"best"``, optionally ``"fun"``, ``"temperature"`` and ``"chain"`` (the
  annealing chain, i.e. restart, each evaluation belongs to);
- a list of rows ``[evaluation, current, best]`` (optionally ``, temperature``);
- a list of dicts with those keys, one per evaluation;
- a list of any of the above, one per independent chain (``--workers``), or a dict
  ``{"chains": [...]}``.

:func:`draw_history` imports matplotlib only when called.
"""

from __future__ import annotations

import numpy as np

_EVAL_KEYS = ("nfev", "evaluation", "evaluations", "eval")


def _from_columns(d: dict) -> dict | None:
    ev = next((d[k] for k in _EVAL_KEYS if k in d), None)
    best = d.get("best")
    cur = d.get("current", d.get("fun"))
    if best is None and cur is None:
        return None
    n = len(best if best is not None else cur)
    out = {"evaluation": np.arange(1, n + 1, dtype=float) if ev is None else ev}
    for key, val in (("current", cur), ("best", best), ("temperature", d.get("temperature")),
                     ("chain", d.get("chain"))):
        if val is not None:
            out[key] = val
    try:
        arrays = {k: np.asarray([np.nan if v is None else v for v in val], dtype=float)
                  for k, val in out.items()}
    except (TypeError, ValueError):
        return None
    if len({a.shape for a in arrays.values()}) != 1 or arrays["evaluation"].ndim != 1:
        return None
    if "best" not in arrays:
        arrays["best"] = np.fmin.accumulate(arrays["current"])
    return arrays


def _one(h) -> dict | None:
    if isinstance(h, dict):
        return _from_columns(h)
    if isinstance(h, list) and h and all(
            isinstance(r, dict) and not any(isinstance(v, (list, dict)) for v in r.values())
            for r in h):  # one dict per evaluation (a list of per-chain dicts is not this)
        keys = set().union(*h)
        return _from_columns({k: [r.get(k) for r in h] for k in keys})
    if isinstance(h, list) and h and all(isinstance(r, (list, tuple)) for r in h):
        try:
            a = np.asarray([[np.nan if v is None else v for v in r] for r in h], dtype=float)
        except (TypeError, ValueError):
            return None
        if a.ndim != 2 or a.shape[1] < 2:
            return None
        cols = {"evaluation": a[:, 0], "current": a[:, 1]}
        cols["best"] = a[:, 2] if a.shape[1] > 2 else np.fmin.accumulate(a[:, 1])
        if a.shape[1] > 3:
            cols["temperature"] = a[:, 3]
        return cols
    return None


def normalize_history(history) -> list[dict]:
    """The search history as a list of chains, each a dict of float arrays of one length.

    Parameters
    ----------
    history : dict or list or None
        The result's ``history`` value (see the module docstring for the accepted forms).

    Returns
    -------
    list of dict
        Per chain: ``"evaluation"``, ``"current"``, ``"best"`` and maybe ``"temperature"``
        and ``"chain"``, each shape (E,). Empty when there is no usable history.
    """
    if history is None:
        return []
    if isinstance(history, dict) and isinstance(history.get("chains"), list):
        history = history["chains"]
        return [c for c in (_one(h) for h in history) if c is not None]
    one = _one(history)
    if one is not None:
        return [one]
    if isinstance(history, list):  # one history per chain
        return [c for c in (_one(h) for h in history) if c is not None]
    return []


def _broken(chain: dict, values: np.ndarray) -> np.ndarray:
    """``values`` with NaN where a new annealing chain starts, so lines do not join chains."""
    if "chain" not in chain or chain["chain"].size < 2:
        return values
    out = np.array(values, dtype=float)
    out[np.flatnonzero(np.diff(chain["chain"]) != 0) + 1] = np.nan
    return out


def first_zero(chain: dict) -> float | None:
    """Evaluation at which the best penalty first reached zero, or None."""
    hit = np.flatnonzero(chain["best"] <= 0.0)
    return float(chain["evaluation"][hit[0]]) if hit.size else None


def chain_starts(chain: dict) -> np.ndarray:
    """Indices of the history rows where a new annealing chain starts (the ``"chain"``
    column changes; none without it)."""
    if "chain" not in chain or chain["chain"].size < 2:
        return np.zeros(0, dtype=int)
    return np.flatnonzero(np.diff(chain["chain"]) != 0) + 1


def restarts(chain: dict) -> np.ndarray:
    """Indices of the history rows where an annealing chain restarted (reheated).

    The annealer (:func:`modarm.design.annealing.anneal`) records no restart flag; a restart
    is where it reheats: the recorded temperature rises within one chain (it only ever cools
    otherwise). The row returned is the restart's own evaluation (recorded with the
    temperature before the reheat), i.e. the row before the rise. A new chain is not a
    restart (see :func:`chain_starts`).
    """
    t = chain.get("temperature")
    if t is None or t.size < 2:
        return np.zeros(0, dtype=int)
    with np.errstate(invalid="ignore"):
        rise = t[1:] > t[:-1] * (1.0 + 1e-9)
    if "chain" in chain and chain["chain"].size == t.size:
        rise &= chain["chain"][1:] == chain["chain"][:-1]
    return np.flatnonzero(rise)


def _two_five(v: float, _pos=None) -> str:
    """A log axis's minor tick label: only the 2s and 5s of each decade (all nine crowd)."""
    if not v > 0:
        return ""
    m = v / 10.0 ** np.floor(np.log10(v) + 1e-9)
    return f"{v:g}" if abs(m - 2) < 1e-6 or abs(m - 5) < 1e-6 else ""


def _paper_reference(ax, x_max: float, paper: float) -> None:
    """The paper's ~2,700 evaluations: a line when on the run's scale, else an arrow at the
    right edge saying where it lies."""
    label = f"paper: ~{paper:,.0f} evaluations to a solution (Sec. 2.4)"
    if paper <= x_max:
        ax.axvline(paper, color="0.45", ls="--", lw=1.2, label=label)
        return
    ax.annotate(f"paper: ~{paper:,.0f} evaluations\nto a solution (Sec. 2.4),\n"
                f"off scale: {paper / x_max:.1f}x this axis",
                xy=(1.0, 0.93), xycoords="axes fraction", xytext=(-40, 0),
                textcoords="offset points", ha="right", va="center", fontsize="small",
                color="0.3", bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.7",
                                   "alpha": 0.9},
                arrowprops={"arrowstyle": "-|>", "color": "0.4", "lw": 1.2,
                            "shrinkA": 2, "shrinkB": 0})


def draw_history(ax, history, *, paper_evaluations: float | None = 2700.0) -> None:
    """Draw the penalty history on a 2-D matplotlib axes.

    Current and best penalty against evaluations (log scale; zero penalties, which a log
    axis cannot show, are marked by a vertical line at the first solution), the
    temperature on a twin axis if recorded, the restarts (reheats, :func:`restarts`) and
    new chains, and the paper's average of about 2,700 evaluations to a solution
    (Sec. 2.4) for reference. The evaluation axis is scaled to the run; a reference beyond
    it is an arrow at the right edge. With no usable history the panel says so.

    Parameters
    ----------
    ax : matplotlib Axes
    history : dict or list or None
        The result's ``history`` (any form :func:`normalize_history` accepts).
    paper_evaluations : float or None
        Where to draw the paper's reference (None: none).
    """
    chains = normalize_history(history)
    ax.set_title("Penalty history of the search")
    if not chains:
        ax.text(0.5, 0.5, "no search history in this result", ha="center", va="center",
                transform=ax.transAxes, color="0.4")
        ax.set_xticks([])
        ax.set_yticks([])
        return
    positive = np.concatenate([c[k][c[k] > 0] for c in chains for k in ("current", "best")])
    many = len(chains) > 1
    for i, c in enumerate(chains):
        ev = c["evaluation"]
        lab = f" (chain {i + 1})" if many else ""
        ax.plot(ev, _broken(c, np.where(c["current"] > 0, c["current"], np.nan)), lw=0.8,
                alpha=0.55, color="tab:blue",
                label="current penalty" + lab if i == 0 or not many else None)
        ax.step(ev, np.where(c["best"] > 0, c["best"], np.nan), where="post", lw=1.8,
                color="tab:red", label="best penalty" if i == 0 else None)
        z = first_zero(c)
        if z is not None:
            ax.axvline(z, color="tab:green", lw=1.5, ls="-",
                       label=f"zero penalty at {z:,.0f}" if i == 0 or not many else None)
    if positive.size:
        from matplotlib.ticker import FuncFormatter

        ax.set_yscale("log")
        plain = FuncFormatter(lambda v, _: f"{v:g}")
        ax.yaxis.set_major_formatter(plain)
        if positive.max() / positive.min() < 100:  # few decades: label minor ticks 2 and 5
            ax.yaxis.set_minor_formatter(FuncFormatter(_two_five))
    n_starts = sum(chain_starts(c).size for c in chains)
    n_restarts = sum(restarts(c).size for c in chains)
    first_s = first_r = True
    for c in chains:
        for s in chain_starts(c):
            ax.axvline(c["evaluation"][s], color="tab:purple", lw=1.2, ls="-.",
                       label=f"new annealing chain ({n_starts})" if first_s else None)
            first_s = False
        for r in restarts(c):
            ax.axvline(c["evaluation"][r], color="tab:purple", lw=1.0, ls=":",
                       label=(f"restart: reheat from the kicked best ({n_restarts})"
                              if first_r else None))
            first_r = False
    ends = [float(np.max(e[np.isfinite(e)])) for c in chains
            for e in (c["evaluation"],) if np.isfinite(e).any()]
    x_max = max(ends + [1.0])
    ax.set_xlim(0.0, 1.04 * x_max)
    if paper_evaluations:
        _paper_reference(ax, 1.04 * x_max, float(paper_evaluations))
    ax.set_xlabel("evaluations (P_conf of one assembly each)")
    ax.set_ylabel("penalty P_conf")
    ax.grid(True, which="both", alpha=0.25)
    temps = [c for c in chains if "temperature" in c and np.any(np.isfinite(c["temperature"]))]
    handles, labels = ax.get_legend_handles_labels()
    if temps:
        tax = ax.twinx()
        for c in temps:
            tax.plot(c["evaluation"], _broken(c, c["temperature"]), color="tab:orange", lw=0.8,
                     alpha=0.6, label="temperature")
        if np.all(np.concatenate([c["temperature"][np.isfinite(c["temperature"])]
                                  for c in temps]) > 0):
            tax.set_yscale("log")
        tax.set_ylabel("temperature", color="tab:orange")
        tax.tick_params(axis="y", colors="tab:orange")
        h2, l2 = tax.get_legend_handles_labels()
        handles, labels = handles + h2[:1], labels + l2[:1]
    ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncols=3,
              fontsize="small", frameon=False)
