"""One execution layer for every parallel part of modarm: a ``concurrent.futures.Executor``.

Parallel code in modarm (annealing chains and restarts, sweeps of design jobs, blocks of
fault tolerant workspace samples, failure sampling) is written against the standard
:class:`concurrent.futures.Executor` interface and gets its executor from here::

    with get_executor(spec, workers) as ex:
        results = map_ordered(fn, items, ex)

``spec`` selects where the work runs:

=========================  ==================================================================
``None`` / ``"local"``     ``workers == 1``: :class:`InProcessExecutor` (runs each call at
                           once, in this process); ``workers > 1``: a
                           :class:`~concurrent.futures.ProcessPoolExecutor` of ``workers``
                           processes (``forkserver`` start method: numba and ``fork`` do not
                           mix well once threads exist).
``"process"``              a process pool even for ``workers == 1``.
``"dask://HOST:PORT"``     a Dask scheduler: ``dask.distributed.Client(HOST:PORT)`` and its
                           ``get_executor()``; ``workers`` is ignored (the cluster decides).
``"dask://local"``         a ``dask.distributed.LocalCluster`` of ``workers`` processes
                           (one thread each) started here and closed on exit.
=========================  ==================================================================

``spec=None`` means ``"local"``. The environment variable ``MODARM_EXECUTOR`` is the default
of the command line's ``--executor`` only (:func:`cli_spec`), never read by library calls, so
that a job running on a worker never sends work back to the cluster by accident. Dask is
an optional extra (``pip install 'modarm[dask]'``) imported only when a ``dask://`` spec is
used. An :class:`~concurrent.futures.Executor` instance is accepted wherever a spec is and is
used as is (and not shut down).

Results never depend on the executor: callers split work by seed and by block (fixed block
sizes, :func:`blocks`, :func:`spawn_seeds`), never by worker count or timing, and
:func:`map_ordered` returns results in input order.

This module imports nothing else of modarm but :mod:`modarm.errors`, so that every layer
may use it.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

import numpy as np

from modarm.errors import ModarmError

T = TypeVar("T")
R = TypeVar("R")

#: environment variable naming the default executor spec
ENV_VAR = "MODARM_EXECUTOR"

#: start method of local process pools (see the module docstring and benchmarks/scale.py)
START_METHOD = "forkserver"

#: the module that local pools' forkserver and ``dask://local`` workers import at start,
#: so that each worker starts warm (:mod:`modarm.scale.preload`; a name, not an import)
PRELOAD = "modarm.scale.preload"


#: Dask settings of the ``dask://local`` cluster modarm starts (measured on 2 cores by
#: benchmarks/scale.py): modarm's jobs are CPU-bound numba code, and on a machine whose
#: every core runs a worker, the worker's statistical profiler (a stack sample every 10 ms,
#: taking the GIL from the job), the 20 ms event-loop tick and the 100-500 ms monitors of
#: the nannies and workers take CPU from the jobs themselves. The profile page of the
#: dashboard is lost; everything else works as with Dask's defaults. A cluster started by
#: hand can be given the same settings (README, "Running on a cluster").
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


class ExecutorSpecError(ModarmError, ValueError):
    """An executor spec (``--executor`` or ``MODARM_EXECUTOR``) that modarm cannot use."""


class InProcessExecutor(cf.Executor):
    """An Executor that runs each submitted call at once, in the calling thread.

    ``submit`` returns an already finished :class:`concurrent.futures.Future` holding the
    result or the exception, so code written for a pool runs unchanged (and debuggably)
    with ``--workers 1``. ``KeyboardInterrupt`` and ``SystemExit`` are not captured.
    """

    def __init__(self) -> None:
        self._shutdown = False
        self._lock = threading.Lock()

    def submit(self, fn: Callable[..., R], /, *args: Any, **kwargs: Any) -> cf.Future:
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot schedule new futures after shutdown")
        future: cf.Future = cf.Future()
        future.set_running_or_notify_cancel()
        try:
            result = fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 (the job's failure belongs to its future)
            future.set_exception(exc)
        else:
            future.set_result(result)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._shutdown = True


def cli_spec(value: str | None) -> str | None:
    """A command's ``--executor`` value, defaulting to ``$MODARM_EXECUTOR`` (None if unset).

    A malformed value of the variable is refused here, naming the variable (a user who gave
    no ``--executor`` would not look for the cause elsewhere).
    """
    if value:
        return value
    env = os.environ.get(ENV_VAR) or None
    if env is not None:
        try:
            check_spec(env)
        except ExecutorSpecError as exc:
            raise ExecutorSpecError(f"${ENV_VAR}: {exc}") from None
    return env


def resolve_spec(spec: str | None) -> str:
    """The spec a value stands for: ``"local"`` for None or empty, else the stripped text."""
    return (spec or "local").strip()


def _check_workers(workers: int) -> int:
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ExecutorSpecError(f"workers: expected an integer >= 1, got {workers!r}")
    return int(workers)


def check_spec(spec: str | cf.Executor | None, workers: int = 1) -> None:
    """Raise :class:`ExecutorSpecError` for a spec or worker count :func:`get_executor`
    would refuse, without starting or connecting to anything."""
    if isinstance(spec, cf.Executor):
        return
    _check_workers(workers)
    spec = resolve_spec(spec)
    if spec in ("local", "process"):
        return
    if spec.startswith("dask://"):
        _dask_address(spec)
        return
    raise ExecutorSpecError(
        f"executor: expected 'local', 'process', 'dask://HOST:PORT' or 'dask://local', "
        f"got {spec!r}")


def _dask_address(spec: str) -> str:
    """``"local"`` or ``"HOST:PORT"`` of a ``dask://`` spec (PORT a number 1-65535)."""
    address = spec[len("dask://"):]
    if address == "local":
        return address
    _host_port(address, spec)
    return address


def _host_port(address: str, spec: str) -> tuple[str, int]:
    """(HOST, PORT) of ``HOST:PORT`` (``[IPv6]:PORT`` too), else a one-line error."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ExecutorSpecError(
            f"executor {spec!r}: expected dask://HOST:PORT (PORT a number 1-65535) "
            "or dask://local")
    return host.strip("[]"), int(port)


def _probe_scheduler(address: str, spec: str) -> None:
    """Fail at once, in one line, when nothing listens at ``HOST:PORT``.

    ``dask.distributed.Client`` retries a refused connection until its timeout; a plain TCP
    connect tells a refused port or an unknown host straight away.
    """
    import socket

    try:
        socket.create_connection(_host_port(address, spec), timeout=10).close()
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise ExecutorSpecError(
            f"executor {spec!r}: cannot reach the Dask scheduler ({reason})") from None


def _import_distributed():
    try:
        import dask.distributed as distributed  # noqa: PLR0402 (fails if the extra is missing)
    except ImportError:
        raise ExecutorSpecError(
            "a dask:// executor needs Dask: pip install 'modarm[dask]'") from None
    return distributed


def process_pool(workers: int) -> cf.ProcessPoolExecutor:
    """A process pool of ``workers`` processes with modarm's start method.

    The workers ignore SIGINT (the pool's owner stops them) and die with the process that
    made the pool, even when it is killed (SIGKILL): see :func:`worker_start`. They share
    the pool's cancellation flags (:func:`cancel_token`).
    """
    ctx = multiprocessing.get_context(START_METHOD)
    if START_METHOD == "forkserver":
        ctx.set_forkserver_preload([PRELOAD])
        _start_forkserver()
    flags = ctx.RawArray("b", POOL_TOKENS)
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                  initializer=worker_start, initargs=(os.getpid(), flags))
    pool._modarm_flags = flags
    pool._modarm_next = 0
    return pool


# ---------------------------------------------------------------------------------------------
# cancelling jobs that already run: a token they poll, set through the executor

#: cancellation flags of a local process pool (tokens in use at once, reused in turn)
POOL_TOKENS = 64
#: the flags of the pool this worker process belongs to (set by :func:`worker_start`)
_POOL_FLAGS = None
#: how often a Dask job asks the scheduler whether its token is set, seconds
DASK_POLL = 0.25


class CancelToken:
    """A flag a running job polls (``is_set()``) to end early; its submitter sets it.

    The base class is an in-process flag (the calling thread, or threads of a thread pool).
    :func:`cancel_token` gives the kind that reaches the executor's workers: shared memory
    for a local process pool of :func:`process_pool`, a ``distributed.Event`` for a Dask
    cluster (a remote one too). Setting a token also cancels the futures not yet started
    that were submitted with it (:meth:`track`); on Dask, where a future cannot tell whether
    its call runs already (cancelling would drop a running call's result, not stop it),
    every call sees the event instead, a pending one at its start.
    """

    def __init__(self) -> None:
        self._event = threading.Event()
        self._futures: list = []

    def is_set(self) -> bool:
        return self._event.is_set()

    def _raise_flag(self) -> None:
        self._event.set()

    def set(self) -> None:
        """Ask the jobs to stop: pending futures are cancelled, running ones see the flag."""
        for f in self._futures:
            f.cancel()
        self._raise_flag()

    def track(self, future) -> cf.Future:
        """Remember a future submitted with this token (cancelled by :meth:`set`)."""
        self._futures.append(future)
        return future

    def close(self) -> None:
        """Release what the token holds (called when its :func:`cancel_token` ends)."""
        self._futures = []

    def __getstate__(self):
        # a plain in-process token sent to another process cannot be reached there: it
        # arrives as a token that is never set (the job then ends at its own budget)
        return {}

    def __setstate__(self, state):
        self.__init__()


class _PoolToken(CancelToken):
    """A token of a local process pool: one byte of the flags its workers share."""

    def __init__(self, flags, slot: int) -> None:
        super().__init__()
        self._flags = flags
        self.slot = slot

    def is_set(self) -> bool:
        flags = self._flags if self._flags is not None else _POOL_FLAGS
        return bool(flags is not None and flags[self.slot])

    def _raise_flag(self) -> None:
        self._flags[self.slot] = 1

    def __getstate__(self):
        return {"slot": self.slot}

    def __setstate__(self, state):
        CancelToken.__init__(self)
        self._flags = None  # the worker's own mapping of the pool's flags
        self.slot = state["slot"]


class _DaskToken(CancelToken):
    """A token of a Dask cluster: a ``distributed.Event`` of a unique name, which a job
    asks the scheduler about at most every :data:`DASK_POLL` seconds."""

    def __init__(self, name: str, client=None) -> None:
        super().__init__()
        self.name = name
        self._client = client
        self._seen = False
        self._last = -math.inf

    def _dask_event(self):
        from distributed import Event

        return Event(self.name, client=self._client) if self._client else Event(self.name)

    def is_set(self) -> bool:
        if self._seen:
            return True
        now = time.monotonic()
        if now - self._last < DASK_POLL:
            return False
        self._last = now
        try:
            self._seen = bool(self._dask_event().is_set())
        except Exception:  # noqa: BLE001 - no scheduler to ask: run on, to the job's budget
            return False
        return self._seen

    def _raise_flag(self) -> None:
        self._seen = True
        with contextlib.suppress(Exception):
            self._dask_event().set()

    def set(self) -> None:
        """Set the event (futures are not cancelled: see the class docstring)."""
        self._raise_flag()

    def close(self) -> None:
        super().close()
        with contextlib.suppress(Exception):
            self._dask_event().clear()  # the scheduler forgets a cleared event

    def __getstate__(self):
        return {"name": self.name}

    def __setstate__(self, state):
        self.__init__(state["name"])


@contextlib.contextmanager
def cancel_token(executor: cf.Executor | None) -> Iterator[CancelToken]:
    """A :class:`CancelToken` that jobs on ``executor`` can poll, released on exit.

    In-process and thread executors get an in-process flag, :func:`process_pool` pools a
    flag their workers share, Dask executors a ``distributed.Event`` (so that a remote
    cluster's jobs see it too). Any other executor gets an in-process flag, which its jobs
    in other processes never see set: they run to their own end (their pending futures
    are still cancelled).
    """
    client = getattr(executor, "_client", None)
    flags = getattr(executor, "_modarm_flags", None)
    if client is not None:
        import uuid

        token: CancelToken = _DaskToken(f"modarm-cancel-{uuid.uuid4().hex}", client)
    elif flags is not None:
        slot = executor._modarm_next % POOL_TOKENS
        executor._modarm_next += 1
        flags[slot] = 0
        token = _PoolToken(flags, slot)
    else:
        token = CancelToken()
    try:
        yield token
    finally:
        token.close()


# ---------------------------------------------------------------------------------------------
# workers die with their parent: no process is left behind when modarm is killed

#: environment variables by which the forkserver learns whom to watch (set only while it
#: starts): the pid of the modarm process, and "1" when it may also ask the kernel to kill
#: it with that process (started from the main thread, which lives as long as the process)
WATCH_PID_VAR = "MODARM_WATCH_PID"
WATCH_DEATHSIG_VAR = "MODARM_WATCH_DEATHSIG"
#: how often a watch thread looks whether the watched process still lives, seconds
WATCH_INTERVAL = 0.25


def _start_forkserver() -> None:
    """Start multiprocessing's forkserver now, telling it (by its environment) to die with
    this process; a forkserver already running is left as it is."""
    from multiprocessing import forkserver

    env = {WATCH_PID_VAR: str(os.getpid()),
           WATCH_DEATHSIG_VAR: "1" if threading.current_thread() is threading.main_thread()
           else "0"}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        forkserver.ensure_running()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _start_time(pid: int) -> bytes | None:
    """The kernel's start time of process ``pid`` (Linux ``/proc``), None if unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            data = f.read()
    except OSError:
        return None
    fields = data[data.rfind(b")") + 2:].split()
    return fields[19] if len(fields) > 19 else None


def process_alive(pid: int, start: bytes | None = None) -> bool:
    """Whether process ``pid`` runs (a zombie does not; with ``start``, it is the same
    process, not a later one that got its pid)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            data = f.read()
    except FileNotFoundError:
        return False
    except OSError:  # no /proc here: ask the kernel
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True
    fields = data[data.rfind(b")") + 2:].split()
    if not fields or fields[0] in (b"Z", b"X"):
        return False
    return start is None or len(fields) <= 19 or fields[19] == start


def _die_with_parent_thread() -> bool:
    """Linux: ask the kernel to SIGKILL this process when the thread that forked it ends."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(1, int(signal.SIGKILL), 0, 0, 0) == 0  # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001 - the watch thread still covers it
        return False


def watch_process(pid: int, interval: float = WATCH_INTERVAL) -> threading.Thread | None:
    """End this process (``os._exit``) as soon as process ``pid`` is gone.

    A daemon thread looks every ``interval`` seconds; None if ``pid`` is this process.
    """
    pid = int(pid)
    if pid == os.getpid():
        return None
    start = _start_time(pid)
    if not process_alive(pid, start):
        os._exit(0)

    def watch():
        while process_alive(pid, start):
            time.sleep(interval)
        os._exit(0)

    t = threading.Thread(target=watch, name=f"modarm-watch-{pid}", daemon=True)
    t.start()
    return t


def worker_start(parent_pid: int, flags=None) -> None:
    """Initializer of modarm's pool workers: ignore SIGINT, die with the pool's owner, and
    keep the pool's cancellation ``flags`` (:func:`cancel_token`).

    The worker's parent is the forkserver, which dies with the owner (see
    :func:`forkserver_watch`); the kernel kills the worker with it, and a thread watching
    the owner covers every other case.
    """
    global _POOL_FLAGS
    _POOL_FLAGS = flags
    try:
        from modarm import _signals

        _signals.ignore_in_worker()
        _die_with_parent_thread()
        watch_process(parent_pid)
    except Exception:  # noqa: BLE001, S110 - a worker that cannot watch still works
        pass


def forkserver_watch() -> None:
    """In the forkserver (its preload imports this): die with the modarm process that
    started it, by the kernel when it was started from that process's main thread, and
    by a watch thread in every case."""
    pid = os.environ.get(WATCH_PID_VAR, "")
    if not pid.isdigit() or int(pid) != os.getppid():
        return
    if os.environ.get(WATCH_DEATHSIG_VAR) == "1":
        _die_with_parent_thread()
    watch_process(int(pid))


@contextlib.contextmanager
def get_executor(spec: str | cf.Executor | None = None,
                 workers: int = 1) -> Iterator[cf.Executor]:
    """An executor for ``spec`` and ``workers``, shut down when the ``with`` block ends.

    Parameters
    ----------
    spec : str, Executor or None
        ``None``/``"local"``, ``"process"``, ``"dask://HOST:PORT"``, ``"dask://local"``
        (module docstring), or an Executor used as is (not shut down here). ``None``:
        ``"local"`` (the environment is not read here; see :func:`cli_spec`).
    workers : int
        Local parallelism: processes of a local pool or of a ``dask://local`` cluster.

    Yields
    ------
    concurrent.futures.Executor

    Raises
    ------
    ExecutorSpecError
        Unknown spec, ``workers < 1``, or Dask asked for but not installed.
    """
    if isinstance(spec, cf.Executor):
        yield spec
        return
    workers = _check_workers(workers)
    spec = resolve_spec(spec)
    if spec == "local" or spec == "process":
        if workers == 1 and spec == "local":
            ex: cf.Executor = InProcessExecutor()
        else:
            ex = process_pool(workers)
        try:
            yield ex
        except BaseException:
            # interrupted or failed: do not wait for running calls to finish
            stop_now(ex)
            raise
        ex.shutdown(wait=True, cancel_futures=True)
        return
    if spec.startswith("dask://"):
        address = _dask_address(spec)
        distributed = _import_distributed()
        if address != "local":
            _probe_scheduler(address, spec)
        cluster = None
        try:
            if address == "local":
                import dask

                # the nannies hand this configuration to the worker processes they start
                with dask.config.set(LOCAL_CLUSTER_CONFIG):
                    cluster = distributed.LocalCluster(
                        n_workers=workers, threads_per_worker=1, processes=True,
                        dashboard_address=":0", preload=[PRELOAD])
                client = distributed.Client(cluster)
            else:
                client = distributed.Client(address, timeout="10s")
        except (OSError, ValueError, TypeError) as exc:
            if cluster is not None:
                cluster.close()
            raise ExecutorSpecError(
                f"executor {spec!r}: cannot reach the Dask scheduler ({exc})") from None
        try:
            _check_workers_versions(client, spec)
        except BaseException:
            client.close()
            if cluster is not None:
                cluster.close()
            raise
        # pure=False: a retried call must run again, not return the cached (failed) result
        ex = client.get_executor(pure=False)
        try:
            yield ex
        finally:
            with contextlib.suppress(Exception):
                ex.shutdown(wait=False)
            client.close()
            if cluster is not None:
                cluster.close()
        return
    check_spec(spec)  # raises: the spec is unknown


def _worker_modarm_version() -> str:
    """Run on a Dask worker: the modarm version it imports."""
    from modarm._version import __version__

    return __version__


def _check_workers_versions(client, spec: str) -> None:
    """Every connected Dask worker imports this modarm version (else a one-line error)."""
    from modarm._version import __version__

    # errors come back as values: a worker without modarm cannot even unpickle the probe,
    # and Dask then re-raises a bare Exception holding the worker's ImportError text
    versions = client.run(_worker_modarm_version, on_error="return")
    broken = {w: v for w, v in versions.items() if isinstance(v, BaseException)}
    if broken:
        w, exc = min(broken.items())
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ExecutorSpecError(
            f"executor {spec!r}: Dask worker {w} cannot import modarm ({text}); install "
            f"modarm=={__version__} with the dask extra on every worker")
    wrong = {w: v for w, v in versions.items() if v != __version__}
    if wrong:
        w, v = min(wrong.items())
        raise ExecutorSpecError(
            f"executor {spec!r}: worker {w} runs modarm {v}, this is modarm {__version__}; "
            "install the same version on every worker")


def stop_now(ex: cf.Executor) -> None:
    """Shut ``ex`` down without waiting; a local pool's processes are terminated.

    For a Ctrl-C: what still runs is of no use. A Dask executor's pending calls are
    cancelled (the cluster itself is left to its owner).
    """
    processes = getattr(ex, "_processes", None) or {}
    with contextlib.suppress(Exception):
        ex.shutdown(wait=False, cancel_futures=True)
    for proc in list(processes.values()):
        with contextlib.suppress(Exception):
            proc.terminate()




def dask_threads(executor: cf.Executor) -> int | None:
    """Worker threads of a Dask executor's cluster now (0 if the scheduler cannot tell);
    None for an executor that is not Dask's."""
    client = getattr(executor, "_client", None)
    if client is None:
        return None
    try:
        return int(sum(client.nthreads().values()))
    except Exception:  # noqa: BLE001 (a scheduler that cannot answer now: no worker known)
        return 0


def executor_slots(executor: cf.Executor) -> int:
    """How many calls ``executor`` runs at once (1 when it cannot tell).

    In-process: 1; process pool: its worker count; Dask: the cluster's threads now.
    """
    if isinstance(executor, InProcessExecutor):
        return 1
    n = getattr(executor, "_max_workers", None)
    if isinstance(n, int) and n > 0:
        return n
    return max(1, dask_threads(executor) or 0)


def map_ordered(fn: Callable[[T], R], items: Iterable[T],
                executor: cf.Executor | None = None) -> list[R]:
    """``[fn(x) for x in items]`` computed on ``executor``, in input order.

    The order of the result is the order of ``items`` whatever order the calls finish in.
    If a call raises, the calls not yet started are cancelled and the exception of the
    first failing item (in input order) is raised.

    Parameters
    ----------
    fn : callable
        Picklable (module-level) when ``executor`` runs in other processes.
    items : iterable
        One call per item.
    executor : Executor or None
        ``None`` runs in this process.

    Returns
    -------
    list
        ``fn(item)`` for each item, in input order.
    """
    items = list(items)
    if executor is None:
        return [fn(x) for x in items]
    futures = [executor.submit(fn, x) for x in items]
    try:
        return [f.result() for f in futures]
    finally:
        for f in futures:
            f.cancel()


def blocks(n: int, block_size: int) -> list[slice]:
    """Split ``range(n)`` into consecutive slices of ``block_size`` (the last may be short).

    The split depends on ``n`` and ``block_size`` only, never on the number of workers, so
    that results stay identical whatever executor runs the blocks.

    Returns
    -------
    list of slice
        ``[slice(0, b), slice(b, 2b), ...]``; empty for ``n == 0``.
    """
    if block_size < 1:
        raise ValueError(f"block_size must be >= 1, got {block_size}")
    return [slice(i, min(i + block_size, n)) for i in range(0, n, block_size)]


def split_blocks(array: np.ndarray, block_size: int) -> list[np.ndarray]:
    """``array`` cut along its first axis into blocks of :func:`blocks`.

    Parameters
    ----------
    array : ndarray, shape (N, ...)
    block_size : int

    Returns
    -------
    list of ndarray, shapes (<= block_size, ...)
        Views of ``array``; ``np.concatenate`` of them gives ``array`` back.
    """
    array = np.asarray(array)
    return [array[s] for s in blocks(len(array), block_size)]


def spawn_seeds(seed: int | np.random.SeedSequence | None,
                n: int) -> list[np.random.SeedSequence]:
    """``n`` independent child seeds of ``seed`` (one per block or per chain).

    ``np.random.default_rng(child)`` in block ``i`` then draws the same numbers whatever
    process runs it and whatever the number of workers.
    """
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return ss.spawn(n)
