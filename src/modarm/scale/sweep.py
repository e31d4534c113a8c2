"""Design sweeps: every task x seed an independent design job, resumable, with a summary.

``run_sweep(tasks, seeds, out_dir, ...)`` runs one design search per (task, seed) on an
executor of :mod:`modarm.scale.executor` and writes

- ``out_dir/<task-stem>/seed-<S>.json``: the job's ``modarm.design/1`` result, written
  atomically **by the sweep process** as soon as the job returns (workers need no shared
  file system: tasks travel to them by content, as parsed :class:`~modarm.task.Task`
  values, and results come back by value);
- ``out_dir/summary.json`` (``modarm.sweep/1``) and ``out_dir/summary.md``: one row per job
  (task, seed, status, success, evaluations, wall time, penalty) and the failed jobs,
  rewritten atomically after every job that ends.

**Resume.** A job is *done* when its file exists, parses, has ``schema`` ``modarm.design/1``
and carries the same ``"sweep"`` inputs (task content hash, seed, budget). A rerun of the
same command skips done jobs (never runs them again, never rewrites their files) and runs
the rest; a job interrupted mid-run left no file and runs again.

**Failures.** A job that raises, or whose worker process dies, is reported on stderr with its
task and seed and retried once (``retries``); a retry after a worker death runs alone, so that
a job that kills its worker cannot take innocent jobs down with it twice. A job that fails
again is listed in the summary's ``"failed"`` with its error; the sweep goes on with the
rest and ends with exit status 1. A broken local process pool is replaced by a new one.

The result of a job depends on (task, seed, budget) only, so a sweep gives the same
assemblies, penalties and evaluation counts whatever the executor and the worker count.

The jobs and their inputs are :mod:`modarm.scale.jobs`, the summary and the result
:mod:`modarm.scale.summary`; this module runs them (:class:`_SweepRun`: the plan, the window
of jobs in flight, finishing and failing a job, replacing a broken pool or a lost Dask
scheduler). Their names are importable from here too.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import sys
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from modarm.errors import RequestError
from modarm.limits import MAX_SWEEP_JOBS
from modarm.scale.executor import (
    InProcessExecutor,
    check_spec,
    dask_threads,
    executor_slots,
    get_executor,
    resolve_spec,
)
from modarm.scale.jobs import (
    DESIGN_SCHEMA,
    JobFn,
    SweepJob,
    _run_job,
    design_job,
    load_tasks,
    parse_seeds,
    read_done,
)
from modarm.scale.summary import SWEEP_SCHEMA, SweepResult, _row, summary_markdown


def _describe_error(exc: BaseException) -> tuple[str, bool]:
    """(one-line message, whether a worker died) for a job's exception."""
    if isinstance(exc, cf.BrokenExecutor):
        return "worker process died (the process pool broke)", True
    if type(exc).__name__ == "KilledWorker":
        return f"worker process died ({exc})", True
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return (f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__), False


# ---------------------------------------------------------------------------------------------
# the sweep

def run_sweep(tasks: Sequence[str | os.PathLike], seeds: Sequence[int], out_dir,
              *, budget: int | None = None, executor: str | cf.Executor | None = None,
              workers: int = 1, retries: int = 1, job: JobFn = design_job,
              progress: TextIO | None = sys.stderr) -> SweepResult:
    """Run every task x seed design job, resuming a previous run in ``out_dir``.

    Parameters
    ----------
    tasks : sequence of path
        Task files (paper format or TOML); their name stems name the result directories.
    seeds : sequence of int
        Seeds, one job per task and seed.
    out_dir : path
        Sweep directory (created).
    budget : int or None
        Evaluation budget per job (None: the design search's default).
    executor : str, Executor or None
        Executor spec or instance (:func:`modarm.scale.executor.get_executor`).
    workers : int
        Local processes (``--workers``).
    retries : int
        Extra attempts of a failed job (default 1: "retried once").
    job : callable
        ``job(task, seed, budget) -> payload``; module-level (picklable). Default
        :func:`design_job`.
    progress : text stream or None
        One line per event (default stderr).

    Returns
    -------
    SweepResult

    Raises
    ------
    TaskFileError, RequestError, ExecutorSpecError
        Bad inputs, before any job runs.
    KeyboardInterrupt
        After writing the summary of what finished.
    """
    out = Path(out_dir)
    if budget is not None and (isinstance(budget, bool) or int(budget) < 1):
        raise RequestError(f"--budget: expected an integer >= 1, got {budget!r}")
    if not seeds:
        raise RequestError("--seeds: expected at least one seed")
    if not tasks:
        raise RequestError("sweep: expected at least one task file")
    check_spec(executor, workers)
    if len(tasks) * len(seeds) > MAX_SWEEP_JOBS:
        raise RequestError(f"sweep: expected at most {MAX_SWEEP_JOBS:,} jobs (tasks x seeds), "
                           f"got {len(tasks)} x {len(seeds)} = {len(tasks) * len(seeds):,}")
    if out.exists() and not out.is_dir():
        raise RequestError(f"-o {out}: expected a directory, got a file")
    loaded = load_tasks(tasks)
    jobs = [SweepJob(stem, path, digest, int(s), budget)
            for stem, (path, digest, _task) in loaded.items() for s in seeds]
    from modarm._io import check_outputs

    # no result or summary file may replace a task file (e.g. a task saved in the sweep
    # directory under the name of a result)
    check_outputs([("TASK", p) for p in tasks],
                  [("-o", out / name) for name in ("summary.json", "summary.md")]
                  + [("-o", out / j.relpath()) for j in jobs])
    if isinstance(executor, cf.Executor):
        desc = type(executor).__name__
    else:
        desc = resolve_spec(executor)
        if desc == "local":
            desc = "in-process" if workers == 1 else f"{workers} local processes"
    run = _SweepRun(out, jobs, loaded, seeds, budget, desc, retries, job, progress)
    return run.run(executor, workers)


class _SweepRun:
    """One run of a sweep: which jobs are done, which run, and the summary of it all."""

    def __init__(self, out: Path, jobs, loaded, seeds, budget, desc, retries, job, progress):
        self.out, self.jobs, self.loaded = out, jobs, loaded
        self.seeds, self.budget, self.desc = seeds, budget, desc
        self.retries, self.job, self.progress = retries, job, progress
        self.state: dict[SweepJob, dict] = {}    # done jobs: their documents
        self.errors: dict[SweepJob, str] = {}
        self.attempts: dict[SweepJob, int] = {}
        self.result = SweepResult(summary={})
        self.todo: list[SweepJob] = []
        self.stale: list[SweepJob] = []  # a file is there, but not a result of these inputs
        for j in jobs:
            doc = read_done(out / j.relpath(), j)
            if doc is None:
                self.todo.append(j)
                if (out / j.relpath()).exists():
                    self.stale.append(j)
            else:
                self.state[j] = doc
                self.result.skipped.append((j.stem, j.seed))
        self.order = {j: i for i, j in enumerate(jobs)}
        self.pending: deque[SweepJob] = deque(self.todo)
        self.solo: set[SweepJob] = set()       # retries after a worker death run alone
        self.in_flight: dict[cf.Future, SweepJob] = {}
        self.t_start = time.perf_counter()

    # -- reporting ------------------------------------------------------------------------
    def say(self, text: str) -> None:
        if self.progress is not None:
            print(f"sweep: {text}", file=self.progress, flush=True)

    def write_summary(self, final: bool = False) -> None:
        """``summary.json`` and ``summary.md`` now (a job that failed once and may be
        retried is still pending, unless the run is over)."""
        rows, failed = [], []
        for j in self.jobs:
            if j in self.state:
                rows.append(_row(j, self.state[j], "done"))
            elif j in self.errors and (final or self.attempts.get(j, 0) > self.retries):
                rows.append(_row(j, None, "failed", self.errors[j]))
                failed.append({"task": j.stem, "seed": j.seed, "attempts": self.attempts[j],
                               "error": self.errors[j]})
            else:
                rows.append(_row(j, None, "pending"))
        counts = {"jobs": len(self.jobs), "done": len(self.state), "failed": len(failed),
                  "pending": len(self.jobs) - len(self.state) - len(failed)}
        summary = {"schema": SWEEP_SCHEMA, "tasks": {s: v[0] for s, v in self.loaded.items()},
                   "seeds": [int(s) for s in self.seeds], "budget": self.budget,
                   "executor": self.desc, "counts": counts, "rows": rows, "failed": failed,
                   "elapsed_s": time.perf_counter() - self.t_start}
        from modarm._io import write_text_atomic
        from modarm.export.results import write_json_atomic

        write_json_atomic(self.out / "summary.json", summary)
        write_text_atomic(self.out / "summary.md", summary_markdown(summary))
        self.result.summary = summary

    # -- a job ends -----------------------------------------------------------------------
    def finish(self, j: SweepJob, payload: dict) -> None:
        """A job's result: written by this process, then the summary."""
        from modarm.export.results import write_json_atomic

        payload["sweep"] = j.inputs()
        if payload.get("schema") != DESIGN_SCHEMA:
            raise TypeError(f"job returned schema {payload.get('schema')!r}, "
                            f"expected {DESIGN_SCHEMA!r}")
        write_json_atomic(self.out / j.relpath(), payload)
        self.state[j] = payload
        self.errors.pop(j, None)
        self.solo.discard(j)
        self.result.ran.append((j.stem, j.seed))
        pen, wall = payload.get("penalty"), payload.get("wall_s")
        pen_s = f"{pen:.4g}" if isinstance(pen, (int, float)) else "-"
        wall_s = f"{wall:.1f} s" if isinstance(wall, (int, float)) else "-"
        self.say(f"[{len(self.state)}/{len(self.jobs)}] {j.name}: "
                 f"{'solved' if payload.get('success') else 'no solution'}, "
                 f"{payload.get('evaluations')} evaluations, penalty {pen_s}, {wall_s}")
        self.write_summary()

    def fail(self, j: SweepJob, exc: BaseException) -> None:
        """A job's failure: retried (alone after a worker death) or, out of attempts,
        listed as failed."""
        msg, died = _describe_error(exc)
        self.errors[j] = msg
        if self.attempts[j] <= self.retries:
            self.say(f"{j.name}: failed (attempt {self.attempts[j]}): {msg}; retrying")
            if died:
                self.solo.add(j)
            self.pending.appendleft(j)
        else:
            self.say(f"{j.name}: FAILED after {self.attempts[j]} attempts: {msg}")
            self.result.failed.append((j.stem, j.seed))
            self.write_summary()

    # -- the run --------------------------------------------------------------------------
    def run(self, executor, workers) -> SweepResult:
        plan = (f"{len(self.jobs)} jobs ({len(self.loaded)} tasks x {len(self.seeds)} seeds), "
                f"{len(self.jobs) - len(self.todo)} already done, {len(self.todo)} to run")
        if not self.todo:
            self.out.mkdir(parents=True, exist_ok=True)
            self.say(plan)
            self.write_summary(final=True)
            self.say("nothing to run: every job is done")
            return self.result
        # start (or reach) the executor before anything is written: a scheduler that cannot
        # be reached is a one-line error that leaves no sweep directory behind
        self.cm = get_executor(executor, workers)
        self.ex = self.cm.__enter__()
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            self.say(f"{plan} on {self.desc}")
            if self.stale:
                names = ", ".join(str(j.relpath()) for j in self.stale[:3])
                more = f" and {len(self.stale) - 3} more" if len(self.stale) > 3 else ""
                self.say(f"{len(self.stale)} existing files hold results of other inputs "
                         "(task content, seed or budget) or do not parse; their jobs run "
                         f"again and replace them: {names}{more}")
            self.write_summary()
        except BaseException:
            with _quiet():
                self.cm.__exit__(*sys.exc_info())
            raise
        try:
            self._loop(executor, workers)
        except BaseException:
            for fut in self.in_flight:
                fut.cancel()
            self.write_summary()
            self.say(f"interrupted: {len(self.state)} of {len(self.jobs)} jobs done; rerun "
                     "the same command to resume")
            with _quiet():
                self.cm.__exit__(*sys.exc_info())
            raise
        self.cm.__exit__(None, None, None)
        self.write_summary(final=True)
        c = self.result.summary["counts"]
        self.say(f"{c['done']} of {c['jobs']} jobs done ({len(self.result.ran)} in this run, "
                 f"{len(self.result.skipped)} before), {c['failed']} failed, "
                 f"{time.perf_counter() - self.t_start:.1f} s")
        return self.result

    def _loop(self, executor, workers) -> None:
        from modarm._version import __version__

        can_rebuild = not isinstance(executor, cf.Executor)
        waiting = False  # said that no Dask worker is connected
        while self.pending or self.in_flight:
            # one job in flight per slot: a local pool that breaks takes down only the jobs
            # really running, and a Dask worker never holds a queued job while another
            # worker idles at the end of the sweep (Dask's default worker-saturation hands
            # each one-thread worker two tasks; measured: up to 3 s of one 13 s sweep left
            # on one worker). The cost is one scheduler round trip per job, milliseconds.
            # A Dask cluster's slots are counted again at every turn: workers come and go.
            threads = dask_threads(self.ex)
            window = executor_slots(self.ex) if threads is None else max(1, threads)
            if threads == 0 and not waiting:
                self.say("no Dask worker is connected to the scheduler: waiting for one "
                         "(Ctrl-C stops; rerunning the same command resumes)")
            elif threads and waiting:
                self.say(f"{threads} Dask worker threads connected: going on")
            waiting = threads == 0
            broken = self._submit(window, __version__)
            lost = False
            if not broken:
                broken, lost = self._collect(threads)
            if lost:
                # the Dask client gave up on its scheduler and cancelled every job: no job
                # failed, so none spends an attempt; connect again (or stop in one line)
                self._requeue_in_flight()
                with _quiet():
                    self.cm.__exit__(None, None, None)
                if not can_rebuild:
                    raise RequestError("the executor given by the caller lost its jobs "
                                       "(a Dask client without its scheduler?)")
                self.say("lost the Dask scheduler: connecting again")
                self.cm = get_executor(executor, workers)
                self.ex = self.cm.__enter__()
                continue
            if broken:
                # shutting the broken pool down settles every future it still held
                with _quiet():
                    self.cm.__exit__(None, None, None)
                for fut, j in sorted(self.in_flight.items(), key=lambda fj: -self.order[fj[1]]):
                    self.fail(j, fut.exception() or cf.BrokenExecutor("pool broke"))
                self.in_flight.clear()
                if not can_rebuild:
                    self.say("the executor given by the caller broke: cannot replace it")
                    for j in self.pending:
                        self.errors[j] = "executor broke and could not be replaced"
                        self.attempts[j] = self.retries + 1
                        self.result.failed.append((j.stem, j.seed))
                    self.pending.clear()
                    self.cm = get_executor(InProcessExecutor(), workers)  # nothing left
                    self.ex = self.cm.__enter__()
                    break
                self.say("a worker process died: starting a new process pool")
                self.cm = get_executor(executor, workers)
                self.ex = self.cm.__enter__()

    def _submit(self, window: int, version: str) -> bool:
        """Fill the window of jobs in flight; True when the pool broke doing so."""
        while self.pending and len(self.in_flight) < window:
            nxt = self.pending[0]
            if nxt in self.solo and self.in_flight:
                break
            self.pending.popleft()
            self.attempts[nxt] = self.attempts.get(nxt, 0) + 1
            try:
                fut = self.ex.submit(_run_job, self.job, self.loaded[nxt.stem][2], nxt.seed,
                                     nxt.budget, version)
            except cf.BrokenExecutor:
                self.attempts[nxt] -= 1
                self.pending.appendleft(nxt)
                return True
            self.in_flight[fut] = nxt
            if nxt in self.solo:
                break
        return False

    def _collect(self, threads) -> tuple[bool, bool]:
        """Finish or fail the jobs that ended; (the pool broke, the Dask scheduler is lost)."""
        broken = lost = False
        # a Dask sweep looks up every few seconds, to see workers that came or went
        done, _ = cf.wait(list(self.in_flight), return_when=cf.FIRST_COMPLETED,
                          timeout=None if threads is None else 5.0)
        for fut in sorted(done, key=lambda f: self.order[self.in_flight[f]]):
            j = self.in_flight.pop(fut)
            if fut.cancelled():  # only a client that lost its scheduler does this
                self.attempts[j] -= 1
                self.pending.appendleft(j)
                lost = True
                continue
            exc = fut.exception()
            if exc is None:
                try:
                    self.finish(j, fut.result())
                    continue
                except (TypeError, ValueError) as bad:
                    exc = bad
            broken = broken or isinstance(exc, cf.BrokenExecutor)
            self.fail(j, exc)
        return broken, lost

    def _requeue_in_flight(self) -> None:
        for _fut, j in sorted(self.in_flight.items(), key=lambda fj: -self.order[fj[1]]):
            self.attempts[j] -= 1
            self.pending.appendleft(j)
        self.in_flight.clear()


class _quiet:
    """Swallow ordinary exceptions (a broken pool may complain while shutting down)."""

    def __enter__(self):
        return self

    def __exit__(self, typ, exc, tb):
        return typ is not None and issubclass(typ, Exception)


__all__ = ["DESIGN_SCHEMA", "SWEEP_SCHEMA", "SweepJob", "SweepResult", "design_job",
           "load_tasks", "parse_seeds", "read_done", "run_sweep", "summary_markdown"]
