"""The TOML task format: exact round trips with the paper format, options, dispatch."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest
from task_paths import DATA, FIG4, FIG4_TOML

from modarm.errors import TaskFileError
from modarm.task import (
    TaskOptions,
    detect_format,
    format_toml,
    load_task,
    parse_paper,
    parse_toml,
    read_paper,
    read_toml,
    write_toml,
)


def test_paper_to_toml_to_task_round_trips_exactly(tmp_path):
    """Issue 2: paper -> Task -> TOML -> Task is exact."""
    task = read_paper(FIG4)
    assert parse_toml(format_toml(task)) == task
    out = tmp_path / "fig4.toml"
    write_toml(task, out)
    assert read_toml(out) == task
    assert format_toml(read_toml(out)) == format_toml(task)


def test_shipped_example_is_the_writers_output():
    """examples/paper-fig4.toml is generated from the paper file and kept in step with it."""
    task = read_paper(FIG4)
    assert load_task(FIG4_TOML) == task
    assert FIG4_TOML.read_text() == format_toml(task)


def test_toml_is_valid_toml_with_names():
    data = tomllib.loads(format_toml(read_paper(FIG4)))
    assert data["task"] == {"dof": 7, "dims": 3, "mi_min": 0.6}
    assert data["catalog"]["orientations"] == 8
    assert data["catalog"]["joints"][3] == {"number": 3, "type": 3, "l1": 0.1, "d": 0.1,
                                            "l2": 0.1, "th_min_deg": -150.0,
                                            "th_max_deg": 150.0}
    assert data["catalog"]["wrists"][0]["limits_deg"] == [[-100.0, 100.0], [-150.0, 150.0],
                                                          [-266.0, 266.0]]
    assert data["obstacles"][4] == {"center": [-1.0, 0.0, 1.0], "rotation_deg": [0.0] * 3,
                                    "size": [1.9, 4.0, 2.0]}
    # every option; ``search`` (the design search's profile) only when it is not the default,
    # so that files written before it existed stay byte for byte what the writer gives
    assert set(data["options"]) == {f.name for f in dataclasses.fields(TaskOptions)} - {"search"}
    fast = dataclasses.replace(read_paper(FIG4), options=TaskOptions(search="fast"))
    assert tomllib.loads(format_toml(fast))["options"]["search"] == "fast"


def test_every_option_round_trips():
    task = read_paper(FIG4)
    options = TaskOptions(tolerance_position=1.0 / 3.0, tolerance_angle_deg=0.1,
                          characteristic_length=1.7, link_radius=0.05,
                          base_pose=(0.1, -0.2, 0.3, 10.0, 1e-17, -90.0),
                          first_joint_vertical=False, isotropy_measure="sigma_ratio",
                          fault_tolerance=1, fault_tolerance_mode="task")
    other = dataclasses.replace(task, options=options)
    assert parse_toml(format_toml(other)) == other
    assert parse_toml(format_toml(other)) != task


def test_options_default_and_integers_are_numbers():
    task = read_toml(DATA / "valid_small.toml")
    assert task.options == TaskOptions(link_radius=0.05, fault_tolerance=1)
    length = task.catalog.link(1).length
    assert length == 1.0 and isinstance(length, float)  # ``length = 1`` in the file


def test_planar_toml_round_trip():
    task = read_paper(DATA / "valid_planar.task")
    text = format_toml(task)
    assert "heading_deg = -45.0" in text and "size = [1.0, 0.5]" in text
    assert parse_toml(text) == task


def test_inline_tables_are_accepted_and_located():
    text = (DATA / "valid_small.toml").read_text()
    task = parse_toml(text)
    head, _, rest = text.partition("[[catalog.links]]")
    _, _, rest = rest.partition("[[catalog.joints]]")
    inline = head + 'links = [{number = 0, length = 0.0}, {number = 1, length = 1.0}]\n\n' \
        "[[catalog.joints]]" + rest
    assert parse_toml(inline) == task
    bad = inline.replace("length = 1.0}", "length = -1.0}")
    with pytest.raises(TaskFileError) as err:
        parse_toml(bad, "x.toml")
    assert err.value.line == bad.split("\n").index(next(
        line for line in bad.split("\n") if line.startswith("links ="))) + 1


def test_load_task_dispatches_on_suffix_and_content(tmp_path):
    task = read_paper(FIG4)
    toml_text = format_toml(task)
    for name, text, fmt in [("a.toml", toml_text, "toml"), ("b.task", toml_text, "toml"),
                            ("c.txt", FIG4.read_text(), "paper"), ("d", toml_text, "toml")]:
        path = tmp_path / name
        path.write_text(text)
        assert detect_format(path, text) == fmt
        assert load_task(path) == task
    # a TOML body that starts with key = value, not a table
    body = "# comment\ntitle_free = 1\n"
    assert detect_format("e.task", body) == "toml"
    with pytest.raises(TaskFileError, match="unknown key 'title_free'"):
        parse_toml(body)


def test_paper_and_toml_agree_on_the_model():
    assert parse_paper(FIG4.read_text()) == parse_toml(FIG4_TOML.read_text())
