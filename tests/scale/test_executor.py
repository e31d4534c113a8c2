"""The execution layer: executors by spec, ordered maps, blocks and seeds."""

from __future__ import annotations

import concurrent.futures as cf
import sys

import numpy as np
import pytest
import scale_jobs

from modarm.errors import ModarmError
from modarm.scale import executor as sx


def test_in_process_executor_runs_at_once_and_keeps_exceptions():
    with sx.get_executor(None, 1) as ex:
        assert isinstance(ex, sx.InProcessExecutor)
        f = ex.submit(pow, 2, 10)
        assert f.done() and f.result() == 1024
        g = ex.submit(scale_jobs.fail_on_two, 2)
        assert g.done() and isinstance(g.exception(), ValueError)
    with pytest.raises(RuntimeError):
        ex.submit(pow, 2, 3)


def test_process_pool_for_workers_above_one():
    with sx.get_executor("local", 2) as ex:
        assert isinstance(ex, cf.ProcessPoolExecutor)
        assert sx.executor_slots(ex) == 2
        # later items finish first; the result is still in input order
        assert sx.map_ordered(scale_jobs.sleepy_identity, [0, 1, 2, 3], ex) == [0, 1, 2, 3]


def test_map_ordered_raises_the_first_failing_item():
    with pytest.raises(ValueError, match="two"):
        sx.map_ordered(scale_jobs.fail_on_two, [0, 1, 2, 3], sx.InProcessExecutor())
    assert sx.map_ordered(scale_jobs.fail_on_two, [5, 1], None) == [5, 1]


def test_blocks_do_not_depend_on_workers_and_map_back():
    x = np.random.default_rng(0).normal(size=(103, 3))
    parts = sx.split_blocks(x, 10)
    assert [len(p) for p in parts] == [10] * 10 + [3]
    np.testing.assert_array_equal(np.concatenate(parts), x)
    assert sx.blocks(0, 4) == []
    with pytest.raises(ValueError):
        sx.blocks(5, 0)
    ref = np.linalg.norm(x, axis=1)
    serial = np.concatenate(sx.map_ordered(scale_jobs.block_norms, parts, None))
    with sx.get_executor("process", 2) as ex:
        pooled = np.concatenate(sx.map_ordered(scale_jobs.block_norms, parts, ex))
    np.testing.assert_array_equal(serial, ref)
    np.testing.assert_array_equal(pooled, ref)


def test_spawn_seeds_are_reproducible_and_distinct():
    a = [np.random.default_rng(s).integers(1 << 30) for s in sx.spawn_seeds(7, 4)]
    b = [np.random.default_rng(s).integers(1 << 30) for s in sx.spawn_seeds(7, 4)]
    assert a == b and len(set(a)) == 4


def test_an_executor_instance_is_used_as_is_and_not_shut_down():
    mine = sx.InProcessExecutor()
    with sx.get_executor(mine, 5) as ex:
        assert ex is mine
    assert mine.submit(pow, 3, 2).result() == 9


@pytest.mark.parametrize("spec", ["bogus", "dask://", "tcp://host:1", "dask://127.0.0.1",
                                  "dask://127.0.0.1:abc", "dask://127.0.0.1:8786/",
                                  "dask://host:0", "dask://:8786"])
def test_bad_specs_are_one_line_errors(spec):
    with pytest.raises(sx.ExecutorSpecError, match="executor"), sx.get_executor(spec, 1):
        pass


def test_bad_worker_count():
    with pytest.raises(ModarmError, match="workers"), sx.get_executor(None, 0):
        pass


def test_environment_variable_is_the_command_line_default_only(monkeypatch, tmp_path, capsys):
    from modarm.cli import main

    monkeypatch.setenv(sx.ENV_VAR, "dask://h:1")
    assert sx.cli_spec(None) == "dask://h:1" and sx.cli_spec("process") == "process"
    with sx.get_executor(None, 1) as ex:  # library calls do not read the environment
        assert isinstance(ex, sx.InProcessExecutor)
    # a malformed value is refused with the variable's name, before anything is written
    monkeypatch.setenv(sx.ENV_VAR, "nonsense")
    task = scale_jobs.TASKS[0]
    out = tmp_path / "sweep"
    assert main(["sweep", str(task), "--seeds", "1", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"${sx.ENV_VAR}: executor: expected" in err and "'nonsense'" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()
    monkeypatch.delenv(sx.ENV_VAR)
    assert sx.cli_spec(None) is None


def test_missing_dask_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails
    msg = r"pip install 'modarm\[dask\]'"
    with pytest.raises(sx.ExecutorSpecError, match=msg), sx.get_executor("dask://h:1", 1):
        pass


def test_an_unreachable_scheduler_is_one_line_at_once_and_writes_nothing(tmp_path, capsys,
                                                                         monkeypatch):
    distributed = pytest.importorskip("dask.distributed")
    import socket

    from modarm.cli import main

    def no_client(*a, **k):  # the Client retries a refused port for its whole timeout
        raise AssertionError("a refused port must be reported before a Client is made")

    monkeypatch.setattr(distributed, "Client", no_client)
    with socket.socket() as s:  # a port nothing listens on once this socket is closed
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "sweep"
    rc = main(["sweep", str(scale_jobs.TASKS[0]), "--seeds", "1", "--executor",
               f"dask://127.0.0.1:{port}", "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "cannot reach the Dask scheduler" in err[0]
    assert not out.exists()


class _FakeClient:
    def __init__(self, answers):
        self.answers = answers

    def run(self, fn, on_error="raise"):
        assert on_error == "return"
        return self.answers


def test_a_worker_without_modarm_is_a_one_line_error():
    from modarm._version import __version__

    # what Dask returns for a worker that cannot unpickle the probe (no modarm there)
    client = _FakeClient({"tcp://a:1": __version__,
                          "tcp://b:2": Exception("ModuleNotFoundError(\"No module named "
                                                 "'modarm.scale'\")")})
    with pytest.raises(sx.ExecutorSpecError,
                       match=r"worker tcp://b:2 cannot import modarm \(ModuleNotFoundError"):
        sx._check_workers_versions(client, "dask://h:1")
    sx._check_workers_versions(_FakeClient({"tcp://a:1": __version__}), "dask://h:1")
