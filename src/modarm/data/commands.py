"""``modarm examples [NAME] [--copy DIR]``: list, locate or copy the shipped examples.

Every example has a name (:data:`modarm.data.EXAMPLES`) that the other commands accept in
place of the file (``modarm design paper-fig4``). ``--copy DIR`` without a name copies the
whole examples folder (what the README's ``examples/...`` paths name); with a name, that
example (a module database with its meshes, a CoBRA task with the assets it names). A file
already in DIR with the same content is left alone; one with other content is refused before
anything is copied.
"""

from __future__ import annotations

import argparse

HELP_EXAMPLES = (
    "modarm examples                    # every example's name and what it is",
    "modarm examples --copy examples    # all of them into ./examples (the README's paths)",
    "modarm examples paper-fig4         # the installed path of one (any command takes the name)",
)


def register(subparsers) -> None:
    """Add the ``examples`` subcommand."""
    from modarm.cli_inputs import epilog

    p = subparsers.add_parser(
        "examples", help="list or copy the shipped examples (their names work as files)",
        description="List the examples shipped with modarm (tasks, points and path CSVs, "
                    "robots, module databases, CoBRA tasks), print one's path, or copy them. "
                    "Every command accepts an example's name where it expects a file; a real "
                    "file of that name wins.",
        **epilog(*HELP_EXAMPLES))
    p.add_argument("name", nargs="?", default=None, metavar="NAME",
                   help="an example (default: all); without --copy, print its installed path")
    p.add_argument("--copy", default=None, metavar="DIR",
                   help="copy the example(s) into this folder (created if missing)")
    p.set_defaults(run=run)


def _files(example) -> tuple[str, list[str]]:
    """(root under modarm/data, files relative to it) of one example."""
    import json

    from modarm.data import data_root

    root = data_root()
    if example.kind == "modules":
        folder = root / example.path.rsplit("/", 1)[0]
        return "modules", sorted(p.relative_to(root / "modules").as_posix()
                                 for p in folder.rglob("*") if p.is_file())
    if example.path.startswith("tasks/cobra/"):
        rel = example.path.removeprefix("tasks/cobra/")
        out = [rel]
        try:
            doc = json.loads((root / example.path).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            doc = None
        for name in sorted(_named_files(doc)):
            if (root / "tasks/cobra" / name).is_file():
                out.append(name)
        return "tasks/cobra", out
    return "examples", [example.path.removeprefix("examples/")]


def _named_files(doc) -> set[str]:
    """The ``"file"`` values anywhere in a CoBRA task document (its mesh assets)."""
    found = set()
    stack = [doc]
    while stack:
        x = stack.pop()
        if isinstance(x, dict):
            f = x.get("file")
            if isinstance(f, str) and ".." not in f and not f.startswith("/"):
                found.add(f)
            stack.extend(x.values())
        elif isinstance(x, list):
            stack.extend(x)
    return found


def _all_examples() -> tuple[str, list[str]]:
    """Every file of the examples folder but its pictures (which the wheel does not ship)."""
    from modarm.data import examples_root

    root = examples_root()
    files = sorted(p.relative_to(root).as_posix() for p in root.rglob("*")
                   if p.is_file() and p.relative_to(root).parts[0] != "figures"
                   and "__pycache__" not in p.parts)
    return "examples", files


def copy(name: str | None, directory) -> tuple[list, int]:
    """Copy an example (all when ``name`` is None) into ``directory``; (files written,
    files already there with the same content).

    Raises
    ------
    RequestError
        An unknown name, or a file in the way with other content (before any copy).
    """
    import os
    import shutil
    from pathlib import Path

    from modarm._io import deferred_sigint
    from modarm.data import data_root
    from modarm.errors import RequestError

    if name is None:
        root, files = _all_examples()
    else:
        root, files = _files(_find(name))
    src = data_root() / root
    dest = Path(directory)
    if dest.exists() and not dest.is_dir():
        raise RequestError(f"--copy {directory}: expected a folder, got a file")
    todo, same = [], 0
    for rel in files:
        target = dest / rel
        if target.exists() or target.is_symlink():
            if target.is_file() and target.read_bytes() == (src / rel).read_bytes():
                same += 1
                continue
            raise RequestError(f"--copy {directory}: {target} is in the way (other content); "
                               "expected a folder without it, nothing copied")
        todo.append(rel)
    written = []
    with deferred_sigint():
        for rel in todo:
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = target.with_name(f".{target.name}.modarm-tmp")
            shutil.copyfile(src / rel, tmp)
            os.replace(tmp, target)
            written.append(target)
    return written, same


def _find(name: str):
    from modarm.data import close_examples, find_example
    from modarm.errors import RequestError

    ex = find_example(name)
    if ex is None:
        close = close_examples(name)
        hint = f" (close: {', '.join(close)})" if close else ""
        raise RequestError(f"{name}: expected an example name (modarm examples lists them), "
                           f"got no such example{hint}")
    return ex


def run(args: argparse.Namespace) -> int:
    """List, locate or copy (see the module docstring)."""
    from modarm.data import EXAMPLES, data_root

    if args.copy is not None:
        written, same = copy(args.name, args.copy)
        note = f" ({same} already there)" if same else ""
        print(f"copied {len(written)} file(s) into {args.copy}{note}")
        return 0
    if args.name is not None:
        print(data_root() / _find(args.name).path)
        return 0
    width = max(len(ex.name) for ex in EXAMPLES)
    print("examples shipped with modarm (a name works wherever a file goes):")
    for ex in EXAMPLES:
        print(f"  {ex.name.ljust(width)}  {ex.description}")
    print("modarm examples NAME prints its path; modarm examples --copy DIR copies the "
          "examples folder")
    return 0
