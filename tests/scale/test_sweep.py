"""``modarm sweep``: same results on every executor, resume, retries, dead workers.

The jobs are real design searches (:func:`modarm.scale.sweep.design_job`) on two small
4-DOF tasks (tests/data/scale), a fraction of a second each. The Dask tests run a real
``dask.distributed.LocalCluster`` of 2 worker processes.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from scale_jobs import BUDGET, TASKS, LoggedJob, result_key

from modarm.cli import main
from modarm.scale.sweep import SWEEP_SCHEMA, parse_seeds, run_sweep

SEEDS = [1, 2, 3]
JOBS = [(t.stem, s) for t in TASKS for s in SEEDS]
HERE = Path(__file__).resolve().parent


def results(out: Path) -> dict:
    """(stem, seed) -> result_key of every result file in a sweep directory."""
    found = {}
    for stem, seed in JOBS:
        p = out / stem / f"seed-{seed}.json"
        if p.exists():
            found[(stem, seed)] = result_key(json.loads(p.read_text()))
    return found


def mtimes(out: Path) -> dict:
    return {(s, sd): (out / s / f"seed-{sd}.json").stat().st_mtime_ns for s, sd in JOBS
            if (out / s / f"seed-{sd}.json").exists()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:
    """The sweep run in this process (``--workers 1``): the results every executor must give."""
    out = tmp_path_factory.mktemp("ref")
    res = run_sweep(TASKS, SEEDS, out, budget=BUDGET, workers=1, progress=None)
    assert res.ok and sorted(res.ran) == sorted(JOBS)
    ref = results(out)
    assert len(ref) == 6
    # the two tasks and three seeds are genuinely different jobs
    assert len({k[2] for k in ref.values()}) > 1
    return ref


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("dask.distributed")
    import dask

    # a worker death fails its task at once (default: 3 reschedules), so that the sweep's
    # own retry is what is tested, quickly
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        lc = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=":0")
    try:
        yield lc
    finally:
        lc.close()


def dask_spec(cluster) -> str:
    return "dask://" + cluster.scheduler_address.removeprefix("tcp://")


def test_parse_seeds():
    assert parse_seeds("1-3") == [1, 2, 3]
    assert parse_seeds("4,1-2,9") == [4, 1, 2, 9]
    assert parse_seeds("0") == [0]


@pytest.mark.parametrize("bad", ["", "a-b", "5-1", "1,1", "-3", "1-"])
def test_bad_seeds_exit_2(bad, tmp_path, capsys):
    assert main(["sweep", str(TASKS[0]), "--seeds", bad, "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--seeds" in err


def test_bad_requests_exit_2(tmp_path, capsys):
    other = tmp_path / "x" / "reach4.task"
    other.parent.mkdir()
    other.write_bytes(TASKS[0].read_bytes())
    assert main(["sweep", str(TASKS[0]), str(other), "-o", str(tmp_path / "o")]) == 2
    assert "same name stem" in capsys.readouterr().err
    assert main(["sweep", str(TASKS[0]), "--executor", "bogus", "--seeds", "1",
                 "-o", str(tmp_path / "o")]) == 2
    assert "executor" in capsys.readouterr().err
    assert main(["sweep", str(TASKS[0]), "--workers", "0", "-o", str(tmp_path / "w")]) == 2
    assert "workers" in capsys.readouterr().err
    assert not (tmp_path / "o").exists() and not (tmp_path / "w").exists()  # nothing written


def test_dask_cluster_gives_the_same_results_as_one_worker(reference, cluster, tmp_path,
                                                          capsys):
    out = tmp_path / "dask"
    status = main(["sweep", *map(str, TASKS), "--seeds", "1-3", "--budget", str(BUDGET),
                   "--executor", dask_spec(cluster), "-o", str(out)])
    assert status == 0
    assert results(out) == reference
    err = capsys.readouterr().err
    assert "[6/6]" in err  # progress on stderr, one line per finished job
    summary = json.loads((out / "summary.json").read_text())
    assert summary["schema"] == SWEEP_SCHEMA and summary["counts"]["done"] == 6
    for row in summary["rows"]:
        doc = json.loads((out / row["file"]).read_text())
        assert (row["success"], row["evaluations"], row["penalty"], row["wall_s"]) == (
            doc["success"], doc["evaluations"], doc["penalty"], doc["wall_s"])
    md = (out / "summary.md").read_text()
    assert md.count("| reach4") == 6 and "evaluations" in md


def check_killed_worker_sweep(reference, out: Path, log: Path, executor, workers):
    """A job that kills its worker every time: the others finish; the rerun completes it."""
    job = LoggedJob(str(log))
    (log / "kill-reach4b-2").touch()
    res = run_sweep(TASKS, SEEDS, out, budget=BUDGET, executor=executor, workers=workers,
                    job=job, progress=None)
    others = [j for j in JOBS if j != ("reach4b", 2)]
    assert not res.ok and res.failed == [("reach4b", 2)]
    assert sorted(res.ran) == sorted(others)
    assert len(job.executions("reach4b", 2)) == 2  # tried, then retried once
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"] == {"jobs": 6, "done": 5, "failed": 1, "pending": 0}
    (failed,) = summary["failed"]
    assert (failed["task"], failed["seed"], failed["attempts"]) == ("reach4b", 2, 2)
    assert "worker" in failed["error"] and "died" in failed["error"]
    assert "reach4b seed 2" in (out / "summary.md").read_text()
    done = results(out)
    assert done == {k: v for k, v in reference.items() if k != ("reach4b", 2)}

    before = mtimes(out)
    counts = {j: len(job.executions(*j)) for j in others}
    (log / "kill-reach4b-2").unlink()
    res2 = run_sweep(TASKS, SEEDS, out, budget=BUDGET, executor=executor, workers=workers,
                     job=job, progress=None)
    assert res2.ok and res2.ran == [("reach4b", 2)] and sorted(res2.skipped) == sorted(others)
    assert {j: len(job.executions(*j)) for j in others} == counts  # none ran again
    assert {k: v for k, v in mtimes(out).items() if k in before} == before  # none rewritten
    assert results(out) == reference


def test_process_pool_survives_a_killed_worker(reference, tmp_path):
    log = tmp_path / "log"
    log.mkdir()
    check_killed_worker_sweep(reference, tmp_path / "out", log, None, 2)


def test_dask_survives_a_killed_worker(reference, cluster, tmp_path):
    log = tmp_path / "log"
    log.mkdir()
    check_killed_worker_sweep(reference, tmp_path / "out", log, dask_spec(cluster), 1)


def test_a_job_that_raises_is_retried_once_and_the_sweep_goes_on(reference, tmp_path):
    log = tmp_path / "log"
    log.mkdir()
    (log / "raise-reach4-1").touch()          # fails once, then succeeds
    (log / "raise-always-reach4b-3").touch()  # fails twice: reported, the sweep goes on
    job = LoggedJob(str(log))
    out = tmp_path / "out"
    res = run_sweep(TASKS, SEEDS, out, budget=BUDGET, workers=1, job=job, progress=None)
    assert res.failed == [("reach4b", 3)]
    assert len(job.executions("reach4", 1)) == 2 and len(job.executions("reach4b", 3)) == 2
    assert all(len(job.executions(*j)) == 1 for j in JOBS if j not in
               [("reach4", 1), ("reach4b", 3)])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"] == [{"task": "reach4b", "seed": 3, "attempts": 2,
                                  "error": "RuntimeError: planned failure of reach4b seed 3"}]
    assert {(r["task"], r["seed"]): r["status"] for r in summary["rows"]}[("reach4b", 3)] == \
        "failed"
    assert results(out) == {k: v for k, v in reference.items() if k != ("reach4b", 3)}
    # a rerun (here by the CLI, whose job has no planned failure) completes the failed job
    assert main(["sweep", *map(str, TASKS), "--seeds", "1-3", "--budget", str(BUDGET),
                 "-q", "-o", str(out)]) == 0
    assert results(out) == reference


def test_only_a_file_that_parses_with_the_same_inputs_counts_as_done(reference, tmp_path):
    log = tmp_path / "log"
    log.mkdir()
    job = LoggedJob(str(log))
    out = tmp_path / "out"
    assert run_sweep(TASKS, SEEDS, out, budget=BUDGET, job=job, progress=None).ok
    truncated = out / "reach4" / "seed-2.json"
    truncated.write_text(truncated.read_text()[:100])
    other_budget = out / "reach4b" / "seed-1.json"
    doc = json.loads(other_budget.read_text())
    doc["sweep"]["budget"] = BUDGET + 1
    other_budget.write_text(json.dumps(doc))
    n = len(job.executions())
    res = run_sweep(TASKS, SEEDS, out, budget=BUDGET, job=job, progress=None)
    assert sorted(res.ran) == [("reach4", 2), ("reach4b", 1)]
    assert len(job.executions()) == n + 2
    assert results(out) == reference


RUNNER = """
import sys
sys.path.insert(0, {here!r})
from scale_jobs import BUDGET, TASKS, LoggedJob
from modarm.scale.sweep import run_sweep
run_sweep(TASKS, [1, 2, 3], {out!r}, budget=BUDGET, workers=1,
          job=LoggedJob({log!r}, sleep=0.4), progress=None)
"""


def test_an_interrupted_sweep_resumes_and_does_no_finished_job_twice(reference, tmp_path):
    out, log = tmp_path / "out", tmp_path / "log"
    log.mkdir()
    code = RUNNER.format(here=str(HERE), out=str(out), log=str(log))
    proc = subprocess.Popen([sys.executable, "-c", code])
    try:
        deadline = time.monotonic() + 60
        while len(mtimes(out)) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)  # the sweep itself dies, mid-job
    finally:
        proc.wait()
    before = mtimes(out)
    assert 2 <= len(before) < 6, "the sweep was not interrupted mid-way"
    job = LoggedJob(str(log))
    counts = {j: len(job.executions(*j)) for j in JOBS}
    res = run_sweep(TASKS, SEEDS, out, budget=BUDGET, workers=1, job=job, progress=None)
    assert res.ok and sorted(res.skipped) == sorted(before)
    rerun = {j: len(job.executions(*j)) - counts[j] for j in JOBS}
    assert all(rerun[j] == 0 for j in before)       # no finished job twice
    assert all(rerun[j] == 1 for j in JOBS if j not in before)  # the rest exactly once
    assert {k: v for k, v in mtimes(out).items() if k in before} == before
    assert results(out) == reference


def test_workers_with_another_modarm_version_are_refused(cluster, monkeypatch):
    import modarm._version
    from modarm.scale.executor import ExecutorSpecError, get_executor

    monkeypatch.setattr(modarm._version, "__version__", "0.0.0-other")
    msg = "runs modarm .* this is modarm 0.0.0-other"
    with pytest.raises(ExecutorSpecError, match=msg), get_executor(dask_spec(cluster)):
        pass


def test_dask_local_spec_starts_and_closes_its_own_cluster():
    pytest.importorskip("dask.distributed")
    import dask
    from scale_jobs import sleepy_identity, worker_setup

    from modarm.scale.executor import executor_slots, get_executor, map_ordered

    profile = dask.config.get("distributed.worker.profile.enabled")
    with get_executor("dask://local", 2) as ex:
        assert executor_slots(ex) == 2
        assert map_ordered(sleepy_identity, [0, 1, 2, 3], ex) == [0, 1, 2, 3]
        client = ex._client
        # every worker started with modarm imported and without the statistical profiler
        assert list(client.run(worker_setup).values()) == [(True, False)] * 2
    assert client.status == "closed"
    # the cluster's settings did not leak into this process's configuration
    assert dask.config.get("distributed.worker.profile.enabled") == profile


def test_a_sweep_file_is_what_modarm_design_writes_for_that_seed(reference, tmp_path, capsys):
    pytest.importorskip("modarm.design.commands")
    out = tmp_path / "d.json"
    main(["design", str(TASKS[1]), "--seed", "2", "--budget", str(BUDGET), "--quiet",
          "-o", str(out)])
    capsys.readouterr()
    doc = json.loads(out.read_text())
    assert doc["schema"] == "modarm.design/1"
    assert result_key(doc) == reference[(TASKS[1].stem, 2)]


CTRL_C = """
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # even where SIGINT is ignored
sys.path.insert(0, {here!r})
from scale_jobs import BUDGET, TASKS, LoggedJob
from modarm.scale.sweep import run_sweep
try:
    run_sweep(TASKS[:1], [1, 2, 3], {out!r}, budget=BUDGET, workers=2,
              job=LoggedJob({log!r}), progress=sys.stderr)
except KeyboardInterrupt:
    sys.exit(130)
"""


def test_ctrl_c_stops_the_pool_at_once_and_keeps_what_finished(tmp_path):
    """SIGINT: the running jobs are stopped, not waited for; the summary keeps what finished."""
    psutil = pytest.importorskip("psutil")
    out, log = tmp_path / "out", tmp_path / "log"
    log.mkdir()
    (log / "sleep-reach4-2").touch()  # a job still running (2 minutes) when Ctrl-C comes
    code = CTRL_C.format(here=str(HERE), out=str(out), log=str(log))
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
    children = []
    try:
        deadline = time.monotonic() + 60
        while len(mtimes(out)) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        children = psutil.Process(proc.pid).children(recursive=True)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)  # far less than the sleeping job's 2 minutes
        _, alive = psutil.wait_procs(children, timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
        for child in children:  # whatever happened, leave no process behind
            with contextlib.suppress(psutil.Error):
                child.kill()
    assert proc.returncode == 130, err
    assert not alive, f"worker processes left running: {alive}"
    assert "interrupted: 2 of 3 jobs done" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"] == {"jobs": 3, "done": 2, "failed": 0, "pending": 1}
    assert {(r["task"], r["seed"]) for r in summary["rows"] if r["status"] == "pending"} == \
        {("reach4", 2)}


class _CancellingExecutor:
    """A Dask-like executor whose client lost its scheduler: every job comes back cancelled."""

    class _Client:
        def nthreads(self):
            return {"tcp://w:1": 1}

    def __init__(self):
        import concurrent.futures as cf

        self._cf = cf
        self._client = self._Client()
        self.submitted = 0

    def submit(self, fn, *args, **kwargs):
        self.submitted += 1
        f = self._cf.Future()
        f.cancel()
        f.set_running_or_notify_cancel()  # as Dask's executor does: now done for wait()
        return f

    def shutdown(self, wait=True, *, cancel_futures=False):
        pass


def test_a_lost_scheduler_spends_no_attempt_and_ends_in_one_line(tmp_path, monkeypatch,
                                                                  capsys):
    import modarm.scale.sweep as sw
    from modarm.scale.executor import ExecutorSpecError

    fake = _CancellingExecutor()
    calls = []

    @contextlib.contextmanager
    def executor_once(spec, workers=1):
        calls.append(spec)
        if len(calls) > 1:  # connecting again finds no scheduler
            raise ExecutorSpecError(f"executor {spec!r}: cannot reach the Dask scheduler")
        yield fake

    monkeypatch.setattr(sw, "get_executor", executor_once)
    out = tmp_path / "sweep"
    rc = main(["sweep", str(TASKS[0]), "--seeds", "1-2", "--budget", str(BUDGET),
               "--executor", "dask://h:1", "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and calls == ["dask://h:1", "dask://h:1"] and fake.submitted == 1
    assert "lost the Dask scheduler: connecting again" in err
    assert err.strip().splitlines()[-1] == ("modarm sweep: error: executor 'dask://h:1': "
                                           "cannot reach the Dask scheduler")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"] == {"jobs": 2, "done": 0, "failed": 0, "pending": 2}
    assert summary["failed"] == []  # a lost connection is not a failed job


def test_a_file_of_other_inputs_is_named_before_it_is_replaced(reference, tmp_path, capsys):
    out = tmp_path / "sweep"
    assert main(["sweep", str(TASKS[0]), "--seeds", "1", "--budget", str(BUDGET),
                 "-o", str(out), "-q"]) == 0
    assert main(["sweep", str(TASKS[0]), "--seeds", "1", "--budget", str(BUDGET + 1),
                 "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "1 existing files hold results of other inputs" in err
    assert f"{TASKS[0].stem}/seed-1.json" in err
    doc = json.loads((out / TASKS[0].stem / "seed-1.json").read_text())
    assert doc["sweep"]["budget"] == BUDGET + 1


def test_a_worker_of_another_version_refuses_the_job():
    """A Dask worker that joined after the connect-time version check runs no job."""
    from modarm.scale.sweep import _run_job

    def never(task, seed, budget):
        raise AssertionError("the job must not run")

    with pytest.raises(RuntimeError, match="this worker runs modarm .*, the sweep modarm 0.0.0-x"):
        _run_job(never, None, 1, 10, "0.0.0-x")
