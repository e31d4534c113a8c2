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
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from modarm.errors import RequestError
from modarm.limits import MAX_SEED, MAX_SWEEP_JOBS
from modarm.scale.executor import (
    InProcessExecutor,
    check_spec,
    dask_threads,
    executor_slots,
    get_executor,
    resolve_spec,
)

DESIGN_SCHEMA = "modarm.design/1"
SWEEP_SCHEMA = "modarm.sweep/1"

#: signature of a job: ``job(task, seed, budget) -> modarm.design/1 payload (dict)``
JobFn = Callable[[Any, int, "int | None"], dict]


# ---------------------------------------------------------------------------------------------
# inputs

def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"1-20"``, ``"3"``, ``"1-5,8,10-12"`` (ranges inclusive, order kept).

    Raises
    ------
    RequestError
        Malformed text, a negative seed, a reversed range, a repeated seed, a seed above
        ``MAX_SEED`` or more than ``MAX_SWEEP_JOBS`` seeds (:mod:`modarm.limits`).
    """
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        try:
            if "-" in part[1:]:
                lo_s, hi_s = part.split("-", 1) if part[0] != "-" else (part, "")
                lo, hi = int(lo_s), int(hi_s)
            else:
                lo = hi = int(part)
        except ValueError:
            raise RequestError(
                f"--seeds: expected seeds like 1-20 or 1,4,7-9, got {text!r}") from None
        if lo < 0 or hi < lo:
            raise RequestError(f"--seeds: expected a range LO-HI with 0 <= LO <= HI, got {part!r}")
        if hi > MAX_SEED:
            raise RequestError(f"--seeds: expected seeds up to {MAX_SEED}, got {part!r}")
        if len(seeds) + (hi - lo + 1) > MAX_SWEEP_JOBS:
            raise RequestError(f"--seeds: expected at most {MAX_SWEEP_JOBS:,} seeds, got "
                               f"{len(seeds) + hi - lo + 1:,} in {_short(text)}")
        seeds.extend(range(lo, hi + 1))
    if len(set(seeds)) != len(seeds):
        raise RequestError(f"--seeds: a seed is repeated in {_short(text)}")
    return seeds


def _short(text: str) -> str:
    text = repr(str(text))
    return text if len(text) <= 60 else text[:57] + "..."


@dataclass(frozen=True)
class SweepJob:
    """One (task, seed) design job of a sweep."""

    stem: str
    task_path: str
    task_sha256: str
    seed: int
    budget: int | None

    @property
    def name(self) -> str:
        """``"<stem> seed <S>"``, how progress and errors name the job."""
        return f"{self.stem} seed {self.seed}"

    def relpath(self) -> str:
        """Result file relative to the sweep directory."""
        return f"{self.stem}/seed-{self.seed}.json"

    def inputs(self) -> dict:
        """The ``"sweep"`` key of the result file: what makes a finished job reusable."""
        return {"task": self.stem, "task_sha256": self.task_sha256, "seed": self.seed,
                "budget": self.budget}


def load_tasks(paths: Sequence[str | os.PathLike]) -> dict[str, tuple[str, str, Any]]:
    """Parse every task file once, here (errors surface before any job runs).

    Returns
    -------
    dict
        ``stem -> (path, sha256 of the file's bytes, Task)`` in the given order; for a task
        whose catalog is a module database, the digest covers the database's content too
        (an edited database makes its jobs run again).

    Raises
    ------
    TaskFileError
        A malformed task file.
    RequestError
        Two task files with the same stem (their results would share a directory).
    """
    from modarm.task import load_task

    out: dict[str, tuple[str, str, Any]] = {}
    for p in paths:
        p = Path(p)
        stem = p.stem
        if stem in out:
            raise RequestError(
                f"{p}: another task file has the same name stem {stem!r} "
                f"({out[stem][0]}); rename one")
        task = load_task(p)
        h = hashlib.sha256(p.read_bytes())
        if task.uses_module_db:
            h.update(b"\0modules:" + task.catalog.digest.encode())
        digest = h.hexdigest()
        out[stem] = (str(p), digest, task)
    return out


# ---------------------------------------------------------------------------------------------
# the job

def design_job(task, seed: int, budget: int | None) -> dict:
    """Run one design search and return its ``modarm.design/1`` document (no file written).

    Runs in a worker: one search with ``workers=1`` (the sweep's parallelism is across jobs);
    the document is :meth:`DesignResult.to_dict`, the same as ``modarm design TASK --seed S
    --budget N`` writes.
    """
    from modarm.design import search

    kwargs: dict[str, Any] = {"seed": int(seed), "workers": 1}
    if budget is not None:
        kwargs["budget"] = int(budget)
    return search.design(task, **kwargs).to_dict()


def _run_job(job_fn: JobFn, task, seed: int, budget: int | None,
             version: str | None = None) -> dict:
    """Worker side of a job: run it and time it.

    ``version`` is the sweep's modarm version: a Dask worker that joined after the version
    check of :func:`~modarm.scale.executor.get_executor` and runs another one refuses the job.
    """
    if version is not None:
        from modarm._version import __version__

        if __version__ != version:
            raise RuntimeError(f"this worker runs modarm {__version__}, the sweep modarm "
                               f"{version}; install the same version on every worker")
    t0 = time.perf_counter()
    payload = job_fn(task, seed, budget)
    if not isinstance(payload, dict):
        raise TypeError(f"job returned {type(payload).__name__}, expected a dict")
    payload = dict(payload)
    payload.setdefault("wall_s", time.perf_counter() - t0)
    return payload


# ---------------------------------------------------------------------------------------------
# done jobs and the summary

def read_done(path: Path, job: SweepJob) -> dict | None:
    """The job's result document if ``path`` holds a finished result for ``job``, else None."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(doc, dict) or doc.get("schema") != DESIGN_SCHEMA:
        return None
    if doc.get("sweep") != job.inputs():
        return None
    return doc


def _row(job: SweepJob, doc: dict | None, status: str, error: str | None = None) -> dict:
    row: dict[str, Any] = {"task": job.stem, "seed": job.seed, "status": status,
                           "file": job.relpath() if doc is not None else None}
    if doc is not None:
        row.update(success=bool(doc.get("success")), evaluations=doc.get("evaluations"),
                   wall_s=doc.get("wall_s"), penalty=doc.get("penalty"))
    else:
        row.update(success=None, evaluations=None, wall_s=None, penalty=None)
    if error is not None:
        row["error"] = error
    return row


def _fmt(v, spec: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float) and spec:
        return format(v, spec)
    return str(v)


def summary_markdown(summary: dict) -> str:
    """The Markdown table of a ``modarm.sweep/1`` summary."""
    c = summary["counts"]
    title = (f"# modarm sweep: {c['done']} of {c['jobs']} jobs done, {c['failed']} failed, "
             f"{c['pending']} pending")
    lines = [title, "",
             f"budget: {_fmt(summary['budget'])}, executor: {summary['executor']}", "",
             "| task | seed | status | success | evaluations | wall time (s) | penalty |",
             "|---|---:|---|---|---:|---:|---:|"]
    for r in summary["rows"]:
        lines.append(f"| {r['task']} | {r['seed']} | {r['status']} | {_fmt(r['success'])} | "
                     f"{_fmt(r['evaluations'])} | {_fmt(r['wall_s'], '.2f')} | "
                     f"{_fmt(r['penalty'], '.4g')} |")
    if summary["failed"]:
        lines += ["", "## Failed jobs", ""]
        for f in summary["failed"]:
            lines.append(f"- {f['task']} seed {f['seed']} ({f['attempts']} attempts): "
                         f"{f['error']}")
    return "\n".join(lines) + "\n"


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    summary : dict
        The ``modarm.sweep/1`` document written to ``summary.json``.
    ran : list of (str, int)
        (task stem, seed) of the jobs that finished in this run.
    skipped : list of (str, int)
        Jobs already done before this run (not run again).
    failed : list of (str, int)
        Jobs that failed every attempt.
    """

    summary: dict
    ran: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    failed: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Every job of the sweep is done."""
        return self.summary["counts"]["done"] == self.summary["counts"]["jobs"]

    @property
    def success(self) -> bool:
        """Every job is done (scipy's name of :attr:`ok`)."""
        return self.ok

    @property
    def status(self) -> int:
        """0 when every job is done, 1 when some failed (the exit status of the command)."""
        return 0 if self.ok else 1

    @property
    def message(self) -> str:
        """``"40 of 40 jobs done (12 in this run, 28 before), 0 failed"``."""
        c = self.summary["counts"]
        return (f"{c['done']} of {c['jobs']} jobs done ({len(self.ran)} in this run, "
                f"{len(self.skipped)} before), {c['failed']} failed")

    def to_dict(self) -> dict:
        """The ``modarm.sweep/1`` summary (what ``summary.json`` holds)."""
        return dict(self.summary)

    def write(self, path) -> Path:
        """Write :meth:`to_dict` atomically; returns the path."""
        from modarm.export.results import write_json_atomic

        return write_json_atomic(path, self.to_dict())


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
    state: dict[SweepJob, dict] = {}
    errors: dict[SweepJob, str] = {}
    attempts: dict[SweepJob, int] = {}
    result = SweepResult(summary={})
    todo: list[SweepJob] = []
    stale: list[SweepJob] = []  # a file is there, but not a result of this job's inputs
    for j in jobs:
        doc = read_done(out / j.relpath(), j)
        if doc is None:
            todo.append(j)
            if (out / j.relpath()).exists():
                stale.append(j)
        else:
            state[j] = doc
            result.skipped.append((j.stem, j.seed))
    t_start = time.perf_counter()

    def say(text: str) -> None:
        if progress is not None:
            print(f"sweep: {text}", file=progress, flush=True)

    def write_summary(final: bool = False) -> None:
        rows, failed = [], []
        for j in jobs:
            if j in state:
                rows.append(_row(j, state[j], "done"))
            elif j in errors and (final or attempts.get(j, 0) > retries):
                rows.append(_row(j, None, "failed", errors[j]))
                failed.append({"task": j.stem, "seed": j.seed, "attempts": attempts[j],
                               "error": errors[j]})
            else:
                rows.append(_row(j, None, "pending"))
        counts = {"jobs": len(jobs), "done": len(state), "failed": len(failed),
                  "pending": len(jobs) - len(state) - len(failed)}
        summary = {"schema": SWEEP_SCHEMA, "tasks": {s: v[0] for s, v in loaded.items()},
                   "seeds": [int(s) for s in seeds], "budget": budget, "executor": desc,
                   "counts": counts, "rows": rows, "failed": failed,
                   "elapsed_s": time.perf_counter() - t_start}
        from modarm.export.results import write_json_atomic

        write_json_atomic(out / "summary.json", summary)
        from modarm._io import write_text_atomic

        write_text_atomic(out / "summary.md", summary_markdown(summary))
        result.summary = summary

    plan = (f"{len(jobs)} jobs ({len(loaded)} tasks x {len(seeds)} seeds), "
            f"{len(jobs) - len(todo)} already done, {len(todo)} to run")
    if not todo:
        out.mkdir(parents=True, exist_ok=True)
        say(plan)
        write_summary(final=True)
        say("nothing to run: every job is done")
        return result
    # start (or reach) the executor before anything is written: a scheduler that cannot be
    # reached is a one-line error that leaves no sweep directory behind
    cm = get_executor(executor, workers)
    ex = cm.__enter__()
    try:
        out.mkdir(parents=True, exist_ok=True)
        say(f"{plan} on {desc}")
        if stale:
            names = ", ".join(str(j.relpath()) for j in stale[:3])
            more = f" and {len(stale) - 3} more" if len(stale) > 3 else ""
            say(f"{len(stale)} existing files hold results of other inputs (task content, "
                f"seed or budget) or do not parse; their jobs run again and replace them: "
                f"{names}{more}")
        write_summary()
    except BaseException:
        with _quiet():
            cm.__exit__(*sys.exc_info())
        raise

    order = {j: i for i, j in enumerate(jobs)}
    pending: deque[SweepJob] = deque(todo)
    solo: set[SweepJob] = set()       # retries after a worker death run alone
    in_flight: dict[cf.Future, SweepJob] = {}
    can_rebuild = not isinstance(executor, cf.Executor)
    from modarm.export.results import write_json_atomic

    def finish(j: SweepJob, payload: dict) -> None:
        payload["sweep"] = j.inputs()
        if payload.get("schema") != DESIGN_SCHEMA:
            raise TypeError(f"job returned schema {payload.get('schema')!r}, "
                            f"expected {DESIGN_SCHEMA!r}")
        write_json_atomic(out / j.relpath(), payload)
        state[j] = payload
        errors.pop(j, None)
        solo.discard(j)
        result.ran.append((j.stem, j.seed))
        pen, wall = payload.get("penalty"), payload.get("wall_s")
        pen_s = f"{pen:.4g}" if isinstance(pen, (int, float)) else "-"
        wall_s = f"{wall:.1f} s" if isinstance(wall, (int, float)) else "-"
        say(f"[{len(state)}/{len(jobs)}] {j.name}: "
            f"{'solved' if payload.get('success') else 'no solution'}, "
            f"{payload.get('evaluations')} evaluations, penalty {pen_s}, {wall_s}")
        write_summary()

    def fail(j: SweepJob, exc: BaseException) -> None:
        msg, died = _describe_error(exc)
        errors[j] = msg
        if attempts[j] <= retries:
            say(f"{j.name}: failed (attempt {attempts[j]}): {msg}; retrying")
            if died:
                solo.add(j)
            pending.appendleft(j)
        else:
            say(f"{j.name}: FAILED after {attempts[j]} attempts: {msg}")
            result.failed.append((j.stem, j.seed))
            write_summary()

    from modarm._version import __version__

    waiting = False  # said that no Dask worker is connected
    try:
        while pending or in_flight:
            # one job in flight per slot: a local pool that breaks takes down only the jobs
            # really running, and a Dask worker never holds a queued job while another
            # worker idles at the end of the sweep (Dask's default worker-saturation hands
            # each one-thread worker two tasks; measured: up to 3 s of one 13 s sweep left
            # on one worker). The cost is one scheduler round trip per job, milliseconds.
            # A Dask cluster's slots are counted again at every turn: workers come and go.
            threads = dask_threads(ex)
            window = executor_slots(ex) if threads is None else max(1, threads)
            if threads == 0 and not waiting:
                say("no Dask worker is connected to the scheduler: waiting for one "
                    "(Ctrl-C stops; rerunning the same command resumes)")
            elif threads and waiting:
                say(f"{threads} Dask worker threads connected: going on")
            waiting = threads == 0
            broken = lost = False
            while pending and len(in_flight) < window:
                nxt = pending[0]
                if nxt in solo and in_flight:
                    break
                pending.popleft()
                attempts[nxt] = attempts.get(nxt, 0) + 1
                try:
                    fut = ex.submit(_run_job, job, loaded[nxt.stem][2], nxt.seed, nxt.budget,
                                    __version__)
                except cf.BrokenExecutor:
                    attempts[nxt] -= 1
                    pending.appendleft(nxt)
                    broken = True
                    break
                in_flight[fut] = nxt
                if nxt in solo:
                    break
            if not broken:
                # a Dask sweep looks up every few seconds, to see workers that came or went
                done, _ = cf.wait(list(in_flight), return_when=cf.FIRST_COMPLETED,
                                  timeout=None if threads is None else 5.0)
                for fut in sorted(done, key=lambda f: order[in_flight[f]]):
                    j = in_flight.pop(fut)
                    if fut.cancelled():  # only a client that lost its scheduler does this
                        attempts[j] -= 1
                        pending.appendleft(j)
                        lost = True
                        continue
                    exc = fut.exception()
                    if exc is None:
                        try:
                            finish(j, fut.result())
                            continue
                        except (TypeError, ValueError) as bad:
                            exc = bad
                    broken = broken or isinstance(exc, cf.BrokenExecutor)
                    fail(j, exc)
            if lost:
                # the Dask client gave up on its scheduler and cancelled every job: no job
                # failed, so none spends an attempt; connect again (or stop in one line)
                for fut, j in sorted(in_flight.items(), key=lambda fj: -order[fj[1]]):
                    attempts[j] -= 1
                    pending.appendleft(j)
                in_flight.clear()
                with _quiet():
                    cm.__exit__(None, None, None)
                if not can_rebuild:
                    raise RequestError("the executor given by the caller lost its jobs "
                                       "(a Dask client without its scheduler?)")
                say("lost the Dask scheduler: connecting again")
                cm = get_executor(executor, workers)
                ex = cm.__enter__()
                continue
            if broken:
                # shutting the broken pool down settles every future it still held
                with _quiet():
                    cm.__exit__(None, None, None)
                for fut, j in sorted(in_flight.items(), key=lambda fj: -order[fj[1]]):
                    fail(j, fut.exception() or cf.BrokenExecutor("pool broke"))
                in_flight.clear()
                if not can_rebuild:
                    say("the executor given by the caller broke: cannot replace it")
                    for j in pending:
                        errors[j] = "executor broke and could not be replaced"
                        attempts[j] = retries + 1
                        result.failed.append((j.stem, j.seed))
                    pending.clear()
                    cm = get_executor(InProcessExecutor(), workers)  # nothing left to run
                    ex = cm.__enter__()
                    break
                say("a worker process died: starting a new process pool")
                cm = get_executor(executor, workers)
                ex = cm.__enter__()
    except BaseException:
        for fut in in_flight:
            fut.cancel()
        write_summary()
        say(f"interrupted: {len(state)} of {len(jobs)} jobs done; rerun the same command "
            "to resume")
        with _quiet():
            cm.__exit__(*sys.exc_info())
        raise
    cm.__exit__(None, None, None)
    write_summary(final=True)
    c = result.summary["counts"]
    say(f"{c['done']} of {c['jobs']} jobs done ({len(result.ran)} in this run, "
        f"{len(result.skipped)} before), {c['failed']} failed, "
        f"{time.perf_counter() - t_start:.1f} s")
    return result


class _quiet:
    """Swallow ordinary exceptions (a broken pool may complain while shutting down)."""

    def __enter__(self):
        return self

    def __exit__(self, typ, exc, tb):
        return typ is not None and issubclass(typ, Exception)


__all__ = ["DESIGN_SCHEMA", "SWEEP_SCHEMA", "SweepJob", "SweepResult", "design_job",
           "load_tasks", "parse_seeds", "read_done", "run_sweep", "summary_markdown"]
