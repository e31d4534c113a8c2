"""The command line's inputs, checked at the boundary before any work.

- bounds of numeric options (:class:`Bound`, :func:`check_bounds`): a bad option is one
  line ``modarm CMD: error: --grid: expected ..., got ...`` and exit status 2;
- robot specs and robot/design documents: the library's own checks
  (:func:`modarm.load_robot`, :func:`modarm.robot.check_robot_document`) under the names the
  commands use; every malformed, non-finite, oversized or nonsensical robot is one
  :class:`~modarm.errors.RobotFileError` ``FILE: JSON.path: expected ..., got ...``
  (``FILE:LINE: ...`` for a syntax error), never an exception from deeper down.

The bounds are those of :mod:`modarm.limits`. Importing this module imports only the
standard library and modarm's bottom layer (the commands' ``register`` functions use it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from modarm import limits as L
from modarm.errors import RequestError

# --------------------------------------------------------------------------- option bounds


@dataclass(frozen=True)
class Bound:
    """The range of a numeric option: ``lo <= value <= hi`` (``above``: ``lo < value``).

    A float option must also be finite; ``None`` (an option not given) is always fine.
    """

    lo: float | None = None
    hi: float | None = None
    above: bool = False

    def check(self, value, option: str) -> None:
        """Raise RequestError ``OPTION: expected ..., got ...`` when ``value`` is outside."""
        if value is None:
            return
        is_int = isinstance(value, int) and not isinstance(value, bool)
        lo = self.lo if self.lo is not None else (None if is_int else -L.MAX_MAGNITUDE)
        hi = self.hi if self.hi is not None else (None if is_int else L.MAX_MAGNITUDE)
        kind = "an integer" if is_int else "a number"
        fmt = (lambda x: f"{x:,}") if is_int else (lambda x: f"{x:g}")
        if lo is not None and hi is not None:
            want = (f"{kind} > {fmt(lo)} and <= {fmt(hi)}" if self.above
                    else f"{kind} from {fmt(lo)} to {fmt(hi)}")
        elif lo is not None:
            want = f"{kind} {'>' if self.above else '>='} {fmt(lo)}"
        else:
            want = f"{kind} <= {fmt(hi)}"
        ok = is_int or math.isfinite(value)
        if lo is not None:
            ok = ok and (value > lo if self.above else value >= lo)
        if hi is not None:
            ok = ok and value <= hi
        if not ok:
            raise RequestError(f"{option}: expected {want}, got {_show(value)}")


#: the bounds of options several commands share (``dest`` -> Bound)
SEED = Bound(0, L.MAX_SEED)
WORKERS = Bound(1, L.MAX_WORKERS)
BUDGET = Bound(1, L.MAX_BUDGET)


def check_bounds(args, bounds: dict[str, Bound]) -> None:
    """Check the options ``args.<dest>`` against ``bounds`` (option ``--dest-with-dashes``).

    Raises
    ------
    RequestError
        One line ``--OPTION: expected ..., got ...`` for the first one outside its bounds.
    """
    for dest, bound in bounds.items():
        value = getattr(args, dest, None)
        if isinstance(value, (list, tuple)):
            for v in value:
                bound.check(v, "--" + dest.replace("_", "-"))
        else:
            bound.check(value, "--" + dest.replace("_", "-"))


#: picture formats of ``-o`` / ``--png`` (by suffix; what matplotlib's Agg canvas writes)
PICTURE_SUFFIXES = (".png", ".pdf", ".svg", ".eps", ".ps")


def check_picture_suffix(path, option: str) -> None:
    """A picture file name with a known suffix (else one line, before any work)."""
    suffix = Path(str(path)).suffix.lower()
    if suffix not in PICTURE_SUFFIXES:
        raise RequestError(f"{option} {path}: expected a picture file ending in "
                           f"{', '.join(PICTURE_SUFFIXES)}, got {suffix or 'no suffix'}")


def _show(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- help texts

#: what a ROBOT argument may be (the help of ftws, ft-check, trajectory)
ROBOT_HELP = ("a built-in: planar:L1,L2,... (a planar chain of these link lengths, e.g. "
              "planar:1,1,1), template:5dof or template:8dof (Tables 3, 4; options "
              "?a=0.3&b=0.2&scale=1, e.g. 'template:5dof?a=0.3&b=0.2'); or a robot file "
              "(modarm.robot/1, as modarm dh --json writes), a design result "
              "(modarm.design/1), or an example's name (modarm examples)")

#: what a TASK argument may be
TASK_HELP = ("task file: the paper's Fig. 4 format (.task), TOML (.toml) or a CoBRA task "
             "(.json); or an example's name (modarm examples), e.g. paper-fig4")

#: what a --modules option may be
MODULES_HELP = ("a module database (CoBRA/timor modules.json) or a shipped one's name "
                "(IMPROV, geometric_primitive_modules)")


def help_formatter():
    """The formatter class of every subcommand's help (:class:`argparse.HelpFormatter`
    wrapping the description's paragraphs, the ``examples:`` epilog kept as written)."""
    import argparse
    import textwrap

    class HelpFormatter(argparse.RawDescriptionHelpFormatter):
        def _fill_text(self, text, width, indent):
            if text.startswith("examples:"):
                return super()._fill_text(text, width, indent)
            paragraphs = [" ".join(p.split()) for p in text.split("\n\n")]
            return "\n\n".join(textwrap.fill(p, width, initial_indent=indent,
                                               subsequent_indent=indent) for p in paragraphs)

    return HelpFormatter


def epilog(*lines: str) -> dict:
    """The ``add_parser`` keywords of a subcommand's ``--help`` ending: ``examples:`` and the
    given command lines (each ``modarm ...  # what it does``), and the formatter."""
    return {"epilog": "examples:\n" + "".join(f"  {line}\n" for line in lines),
            "formatter_class": help_formatter()}


# --------------------------------------------------------------------------- input files


class InputFile:
    """An argparse ``type=`` for an input file that may be given by an example's name.

    A path that exists is kept as given (a real file of that name wins); else an example of
    one of ``kinds`` called so (:func:`modarm.data.find_example`, ``modarm examples``) gives
    its installed path; else, for a bare name (no folder) close to some example names, the
    argument is refused with the usual one-line file error naming them; else it is kept,
    for the loader's own error. Built-in robot specs (``planar:...``, ``template:...``) are kept.
    """

    def __init__(self, *kinds: str):
        self.kinds = kinds

    def __call__(self, text: str) -> str:
        import argparse
        import os

        from modarm import data

        if is_builtin(text) or text == "-":
            return text
        try:
            if os.path.exists(text):
                return text
        except (OSError, ValueError):
            return text
        path = data.example_path(text, self.kinds)
        if path is not None:
            return str(path)
        bare = "/" not in text and os.sep not in text
        close = data.close_examples(text, self.kinds) if bare else []
        if close:
            what = data.KIND_NAMES[self.kinds[0]]
            raise argparse.ArgumentTypeError(
                f"{text}: expected an existing {what} or an example name, got no such file "
                f"(close example names: {', '.join(close)}; modarm examples lists them)")
        return text

    def __repr__(self) -> str:  # argparse names the type in some messages
        return "file"


# --------------------------------------------------------------------------- tasks

def task_inputs(path, task) -> list[tuple[str, str]]:
    """The input files of a task for :func:`modarm._io.check_outputs`: the task file and,
    for a module-database catalog, the database."""
    out = [("TASK", path)]
    file = getattr(task.catalog, "file", None)
    if file:
        out.append(("the task's module database", file))
    return out


# --------------------------------------------------------------------------- robots

def read_document(path):
    """A robot or result document (:func:`modarm.export.results.read_document`)."""
    from modarm.export.results import read_document as read

    return read(path)


def check_robot_document(doc, source: str) -> None:
    """:func:`modarm.robot.check_robot_document` (every value of a robot or design file)."""
    from modarm.robot import check_robot_document as check

    check(doc, source)


def check_task_reference(doc, source: str) -> None:
    """:func:`modarm.robot.check_task_reference` (the task file a design names)."""
    from modarm.robot import check_task_reference as check

    check(doc, source)


def is_builtin(spec) -> bool:
    """``planar:...`` or ``template:...`` (not a file)."""
    return str(spec).strip().startswith(("planar:", "template:"))


def load_robot_spec(spec):
    """``modarm.load_robot(spec)`` with the command line's bounds of a built-in spec
    (:func:`modarm.faults.robots.check_builtin`: at most MAX_DOF links, lengths within
    MAX_MAGNITUDE, Table 3's offsets >= 0, a scale > 0); the library takes any."""
    from modarm.faults.robots import check_builtin, is_builtin
    from modarm.robot import load_robot as load

    if is_builtin(spec):
        check_builtin(str(spec).strip())
    return load(spec)


def load_robot(spec):
    """The DHChain of a robot spec, checked: ``load_robot_spec(spec).chain``."""
    return load_robot_spec(spec).chain


def check_chain(chain, source: str) -> None:
    """:func:`modarm.faults.robots.check_chain` (a free joint and a reach)."""
    from modarm.faults.robots import check_chain as check

    check(chain, source)


__all__ = [
    "BUDGET",
    "PICTURE_SUFFIXES",
    "SEED",
    "WORKERS",
    "Bound",
    "InputFile",
    "MODULES_HELP",
    "ROBOT_HELP",
    "TASK_HELP",
    "check_bounds",
    "check_chain",
    "check_picture_suffix",
    "check_robot_document",
    "check_task_reference",
    "epilog",
    "help_formatter",
    "is_builtin",
    "load_robot",
    "load_robot_spec",
    "read_document",
    "task_inputs",
]
