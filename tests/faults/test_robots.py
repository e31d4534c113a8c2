"""Robot specs for the analysis commands (built-ins of Secs. 4.2-4.5 and robot files)."""

import numpy as np
import pytest

from modarm.errors import RobotFileError
from modarm.faults.robots import load_robot, robot_space_default
from modarm.kinematics.reference import fk_ref


def test_planar_spec_is_a_planar_chain():
    chain = load_robot("planar:1,1,1,0.5")
    assert chain.n == 4 and chain.dof == 4
    np.testing.assert_array_equal(chain.a, [1, 1, 1, 0.5])
    q = np.array([0.3, -0.2, 1.0, 0.5])
    p = fk_ref(chain, q)[:3, 3]
    c = np.cumsum(q)
    expected = [np.sum(chain.a * np.cos(c)), np.sum(chain.a * np.sin(c)), 0.0]
    np.testing.assert_allclose(p, expected, atol=1e-12)
    assert robot_space_default(chain) == "planar-position"


def test_table3_template_rows():
    chain = load_robot("template:5dof?a=0.4&b=0.1")
    np.testing.assert_allclose(chain.d, [0, 0.4, -0.4, 0.1, -0.1])
    np.testing.assert_allclose(chain.a, 1.0)
    np.testing.assert_allclose(np.degrees(chain.alpha), [90, 0, 90, 0, 0])
    assert robot_space_default(chain) == "position"
    default = load_robot("template:5dof")
    np.testing.assert_allclose(default.d, [0, 0.3, -0.3, 0.2, -0.2])


def test_table4_wrist_centre_is_table3_tip():
    """Table 4 = Table 3 + zero-length 3-roll wrist: the tool point ignores joints 6-8."""
    c5 = load_robot("template:5dof?a=0.3&b=0.2")
    c8 = load_robot("template:8dof?a=0.3&b=0.2")
    rng = np.random.default_rng(0)
    q8 = rng.uniform(-np.pi, np.pi, (20, 8))
    q5 = q8[:, :5].copy()
    q5[:, 4] -= np.pi / 2  # Table 4's last link lies along -y_5 instead of x_5
    np.testing.assert_allclose(fk_ref(c8, q8)[:, :3, 3], fk_ref(c5, q5)[:, :3, 3], atol=1e-12)
    assert robot_space_default(c8) == "pose"


def test_scale_parameter_scales_lengths():
    chain = load_robot("template:5dof?scale=2")
    np.testing.assert_allclose(chain.a, 2.0)


@pytest.mark.parametrize("spec", [
    "planar:", "planar:1,x", "planar:1,-1", "template:6dof", "template:5dof?c=1",
    "template:5dof?a=zz", "template:5dof?scale=0", "no/such/robot.json",
])
def test_bad_specs_raise_one_line(spec):
    with pytest.raises(RobotFileError) as err:
        load_robot(spec)
    assert "\n" not in str(err.value)
