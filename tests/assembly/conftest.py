import pytest

from modarm.task.model import Catalog, JointModule, LinkModule, WristModule


def fig4_catalog() -> Catalog:
    """The paper's Fig. 4 module catalog, built by hand (independent of the file reader)."""
    links = tuple(LinkModule(i, i / 10) for i in range(16))
    joints = (
        JointModule(0, 0, 0.0, 0.1, 0.0, -150.0, 150.0),
        JointModule(1, 1, 0.1, 0.1, 0.0, -150.0, 150.0),
        JointModule(2, 2, 0.1, 0.1, 0.1, -150.0, 150.0),
        JointModule(3, 3, 0.1, 0.1, 0.1, -150.0, 150.0),
    )
    wrists = (WristModule(0, 0.1, 0.05, ((-100.0, 100.0), (-150.0, 150.0), (-266.0, 266.0))),)
    return Catalog(8, links, joints, wrists)


@pytest.fixture
def catalog():
    return fig4_catalog()
