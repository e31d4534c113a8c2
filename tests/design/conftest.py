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
