"""Design search: simulated annealing over assemblies guided by the penalty (paper Sec. 2).

The search is a sequence of independent annealing **chains**. Chain ``i`` starts from a random
valid assembly drawn from ``np.random.default_rng([seed, i])``, anneals with the neighbour
moves of :mod:`modarm.design.moves` on the log of P_conf (:mod:`modarm.design.penalty`),
restarts from its best assembly plus a small random kick whenever it freezes, and ends at zero
penalty, with no restarts left, or after its share of the budget (``chain_budget``); see
:class:`SearchOptions`. The next chain starts when one ends without a solution, until one
succeeds or the total budget is spent. The answer is the **lowest-index chain that succeeds** (else the best design seen) and
the evaluations are those of chains ``0..i`` as if run one after another, so the result for a
seed is the same whatever ``workers``: with ``workers > 1`` later chains merely run
speculatively in other processes (and a chain whose true share turns out smaller than the one it
ran with is re-run with that share).

**What counts as an evaluation**: one P_conf computation of one assembly (the paper's
"configurations evaluated", Sec. 2.4). Each chain caches P_conf by assembly; a revisit is free
and not counted, and the neighbour move prefers assemblies the chain has not evaluated yet. A
computation that stopped early because its partial sum already exceeded the acceptance
threshold of Eq. 2 (:func:`modarm.design.annealing.anneal` with ``bounded=True``) counts as a
full evaluation; such a rejected trial's penalty is never reported as a penalty.
"""

from __future__ import annotations

import contextlib
import math
import time
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace

import numpy as np

from modarm import _signals
from modarm.design.annealing import AnnealResult, Geometric, Stop, anneal
from modarm.design.moves import MoveSpace
from modarm.design.penalty import REQUIREMENTS, Breakdown, PenaltyModel, Settings, conf_model
from modarm.design.result import STATUS_OF, DesignResult
from modarm.errors import RequestError
from modarm.scale.executor import cancel_token, executor_slots, process_pool
from modarm.task.validate import SEARCH_PROFILES


@dataclass(frozen=True)
class SearchOptions:
    """Tuning of the annealing chains (defaults chosen on the paper's Fig. 4 task).

    The annealer works on ``F = log(P_conf + tol_pos)`` (``log_scale``), so that the
    temperature means the same at every scale of the penalty: at ``T = 1`` a trial that
    doubles a small penalty is accepted with probability about 1/2, at ``T = 0.1`` about 0.1%.
    A chain cools geometrically (``alpha`` per trial) from ``t0`` (``None``: estimated from the
    initial spread of penalties, ``chi0``, ``n_t0``); when frozen (``patience`` rejections in a
    row below ``frozen_fraction * t0``) it restarts, up to ``restarts`` times, from its best
    assembly kicked by ``kick`` random moves (iterated local search; ``kick=0``: from the best
    itself), reheated to ``reheat * t0``. A chain ends at zero penalty, after ``chain_budget``
    evaluations, or frozen with no restarts left; then the next chain starts afresh.
    ``tries_unseen`` neighbour draws are made to find an assembly the chain has not evaluated.

    Fault tolerance (``task.options.fault_tolerance = k > 0``): the penalty is
    :class:`modarm.design.ft_penalty.FTPenaltyModel` (P_conf plus the fifth term, zero only
    after the dense confirmation) with ``ft_settings`` (``None``: its defaults), and the DOF may
    grow from ``task.dof`` to ``max_dof`` (``None``: ``task.dof + 2k`` in general mode, the
    paper's two redundant DOFs per order, ``task.dof + k`` in task mode). Without fault
    tolerance ``max_dof`` also lets the DOF grow; ``None`` keeps it at ``task.dof``.

    ``profile`` names the search profile these options came from (:func:`profile_options`;
    a design file records it in its inputs when it is not ``"default"``).
    """

    chain_budget: int = 4000
    alpha: float = 0.995
    t0: float | None = 1.0
    patience: int = 30
    frozen_fraction: float = 0.1
    restarts: int = 20
    kick: int = 3
    reheat: float = 0.5
    n_t0: int = 6
    chi0: float = 0.5
    tries_unseen: int = 8
    log_scale: bool = True
    settings: Settings = field(default_factory=Settings)
    max_dof: int | None = None
    ft_settings: object = None
    profile: str = "default"


#: the penalty settings of the ``"fast"`` search profile (issue 16): one refined posture per
#: point instead of three, and a refinement that gives up once its step is below 1e-2 (four
#: failed steps in a row) instead of 1e-4 (nine). Measured on 800 recorded evaluations of the
#: Fig. 4 task: the refinement was 49 % of the kernel, one refined posture instead of three
#: took it from 6.5 to 4.2 ms; an IK tolerance of 1e-8 or 1e-6 instead of 1e-11 saved 2 % (the
#: starts that converge do so quadratically, the others stall first), 12 refinement
#: iterations instead of 25 or 30 IK iterations instead of 60 nothing. Seeds 1-20:
#: ``python benchmarks/design.py --search fast --baseline DIR``.
FAST_SETTINGS = Settings(n_refine=1, refine_min_step=1e-2)


def profile_options(profile: str = "default", **changes) -> SearchOptions:
    """The :class:`SearchOptions` of a search profile (:data:`SEARCH_PROFILES`):
    ``"default"``, the reference search every ratio is measured against, or ``"fast"``
    (:data:`FAST_SETTINGS`); ``changes`` replace fields."""
    if profile not in SEARCH_PROFILES:
        raise RequestError(f"search: expected one of {', '.join(SEARCH_PROFILES)}, "
                           f"got {profile!r}")
    base = SearchOptions() if profile == "default" else SearchOptions(settings=FAST_SETTINGS,
                                                                      profile="fast")
    return replace(base, **changes) if changes else base


@dataclass(frozen=True)
class ChainResult:
    """One annealing chain: its best assembly and its accounting."""

    index: int
    budget: int
    assembly: object
    penalty: float
    breakdown: Breakdown
    evaluations: int
    trials: int
    message: str
    t0: float
    history: dict
    ft: object = None


def max_dof_for(task, options: SearchOptions) -> int:
    """The DOF bound of the search (see :class:`SearchOptions`)."""
    if options.max_dof is not None:
        return int(options.max_dof)
    k = int(task.options.fault_tolerance)
    if k <= 0:
        return int(task.dof)
    return int(task.dof) + (2 * k if task.options.fault_tolerance_mode == "general" else k)


def move_space(task, options: SearchOptions):
    """The neighbour moves of the search (DOF growth up to :func:`max_dof_for`): over the
    paper catalog's rows (:class:`MoveSpace`) or a module database's chains
    (:class:`modarm.design.kit.KitSpace`)."""
    if task.uses_module_db:
        from modarm.design.kit import KitSpace

        return KitSpace.for_task(task, max_dof=max_dof_for(task, options))
    return MoveSpace.for_task(task, max_dof=max_dof_for(task, options))


def penalty_model(task, options: SearchOptions):
    """P_conf of the search: with the fifth term when the task asks for fault tolerance."""
    if task.options.fault_tolerance > 0:
        from modarm.design.ft_penalty import FTPenaltyModel

        return FTPenaltyModel(task, options.settings, options.ft_settings)
    return conf_model(task, options.settings)


class _Objective:
    """P_conf of one chain's assemblies, cached (a revisit is free), on the annealer's scale.

    With ``log_eps``, the annealer minimises ``F = log(P_conf + log_eps)`` (P_conf == 0 ->
    -inf, the stop); bounds (:func:`modarm.design.annealing.anneal` with ``bounded=True``)
    are mapped back to the penalty's scale.
    """

    def __init__(self, model: PenaltyModel, log_eps: float | None):
        self.model = model
        self.log_eps = log_eps
        self.counts: list[int] = []  # evaluations so far after each call
        self.values: list[float] = []  # P_conf (or its lower bound) of each call

    def _bound(self, bound: float) -> float:
        """An acceptance bound of the annealer's objective on the penalty's scale."""
        if self.log_eps is None or bound == math.inf:
            return bound
        return max(math.exp(bound) - self.log_eps, 0.0)

    def __call__(self, a, bound=math.inf):
        m = self.model
        f = m(a, self._bound(bound))
        self.counts.append(m.evaluations)
        self.values.append(f)
        eps = self.log_eps
        if eps is None:
            return f
        if f == 0.0:
            return -math.inf
        F = math.log(f + eps)
        if a not in m._cache:  # a lower bound: keep it >= bound despite rounding
            F = max(F, bound)
        return F

    def costs(self, a, bound=math.inf) -> bool:
        """Whether evaluating ``a`` computes P_conf (an evaluation that counts) rather than
        answering from the cache: the budget of :class:`modarm.design.annealing.Stop`."""
        m = self.model
        p_bound = self._bound(bound)
        return not (a in m._cache or (a in m._bounds and m._bounds[a] >= p_bound))

    def penalty_of(self, a) -> float:
        """P_conf of an evaluated assembly (its cached exact value or lower bound)."""
        m = self.model
        return m._cache[a].total if a in m._cache else m._bounds.get(a, math.nan)

    def seen(self, a) -> bool:
        return a in self.model._cache or a in self.model._bounds


def run_chain(task, seed: int, index: int, budget: int, options: SearchOptions = SearchOptions(),
              progress=None, cancel=None) -> ChainResult:
    """Run annealing chain ``index`` of the search for ``seed`` with ``budget`` evaluations.

    Picklable entry point for worker processes; deterministic in ``(task, seed, index, budget,
    options)``. ``cancel`` (a :class:`modarm.scale.executor.CancelToken`, or None) stops the
    chain when set ("interrupted"): the search sets it once an earlier chain has succeeded,
    so that speculative chains end early wherever they run; so does a Ctrl-C of this process.
    """
    rng = np.random.default_rng([int(seed), int(index)])
    space = move_space(task, options)
    model = penalty_model(task, options)
    obj = _Objective(model, float(task.options.tolerance_position) if options.log_scale
                     else None)

    def neighbour(a, r):
        b = space.neighbour(a, r)
        for _ in range(options.tries_unseen - 1):
            if not obj.seen(b):
                break
            b = space.neighbour(a, r)
        return b

    best_x = []

    def callback(info):
        best_x[:] = [info["best_x"]]
        if progress is not None:
            progress({"chain": index, "evaluations": model.evaluations,
                      "best": obj.penalty_of(info["best_x"]),
                      "current": obj.penalty_of(info["x"]), "temperature": info["temperature"]})

    def cancelled() -> bool:
        # a Ctrl-C that something swallowed, or the search's (or executor's) token
        return _signals.requested() or (cancel is not None and cancel.is_set())

    def restart(r):
        """Iterated local search: the best so far, kicked by ``options.kick`` random moves."""
        a = best_x[0]
        for _ in range(options.kick):
            a = space.neighbour(a, r)
        return a

    stop = Stop(budget=budget, at=-math.inf if options.log_scale else 0.0,
                calls=20 * options.chain_budget + 100, costs=obj.costs, cancel=cancelled)
    res: AnnealResult = anneal(obj, space.random(rng), neighbour, rng=rng, stop=stop,
                               schedule=Geometric(options.alpha),
                               patience=options.patience, t0=options.t0,
                               frozen_fraction=options.frozen_fraction, n_t0=options.n_t0,
                               chi0=options.chi0, callback=callback, bounded=True,
                               restarts=options.restarts, reheat=options.reheat,
                               restart=restart if options.kick > 0 else None)
    if (cancel is None and res.message == "interrupted" and res.x not in model._cache
            and not math.isfinite(res.fun)):
        raise KeyboardInterrupt  # Ctrl-C before any evaluation finished: nothing to report
    # a cache hit: the best value is always a full evaluation, unless every penalty was
    # infinite (then even the best is only a bound, and its breakdown says so)
    if res.x in model._cache or math.isfinite(res.fun):
        bd = model.breakdown(res.x) or infinite_breakdown(task, res.x)
    else:  # not one finite penalty: evaluating the best again would give a bound again
        bd = infinite_breakdown(task, res.x)
    hist = {"evaluation": list(obj.counts), "fun": list(obj.values),
            "temperature": list(res.history["temperature"])}
    cur = []
    best = []
    b = math.inf
    for f, c in zip(obj.values, res.history["current"]):
        b = min(b, f)
        best.append(b)
    # current penalty: map the annealer's objective values back through the recorded pairs
    back = dict(zip(res.history["fun"], obj.values))
    for c in res.history["current"]:
        cur.append(back.get(c, math.nan))
    hist["current"] = cur
    hist["best"] = best
    ft = model.ft_term(res.x) if hasattr(model, "ft_term") else None
    return ChainResult(index=index, budget=budget, assembly=res.x, penalty=float(bd.total),
                       breakdown=bd, evaluations=model.evaluations, trials=res.nfev,
                       message=res.message, t0=res.t0, history=hist, ft=ft)


def infinite_breakdown(task, assembly) -> Breakdown:
    """The breakdown of an assembly whose P_conf is infinite (no posture, every term inf).

    What the search reports when no assembly had a finite penalty (inputs beyond the
    bounds of :mod:`modarm.limits`, which the task readers refuse, are the usual cause).
    """
    k = len(task.points)
    n = int(getattr(assembly, "dof", task.dof))
    inf = np.full(k, math.inf)
    terms = np.full((k, len(REQUIREMENTS)), math.inf)
    terms[:, 4:] = 0.0   # self-collision and torques: nothing was measured
    return Breakdown(total=math.inf, terms=terms, q=np.full((k, n), np.nan),
                     pos_err=inf, rot_err=inf.copy(), isotropy=np.zeros(k),
                     penetration=inf.copy())


def _chain_budget(budget: int, used: int, options: SearchOptions) -> int:
    return max(0, min(options.chain_budget, budget - used))


def design(task, *, seed: int = 0, budget: int = 20_000, workers: int = 1,
           options: SearchOptions | None = None, progress=None,
           executor: Executor | None = None) -> DesignResult:
    """Design an assembly for ``task`` by annealing chains (see the module docstring).

    Parameters
    ----------
    task : modarm.task.Task
        A 3-D task (DOF, catalog, points, obstacles, options).
    seed : int
        The result is a function of ``(task, seed, budget, options)`` alone.
    budget : int
        Maximum P_conf evaluations over all chains.
    workers : int
        Processes running chains concurrently (same result for every value).
    options : SearchOptions or None
        Chain length, cooling, penalty settings; None: those of the task's search profile
        (``task.options.search``, :func:`profile_options`).
    progress : callable ``info -> None`` or None
        Called with ``{"chain", "evaluations", "best", "current", "temperature"}`` (evaluations
        counted over all chains so far; with ``workers > 1`` only when chains finish).
    executor : concurrent.futures.Executor or None
        Run chains on this executor instead of a new process pool of ``workers``.

    Returns
    -------
    DesignResult
    """
    if budget < 1:
        raise RequestError(f"budget: expected at least 1 evaluation, got {budget}")
    if workers < 1:
        raise RequestError(f"workers: expected at least 1, got {workers}")
    options = options or profile_options(task.options.search)
    move_space(task, options)  # validate before any work
    if task.options.fault_tolerance > 0:
        from modarm.design.ft_penalty import check_mode

        check_mode(task.options.fault_tolerance_mode)
        if task.options.fault_tolerance >= max_dof_for(task, options):
            raise RequestError(f"fault tolerance order {task.options.fault_tolerance} needs "
                               f"more than {max_dof_for(task, options)} DOF (raise --max-dof)")
    inputs = design_inputs(task, seed, budget, workers, options)
    t_start = time.perf_counter()
    done: list[ChainResult] = []
    interrupted = False
    used = 0

    def counted_progress(offset):
        if progress is None:
            return None
        return lambda info: progress({**info, "evaluations": offset + info["evaluations"],
                                      "best": min(info["best"], _best_so_far(done))})

    try:
        if workers == 1 and executor is None:
            index = 0
            while used < budget:
                cb = _chain_budget(budget, used, options)
                r = run_chain(task, seed, index, cb, options, counted_progress(used))
                done.append(r)
                used += r.evaluations
                if r.penalty == 0.0 or r.message == "interrupted":
                    interrupted = r.message == "interrupted"
                    break
                index += 1
        else:
            done, interrupted = _run_parallel(task, seed, budget, options, workers, executor,
                                              progress)
    except KeyboardInterrupt:
        interrupted = True
    except Exception as exc:
        # a bug (or a worker that died): the chains that finished are still a result; it
        # travels on the exception for the command to write (``success: false``)
        if done:
            wall = time.perf_counter() - t_start
            error = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            exc.design_result = _assemble(task, seed, budget, done, True, wall, workers,
                                          inputs, options, error=error)
        raise
    wall = time.perf_counter() - t_start
    return _assemble(task, seed, budget, done, interrupted, wall, workers, inputs, options)


def design_inputs(task, seed: int, budget: int, workers: int, options: SearchOptions) -> dict:
    """The ``inputs`` a design file records: what ``modarm design`` was given (the task file,
    seed, budget, workers; the fault tolerance options when the search uses them, the
    margin ``ft_margin`` only when one is asked)."""
    inputs = {"task": str(task.source), "seed": int(seed), "budget": int(budget),
              "workers": int(workers)}
    if options.profile != "default":
        inputs["search"] = options.profile
    if task.options.fault_tolerance > 0 or options.max_dof is not None:
        inputs.update({"fault_tolerance": int(task.options.fault_tolerance),
                       "ft_mode": task.options.fault_tolerance_mode,
                       "max_dof": max_dof_for(task, options)})
        if task.options.fault_tolerance > 0 and task.options.fault_tolerance_margin > 0.0:
            inputs["ft_margin"] = float(task.options.fault_tolerance_margin)
    return inputs


def _best_so_far(done) -> float:
    return min((r.penalty for r in done), default=math.inf)


def _run_parallel(task, seed, budget, options, workers, executor, progress):
    """Speculative parallel chains with sequential accounting (see the module docstring).

    Chains run on the executor with a cancellation token (:func:`~modarm.scale.executor.
    cancel_token`): once the answer is known (a chain succeeded, the budget is spent, or
    Ctrl-C), the token is set, pending chains are cancelled and running ones stop at their
    next trial, wherever they run (processes or a Dask cluster); the search waits for them
    to stop (at most :data:`SETTLE_S` seconds) before it returns.
    """
    own = executor is None
    ex = executor or process_pool(workers)
    slots = workers if own else executor_slots(ex)  # chains in flight
    futures = {}
    done: list[ChainResult] = []
    used = 0
    interrupted = False
    next_index = 0
    with cancel_token(ex) as token:
        try:
            while used < budget:
                while len(futures) < slots:
                    futures[next_index] = token.track(ex.submit(
                        run_chain, task, seed, next_index, options.chain_budget, options, None,
                        token))
                    next_index += 1
                i = len(done)
                r = futures[i].result()  # popped after: a Ctrl-C here still finds chain i
                del futures[i]
                share = _chain_budget(budget, used, options)
                if share < r.budget and r.evaluations > share:
                    r = run_chain(task, seed, i, share, options)  # its true (smaller) share
                elif share < r.budget:
                    r = replace(r, budget=share)
                done.append(r)
                used += r.evaluations
                if progress is not None:
                    progress({"chain": i, "evaluations": used, "best": _best_so_far(done),
                              "current": r.penalty, "temperature": math.nan})
                if r.penalty == 0.0 or r.message == "interrupted":
                    interrupted = r.message == "interrupted"
                    break
        except KeyboardInterrupt:
            interrupted = True
            token.set()  # stop the running chains; the next ones in order come back within
            for r in _interrupted_chains(futures, len(done)):  # a trial: their best counts
                if r.evaluations == 0 or r.evaluations > _chain_budget(budget, used, options):
                    break  # nothing evaluated, or past its true share: not a chain of this search
                done.append(r)
                used += r.evaluations
                if r.penalty == 0.0 or r.message == "interrupted":
                    break
        finally:
            token.set()  # speculative chains still running: stop them
            if not interrupted:
                _settle(futures.values(), SETTLE_S)
            if own:
                ex.shutdown(wait=not interrupted, cancel_futures=True)
    return done, interrupted


#: how long the search waits for cancelled speculative chains to stop, seconds
SETTLE_S = 30.0


def _settle(futures, timeout: float) -> None:
    """Wait until cancelled chains have stopped (they poll their token every trial)."""
    import concurrent.futures as cf

    pending = [f for f in futures if not f.done()]
    if pending:
        with contextlib.suppress(Exception):
            cf.wait(pending, timeout=timeout)


def _interrupted_chains(futures: dict, first: int, wait_s: float = 5.0):
    """After Ctrl-C: the results of chains ``first, first + 1, ...`` in order, as long as
    each comes back (stopped through its cancel token) within ``wait_s`` seconds in all; a
    second Ctrl-C ends the wait."""
    import concurrent.futures as cf

    deadline = time.monotonic() + wait_s
    i = first
    try:
        while i in futures:
            try:
                r = futures[i].result(timeout=max(0.0, deadline - time.monotonic()))
            except (cf.TimeoutError, cf.CancelledError, Exception):  # noqa: BLE001
                return
            if not isinstance(r, ChainResult):
                return
            yield r
            i += 1
    except KeyboardInterrupt:
        return


def _assemble(task, seed, budget, done, interrupted, wall, workers, inputs, options,
              error: str | None = None) -> DesignResult:
    if not done:
        raise KeyboardInterrupt
    win = next((r for r in done if r.penalty == 0.0), None)
    best = win or min(done, key=lambda r: (r.penalty, r.index))
    hist = {"evaluation": [], "fun": [], "current": [], "best": [], "temperature": [],
            "chain": []}
    offset = 0
    running = math.inf
    for r in done:
        h = r.history
        for e, f, c, b, t in zip(h["evaluation"], h["fun"], h["current"], h["best"],
                                 h["temperature"]):
            running = min(running, b)
            hist["evaluation"].append(offset + e)
            hist["fun"].append(f)
            hist["current"].append(c)
            hist["best"].append(running)
            hist["temperature"].append(t)
            hist["chain"].append(r.index)
        offset += r.evaluations
    if error is not None:
        message = "error"
    elif win is not None:
        message = "zero penalty"
    elif interrupted:
        message = "interrupted"
    elif offset >= budget:
        message = "budget"
    else:
        message = done[-1].message
    model = conf_model(task)
    compiled = model.model(best.assembly) if task.uses_module_db else None
    chain = compiled.dh if compiled is not None else model.chain(best.assembly)
    ft = None
    if task.options.fault_tolerance > 0 and best.ft is not None:
        from modarm.design.ft_penalty import ft_summary

        ft = ft_summary(best.ft, confirmed=win is not None)
    return DesignResult(success=win is not None and error is None, status=STATUS_OF[message],
                        message=message, assembly=best.assembly, chain=chain,
                        penalty=best.penalty, breakdown=best.breakdown, evaluations=offset,
                        trials=sum(r.trials for r in done), chains=len(done), seed=seed,
                        budget=budget, history=hist, wall_s=wall, workers=workers,
                        objective=("log(P_conf + tolerance_position)" if options.log_scale
                                   else "P_conf"),
                        fault_tolerance=ft, inputs=inputs, task=task, model=compiled,
                        error=error)
