"""Run a benchmark's measurement against another source tree of modarm in the same run.

``--baseline DIR`` names a checkout of the previous code (for example
``git worktree add /tmp/modarm-base <commit>`` or ``git archive <commit> | tar -x -C DIR``);
the benchmark then runs the same measurement in a child process with ``DIR/src`` first on
``PYTHONPATH`` (and once with this tree's ``src``), alternating, and prints ratios. Children
report their answers as one JSON line each, so only public modarm calls are used and any
recent commit serves as a baseline.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
THIS_SRC = HERE.parent / "src"


def child_env(tree: str | os.PathLike | None) -> dict:
    """The environment of a child running ``tree``'s modarm (None: this tree's)."""
    src = Path(tree).resolve() / "src" if tree else THIS_SRC
    if not (src / "modarm" / "__init__.py").exists():
        raise SystemExit(f"{src}: no modarm package (expected DIR/src/modarm)")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(src), str(HERE)] + [p for p in [env.get("PYTHONPATH")] if p])
    return env


def run_child(script: str, args: list[str], tree=None) -> list[dict]:
    """Run ``python script --child args...`` on ``tree``'s modarm; its JSON lines."""
    r = subprocess.run([sys.executable, script, "--child", *args], env=child_env(tree),
                       capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise SystemExit(f"{script} child on {tree or 'this tree'} failed:\n{r.stderr[-2000:]}")
    return [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]


def emit(**record) -> None:
    """A child's answer: one JSON line on stdout."""
    print(json.dumps(record), flush=True)


class Clock:
    """Wall and CPU (user + system) time of a block, in seconds; the CPU time includes child
    processes that ended inside the block (a process pool's workers)."""

    def __enter__(self):
        self.w0 = time.perf_counter()
        self.c0 = _cpu()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.w0
        self.cpu = _cpu() - self.c0


def _cpu() -> float:
    t = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        r = resource.getrusage(who)
        t += r.ru_utime + r.ru_stime
    return t


def modarm_origin() -> str:
    """Where the running modarm comes from (for the report)."""
    import modarm

    return str(Path(modarm.__file__).resolve().parents[1])
