"""Issue 11: one Dask worker of a LocalCluster killed in the middle of a sweep job changes
no result: every result equals the serial run's."""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import pytest
from hardening_jobs import HangOnceJob

SCALE = Path(__file__).resolve().parents[1] / "scale"
sys.path.insert(0, str(SCALE))

from scale_jobs import BUDGET, TASKS, result_key

from modarm.scale.sweep import run_sweep

SEEDS = [1, 2, 3]


def _results(out: Path) -> dict:
    return {(t.stem, s): result_key(json.loads((out / t.stem / f"seed-{s}.json").read_text()))
            for t in TASKS for s in SEEDS}


def test_a_killed_dask_worker_changes_no_result(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    serial = tmp_path / "serial"
    assert run_sweep(TASKS, SEEDS, serial, budget=BUDGET, workers=1, progress=None).ok
    reference = _results(serial)

    log = tmp_path / "log"
    log.mkdir()
    (log / "hang-reach4-2").touch()
    job = HangOnceJob(str(log))
    out = tmp_path / "dask"
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
    box = {}
    try:
        spec = "dask://" + cluster.scheduler_address.removeprefix("tcp://")

        def sweep():
            try:
                box["res"] = run_sweep(TASKS, SEEDS, out, budget=BUDGET, executor=spec,
                                       job=job, progress=None)
            except BaseException as exc:  # noqa: BLE001 - reported by the test below
                box["exc"] = exc

        t = threading.Thread(target=sweep, daemon=True)
        t.start()
        deadline = time.monotonic() + 300
        while not list(log.glob("hanging-*")):
            assert t.is_alive() and time.monotonic() < deadline, box
            time.sleep(0.05)
        (hanging,) = log.glob("hanging-*")
        os.kill(int(hanging.name.split("-")[1]), signal.SIGKILL)  # the worker, mid-job
        t.join(timeout=600)
        assert not t.is_alive()
    finally:
        cluster.close()
    assert "exc" not in box, box.get("exc")
    res = box["res"]
    assert res.ok and not res.failed
    assert job.executions("reach4", 2) == 2  # the killed attempt and the rerun
    assert _results(out) == reference
