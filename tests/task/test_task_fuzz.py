"""Property tests: mutated task files raise nothing but TaskFileError; random valid tasks
round-trip exactly through both formats."""

from __future__ import annotations

import dataclasses

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from task_paths import FIG4, FIG4_TOML

from modarm.errors import TaskFileError
from modarm.task import (
    Box,
    Catalog,
    JointModule,
    LinkModule,
    Task,
    TaskOptions,
    TaskPoint,
    WristModule,
    format_paper,
    format_toml,
    load_task,
    parse_paper,
    parse_toml,
    read_paper,
)

GARBAGE = ["nan", "-inf", "1e999", "-1", "0", "4", "x", "0x10", "1_0", "\u0663", "1,5", "[",
           "]", "=", "a = 1", '"', "#", "-", ".", "1e", "99999999999999999999", "\t", "\x00",
           "[[catalog.links]]", "true"]


@st.composite
def mutated(draw, original: bytes) -> bytes:
    lines = original.split(b"\n")
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["delete", "duplicate", "swap", "token", "truncate",
                                     "insert"]))
        i = draw(st.integers(0, max(len(lines) - 1, 0)))
        if kind == "delete" and lines:
            del lines[i]
        elif kind == "duplicate" and lines:
            lines.insert(i, lines[i])
        elif kind == "swap" and lines:
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif kind == "token" and lines:
            tokens = lines[i].split(b" ")
            k = draw(st.integers(0, len(tokens) - 1))
            tokens[k] = draw(st.sampled_from(GARBAGE)).encode()
            lines[i] = b" ".join(tokens)
        elif kind == "truncate":
            text = b"\n".join(lines)
            lines = text[: draw(st.integers(0, len(text)))].split(b"\n")
        elif kind == "insert":
            text = b"\n".join(lines)
            at = draw(st.integers(0, len(text)))
            lines = (text[:at] + draw(st.binary(min_size=1, max_size=8)) + text[at:]).split(b"\n")
    return b"\n".join(lines)


def _check_mutant(data: bytes, path) -> None:
    path.write_bytes(data)
    try:
        task = load_task(path)
    except TaskFileError as err:
        n_lines = data.count(b"\n") + 1
        assert err.line is None or 1 <= err.line <= n_lines
        assert "\n" not in str(err)
        return
    # whatever parses is a valid task that round-trips through both formats
    assert isinstance(task, Task)
    assert parse_toml(format_toml(task)) == task
    if task.options == TaskOptions():
        assert parse_paper(format_paper(task)) == task


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=mutated(FIG4.read_bytes()))
def test_mutated_paper_file_raises_only_task_file_errors(data, tmp_path_factory):
    _check_mutant(data, tmp_path_factory.getbasetemp() / "mutant.task")


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=mutated(FIG4_TOML.read_bytes()))
def test_mutated_toml_file_raises_only_task_file_errors(data, tmp_path_factory):
    _check_mutant(data, tmp_path_factory.getbasetemp() / "mutant.toml")


def test_valid_mutations_still_parse():
    """Comment and blank lines may be deleted or duplicated; rows of one table may be swapped."""
    task = read_paper(FIG4)
    lines = FIG4.read_text().split("\n")
    filler = [i for i, line in enumerate(lines) if not line.split("#")[0].strip()]
    for i in filler:
        assert parse_paper("\n".join(lines[:i] + lines[i + 1:])) == task
        assert parse_paper("\n".join(lines[:i] + [lines[i]] + lines[i:])) == task
    first = lines.index(next(line for line in lines if line.startswith("0.5        0.5")))
    swapped = list(lines)
    swapped[first], swapped[first + 3] = swapped[first + 3], swapped[first]
    points = list(task.points)
    points[0], points[3] = points[3], points[0]
    assert parse_paper("\n".join(swapped)) == dataclasses.replace(task, points=tuple(points))


# --------------------------------------------------------------------------- random tasks

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
# angles within modarm.limits.MAX_ANGLE_DEG (ten turns)
angle = st.floats(min_value=-3600.0, max_value=3600.0, allow_nan=False, allow_infinity=False)
length = st.floats(min_value=0.0, max_value=1e3, allow_nan=False, allow_infinity=False)
size = st.floats(min_value=1e-9, max_value=1e3, allow_nan=False, allow_infinity=False)


@st.composite
def ranges(draw):
    a, b = draw(angle), draw(angle)
    return (min(a, b), max(a, b))


@st.composite
def tasks(draw):
    dims = draw(st.sampled_from([2, 3]))
    numbers = st.lists(st.integers(0, 10**6), unique=True, max_size=4)
    links = tuple(LinkModule(n, draw(length)) for n in draw(numbers))
    joints = tuple(JointModule(n, draw(st.integers(0, 3)), draw(length), draw(length),
                               draw(length), *draw(ranges())) for n in draw(numbers))
    wrists = tuple(WristModule(n, draw(length), draw(length),
                               (draw(ranges()), draw(ranges()), draw(ranges())))
                   for n in draw(numbers))
    if dims == 3:
        pts = st.builds(TaskPoint, st.tuples(finite, finite, finite),
                        st.tuples(angle, angle, angle))
        boxes = st.builds(Box, st.tuples(finite, finite, finite),
                          st.tuples(angle, angle, angle), st.tuples(size, size, size))
    else:
        pts = st.builds(lambda x, y, h: TaskPoint((x, y, 0.0), (0.0, 0.0, h)),
                        finite, finite, angle)
        boxes = st.builds(lambda x, y, a, sx, sy: Box((x, y, 0.0), (0.0, 0.0, a),
                                                      (sx, sy, 0.0)),
                          finite, finite, angle, size, size)
    dof = draw(st.integers(1, 32))
    return Task(dof=dof, dims=dims,
                catalog=Catalog(draw(st.integers(1, 64)), links, joints, wrists),
                mi_min=draw(st.floats(0.0, 1.0)), points=tuple(draw(st.lists(pts, max_size=4))),
                obstacles=tuple(draw(st.lists(boxes, max_size=3))))


@settings(max_examples=100, deadline=None)
@given(task=tasks())
def test_random_tasks_round_trip_exactly(task):
    """Floats are written with repr, so every finite value comes back bit for bit."""
    assert parse_paper(format_paper(task)) == task
    assert parse_toml(format_toml(task)) == task
