"""The design kernels free every array they allocate. Many of them run without numba's
reference counting (``_nrt=False``: an array argument would otherwise cost an atomic
increment and decrement per call); a mistake there (an array returned into such a kernel,
or allocated in one) leaks or frees early. numba's allocation statistics
(``NUMBA_NRT_STATS=1``, in a child process) show it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

CHILD = r"""
import gc, json, sys
sys.path.insert(0, sys.argv[2])
from numba.core.runtime import rtsys
from modarm.design.search import design
from modarm.task import load_task
from modarm.task.model import Box

if sys.argv[1] == "fig4":
    task = load_task(sys.argv[3])
else:
    from test_kit import _reachable_points, _task
    task = _task(_reachable_points(3),
                 obstacles=[Box((0.0, 0.0, -0.05), (0.0, 0.0, 0.0), (2.0, 2.0, 0.1))])

def live():
    gc.collect()
    s = rtsys.get_allocation_stats()
    return [s.alloc - s.free, s.mi_alloc - s.mi_free, s.alloc]

design(task, seed=1, budget=5)          # compiles or loads, fills the caches
before = live()
r = design(task, seed=2, budget=40)
n = r.evaluations
del r
print(json.dumps({"before": before, "after": live(), "evaluations": n}))
"""


@pytest.mark.parametrize("which", ["fig4", "improv-bodies"])
def test_design_search_leaves_no_kernel_allocation_behind(which):
    env = dict(os.environ, NUMBA_NRT_STATS="1")
    r = subprocess.run([sys.executable, "-c", CHILD, which, str(HERE),
                        str(ROOT / "examples" / "paper-fig4.task")],
                       capture_output=True, text=True, env=env, check=False, timeout=1800)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["evaluations"] > 0
    assert out["after"][2] > out["before"][2]        # the kernels did allocate meanwhile
    assert out["after"][:2] == out["before"][:2]     # and freed all of it
