"""The one stop mechanism across executors: a cancellation token set through the executor
stops running annealing chains in this process, in local worker processes and on a Dask
cluster (a LocalCluster here, as a remote one would).

No test here depends on timing: a token is set before the chain starts (or the chain is
held until it is set), so a chain that does not honour it runs its whole budget instead of
stopping at its first trial.
"""

from __future__ import annotations

import concurrent.futures as cf
from pathlib import Path

import pytest
from scale_jobs import after_cancel

from modarm.design.search import SearchOptions, design, run_chain
from modarm.scale.executor import CancelToken, cancel_token, get_executor, process_pool
from modarm.task import load_task

DATA = Path(__file__).resolve().parents[1] / "data"
#: a chain of the paper's task that needs 626 evaluations to a solution (seed 1, chain 0)
FIG4 = Path(__file__).resolve().parents[2] / "examples" / "paper-fig4.task"


@pytest.fixture(scope="module")
def fig4():
    return load_task(FIG4)


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("dask.distributed")
    lc = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None)
    try:
        yield lc.scheduler_address.replace("tcp://", "dask://")
    finally:
        lc.close()


def _executors(cluster):
    yield "in-process", get_executor("local", 1)
    yield "process pool", get_executor("process", 2)
    yield "dask", get_executor(cluster)


def test_a_set_token_stops_a_chain_at_its_first_trial(fig4, cluster):
    """Set before the chain starts, on every kind of executor: the chain stops after its
    first trial ("interrupted", its start and one neighbour evaluated); unset, the same
    chain runs to its budget."""
    for name, cm in _executors(cluster):
        with cm as ex, cancel_token(ex) as token:
            free = ex.submit(run_chain, fig4, 1, 0, 25, SearchOptions(), None, token).result()
            assert (free.message, free.evaluations) == ("budget", 25), name
            token.set()
            assert token.is_set()
            r = ex.submit(run_chain, fig4, 1, 0, 4000, SearchOptions(), None, token).result()
            assert r.message == "interrupted" and r.evaluations == r.trials == 2, name


def test_setting_a_token_cancels_the_futures_not_started():
    """On a one-process pool busy with a job, the queued job is cancelled by ``set``."""
    import time

    ex = process_pool(1)
    try:
        with cancel_token(ex) as token:
            busy = token.track(ex.submit(time.sleep, 1.0))
            queued = [token.track(ex.submit(time.sleep, 60.0)) for _ in range(3)]
            token.set()
            assert busy.result() is None
            assert all(f.cancelled() for f in queued[1:])
    finally:
        ex.shutdown(wait=False, cancel_futures=True)


def test_a_plain_token_sent_elsewhere_is_never_set():
    """An in-process token pickled to another process cannot be reached: it arrives unset
    (documented: such executors' running jobs end at their own budget)."""
    import pickle

    t = CancelToken()
    t.set()
    assert t.is_set() and not pickle.loads(pickle.dumps(t)).is_set()


class _HoldSpeculative(cf.Executor):
    """Runs chain 0 as submitted and holds every later (speculative) chain until the
    search's token is set (:func:`scale_jobs.after_cancel`); everything else is the wrapped
    executor's (its Dask client or pool flags, so cancel_token sees what it is)."""

    def __init__(self, inner, log_dir):
        self.inner = inner
        self.log_dir = log_dir
        self.submitted = {}

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def submit(self, fn, *args, **kwargs):
        index, token = args[2], args[6]
        if index == 0:
            f = self.inner.submit(fn, *args, **kwargs)
        else:
            log = str(self.log_dir / f"chain-{index}.json")
            f = self.inner.submit(after_cancel, token, log, fn, *args, **kwargs)
        self.submitted[index] = f
        return f

    def shutdown(self, wait=True, *, cancel_futures=False):
        pass


@pytest.mark.parametrize("kind", ["process pool", "dask"])
def test_design_stops_its_speculative_chains(kind, cluster, tmp_path):
    """design() on 2 workers: chain 0 wins, and the speculative chain 1, held until the
    search asks it to stop, stops at its first trial wherever it runs; the answer is the
    serial one, and when design() returns no chain is running any more."""
    import json

    task = load_task(DATA / "scale" / "reach4.task")
    serial = design(task, seed=1, budget=400)
    assert serial.chains == 1 and serial.success
    with get_executor("process" if kind == "process pool" else cluster, 2) as inner:
        ex = _HoldSpeculative(inner, tmp_path)
        result = design(task, seed=1, budget=400, workers=2, executor=ex)
        assert all(f.done() for f in ex.submitted.values())
        if kind == "dask":
            assert not any(inner._client.processing().values())
    assert (result.assembly, result.evaluations, result.penalty) == (
        serial.assembly, serial.evaluations, serial.penalty)
    stopped = json.loads((tmp_path / "chain-1.json").read_text())
    assert stopped == {"message": "interrupted", "evaluations": 2, "index": 1}
