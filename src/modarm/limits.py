"""The bounds modarm puts on its inputs, in one place, with names (README, "Reliability").

Every input is checked against these at load time, where the problem can still be named
(``FILE:LINE`` for files, the option for the command line), so that nothing accepted can
later overflow to infinity, exhaust memory or run for days. They are far beyond any real
task (the paper's Fig. 4 task: 7 DOF, 8 orientations, 16 + 4 + 1 modules, 8 points, 5
boxes, lengths of a few metres) and far below what breaks the arithmetic or the machine.

Magnitudes are in the task's length unit. ``MAX_MAGNITUDE`` keeps every square and sum of
squares of lengths finite with a wide margin (``(1e9)^2 = 1e18``, double precision ends at
``1.8e308``). The relative bounds tie a task's scalars to the task's own size
(:func:`task_extent` in :mod:`modarm.task.validate`): a position tolerance below
``RELATIVE_RESOLUTION`` times the task's size cannot be resolved in double precision, and a
link radius larger than everything else in the task is a typing error, not a robot.

This module imports nothing (it sits with :mod:`modarm.errors` at the bottom of the layers).
"""

from __future__ import annotations

# --------------------------------------------------------------------------- files
#: Largest input file read (task, robot/design document, CSV table), bytes.
MAX_INPUT_BYTES = 16 * 1024 * 1024
#: Most data rows of a CSV table (ft-check points, trajectory path).
MAX_TABLE_ROWS = 100_000

# --------------------------------------------------------------------------- tasks, robots
#: Most degrees of freedom of a task, an assembly (``--max-dof``) or a robot (D-H rows).
MAX_DOF = 32
#: Most relative orientations R of a catalog (R = 3600: steps of 0.1 degree).
MAX_ORIENTATIONS = 3600
#: Most modules of one kind (links, joints, wrists) in a catalog.
MAX_MODULES = 1000
#: Most task points of a task.
MAX_POINTS = 1000
#: Most obstacles of a task.
MAX_OBSTACLES = 1000
#: Largest absolute value of any length or coordinate (task unit).
MAX_MAGNITUDE = 1e9
#: Largest absolute value of any angle, degrees (joint limits, rotations: ten turns).
MAX_ANGLE_DEG = 3600.0
#: Smallest position tolerance (and characteristic length) relative to the task's size.
RELATIVE_RESOLUTION = 1e-12
#: Largest angle tolerance, degrees.
MAX_TOLERANCE_ANGLE_DEG = 180.0

# --------------------------------------------------------------------------- command line
#: Largest seed (seeds are 0 .. 2**63 - 1, so that every JSON reader keeps them exact).
MAX_SEED = 2**63 - 1
#: Largest design budget (penalty evaluations; about a week at 165 evaluations/s).
MAX_BUDGET = 100_000_000
#: Most jobs of one sweep (tasks x seeds).
MAX_SWEEP_JOBS = 100_000
#: Most local worker processes (``--workers``).
MAX_WORKERS = 128
#: Most samples per axis of an FTWS grid (``ftws --grid``: 2001^2 = 4 million points).
MAX_GRID = 2001
#: Most frozen-angle samples per joint (``--angles``).
MAX_ANGLES = 3600
#: Most random IK starts (``--starts``) and orientations per point (``--orientations``).
MAX_STARTS = 1000
#: Most path samples and beta samples of a trajectory grid (``trajectory --grid NA,NB``).
MAX_TRAJECTORY_GRID = 2000
#: Resolution of pictures (``render --dpi``).
MIN_DPI, MAX_DPI = 10, 1200

__all__ = [name for name in dir() if name.isupper()]
