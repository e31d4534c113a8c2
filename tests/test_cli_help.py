"""Every subcommand's ``--help``: ends with examples that parse, one spelling of positionals,
the shared options spelled alike (issue 18). The subcommands are read from the parser, so a
new command without examples fails here."""

from __future__ import annotations

import argparse
import shlex

import pytest

from modarm.cli import build_parser


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert len(actions) == 1
    return dict(actions[0].choices)


SUBCOMMANDS = _subparsers()


def _examples(p: argparse.ArgumentParser) -> list[str]:
    """The ``modarm ...`` lines after ``examples:`` at the end of the help."""
    text = p.format_help()
    assert "\nexamples:\n" in text, f"{p.prog}: no examples in --help"
    tail = text.rsplit("\nexamples:\n", 1)[1]
    return [x.strip() for x in tail.strip("\n").split("\n")]


def test_the_registered_commands_are_all_there():
    assert {"examples", "check", "count", "dh", "design", "render", "export", "ftws",
            "ft-check", "template", "trajectory", "sweep", "reproduce"} <= set(SUBCOMMANDS)


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_help_ends_with_two_or_three_examples_that_parse(name, tmp_path, monkeypatch):
    p = SUBCOMMANDS[name]
    lines = _examples(p)
    assert 2 <= len(lines) <= 3, lines
    monkeypatch.chdir(tmp_path)  # no file the examples name is here: names and paths parse
    for line in lines:
        assert line.startswith(f"modarm {name} "), line
        assert len(line) + 2 <= 100, f"{name}: example wider than 100 columns: {line}"
        argv = shlex.split(line.split("  #")[0])
        args = build_parser().parse_args(argv[1:])  # SystemExit (exit 2) on a bad example
        assert args.command == name and callable(args.run)


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_positionals_are_uppercase_and_explained(name):
    for a in SUBCOMMANDS[name]._actions:
        if a.option_strings or isinstance(a, argparse._SubParsersAction):
            continue
        assert a.metavar and a.metavar == a.metavar.upper(), (name, a.dest, a.metavar)
        assert a.help, (name, a.metavar)


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_quiet_is_q_and_quiet_wherever_it_exists(name):
    for a in SUBCOMMANDS[name]._actions:
        if "--quiet" in a.option_strings or "-q" in a.option_strings:
            assert set(a.option_strings) == {"-q", "--quiet"}, (name, a.option_strings)


@pytest.mark.parametrize("name", ["ftws", "ft-check", "trajectory"])
def test_robot_argument_gives_the_spec_syntax(name):
    (robot,) = [a for a in SUBCOMMANDS[name]._actions if a.metavar == "ROBOT"]
    for piece in ("planar:", "template:5dof", "?a=", "&b=", "modarm.robot/1",
                  "modarm.design/1"):
        assert piece in robot.help, (name, piece)


def test_design_workers_states_its_default():
    (w,) = [a for a in SUBCOMMANDS["design"]._actions if "--workers" in a.option_strings]
    assert "default 1" in w.help and w.default == 1


def test_export_takes_o_and_keeps_urdf():
    p = SUBCOMMANDS["export"]
    (o,) = [a for a in p._actions if "-o" in a.option_strings]
    assert {"-o", "--output", "--urdf"} <= set(o.option_strings)
    parse = build_parser().parse_args
    assert parse(["export", "d.json", "-o", "r.urdf"]).urdf == "r.urdf"
    assert parse(["export", "d.json", "--urdf", "r.urdf"]).urdf == "r.urdf"


def test_template_positionals_have_help():
    text = SUBCOMMANDS["template"].format_help()
    assert "ACTION NAME [POINTS]" in text and "Table 3" in text and "Table 4" in text


def test_fail_option_says_both_numbers_are_1_based():
    (f,) = [a for a in SUBCOMMANDS["trajectory"]._actions if "--fail" in a.option_strings]
    assert "both numbered from 1" in f.help
