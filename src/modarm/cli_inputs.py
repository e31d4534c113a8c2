"""The command line's inputs, checked at the boundary before any work.

- bounds of numeric options (:class:`Bound`, :func:`check_bounds`): a bad option is one
  line ``modarm CMD: error: --grid: expected ..., got ...`` and exit status 2;
- robot specs and robot/design documents (:func:`load_robot`, :func:`read_document`,
  :func:`check_robot_document`): every malformed, non-finite, oversized or nonsensical
  robot is one :class:`~modarm.errors.RobotFileError` ``FILE: JSON.path: expected ...,
  got ...`` (``FILE:LINE: ...`` for a syntax error), never an exception from deeper down.

The bounds are those of :mod:`modarm.limits`. Importing this module imports only the
standard library and modarm's bottom layer (the commands' ``register`` functions use it).
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import parse_qsl

from modarm import limits as L
from modarm._io import InputReadError, read_input
from modarm.errors import RequestError, RobotFileError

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


# --------------------------------------------------------------------------- robot documents

def read_document(path: str | os.PathLike) -> Any:
    """A JSON (or, by suffix, TOML) document, every failure a one-line RobotFileError.

    At most ``MAX_INPUT_BYTES``; UTF-8; JSON's non-standard ``NaN``/``Infinity`` literals,
    integers of thousands of digits and nesting too deep for the parser are refused too.
    """
    name = os.fspath(path)
    try:
        raw = read_input(name, "robot or result file")
    except InputReadError as exc:
        raise RobotFileError(f"{name}: cannot read: expected {exc.expected}, got {exc.got}") \
            from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise RobotFileError(f"{name}:{line}: expected UTF-8 text, got binary data "
                             f"(byte 0x{raw[exc.start]:02x})") from None
    text = text.removeprefix("\ufeff")
    if Path(name).suffix.lower() == ".toml":
        import tomllib

        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            msg = str(exc)
            line = msg.rsplit("line ", 1)[-1].split(",")[0] if "line " in msg else ""
            where = f"{name}:{line}" if line.isdigit() else name
            raise RobotFileError(f"{where}: expected valid TOML, got {_show(msg, 80)}") \
                from None
        except (ValueError, RecursionError, OverflowError) as exc:
            raise RobotFileError(f"{name}: expected valid TOML of sensible size, got "
                                 f"{type(exc).__name__}") from None

    def no_constant(token: str):
        raise ValueError(f"the non-standard JSON literal {token}")

    try:
        return json.loads(text, parse_constant=no_constant)
    except json.JSONDecodeError as exc:
        raise RobotFileError(f"{name}:{exc.lineno}: expected JSON ({exc.msg}, column "
                             f"{exc.colno})") from None
    except RecursionError:
        raise RobotFileError(f"{name}: expected JSON, got values nested too deeply") from None
    except ValueError as exc:  # a NaN/Infinity literal, an integer beyond the digit limit
        reason = str(exc).split(";")[0]
        m = _NONSTANDARD_RE.search(text)
        where = f"{name}:{text.count(chr(10), 0, m.start()) + 1}" if m else name
        raise RobotFileError(f"{where}: expected standard JSON numbers, got {reason}") \
            from None


#: where json.loads met NaN, Infinity or a number of thousands of digits (it does not say)
_NONSTANDARD_RE = re.compile(r'(?<![\w."])(?:-?(?:NaN|Infinity)\b|-?[0-9]{4000,})')


_DH_KEYS = ("d", "a", "alpha_deg", "theta_offset_deg", "theta_min_deg", "theta_max_deg",
            "locked_deg")
_LENGTH_KEYS = ("d", "a")


def _num(value: Any, where: str, bound: float, *, null: bool = False) -> None:
    if value is None and null:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RobotFileError(f"{where}: expected a number, got {_show(value)}")
    try:
        f = float(value)
    except OverflowError:
        raise RobotFileError(f"{where}: expected a finite number, got an integer of "
                             f"{len(str(value))} digits") from None
    if not math.isfinite(f) or abs(f) > bound:
        raise RobotFileError(f"{where}: expected a finite number within +-{bound:g}, "
                             f"got {_show(value)}")


def _matrix(value: Any, where: str) -> None:
    if value is None:
        return
    if (not isinstance(value, list) or len(value) != 4
            or any(not isinstance(r, list) or len(r) != 4 for r in value)):
        raise RobotFileError(f"{where}: expected a 4x4 matrix (a list of 4 lists of 4 "
                             f"numbers), got {_show(value)}")
    for i, r in enumerate(value):
        for j, x in enumerate(r):
            _num(x, f"{where}[{i}][{j}]", L.MAX_MAGNITUDE)


def check_robot_document(doc: Any, source: str) -> None:
    """Check a ``modarm.robot/1`` or ``modarm.design/1`` document before it is used.

    The ``schema``, the ``dh`` rows (at most ``MAX_DOF``; lengths within
    ``MAX_MAGNITUDE``, angles within ``MAX_ANGLE_DEG``, ``null`` limits for none), the
    ``base`` and ``tool`` matrices and, if present, the ``assembly`` rows and ``postures``.

    Raises
    ------
    RobotFileError
        ``SOURCE: JSON.path: expected ..., got ...``.
    """
    if not isinstance(doc, dict):
        raise RobotFileError(f"{source}: expected a JSON object with a 'dh' key, got "
                             f"{type(doc).__name__}")
    schema = doc.get("schema", "modarm.robot/1")
    if not isinstance(schema, str) or schema.split("/")[0] not in ("modarm.robot",
                                                                     "modarm.design"):
        raise RobotFileError(f"{source}: schema: expected 'modarm.robot/1' or "
                             f"'modarm.design/1', got {_show(schema)}")
    dh = doc.get("dh")
    if not isinstance(dh, dict):
        raise RobotFileError(f"{source}: dh: expected an object with a list 'rows', got "
                             f"{_show(dh)}")
    rows = dh.get("rows")
    if not isinstance(rows, list) or not 1 <= len(rows) <= L.MAX_DOF:
        got = f"{len(rows)} rows" if isinstance(rows, list) else _show(rows)
        raise RobotFileError(f"{source}: dh.rows: expected a non-empty list 'rows' of at most "
                             f"{L.MAX_DOF} rows, got {got}")
    for i, row in enumerate(rows):
        where = f"{source}: dh.rows[{i}]"
        if not isinstance(row, dict):
            raise RobotFileError(f"{where}: expected an object, got {_show(row)}")
        for key, value in row.items():
            if key not in _DH_KEYS:
                raise RobotFileError(f"{where}: expected keys {', '.join(_DH_KEYS)}, got "
                                     f"{_show(key)}")
            bound = L.MAX_MAGNITUDE if key in _LENGTH_KEYS else L.MAX_ANGLE_DEG
            _num(value, f"{where}.{key}", bound,
                 null=key in ("theta_min_deg", "theta_max_deg"))
        lo, hi = row.get("theta_min_deg"), row.get("theta_max_deg")
        if lo is not None and hi is not None and lo > hi:
            raise RobotFileError(f"{where}: expected theta_min_deg <= theta_max_deg, got "
                                 f"{lo} > {hi}")
    for key in ("base", "tool"):
        _matrix(doc.get(key), f"{source}: {key}")
    if "assembly" in doc:
        _check_assembly(doc["assembly"], source)
    if "postures" in doc:
        _check_postures(doc["postures"], len(rows), source)


def check_task_reference(doc: dict, source: str) -> None:
    """The task file a design names (``inputs.task``, which render and export look up): a
    name the system can look up (no NUL byte, not too long), else RobotFileError."""
    inputs = doc.get("inputs") if isinstance(doc, dict) else None
    if isinstance(inputs, dict) and isinstance(inputs.get("task"), str):
        _check_file_name(inputs["task"], Path(source).parent, f"{source}: inputs.task")


def _check_file_name(name: str, folder: Path, where: str) -> None:
    """A string the commands will look up as a file (as given and beside the document):
    the system must be able to look it up (no NUL byte, not too long)."""
    for cand in (name, os.path.join(folder, name)):
        try:
            os.stat(cand)
        except ValueError:
            raise RobotFileError(f"{where}: expected a file name, got a name with a NUL "
                                 "byte") from None
        except OSError as exc:
            if exc.errno == errno.ENAMETOOLONG:
                raise RobotFileError(f"{where}: expected a file name, got a name of "
                                     f"{len(name):,} characters") from None


def _int(value: Any, where: str, lo: int = 0, hi: int = 10**18) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise RobotFileError(f"{where}: expected an integer from {lo} to {hi}, got "
                             f"{_show(value)}")


def _check_assembly(items: Any, source: str) -> None:
    if not isinstance(items, list) or not 1 <= len(items) <= L.MAX_DOF:
        raise RobotFileError(f"{source}: assembly: expected a list of 1 to {L.MAX_DOF} rows, "
                             f"got {_show(items)}")
    for i, it in enumerate(items):
        where = f"{source}: assembly[{i}]"
        if not isinstance(it, dict):
            raise RobotFileError(f"{where}: expected an object, got {_show(it)}")
        _int(it.get("link"), f"{where}.link")
        _int(it.get("orientation"), f"{where}.orientation", 0, L.MAX_ORIENTATIONS - 1)
        joint = it.get("joint")
        if joint != "wrist":
            _int(joint, f"{where}.joint")
        if "wrist" in it:
            _int(it["wrist"], f"{where}.wrist")


def _check_postures(items: Any, n: int, source: str) -> None:
    if not isinstance(items, list) or len(items) > L.MAX_POINTS:
        raise RobotFileError(f"{source}: postures: expected a list of at most "
                             f"{L.MAX_POINTS} postures, got {_show(items)}")
    for i, p in enumerate(items):
        where = f"{source}: postures[{i}]"
        if not isinstance(p, dict):
            raise RobotFileError(f"{where}: expected an object, got {_show(p)}")
        _int(p.get("point"), f"{where}.point", 1, L.MAX_POINTS)
        theta = p.get("theta_deg")
        if not isinstance(theta, list) or len(theta) > L.MAX_DOF:
            raise RobotFileError(f"{where}.theta_deg: expected a list of joint angles, got "
                                 f"{_show(theta)}")
        for j, x in enumerate(theta):
            _num(x, f"{where}.theta_deg[{j}]", L.MAX_ANGLE_DEG)
        for key in ("isotropy", "penalty"):
            if key in p:
                _num(p[key], f"{where}.{key}", L.MAX_MAGNITUDE ** 2, null=True)


# --------------------------------------------------------------------------- robot specs

def _check_builtin(spec: str) -> None:
    """Bounds of ``planar:...`` and ``template:...`` beyond what their parser checks."""
    if spec.startswith("planar:"):
        cells = [c for c in spec[len("planar:"):].split(",") if c.strip()]
        if len(cells) > L.MAX_DOF:
            raise RobotFileError(f"robot {_show(spec)}: expected at most {L.MAX_DOF} link "
                                 f"lengths, got {len(cells)}")
        for c in cells:
            try:
                x = float(c)
            except ValueError:
                return  # the parser names it
            if math.isfinite(x) and abs(x) > L.MAX_MAGNITUDE:
                raise RobotFileError(f"robot {_show(spec)}: expected link lengths within "
                                     f"{L.MAX_MAGNITUDE:g}, got {c.strip()}")
        return
    if spec.startswith("template:"):
        _, _, query = spec.partition("?")
        for key, value in parse_qsl(query, keep_blank_values=True):
            try:
                x = float(value)
            except ValueError:
                return  # the parser names it
            if key in ("a", "b") and not 0.0 <= x <= L.MAX_MAGNITUDE:
                raise RobotFileError(f"robot {_show(spec)}: expected the offset {key} of "
                                     f"paper Table 3 from 0 to {L.MAX_MAGNITUDE:g}, got "
                                     f"{value}")
            if key == "scale" and not 0.0 < x <= L.MAX_MAGNITUDE:
                raise RobotFileError(f"robot {_show(spec)}: expected a scale > 0 and <= "
                                     f"{L.MAX_MAGNITUDE:g}, got {value}")


def is_builtin(spec: str) -> bool:
    """``planar:...`` or ``template:...`` (not a file)."""
    spec = str(spec).strip()
    return spec.startswith(("planar:", "template:"))


def load_robot(spec: str | os.PathLike):
    """The DHChain of a robot spec, checked (the ``ROBOT`` argument of the commands).

    Built-ins go to :func:`modarm.faults.robots.load_robot` after their bounds are checked;
    files are read and checked here (:func:`read_document`, :func:`check_robot_document`)
    and built by :func:`modarm.export.results.chain_from_dict`. The chain must reach
    beyond its base (some length > 0) and have at least one free joint.

    Raises
    ------
    RobotFileError
        One line naming the spec or file and where in it.
    """
    from modarm.faults.robots import load_robot as builtin_robot

    text = str(os.fspath(spec)).strip()
    if is_builtin(text):
        _check_builtin(text)
        chain = builtin_robot(text)
    else:
        path = Path(text)
        try:
            is_file, is_dir = path.is_file(), path.is_dir()
        except (OSError, ValueError):  # a name too long for the system, a NUL byte
            is_file = is_dir = False
        if not is_file:
            name = text if len(text) <= 80 else text[:77] + "..."
            raise RobotFileError(f"{name}: expected a robot file or a built-in "
                                 f"robot (planar:L1,L2,..., template:5dof, template:8dof), "
                                 f"got {'a directory' if is_dir else 'no such file'}")
        doc = read_document(path)
        check_robot_document(doc, text)
        from modarm.export.results import chain_from_dict

        chain = chain_from_dict(doc, text)
    check_chain(chain, text)
    return chain


def check_chain(chain, source: str) -> None:
    """A chain the analyses can use: a free joint, and some length > 0 (a reach)."""
    import numpy as np

    if chain.dof < 1:
        raise RobotFileError(f"{source}: expected a robot with a free joint, got every joint "
                             "locked")
    reach = (np.abs(chain.a).sum() + np.abs(chain.d).sum()
             + np.linalg.norm(np.asarray(chain.n_T_tool)[:3, 3]))
    if not reach > 0.0:
        raise RobotFileError(f"{source}: expected a robot that reaches beyond its base (some "
                             "link length, offset or tool length > 0), got every length 0")


__all__ = ["BUDGET", "PICTURE_SUFFIXES", "SEED", "WORKERS", "Bound", "check_bounds",
           "check_chain", "check_picture_suffix",
           "check_robot_document", "check_task_reference", "is_builtin", "load_robot",
           "read_document"]
