"""Make a worker process warm when it starts: modarm imported, its hot kernels loaded.

This module exists to be imported by worker processes: local process pools import it in
their forkserver (whose children then start warm), and the ``dask://local`` cluster's workers
import it at start. On a cluster started by hand, give it to each worker::

    dask worker tcp://HOST:8786 --nthreads 1 --preload modarm.scale.preload

Importing it imports :data:`PRELOAD_MODULES` and runs :func:`warm` (about 0.6 s on the
benchmark machine with numba's cache in place). Without it, a worker's first job pays that
time instead. With a cold numba cache the warm-up compiles (and caches) the kernels once, in
the forkserver, instead of once in every worker.
"""

from __future__ import annotations

import importlib
import os

#: the modules a worker's jobs need (names only, so that this list imports nothing itself)
PRELOAD_MODULES = ["numpy", "modarm.kinematics", "modarm.task", "modarm.design.search",
                   "modarm.faults", "modarm.faults.workspace", "modarm.scale.sweep"]


def warm() -> None:
    """Run the FTWS check and the design search once on a tiny problem, single-threaded.

    numba loads (or compiles) a kernel at its first call in a process; this makes that first
    call here. Nothing is written but numba's own cache. Any failure is ignored: a worker
    that cannot warm up still works, its first job only pays the time.
    """
    try:
        import numpy as np

        from modarm.data import paper_fig4_path
        from modarm.faults.robots import template_5dof
        from modarm.faults.workspace import check_points
        from modarm.scale.sweep import design_job
        from modarm.task import load_task

        check_points(template_5dof(), np.array([[1.0, 0.0, 0.5]]), 1, space="position",
                     parallel=False)
        design_job(load_task(paper_fig4_path()), 0, 2)
    except Exception:  # noqa: BLE001, S110 (warming up is an optimisation, never a failure)
        pass


def dask_setup(worker) -> None:
    """Dask calls this in a worker that preloads this module: the worker ends as soon as
    the process that started it (the nanny, or modarm for ``dask://local``) is gone."""
    from modarm.scale.executor import watch_process

    watch_process(os.getppid())


# the forkserver of modarm's process pools imports this module first: it dies with modarm
# (a name it finds in its environment; any other importer is left alone)
from modarm.scale.executor import forkserver_watch

forkserver_watch()
for _name in PRELOAD_MODULES:
    importlib.import_module(_name)
warm()
