"""Signals and processes (issue 11): SIGKILL of the main process leaves no worker, no
forkserver, no tracker behind after 5 s; SIGINT at any moment ends with exit 130, one line,
no traceback, and a valid result file or none (the best so far once an evaluation finished).

Every wait is for a condition (a progress line, a worker process, a cache file) with a
generous deadline, never a fixed sleep: a busy CI machine only makes them slower.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from hardening_helpers import FIG4, UNREACHABLE, child_env, modarm_cmd

psutil = pytest.importorskip("psutil")

SCALE_TASK = Path(__file__).resolve().parents[1] / "data" / "scale" / "reach4.task"

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="process and signal tests use Linux semantics")


class Child:
    """A ``modarm`` child process whose stderr is read line by line as it comes."""

    def __init__(self, args, cwd, *, ignore_sigint=False, new_session=False, **env):
        def preexec():
            if ignore_sigint:  # what '&' in a non-interactive shell does to its job
                signal.signal(signal.SIGINT, signal.SIG_IGN)

        self.proc = subprocess.Popen(
            modarm_cmd() + [str(a) for a in args], cwd=cwd, env=child_env(**env),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=preexec, start_new_session=new_session)  # noqa: PLW1509
        self.err: list[str] = []
        self.out: list[str] = []
        self._threads = [threading.Thread(target=self._read, args=(s, b), daemon=True)
                         for s, b in ((self.proc.stderr, self.err),
                                      (self.proc.stdout, self.out))]
        for t in self._threads:
            t.start()

    @staticmethod
    def _read(stream, buf):
        for line in stream:
            buf.append(line)

    def wait_for(self, predicate, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            if self.proc.poll() is not None:
                raise AssertionError(f"the child ended ({self.proc.returncode}) before "
                                     f"{what}: {''.join(self.err)}")
            if time.monotonic() > deadline:
                raise AssertionError(f"no {what} within {timeout} s: {''.join(self.err)}")
            time.sleep(0.05)

    def finish(self, timeout: float) -> int:
        rc = self.proc.wait(timeout=timeout)
        for t in self._threads:
            t.join(timeout=10)
        return rc

    def descendants(self):
        try:
            return psutil.Process(self.proc.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            return []


def _maps_numpy(pid: int) -> bool:
    """The process has begun to load numpy (its extension module is mapped)."""
    try:
        with open(f"/proc/{pid}/maps") as f:
            return "numpy" in f.read()
    except OSError:
        return False


def _running(procs):
    alive = []
    for p in procs:
        with contextlib.suppress(psutil.NoSuchProcess):
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                alive.append(p)
    return alive


def _workers(child, n):
    """At least ``n`` pool workers (the forkserver's children) are running."""
    procs = child.descendants()
    forkservers = [p for p in procs if "forkserver" in " ".join(p.cmdline())]
    kids = [p for p in procs if p.ppid() in {f.pid for f in forkservers}]
    return len(kids) >= n


@pytest.mark.parametrize("args", [
    ["sweep", SCALE_TASK, "--seeds", "1-8", "--budget", "20000", "--workers", "2", "-o",
     "runs"],
    ["design", UNREACHABLE, "--seed", "1", "--budget", "100000", "--workers", "2", "-o",
     "d.json"],
    # ftws runs its sweep on threads in one process unless an executor is asked for
    ["ftws", "template:5dof", "--executor", "process", "--workers", "2", "--grid", "151",
     "-o", "f.json"],
], ids=["sweep", "design", "ftws"])
def test_sigkill_of_the_main_process_leaves_no_process_after_5_s(tmp_path, args):
    child = Child(args, tmp_path)
    try:
        child.wait_for(lambda: _workers(child, 2), 120, "two pool workers")
        procs = child.descendants()  # pool workers, forkserver, resource tracker
        assert len(procs) >= 3
        child.proc.send_signal(signal.SIGKILL)
        child.finish(30)
        deadline = time.monotonic() + 5.0
        while _running(procs) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = _running(procs)
        assert not left, [(p.pid, " ".join(p.cmdline())[:80]) for p in left]
    finally:
        for p in child.descendants():
            with contextlib.suppress(psutil.Error):
                p.kill()
        if child.proc.poll() is None:
            child.proc.kill()


def _check_interrupted(child, rc, result: Path | None):
    err = "".join(child.err)
    assert rc == 130, err
    assert "Traceback" not in err and "Exception ignored" not in err, err
    last = [line for line in err.splitlines() if line.strip()][-1]
    assert last.endswith("interrupted"), err
    if result is not None and result.exists():  # a valid file or none
        doc = json.loads(result.read_text())
        assert doc["success"] is False and doc["stop_reason"] == "interrupted"
        return doc
    return None


@pytest.mark.parametrize("ignored", [False, True], ids=["default", "inherited-ignored"])
def test_sigint_at_half_a_second(tmp_path, ignored):
    """Ctrl-C 0.5 s after the start (importing, or starting the search): exit 130. With
    SIGINT inherited as ignored (a job started with '&' by a script) too: never swallowed."""
    t0 = time.monotonic()
    child = Child(["design", FIG4, "--seed", "1", "-o", "d.json"], tmp_path,
                  ignore_sigint=ignored)
    try:
        # 0.5 s, and not before Python's own start-up is over (a loaded machine can take
        # longer): once numpy is being loaded, modarm's code runs and owns SIGINT
        child.wait_for(lambda: _maps_numpy(child.proc.pid), 120, "numpy being loaded")
        time.sleep(max(0.0, 0.5 - (time.monotonic() - t0)))
        child.proc.send_signal(signal.SIGINT)
        rc = child.finish(120)
    finally:
        if child.proc.poll() is None:
            child.proc.kill()
    _check_interrupted(child, rc, tmp_path / "d.json")


def test_sigint_during_the_first_numba_compile(tmp_path):
    """An empty numba cache: the kernels compile first. Ctrl-C once the first one is cached
    (so, while the next ones compile) ends the run at once, exit 130, no file (no evaluation
    finished)."""
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    child = Child(["design", FIG4, "--seed", "1", "-o", "d.json"], tmp_path,
                  NUMBA_CACHE_DIR=cache)
    try:
        child.wait_for(lambda: any(p.is_file() for p in cache.rglob("*")), 300,
                       "a compiled kernel in the cache")
        assert not any("evaluations" in line for line in child.err)  # still compiling
        child.proc.send_signal(signal.SIGINT)
        rc = child.finish(120)
    finally:
        if child.proc.poll() is None:
            child.proc.kill()
    _check_interrupted(child, rc, tmp_path / "d.json")


@pytest.mark.parametrize("ignored", [False, True], ids=["default", "inherited-ignored"])
def test_sigint_during_the_search_writes_the_best_so_far(tmp_path, ignored):
    child = Child(["design", UNREACHABLE, "--seed", "1", "--budget", "100000", "-o", "d.json"],
                  tmp_path, ignore_sigint=ignored)
    try:
        child.wait_for(lambda: any(line.startswith("evaluations") for line in child.err), 300,
                       "a progress line")
        child.proc.send_signal(signal.SIGINT)
        rc = child.finish(120)
    finally:
        if child.proc.poll() is None:
            child.proc.kill()
    doc = _check_interrupted(child, rc, tmp_path / "d.json")
    assert doc is not None and doc["evaluations"] >= 1 and len(doc["postures"]) == 8


def test_ctrl_c_in_a_terminal_stops_a_2_worker_design_cleanly(tmp_path):
    """A terminal's Ctrl-C goes to the whole process group: the workers ignore it (no
    worker traceback), the main process stops them and writes the best design so far."""
    child = Child(["design", UNREACHABLE, "--seed", "1", "--budget", "100000", "--workers",
                   "2", "-o", "d.json"], tmp_path, new_session=True)
    procs = []
    try:
        def busy_workers():
            if not _workers(child, 2):
                return False
            procs[:] = child.descendants()
            kids = [p for p in procs if "forkserver" in " ".join(p.cmdline())]
            return sum(p.cpu_times().user > 1.0 for p in kids) >= 2  # both evaluating
        child.wait_for(busy_workers, 300, "two busy pool workers")
        os.killpg(child.proc.pid, signal.SIGINT)
        rc = child.finish(120)
        deadline = time.monotonic() + 5.0
        while _running(procs) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _running(procs)
    finally:
        for p in procs:
            with contextlib.suppress(psutil.Error):
                p.kill()
        if child.proc.poll() is None:
            child.proc.kill()
    doc = _check_interrupted(child, rc, tmp_path / "d.json")
    assert doc is not None and doc["evaluations"] >= 1


def test_sigint_during_a_write_is_held_until_the_file_is_whole(tmp_path, monkeypatch):
    """A Ctrl-C that arrives while a result is being written: the file is completed and
    renamed, then the KeyboardInterrupt comes (never a half file, never a lost Ctrl-C)."""
    from modarm import _io

    real_fsync = os.fsync
    calls = []

    def fsync_then_ctrl_c(fd):
        real_fsync(fd)
        calls.append(fd)
        os.kill(os.getpid(), signal.SIGINT)  # arrives now, in the middle of the write
        time.sleep(0.01)

    monkeypatch.setattr(_io.os, "fsync", fsync_then_ctrl_c)
    path = tmp_path / "r.json"
    text = '{"schema": "modarm.design/1", "x": "' + "y" * 100000 + '"}\n'
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            _io.write_text_atomic(path, text)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert calls and path.read_text() == text
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary file left
