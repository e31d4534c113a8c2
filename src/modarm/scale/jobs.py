"""The jobs of a design sweep: seeds, tasks read once, one (task, seed) design job, and
whether a job is done (:mod:`modarm.scale.sweep` runs them).

- :func:`parse_seeds` ``("1-5,8")``: the seeds of ``--seeds``, bounded;
- :func:`load_tasks`: every task file parsed once, before any job runs, with the digest that
  makes a finished job reusable (the task file's content, and a module database's);
- :class:`SweepJob` and :func:`design_job` (what a worker runs; tasks travel by content);
- :func:`read_done`: a finished job's file, if it holds the result of the same inputs.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modarm.errors import RequestError
from modarm.limits import MAX_SEED, MAX_SWEEP_JOBS

DESIGN_SCHEMA = "modarm.design/1"

#: signature of a job: ``job(task, seed, budget) -> modarm.design/1 payload (dict)``
JobFn = Callable[[Any, int, "int | None"], dict]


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


__all__ = ["DESIGN_SCHEMA", "JobFn", "SweepJob", "design_job", "load_tasks", "parse_seeds",
           "read_done"]
