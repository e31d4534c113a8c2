"""Generic simulated annealing (paper Sec. 2.2, Eq. 2). Knows nothing of robots.

A trial state ``y`` drawn by ``neighbour(x, rng)`` replaces the current state ``x`` when::

    dF = F(y) - F(x) <= 0                       -> accept
    exp(-dF / T) > u,   u ~ uniform[0, 1)       -> accept

The temperature ``T`` starts at ``t0`` and follows a cooling schedule. The run ends when
the search is frozen: ``patience`` trials in a row were rejected while ``T`` is below
``t0 * frozen_fraction`` ("frozen"; with ``restarts`` left the run instead restarts from
``restart(rng)``, or from the best state, and reheats to ``t0``), or earlier, for one of the
reasons a :class:`Stop` value holds (the one stop mechanism):

* a trial reaches ``F <= stop.at`` (the paper stops at zero penalty, "zero penalty"),
* the evaluations that count are spent: ``stop.budget`` of them (``stop.costs(x, bound)``
  says whether an evaluation counts: an objective with a cache makes revisits free), or
  ``stop.calls`` objective calls in all ("budget"),
* ``stop.cancel()`` is true after a trial (the caller's Ctrl-C, another annealing chain
  that already won, an executor cancelling its jobs), or Ctrl-C in the objective
  ("interrupted").

``t0=None`` estimates the start temperature from the initial spread of penalties (after
Kirkpatrick / Johnson et al.): ``n_t0`` neighbours of the start are evaluated (they count as
evaluations and may end the run at once) and ``t0 = mean(dF+) / ln(1 / chi0)``, so that an
average uphill step is accepted with probability ``chi0`` at the start.

Every call of ``objective`` is one call: ``nfev`` equals the number of calls, and
``evaluations`` the number of those that counted toward ``stop.budget``.

With ``bounded=True`` the objective is called as ``objective(y, bound)`` and may stop early:
it returns the exact value when that is below ``bound``, else any value ``>= bound``. The
uniform number ``u`` of Eq. 2 is drawn *before* each trial, so the acceptance test
``dF <= 0 or exp(-dF / T) > u`` is exactly ``F(y) < bound`` with ``bound = F(x) - T ln u``:
the run is the same as with exact values (a rejected trial's value is never the best). Such
values are recorded in the history as they were returned (lower bounds).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

import numpy as np

X = TypeVar("X")

#: stop reasons, ``AnnealResult.status`` codes
STATUS = {0: "zero penalty", 1: "frozen", 2: "budget", 3: "interrupted"}


@dataclass(frozen=True)
class Geometric:
    """Geometric cooling ``T_k = t0 * alpha ** k`` (k = trials since the last (re)start)."""

    alpha: float = 0.99

    def __call__(self, t0: float, k: int) -> float:
        return t0 * self.alpha ** k


@dataclass(frozen=True)
class Stop:
    """When a run of :func:`anneal` ends early: every such reason in one value.

    Attributes
    ----------
    budget : int
        Evaluations that count (``>= 1``): the next one that would count ends the run
        ("budget") instead.
    at : float
        A value ``<= at`` ends the run at once ("zero penalty", a success).
    calls : int or None
        Objective calls allowed in all, free ones included (None: ``budget``).
    costs : callable ``(x, bound) -> bool`` or None
        Whether evaluating ``x`` (with the acceptance ``bound`` of a bounded run) counts
        toward ``budget``; None: every call counts.
    cancel : callable ``() -> bool`` or None
        Polled after every trial; True ends the run ("interrupted"). It must be cheap.
    """

    budget: int = 10_000
    at: float = 0.0
    calls: int | None = None
    costs: Callable[[Any, float], bool] | None = None
    cancel: Callable[[], bool] | None = None


@dataclass(frozen=True)
class AnnealResult(Generic[X]):
    """Outcome of :func:`anneal`, named like scipy's ``OptimizeResult``.

    Attributes
    ----------
    x : state
        Best state found.
    fun : float
        Its objective value.
    success : bool
        ``fun <= stop.at``.
    status : int
        Key of :data:`STATUS`.
    message : str
        The stop reason: "zero penalty", "frozen", "budget" or "interrupted".
    nfev : int
        Objective calls.
    evaluations : int
        Those of them that counted toward ``stop.budget`` (``nfev`` when every call counts).
    nit : int
        Annealing trials (neighbour moves tried; the t0 samples are not trials).
    restarts : int
        Restarts performed.
    t0 : float
        Start temperature used.
    history : dict of str to list
        Per evaluation: ``"nfev"``, ``"fun"`` (value of that evaluation), ``"current"``
        (value of the current state after the trial), ``"best"`` and ``"temperature"``.
    """

    x: Any
    fun: float
    success: bool
    status: int
    message: str
    nfev: int
    nit: int
    restarts: int
    t0: float
    history: dict = field(repr=False)
    evaluations: int = 0


class _Stop(Exception):
    def __init__(self, status: int):
        self.status = status


def anneal(objective: Callable[[X], float], x0: X, neighbour: Callable[[X, np.random.Generator], X],
           *, rng: np.random.Generator | int | None = None, stop: Stop | None = None,
           t0: float | None = None, schedule: Callable[[float, int], float] = Geometric(),
           callback: Callable[[dict], None] | None = None,
           patience: int = 100, frozen_fraction: float = 1e-2, restarts: int = 0,
           restart: Callable[[np.random.Generator], X] | None = None, n_t0: int = 8,
           chi0: float = 0.8, bounded: bool = False, reheat: float = 1.0) -> AnnealResult:
    """Minimise ``objective`` over a discrete state space by simulated annealing (Eq. 2).

    Parameters
    ----------
    objective : callable ``x -> float``
        Non-negative badness; called exactly ``nfev`` times.
    x0 : state
        Start state (any hashable or not; the annealer never inspects it).
    neighbour : callable ``(x, rng) -> state``
        A random state near ``x``; must not modify ``x``.
    rng : numpy Generator, int or None
        Randomness (normalised once with ``np.random.default_rng``).
    stop : Stop or None
        When the run ends early (budget, target value, cancellation); default ``Stop()``.
    t0 : float or None
        Start temperature; ``None`` estimates it from the initial spread of penalties.
    schedule : callable ``(t0, k) -> T``
        Temperature after ``k`` trials since the last (re)start.
    callback : callable ``info -> None`` or None
        Called after every trial with ``{"nfev", "nit", "fun", "best", "temperature", "x",
        "best_x"}`` (progress, bookkeeping; ``stop.cancel`` stops a run).
    patience : int
        Consecutive rejections at low temperature that mean "frozen".
    frozen_fraction : float
        Frozen only once ``T < t0 * frozen_fraction`` as well.
    restarts : int
        Restarts allowed when frozen (from ``restart(rng)`` or else from the best state).
    restart : callable ``rng -> state`` or None
        Draws a fresh start for a restart.
    n_t0 : int
        Neighbours sampled to estimate ``t0``.
    chi0 : float
        Initial acceptance probability of an average uphill move (``t0`` estimate).
    bounded : bool
        Call ``objective(x, bound)`` (early stop allowed, see the module docstring).
    reheat : float
        A restart cools again from ``reheat * t0``.

    Returns
    -------
    AnnealResult
    """
    stop = Stop() if stop is None else stop
    if stop.budget < 1:
        raise ValueError(f"budget must be >= 1, got {stop.budget}")
    calls = stop.budget if stop.calls is None else stop.calls
    stop_at = stop.at
    costs, cancel = stop.costs, stop.cancel
    rng = np.random.default_rng(rng)
    hist = {"nfev": [], "fun": [], "current": [], "best": [], "temperature": []}
    state = {"nfev": 0, "spent": 0, "best_x": x0, "best": math.inf, "cur": math.inf,
             "T": math.nan}

    def evaluate(x, bound=math.inf):
        if state["nfev"] >= calls:
            raise _Stop(2)
        counts = True if costs is None else bool(costs(x, bound))
        if counts and state["spent"] >= stop.budget:
            raise _Stop(2)
        f = float(objective(x, bound) if bounded else objective(x))
        state["nfev"] += 1
        state["spent"] += counts
        if f < state["best"]:
            state["best"], state["best_x"] = f, x
        return f

    def record(f):
        hist["nfev"].append(state["nfev"])
        hist["fun"].append(f)
        hist["current"].append(state["cur"])
        hist["best"].append(state["best"])
        hist["temperature"].append(state["T"])

    nit = 0
    n_restarts = 0
    t_start = math.nan if t0 is None else float(t0)
    status = 2
    try:
        x = x0
        fx = evaluate(x)
        state["cur"] = fx
        record(fx)
        if fx <= stop_at:
            raise _Stop(0)
        if t0 is None:
            ups = []
            for _ in range(n_t0):
                f = evaluate(neighbour(x, rng))
                record(f)
                if f <= stop_at:
                    raise _Stop(0)
                if f > fx:
                    ups.append(f - fx)
            spread = float(np.mean(ups)) if ups else max(abs(fx), 1.0) * 1e-3
            t_start = spread / math.log(1.0 / chi0)
        k = 0
        rejected = 0
        t_run = t_start
        while True:
            T = schedule(t_run, k)
            state["T"] = T
            u = rng.random()
            if T > 0:
                bound = math.inf if u <= 0.0 else fx - T * math.log(u)
            else:
                bound = math.nextafter(fx, math.inf)
            y = neighbour(x, rng)
            fy = evaluate(y, bound)
            nit += 1
            k += 1
            # Eq. 2: dF <= 0, or exp(-dF / T) > u  <=>  F(y) < F(x) - T ln u
            if fy <= fx or fy < bound:
                x, fx = y, fy
                rejected = 0
            else:
                rejected += 1
            state["cur"] = fx
            record(fy)
            if fy <= stop_at:
                raise _Stop(0)
            if callback is not None:
                callback({"nfev": state["nfev"], "nit": nit, "fun": fx, "best": state["best"],
                          "temperature": T, "x": x, "best_x": state["best_x"]})
            if cancel is not None and cancel():
                raise _Stop(3)
            if rejected >= patience and T < t_run * frozen_fraction:
                if n_restarts >= restarts:
                    raise _Stop(1)
                n_restarts += 1
                x = restart(rng) if restart is not None else state["best_x"]
                fx = evaluate(x)
                state["cur"] = fx
                record(fx)
                if fx <= stop_at:
                    raise _Stop(0)
                k = 0
                rejected = 0
                t_run = t_start * reheat
    except _Stop as stop:
        status = stop.status
    except KeyboardInterrupt:
        status = 3
    best = state["best"]
    return AnnealResult(x=state["best_x"], fun=best, success=bool(best <= stop_at),
                        status=status, message=STATUS[status], nfev=state["nfev"], nit=nit,
                        restarts=n_restarts, t0=t_start, history=hist,
                        evaluations=state["spent"])
