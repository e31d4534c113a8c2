"""The paper's task format (Paredis & Khosla, Fig. 4): reading, writing, round trips."""

from __future__ import annotations

import dataclasses
import math

import pytest
from task_paths import DATA, FIG4

from modarm.errors import RequestError, TaskFileError
from modarm.task import (
    TaskOptions,
    format_paper,
    load_task,
    parse_paper,
    read_paper,
    validate_task,
    write_paper,
)


def test_fig4_content_matches_the_paper():
    """Sec. 2.4: 7 DOF, 16 links (one of length zero), 4 joints, 1 wrist, R = 8, mi_min 0.6,
    eight task points and five obstacles."""
    task = read_paper(FIG4)
    assert (task.dof, task.dims, task.catalog.orientations) == (7, 3, 8)
    assert [m.number for m in task.catalog.links] == list(range(16))
    assert [m.length for m in task.catalog.links] == [k / 10 for k in range(16)]
    assert [j.type for j in task.catalog.joints] == [0, 1, 2, 3]
    # Eq. 6 counts joints of type 0 or 1 for the first joint: 2 of the 4
    assert sum(j.type in (0, 1) for j in task.catalog.joints) == 2
    j3 = task.catalog.joint(3)
    assert (j3.l1, j3.d, j3.l2, j3.th_min_deg, j3.th_max_deg) == (0.1, 0.1, 0.1, -150.0, 150.0)
    assert math.isclose(j3.th_max, math.radians(150.0))
    w = task.catalog.wrist(0)
    assert (w.l1, w.l2) == (0.1, 0.05)
    assert w.limits_deg == ((-100.0, 100.0), (-150.0, 150.0), (-266.0, 266.0))
    assert task.mi_min == 0.6
    assert len(task.points) == 8 and len(task.obstacles) == 5
    assert task.points[2].position == (0.5, 0.0, 1.5)
    assert task.points[2].rotation_deg == (0.0, -90.0, 0.0)
    assert task.obstacles[4].center == (-1.0, 0.0, 1.0)
    assert task.obstacles[4].size == (1.9, 4.0, 2.0)
    assert task.options == TaskOptions(first_joint_vertical=True)
    assert task.source == str(FIG4)


def test_round_trip_fig4_exact(tmp_path):
    task = read_paper(FIG4)
    text = format_paper(task)
    assert parse_paper(text) == task
    assert format_paper(parse_paper(text)) == text  # the writer is a fixed point
    out = tmp_path / "again.task"
    write_paper(task, out)
    assert read_paper(out) == task
    assert load_task(out) == task


def test_writer_keeps_the_fig4_layout():
    text = format_paper(read_paper(FIG4))
    for comment in ("# number of degrees of freedom", "# number of dimensions",
                    "# number of relative orientations", "# number of link modules",
                    "#number|type |l1 |d |l2 |th_min |th_max", "# number of wrist modules",
                    "# mi_min", "# num_points", "# num_obst"):
        assert comment in text
    assert text.count("#-----") == 5
    data = [line.split("#")[0].split() for line in text.splitlines()]
    data = [row for row in data if row]
    # same sequence of row widths as Fig. 4 itself
    fig4 = [line.split("#")[0].split() for line in FIG4.read_text().splitlines()]
    assert [len(r) for r in data] == [len(r) for r in fig4 if r]


def test_number_spellings_comments_whitespace_and_line_endings():
    fig4_text = FIG4.read_text()
    task = parse_paper(fig4_text)
    variant = (fig4_text.replace("2.    -2.", "2.0e0\t-2.000")
               .replace("\n", "   # trailing comment\r\n"))
    assert parse_paper("\ufeff" + variant) == task


def test_paper_writer_refuses_options_it_cannot_carry(tmp_path):
    task = read_paper(FIG4)
    other = dataclasses.replace(task, options=TaskOptions(link_radius=0.05))
    with pytest.raises(RequestError, match="TOML"):
        format_paper(other)
    assert parse_paper(format_paper(other, lossy=True)) == task


def test_planar_task_is_stored_in_the_3d_model():
    task = read_paper(DATA / "valid_planar.task")
    assert task.dims == 2
    assert task.points[1].position == (-1.0, 0.5, 0.0)
    assert task.points[1].rotation_deg == (0.0, 0.0, -45.0)
    box = task.obstacles[0]
    assert box.center == (0.0, 2.0, 0.0)
    assert box.rotation_deg == (0.0, 0.0, 30.0)
    assert box.size == (1.0, 0.5, 0.0)  # a rectangle: z size 0 (documented)
    assert parse_paper(format_paper(task)) == task
    assert "1.0    0.5    90.0" in format_paper(task)  # x y heading rows


def test_validate_task_in_memory():
    task = read_paper(FIG4)
    validate_task(task)
    bad = dataclasses.replace(task, mi_min=1.2)
    with pytest.raises(TaskFileError) as err:
        validate_task(bad)
    assert err.value.line is None and "mi_min" in err.value.expected
    with pytest.raises(TaskFileError):
        format_paper(bad)  # writers never write an invalid task
