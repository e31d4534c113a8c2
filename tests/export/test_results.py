import json
import os

import numpy as np
import pytest

from modarm.errors import RobotFileError
from modarm.export.results import (
    chain_from_dict,
    chain_to_dict,
    load_robot_file,
    robot_payload,
    write_json_atomic,
)
from modarm.kinematics.dh import DHChain


def _chain():
    rng = np.random.default_rng(4)
    return DHChain(d=rng.normal(size=4), a=rng.normal(size=4), alpha=rng.uniform(-3, 3, 4),
                   theta_offset=rng.uniform(-3, 3, 4), q_min=[-1, -2, -np.inf, -3],
                   q_max=[1, 2, np.inf, 3]).lock([1], [0.25])


def test_chain_round_trip_through_json(tmp_path):
    c = _chain()
    p = write_json_atomic(tmp_path / "r.json", robot_payload(c))
    doc = json.loads(p.read_text())
    assert doc["modarm_version"] and doc["schema"] == "modarm.robot/1"
    assert doc["dh"]["rows"][2]["theta_min_deg"] is None  # unlimited -> null
    c2 = load_robot_file(p)
    np.testing.assert_allclose(c2.d, c.d)
    np.testing.assert_allclose(c2.alpha, c.alpha, atol=1e-15)
    assert np.isinf(c2.q_min[2]) and c2.locked.tolist() == [False, True, False, False]
    np.testing.assert_allclose(c2.locked_q[1], 0.25)


def test_atomic_write_leaves_no_temp_files(tmp_path):
    write_json_atomic(tmp_path / "a.json", {"schema": "x"})
    write_json_atomic(tmp_path / "a.json", {"schema": "y"})
    assert sorted(os.listdir(tmp_path)) == ["a.json"]
    assert json.loads((tmp_path / "a.json").read_text())["schema"] == "y"


def test_atomic_write_gives_the_mode_of_a_plain_open(tmp_path):
    """Not mkstemp's 0o600: others may read results as they may any file this user writes."""
    from modarm._io import _file_mode

    mask = os.umask(0o022)  # read the umask (only setting it tells) and put it back
    os.umask(mask)
    p = write_json_atomic(tmp_path / "a.json", {"schema": "x"})
    with open(tmp_path / "plain.txt", "w") as f:
        f.write("x")
    assert p.stat().st_mode & 0o777 == (tmp_path / "plain.txt").stat().st_mode & 0o777
    assert _file_mode() == 0o666 & ~mask


@pytest.mark.parametrize("text, msg", [
    ("{", "expected JSON"),
    ('{"schema": "modarm.ftws/1", "dh": {}}', "schema"),
    ('{"dh": {"rows": []}}', "non-empty list"),
    ('{"dh": {"rows": [{"d": "x"}]}}', "expected a number"),
    ('{"dh": {"rows": [{"d": 1, "bogus": 2}]}}', r"dh.rows\[0\]: expected keys d, a, .*got 'bogus'"),
    ('{"dh": {"rows": [{"theta_min_deg": 5, "theta_max_deg": 1}]}}',
     "expected theta_min_deg <= theta_max_deg, got 5 > 1"),
    ('{"dh": {"rows": [{"prismatic": true, "q_min": 0.5, "q_max": 0.1}]}}',
     "expected q_min <= q_max, got 0.5 > 0.1"),
    ('{"dh": {"rows": [{"prismatic": true, "theta_min_deg": 0}]}}', "got 'theta_min_deg'"),
    ('{"dh": {"rows": [{"prismatic": 1}]}}', r"prismatic: expected true or false, got 1"),
    (('{"dh": {"rows": [{"d": 1}]}, "base": [[1, 2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], '
      '[0, 0, 0, 1]]}'), "base: expected a rigid transform"),
    ('{"dh": {"rows": [{"d": 1}]}, "base": [[1, 0], [0, 1]]}', "4x4"),
])
def test_bad_robot_files(tmp_path, text, msg):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(RobotFileError, match=msg):
        load_robot_file(p)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(RobotFileError, match="cannot read"):
        load_robot_file(tmp_path / "nope.json")
    (tmp_path / "b.json").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(RobotFileError, match="binary"):
        load_robot_file(tmp_path / "b.json")


def test_prismatic_rows_round_trip_with_lengths(tmp_path):
    """A prismatic joint's limits and frozen value are lengths, written as they are."""
    c = DHChain(d=[0.1, 0.2, 0.0], a=[0.3, 0.0, 0.1], alpha=[0.5, -1.0, 0.0],
                theta_offset=[0.0, 0.7, 0.0], q_min=[-1.0, 0.05, -np.inf],
                q_max=[1.0, 0.4, np.inf], prismatic=[False, True, False]).lock([1], [0.25])
    doc = chain_to_dict(c)
    assert doc["dh"]["rows"][1] == {"d": 0.2, "a": 0.0, "alpha_deg": pytest.approx(-57.29578),
                                    "theta_offset_deg": pytest.approx(40.10705),
                                    "prismatic": True, "q_min": 0.05, "q_max": 0.4,
                                    "locked": 0.25}
    assert "prismatic" not in doc["dh"]["rows"][0]
    p = write_json_atomic(tmp_path / "p.json", robot_payload(c))
    assert load_robot_file(p) == c


def test_toml_robot(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text('schema = "modarm.robot/1"\n[dh]\nconvention = "standard"\n'
                 '[[dh.rows]]\nd = 0.0\na = 1.0\nalpha_deg = 0.0\n'
                 '[[dh.rows]]\nd = 0.0\na = 1.0\nalpha_deg = 0.0\n')
    c = load_robot_file(p)
    assert c.n == 2 and c.a.tolist() == [1.0, 1.0]
    assert chain_from_dict(chain_to_dict(c)) == c
