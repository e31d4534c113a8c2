"""Mutation fuzzing of modarm's loaders (issue 11), shared by the suite's fuzz test and the
by-hand benchmark ``benchmarks/fuzz.py``.

Each *kind* of input has seeds (valid files), a mutator and a loader. A case is a seed
mutated 1-4 times by a ``random.Random`` (deterministic for a given case number), written
to a file and given to the loader. A case passes when the loader accepts the file, or raises
one of modarm's own errors whose message is one line, names the file, and names the line
(``FILE:LINE: ...``) whenever the problem is on a line (:func:`check_error`). Anything else
(another exception, a message of two lines, a line number outside the file) is a finding.
"""

from __future__ import annotations

import json
import random
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hardening_helpers import CIRCLE, EXAMPLES, FIG4, FIG4_TOML, POINTS5, POSE_POINTS, TABLE1

from modarm.errors import ModarmError, RobotFileError, TaskFileError

# ------------------------------------------------------------------------------------------
# values that break parsers

GARBAGE = [
    "nan", "NaN", "-inf", "inf", "Infinity", "1e999", "-1e999", "1e308", "-1e308", "1e-320",
    "-1", "0", "-0", "4", "999999999", "99999999999999999999", "9" * 400, "0x10", "1_0",
    "\u0663", "\uff11", "1,5", "1.2.3", "1e", ".", "-", "+", "[", "]", "{", "}", "=", "a = 1",
    '"', "'", "#", "\\", "\t", "\x00", "\x7f", "\ufeff", "\u202e", "[[catalog.links]]",
    "true", "false", "null", "x", "é", "1e5000", "-9223372036854775809", "3.4e38",
    "[1, 2, [3]]", "{a = 1}", '"\\u0000"', "1979-05-27", "0o17", "0b11",
]
BYTES = [b"\x00", b"\xff", b"\xc3(", b"\xed\xa0\x80", b"\r", b"\r\n", b"\x1b[2J", b"\xef\xbb\xbf",
         b"\x80\x81", b"\n" * 3]


def mutate_text(data: bytes, rng: random.Random) -> bytes:
    """One random edit of a text file's bytes (line, token or byte level)."""
    lines = data.split(b"\n")
    kind = rng.choice(["delete", "duplicate", "swap", "token", "token", "token", "truncate",
                       "insert", "bytes", "repeat", "scale", "blank", "crlf"])
    i = rng.randrange(len(lines)) if lines else 0
    if kind == "delete" and lines:
        del lines[i]
    elif kind == "duplicate" and lines:
        lines.insert(i, lines[i])
    elif kind == "swap" and lines:
        j = rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif kind in ("token", "scale") and lines:
        tokens = lines[i].replace(b",", b" , ").split(b" ")
        k = rng.randrange(len(tokens))
        if kind == "scale":
            try:
                x = float(tokens[k])
                tokens[k] = repr(x * rng.choice([1e300, -1e300, 1e10, -1.0, 0.0, 1e-300])
                                 ).encode()
            except ValueError:
                tokens[k] = rng.choice(GARBAGE).encode("utf-8")
        else:
            tokens[k] = rng.choice(GARBAGE).encode("utf-8")
        lines[i] = b" ".join(tokens).replace(b" , ", b",")
    elif kind == "truncate":
        text = b"\n".join(lines)
        return text[: rng.randrange(len(text) + 1)]
    elif kind == "insert":
        text = b"\n".join(lines)
        at = rng.randrange(len(text) + 1)
        blob = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 9)))
        return text[:at] + blob + text[at:]
    elif kind == "bytes":
        text = b"\n".join(lines)
        at = rng.randrange(len(text) + 1)
        return text[:at] + rng.choice(BYTES) + text[at:]
    elif kind == "repeat" and lines:
        lines[i:i + 1] = [lines[i]] * rng.choice([2, 10, 200])
    elif kind == "blank":
        lines.insert(i, rng.choice([b"", b"   ", b"#", b"# comment", b"\t"]))
    elif kind == "crlf":
        return b"\r\n".join(lines)
    return b"\n".join(lines)


def _garbage_json(rng: random.Random):
    return rng.choice([None, True, False, -1, 0, 10**400, 1e308, -1e308, 1.5, "x", "", "nan",
                       [], {}, [1, 2, 3], {"a": 1}, [[[[[[[[]]]]]]]], [None] * 4,
                       [[0.0] * 4] * 4, [[1, 0, 0, 0]] * 4, 2**63, -(2**63) - 1, "wrist",
                       "x" * 5000, "a\u0000b", "../" * 40 + "etc"])


def _json_paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _json_paths(v, path + (k,))
    elif isinstance(node, list):
        for k, v in enumerate(node):
            yield from _json_paths(v, path + (k,))


def mutate_json(data: bytes, rng: random.Random) -> bytes:
    """One random edit of a JSON document: a value, a key or the text itself."""
    if rng.random() < 0.3:
        return mutate_text(data, rng)
    try:
        doc = json.loads(data)
    except (ValueError, RecursionError):
        return mutate_text(data, rng)
    paths = list(_json_paths(doc))
    path = rng.choice(paths)
    if not path:
        return json.dumps(_garbage_json(rng)).encode()
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    key = path[-1]
    op = rng.choice(["value", "value", "value", "delete", "rename", "nan", "deep"])
    if op == "value":
        parent[key] = _garbage_json(rng)
    elif op == "delete":
        del parent[key]
    elif op == "rename" and isinstance(parent, dict):
        parent[rng.choice(["bogus", "d ", "", "dh", "rows"])] = parent.pop(key)
    elif op == "deep":
        v = []
        for _ in range(rng.choice([50, 5000])):
            v = [v]
        parent[key] = v
    else:
        parent[key] = float(rng.choice(["nan", "inf", "-inf"]))
    try:
        return json.dumps(doc, indent=1).encode()  # NaN/Infinity literals: not standard JSON
    except (ValueError, RecursionError):
        return mutate_text(data, rng)


ROBOT_SPEC_PARTS = ["planar:", "template:", "template:5dof", "template:8dof", "template:9dof",
                    "?", "&", "=", "a=", "b=", "scale=", ",", "1", "0", "-1", "0.5", "1e308",
                    "nan", "inf", "x", "", " ", "%00", "%20", "a=1&a=2", "1" * 30, "c=1"]


def mutate_spec(seed: bytes, rng: random.Random) -> bytes:
    """A robot spec: the seed edited by inserting, dropping or replacing pieces."""
    text = seed.decode()
    for _ in range(rng.randint(1, 3)):
        op = rng.choice(["insert", "drop", "replace", "many"])
        at = rng.randrange(len(text) + 1)
        if op == "insert":
            text = text[:at] + rng.choice(ROBOT_SPEC_PARTS) + text[at:]
        elif op == "drop" and text:
            text = text[:at] + text[at + rng.randint(1, 4):]
        elif op == "many":
            text = "planar:" + ",".join(rng.choice(["1", "0", "2.5", "-1", "1e9", "1e10"])
                                        for _ in range(rng.choice([1, 3, 33, 200])))
        else:
            text = text[:at] + rng.choice(ROBOT_SPEC_PARTS) + text[at + 1:]
    return text.encode()


# ------------------------------------------------------------------------------------------
# what a good error looks like

#: whole-file problems, which have no line
NO_LINE = ("an empty file", "only comments", "no such file", "a directory", "no rows",
           "no such key", "nested too deeply", "MiB")


def check_error(exc: BaseException, path: Path, data: bytes) -> str | None:
    """None if ``exc`` is a good modarm error for ``path`` (see the module docstring), else
    what is wrong with it."""
    if not isinstance(exc, ModarmError):
        return f"not a modarm error: {type(exc).__name__}: {exc}"
    msg = str(exc)
    if "\n" in msg or "\r" in msg:
        return f"a message of more than one line: {msg!r}"
    file = str(path)
    if not msg.startswith(file):
        return f"the message does not name the file: {msg!r}"
    n_lines = data.count(b"\n") + 1
    if isinstance(exc, TaskFileError):
        if exc.line is None:
            if not any(t in exc.got or t in exc.expected for t in NO_LINE):
                return f"no line for a problem on a line: {msg!r}"
        elif not 1 <= exc.line <= n_lines:
            return f"line {exc.line} outside the file's {n_lines} lines: {msg!r}"
        elif not msg.startswith(f"{file}:{exc.line}: expected "):
            return f"not FILE:LINE: expected ...: {msg!r}"
    elif isinstance(exc, RobotFileError):
        rest = msg[len(file):]
        if rest.startswith(":") and rest[1:2].isdigit():
            line = int(rest[1:].split(":", 1)[0])
            if not 1 <= line <= n_lines:
                return f"line {line} outside the file's {n_lines} lines: {msg!r}"
        elif not rest.startswith(": "):
            return f"neither FILE:LINE: nor FILE: JSON.path: {msg!r}"
    return None


# ------------------------------------------------------------------------------------------
# kinds of input

@dataclass
class Kind:
    """A kind of input: seeds (name, bytes), a mutator, a loader ``path -> object`` and the
    file suffix."""

    name: str
    seeds: list[tuple[str, bytes]]
    mutate: Callable[[bytes, random.Random], bytes]
    load: Callable[[Path], object]
    suffix: str
    spec: bool = False  # the case is a robot spec string, not a file


def _load_task(path):
    from modarm.task import load_task, validate_task

    task = load_task(path)
    validate_task(task)  # what the reader accepted the in-code checks accept too
    return task


def _load_path(path):
    from modarm.task.tables import read_path

    return read_path(path)


def _load_points(path):
    """As ft-check reads points, accepting every space's width (2, 3 or 6 numbers)."""
    from modarm.task.tables import read_table

    return read_table(path, (2, 3, 6), what="CSV points file")


def _load_robot(path_or_spec):
    from modarm.cli_inputs import load_robot

    return load_robot(path_or_spec)


def _load_result(path):
    """A robot or design file as the analysis commands and render read it."""
    from modarm.cli_inputs import (
        check_robot_document,
        check_task_reference,
        load_robot,
        read_document,
    )

    chain = load_robot(path)
    doc = read_document(path)
    check_robot_document(doc, str(path))
    check_task_reference(doc, str(path))
    if doc.get("schema", "").startswith("modarm.design"):
        from modarm.render.robot import as_robot, check_result

        check_result(as_robot(doc, str(path)))
    return chain


def design_seed() -> bytes:
    """A small ``modarm.design/1`` document (a short search on the paper's task)."""
    from modarm.design.search import SearchOptions, design
    from modarm.export.results import _jsonable
    from modarm.task import load_task

    task = load_task(FIG4)
    res = design(task, seed=1, budget=2, options=SearchOptions(chain_budget=2))
    doc = res.to_dict()
    return (json.dumps(_jsonable({**doc, "modarm_version": "0"}), indent=1) + "\n").encode()


def robot_seed() -> bytes:
    from modarm.assembly import parse_assembly
    from modarm.assembly.to_dh import to_dh
    from modarm.export.results import _jsonable, robot_payload
    from modarm.task import load_task

    task = load_task(FIG4)
    chain = to_dh(parse_assembly(TABLE1), task.catalog, task.options.world_T_base)
    return (json.dumps(_jsonable(robot_payload(chain)), indent=1) + "\n").encode()


def kinds() -> dict[str, Kind]:
    """Every kind the acceptance of issue 11 names, with its seeds."""
    rd = lambda p: Path(p).read_bytes()
    return {
        "paper": Kind("paper task files", [("fig4", rd(FIG4))], mutate_text, _load_task,
                      ".task"),
        "toml": Kind("TOML task files", [("fig4", rd(FIG4_TOML)),
                                         ("ft", rd(EXAMPLES / "ft-task.toml"))],
                     mutate_text, _load_task, ".toml"),
        "path": Kind("path CSVs", [("circle", rd(CIRCLE)),
                                   ("spatial", rd(EXAMPLES / "paths" / "spatial4-circle-ok.csv"))],
                     mutate_text, _load_path, ".csv"),
        "points": Kind("points CSVs", [("points5", rd(POINTS5)), ("poses", rd(POSE_POINTS))],
                       mutate_text, _load_points, ".csv"),
        "spec": Kind("robot specs", [(s, s.encode()) for s in (
            "planar:1,1,1", "planar:1,1,1,0.5", "template:5dof?a=0.3&b=0.2",
            "template:8dof?scale=2", "template:5dof")], mutate_spec, _load_robot, "",
            spec=True),
        "json": Kind("robot/design JSON files", [
            ("spatial4", rd(EXAMPLES / "paths" / "spatial4.robot.json")),
            ("table2", robot_seed()), ("design", design_seed())], mutate_json, _load_result,
            ".json"),
    }


@dataclass
class Tally:
    """Counts of one kind's cases."""

    cases: int = 0
    accepted: int = 0
    refused: int = 0
    with_line: int = 0
    located: int = 0  # with a line, or (JSON documents) the JSON path of the bad value
    findings: list[str] = field(default_factory=list)
    seconds: float = 0.0


_JSON_PATH_RE = re.compile(r": (?:schema|dh|base|tool|assembly|postures)(?:\.\w+|\[\d+\])*: ")


def run_kind(kind: Kind, n: int, folder: Path, seed: int = 0, first: int = 0) -> Tally:
    """Run cases ``first .. first + n - 1`` of ``kind`` in ``folder``; return the tally."""
    tally = Tally()
    t0 = time.perf_counter()
    for case in range(first, first + n):
        rng = random.Random(f"{kind.name}/{seed}/{case}")
        name, data = kind.seeds[case % len(kind.seeds)]
        for _ in range(rng.randint(1, 4)):
            data = kind.mutate(data, rng)
        if kind.spec:
            target = data.decode("utf-8", "replace")
            path = Path(target.strip())
        else:
            path = folder / f"{kind.name.split()[0].replace('/', '-')}-{case}{kind.suffix}"
            path.write_bytes(data)
            target = path
        tally.cases += 1
        try:
            kind.load(target)
            tally.accepted += 1
        except Exception as exc:  # noqa: BLE001 - judging what came out is the point
            tally.refused += 1
            if kind.spec:
                bad = None if isinstance(exc, RobotFileError) and "\n" not in str(exc) \
                    else f"{type(exc).__name__}: {exc}"
            else:
                bad = check_error(exc, path, data)
                rest = str(exc)[len(str(path)):]
                if bad is None and rest[:1] == ":" and rest[1:].split(":", 1)[0].isdigit():
                    tally.with_line += 1
                    tally.located += 1
                elif bad is None and _JSON_PATH_RE.match(rest):
                    tally.located += 1
            if bad is not None:
                tally.findings.append(f"{kind.name} case {case} (seed {name}): {bad}")
        if not kind.spec:
            path.unlink()
    tally.seconds = time.perf_counter() - t0
    return tally


__all__ = ["Kind", "Tally", "check_error", "kinds", "mutate_json", "mutate_spec",
           "mutate_text", "run_kind"]
