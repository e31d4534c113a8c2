import pathlib

import pytest

DATA = pathlib.Path(__file__).resolve().parents[1] / "data"
ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def fig4_task():
    from modarm.task import load_task

    return load_task(ROOT / "examples" / "paper-fig4.task")


@pytest.fixture(scope="session")
def fig4_path():
    return ROOT / "examples" / "paper-fig4.task"


@pytest.fixture(scope="session")
def unreachable_path():
    return DATA / "design" / "unreachable.task"


def _walk(task, count, seed=0):
    """A random assembly of ``task`` and ``count`` neighbour moves from it (all returned)."""
    import numpy as np

    from modarm.design.moves import MoveSpace

    space = MoveSpace.for_task(task, max_dof=task.dof)
    rng = np.random.default_rng(seed)
    a = space.random(rng)
    out = [a]
    for _ in range(count):
        a = space.neighbour(a, rng)
        out.append(a)
    return out


@pytest.fixture(scope="session")
def neighbour_walk():
    """``walk(task, count, seed=0)``: a random assembly and ``count`` neighbour moves."""
    return _walk
