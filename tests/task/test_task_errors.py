"""Every kind of bad task file gives a TaskFileError with the file, line, expected, got.

One small file per failure mode in tests/data/task/; the line numbers below are the lines of
those files where the problem is.
"""

from __future__ import annotations

import pytest
from task_paths import DATA

from modarm.errors import ModarmError, TaskFileError
from modarm.task import load_task, parse_paper, parse_toml, read_paper

CASES = [
    # file, line, text expected to occur in `expected`, text expected in `got`
    ("missing_row.task", 8, "a link row: 2 numbers", "fewer link rows than the count 3"),
    ("extra_row.task", 7, "number of joint modules alone", "more link rows than the count 1"),
    ("truncated.task", 16, "an obstacle row: 9 numbers", "end of file"),
    ("extra_tokens.task", 9, "a joint row: 7 numbers", "8 numbers"),
    ("two_scalars.task", 3, "number of dimensions alone on its line", "2 numbers '3 3'"),
    ("trailing_row.task", 17, "end of file after the obstacles", "more obstacle rows"),
    ("non_number.task", 7, "link length (a number)", "'abc'"),
    ("non_integer_dof.task", 2, "degrees of freedom (an integer)", "'7.5'"),
    ("nan.task", 14, "task point y (a finite number)", "'nan'"),
    ("overflow.task", 16, "obstacle xdim (a finite number)", "overflows"),
    ("negative_length.task", 7, "link length >= 0", "-0.5"),
    ("negative_joint_d.task", 9, "joint d >= 0", "-0.1"),
    ("th_min_gt_max.task", 9, "th_min_deg <= th_max_deg", "150.0 > -150.0"),
    ("wrist_limits.task", 11, "wrist joint 2 limits min2 <= max2", "150.0 > -150.0"),
    ("unknown_joint_type.task", 9, "joint type (0 roll, 1 turret", "4"),
    ("dims.task", 3, "number of dimensions 2 or 3", "4"),
    ("zero_obstacle_size.task", 16, "obstacle y size > 0", "0.0"),
    ("negative_obstacle_size.task", 16, "obstacle z size > 0", "-1.0"),
    ("mi_min.task", 12, "mi_min in [0, 1]", "1.5"),
    ("dof.task", 2, "degrees of freedom from 1 to 32", "0"),
    ("orientations.task", 4, "relative orientations from 1 to 3600", "0"),
    ("negative_count.task", 13, "number of task points >= 0", "-1"),
    ("duplicate_module.task", 7, "a unique link module number",
     "duplicate number 0 (first at line 6)"),
    ("empty.task", None, "a task file", "an empty file"),
    ("comments_only.task", None, "a task file", "only comments"),
    ("binary.task", 12, "text", "NUL byte"),
    ("undecodable.task", 7, "UTF-8 text", "undecodable byte 0xff"),
    ("planar_3d_row.task", 12, "a task point row: 3 numbers (x y heading)", "6 numbers"),
    ("planar_zero_size.task", 15, "obstacle y size > 0", "0.0"),
    ("toml_syntax.toml", 12, "valid TOML", "Expected newline"),
    ("toml_unknown_key.toml", 16, "a key of [catalog.links[1]] (number, length)",
     "unknown key 'lenght'"),
    ("toml_unknown_table.toml", 46, "a key of [top level]", "unknown key 'robot'"),
    ("toml_missing_key.toml", 18, "key 'd' in [catalog.joints[0]]", "no such key"),
    ("toml_missing_table.toml", None, "key 'task'", "no such key"),
    ("toml_wrong_type.toml", 3, "dof: an integer", "string '3'"),
    ("toml_bool_as_int.toml", 4, "dims: an integer", "boolean True"),
    ("toml_nan.toml", 12, "length: a finite number", "nan"),
    ("toml_th_min_gt_max.toml", 24, "th_min_deg <= th_max_deg", "160.0 > 150.0"),
    ("toml_duplicate.toml", 15, "a unique link module number", "(first at line 11)"),
    ("toml_bad_option.toml", 44, "'isotropy' or 'sigma_ratio'", "'condition'"),
    ("toml_fault_order.toml", 44, "0 <= k < dof = 3", "3"),
    ("toml_vector_length.toml", 34, "position: an array of 3 numbers", "[1.0, 0.0]"),
    ("toml_wrist_limits.toml", 31, "limits_deg: three [min, max] pairs", "array"),
    ("toml_zero_size.toml", 40, "obstacle y size > 0", "0.0"),
]


@pytest.mark.parametrize("name, line, expected, got", CASES, ids=[c[0] for c in CASES])
def test_bad_file(name, line, expected, got):
    path = DATA / name
    with pytest.raises(TaskFileError) as err:
        load_task(path)
    e = err.value
    assert e.file == str(path)
    assert e.line == line
    assert expected in e.expected
    assert got in e.got
    message = str(e)
    assert "\n" not in message
    assert message.startswith(f"{path}:{line}:" if line is not None else f"{path}:")


def test_every_data_file_is_covered():
    """Each bad file in tests/data/task has a row above (and the valid ones load)."""
    names = {p.name for p in DATA.iterdir()}
    valid = {n for n in names if n.startswith("valid_")}
    assert names - valid == {c[0] for c in CASES}
    for n in valid:
        load_task(DATA / n)


def test_the_valid_base_differs_from_each_bad_file_in_one_line():
    """The bad paper files are the valid one with one problem each (a single-line edit, or
    one line added at the end)."""
    base = (DATA / "valid_small.task").read_bytes().split(b"\n")
    for name, line, *_ in CASES:
        if name.startswith(("toml_", "planar")) or line is None:
            continue
        lines = (DATA / name).read_bytes().split(b"\n")
        if len(lines) == len(base):
            diff = [i + 1 for i, (a, b) in enumerate(zip(base, lines)) if a != b]
        else:
            diff = [len(base)]
            assert lines[: len(base) - 1] == base[:-1]
        assert len(diff) == 1
        assert diff[0] in (line, 5, 13, 15)  # the edited line, or the count it contradicts


def test_missing_file_and_directory(tmp_path):
    for path, got in [(tmp_path / "nope.task", "no such file"), (tmp_path, "a directory")]:
        with pytest.raises(TaskFileError) as err:
            load_task(path)
        assert err.value.line is None and err.value.got == got
        assert str(err.value).startswith(str(path) + ":")


def test_task_file_error_is_a_modarm_and_value_error():
    with pytest.raises(ModarmError):
        parse_paper("", "x")
    with pytest.raises(ValueError):
        parse_toml("a = ", "x")


def test_toml_read_as_paper_is_an_error():
    with pytest.raises(TaskFileError) as err:
        read_paper(DATA / "valid_small.toml")
    assert err.value.line == 2 and "'[task]'" in err.value.got


def test_deeply_nested_toml():
    with pytest.raises(TaskFileError):
        parse_toml("a = " + "[" * 5000, "deep.toml")
