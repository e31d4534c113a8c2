"""Import modarm's working modules when a worker process starts, before its first job.

Local process pools import these in their forkserver (:data:`PRELOAD_MODULES`), and the
``dask://local`` cluster's workers import this module at start; on a cluster started by
hand, give it to each worker::

    dask worker tcp://HOST:8786 --nthreads 1 --preload modarm.scale.preload

Without it, a worker's first job also pays these imports (about 0.3 s on the benchmark
machine). Importing this module only imports other modules: no files, no network.
"""

from __future__ import annotations

import importlib

#: the modules a worker's jobs need (names only, so that this list imports nothing itself)
PRELOAD_MODULES = ["numpy", "modarm.kinematics", "modarm.task", "modarm.design.search",
                   "modarm.faults", "modarm.faults.workspace", "modarm.scale.sweep"]

for _name in PRELOAD_MODULES:
    importlib.import_module(_name)
