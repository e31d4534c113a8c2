"""``--executor`` on ``modarm design`` and ``modarm ftws``: the same answer wherever it runs
(work is split by seed and block, never by timing)."""

import json
from pathlib import Path

import numpy as np
import pytest

from modarm.cli import main

DATA = Path(__file__).resolve().parents[1] / "data" / "scale"


def _design(tmp_path, name, *extra):
    out = tmp_path / f"{name}.json"
    code = main(["design", str(DATA / "reach4.task"), "--seed", "3", "--budget", "400",
                 "--quiet", "-o", str(out), *extra])
    doc = json.loads(out.read_text())
    return code, doc


def test_design_same_result_in_process_pool_and_dask(tmp_path, cluster):
    code1, one = _design(tmp_path, "one")
    code2, pool = _design(tmp_path, "pool", "--workers", "2")
    code3, dask = _design(tmp_path, "dask", "--executor", cluster)
    assert code1 == code2 == code3
    for other in (pool, dask):
        assert other["assembly"] == one["assembly"]
        assert other["evaluations"] == one["evaluations"]
        assert other["penalty"] == one["penalty"]


def _ftws(tmp_path, name, *extra):
    out = tmp_path / f"{name}.json"
    assert main(["ftws", "template:5dof", "--order", "1", "--plane", "xz", "--grid", "9",
                 "--bounds", "0", "3", "-3", "3", "-o", str(out), *extra]) == 0
    return np.array(json.loads(out.read_text())["fault_tolerant"])


def test_ftws_same_classification_with_an_executor(tmp_path, cluster):
    base = _ftws(tmp_path, "one")
    assert base.any() and not base.all()
    assert np.array_equal(_ftws(tmp_path, "pool", "--workers", "2"), base)
    assert np.array_equal(_ftws(tmp_path, "dask", "--executor", cluster), base)


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("dask.distributed")
    lc = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None)
    try:
        yield lc.scheduler_address.replace("tcp://", "dask://")
    finally:
        lc.close()


class _CountingExecutor:
    """An in-process Executor that counts what is submitted to it."""

    def __init__(self):
        from modarm.scale.executor import InProcessExecutor

        self.inner = InProcessExecutor()
        self.calls = 0

    def submit(self, fn, *a, **k):
        self.calls += 1
        return self.inner.submit(fn, *a, **k)

    def map(self, fn, *its, **k):  # pragma: no cover - map_ordered uses submit
        return self.inner.map(fn, *its, **k)

    def shutdown(self, *a, **k):
        self.inner.shutdown(*a, **k)


def test_check_points_uses_the_executor_for_axisymmetric_chains_too():
    """The symmetric shortcut (Table 3 turns about its first axis) must not drop the executor."""
    from modarm.faults.robots import load_robot
    from modarm.faults.workspace import check_points

    chain = load_robot("template:5dof")
    pts = np.array([[1.0, 0.2, 0.3], [1.5, -0.4, 0.0], [0.5, 0.0, 1.0], [2.5, 0.0, 0.0]])
    ex = _CountingExecutor()
    got = check_points(chain, pts, 1, space="position", rng=0, executor=ex)
    assert ex.calls > 0, "the work did not go to the executor"
    ref = check_points(chain, pts, 1, space="position", rng=0)
    assert np.array_equal(got.fault_tolerant, ref.fault_tolerant)
