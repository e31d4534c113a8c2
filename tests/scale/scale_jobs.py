"""Job callables for the scale tests, importable by worker processes (pools and Dask).

Each is a picklable object wrapping the real :func:`modarm.scale.sweep.design_job`, which
records every execution in a log directory (one file per execution, so concurrent workers
never share a file) and can misbehave on a marker file: raise, or kill its own process.
"""

from __future__ import annotations

import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent.parent / "data" / "scale"
TASKS = [DATA / "reach4.task", DATA / "reach4b.task"]
BUDGET = 300


def job_stem(task) -> str:
    """The task file's name stem (``Task.source`` is the path the sweep parsed)."""
    return Path(task.source).stem


@dataclass(frozen=True)
class LoggedJob:
    """``design_job`` that logs each execution to ``log_dir`` and obeys marker files.

    Markers (in ``log_dir``): ``kill-<stem>-<seed>`` makes the job kill its own process
    (``os._exit``) every time; ``raise-<stem>-<seed>`` makes it raise once (the marker is
    removed); ``raise-always-<stem>-<seed>`` makes it raise every time;
    ``sleep-<stem>-<seed>`` makes it sleep 2 minutes. ``sleep`` seconds are added to each job.
    """

    log_dir: str
    sleep: float = 0.0

    def executions(self, stem: str | None = None, seed: int | None = None) -> list[str]:
        """Names of the logged executions, ``"<stem>-<seed>"`` (optionally filtered)."""
        out = []
        for p in sorted(Path(self.log_dir).glob("run-*")):
            name = p.read_text().strip()
            s, sd = name.rsplit("-", 1)
            if (stem is None or s == stem) and (seed is None or int(sd) == seed):
                out.append(name)
        return out

    def __call__(self, task, seed, budget):
        from modarm.scale.sweep import design_job

        stem = job_stem(task)
        log = Path(self.log_dir)
        (log / f"run-{time.time_ns()}-{uuid.uuid4().hex}").write_text(f"{stem}-{seed}")
        if (log / f"kill-{stem}-{seed}").exists():
            os._exit(17)
        once = log / f"raise-{stem}-{seed}"
        if once.exists():
            once.unlink()
            raise RuntimeError(f"planned failure of {stem} seed {seed}")
        if (log / f"raise-always-{stem}-{seed}").exists():
            raise RuntimeError(f"planned failure of {stem} seed {seed}")
        if self.sleep:
            time.sleep(self.sleep)
        if (log / f"sleep-{stem}-{seed}").exists():
            time.sleep(120)
        return design_job(task, seed, budget)


def result_key(doc: dict) -> tuple:
    """What must not depend on the executor: assembly, penalty, evaluations, postures, D-H."""
    post = tuple((p["point"], tuple(np.round(p["theta_deg"], 9)), p["penalty"])
                 for p in doc["postures"])
    dh = tuple(tuple(sorted(r.items())) for r in doc["dh"]["rows"])
    asm = tuple(tuple(sorted(r.items())) for r in doc["assembly"])
    return (doc["success"], doc["penalty"], doc["evaluations"], asm, dh, post)


def block_norms(block: np.ndarray) -> np.ndarray:
    """A per-row computation for map_ordered tests: row norms, shape (B,)."""
    return np.linalg.norm(np.asarray(block, dtype=float), axis=-1)


def sleepy_identity(x):
    """Return ``x`` after sleeping ``0.05 * (3 - x)`` s (later items finish first)."""
    time.sleep(0.05 * (3 - x))
    return x


def fail_on_two(x):
    """Raise for ``x == 2``."""
    if x == 2:
        raise ValueError("two")
    return x


def worker_setup() -> tuple[bool, bool]:
    """Run on a worker: (modarm's preload module was imported, the Dask profiler is on)."""
    import sys

    import dask

    return ("modarm.scale.preload" in sys.modules,
            bool(dask.config.get("distributed.worker.profile.enabled")))


def after_cancel(token, log_file, fn, *args):
    """``fn(*args)`` once ``token`` is set: a speculative chain that starts only after the
    search asked it to stop, so that a test can tell, without timing, that the request
    reaches the worker (give up waiting after two minutes: the test then fails, not hangs).
    The chain's stop reason and evaluations are written to ``log_file`` as it returns."""
    import json

    deadline = time.monotonic() + 120.0
    while not token.is_set() and time.monotonic() < deadline:
        time.sleep(0.02)
    r = fn(*args)
    Path(log_file).write_text(json.dumps({"message": r.message, "evaluations": r.evaluations,
                                          "index": r.index}))
    return r
