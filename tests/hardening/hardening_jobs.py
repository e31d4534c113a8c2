"""Sweep jobs for the hardening tests, importable by worker processes (pools and Dask)."""

from __future__ import annotations

import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class HangOnceJob:
    """``design_job`` that logs each execution (with its process id) in ``log_dir``; the
    job named by a marker ``hang-<stem>-<seed>`` hangs on its first attempt (the marker is
    removed, and ``hanging-<pid>`` says which process hangs), so that a test can kill that
    very process in the middle of a job."""

    log_dir: str

    def executions(self, stem: str, seed: int) -> int:
        return len(list(Path(self.log_dir).glob(f"run-{stem}-{seed}-*")))

    def __call__(self, task, seed, budget):
        from modarm.scale.sweep import design_job

        stem = Path(task.source).stem
        log = Path(self.log_dir)
        (log / f"run-{stem}-{seed}-{os.getpid()}-{uuid.uuid4().hex}").touch()
        hang = log / f"hang-{stem}-{seed}"
        if hang.exists():
            hang.unlink()
            (log / f"hanging-{os.getpid()}").touch()
            time.sleep(600)
        return design_job(task, seed, budget)
