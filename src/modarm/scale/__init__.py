"""Scale-out: one execution layer over ``concurrent.futures`` (local, processes, Dask).

- :mod:`modarm.scale.executor`: ``get_executor(spec, workers)``, ``map_ordered``, ``blocks``,
  ``spawn_seeds``; imports nothing else of modarm, so every layer may use it.
- :mod:`modarm.scale.sweep`: ``run_sweep`` (``modarm sweep``): task x seed design jobs with
  resume, retries and a summary table.

Importing this package imports neither Dask nor the design search.
"""

from modarm.scale.executor import (
    ENV_VAR,
    ExecutorSpecError,
    InProcessExecutor,
    blocks,
    cli_spec,
    executor_slots,
    get_executor,
    map_ordered,
    spawn_seeds,
    split_blocks,
)

__all__ = [
    "ENV_VAR",
    "ExecutorSpecError",
    "InProcessExecutor",
    "blocks",
    "cli_spec",
    "executor_slots",
    "get_executor",
    "map_ordered",
    "spawn_seeds",
    "split_blocks",
]
