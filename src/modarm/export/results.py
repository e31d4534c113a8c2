"""JSON documents of modarm (docs/DESIGN.md's file contracts): reading, writing, D-H chains.

- :func:`write_json_atomic` ``(path, payload)``: adds ``modarm_version``, writes a temporary
  file beside the target and renames it, so a result is either whole or absent.
- :func:`read_document` ``(path)``: a JSON (or, by suffix, TOML) document, every failure one
  :class:`~modarm.errors.RobotFileError` line (``FILE:LINE: ...`` for a syntax error).
- :func:`chain_to_dict` / :func:`chain_from_dict`: the ``dh``, ``base``, ``tool`` keys that
  ``modarm.robot/1``, ``modarm.design/1`` and the analyses' results share (angles in
  degrees, lengths in the task's unit); :func:`check_chain_document` checks them first.
- :func:`load_robot_file` ``(path) -> DHChain``: the chain of a ``modarm.robot/1`` file or a
  ``modarm.design/1`` result (:func:`modarm.load_robot` reads the whole robot: assembly,
  postures, task).

This layer knows D-H chains only, not tasks or assemblies.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from modarm import limits as L
from modarm._io import InputReadError, read_input, write_text_atomic
from modarm._version import __version__
from modarm.errors import RobotFileError
from modarm.kinematics.dh import DHChain

ROBOT_SCHEMA = "modarm.robot/1"
DESIGN_SCHEMA = "modarm.design/1"


# --------------------------------------------------------------------------- writing

def jsonable(obj):
    """``obj`` as plain JSON values: numpy arrays and numbers, paths; inf and NaN -> null."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        if math.isinf(f) or math.isnan(f):  # JSON has neither: unlimited joints are null
            return None
        return f
    if isinstance(obj, Path):
        return str(obj)
    return obj


_jsonable = jsonable  # the name the fuzz tests of issue 11 use


def write_json_atomic(path, payload: dict) -> Path:
    """Write ``payload`` (plus ``modarm_version``) as JSON to ``path`` atomically.

    Infinite and NaN floats become ``null``; numpy values become plain JSON.
    """
    path = Path(path)
    data = dict(payload)
    data.setdefault("modarm_version", __version__)
    return write_text_atomic(path, json.dumps(jsonable(data), indent=1) + "\n")


# --------------------------------------------------------------------------- reading

def _show(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


#: where json.loads met NaN, Infinity or a number of thousands of digits (it does not say)
_NONSTANDARD_RE = re.compile(r'(?<![\w."])(?:-?(?:NaN|Infinity)\b|-?[0-9]{4000,})')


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


# --------------------------------------------------------------------------- checking

def check_number(value: Any, where: str, bound: float, *, null: bool = False) -> None:
    """A JSON number within ``+-bound`` (``null`` allowed when ``null``), else one line."""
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


def check_matrix(value: Any, where: str) -> None:
    """``None`` or a 4x4 list of finite numbers (rigidity is checked when it is built)."""
    if value is None:
        return
    if (not isinstance(value, list) or len(value) != 4
            or any(not isinstance(r, list) or len(r) != 4 for r in value)):
        raise RobotFileError(f"{where}: expected a 4x4 matrix (a list of 4 lists of 4 "
                             f"numbers), got {_show(value)}")
    for i, r in enumerate(value):
        for j, x in enumerate(r):
            check_number(x, f"{where}[{i}][{j}]", L.MAX_MAGNITUDE)


#: keys of a revolute D-H row (angles in degrees) and of a prismatic one (lengths)
REVOLUTE_KEYS = ("d", "a", "alpha_deg", "theta_offset_deg", "theta_min_deg", "theta_max_deg",
                 "locked_deg")
PRISMATIC_KEYS = ("d", "a", "alpha_deg", "theta_offset_deg", "prismatic", "q_min", "q_max",
                  "locked")
_LENGTHS = ("d", "a", "q_min", "q_max", "locked")


def check_chain_document(doc: Any, source: str) -> None:
    """Check the ``dh``, ``base`` and ``tool`` keys of a document before a chain is built.

    At most ``MAX_DOF`` rows; lengths within ``MAX_MAGNITUDE``, angles within
    ``MAX_ANGLE_DEG``, ``null`` limits for none, ordered limits; 4x4 matrices.

    Raises
    ------
    RobotFileError
        ``SOURCE: JSON.path: expected ..., got ...``.
    """
    if not isinstance(doc, dict):
        raise RobotFileError(f"{source}: expected a JSON object with a 'dh' key, got "
                             f"{type(doc).__name__}")
    dh = doc.get("dh")
    if not isinstance(dh, dict):
        raise RobotFileError(f"{source}: dh: expected an object with a list 'rows', got "
                             f"{_show(dh)}")
    conv = dh.get("convention", "standard")
    if conv != "standard":
        raise RobotFileError(f"{source}: dh.convention: expected 'standard', got {_show(conv)}")
    rows = dh.get("rows")
    if not isinstance(rows, list) or not 1 <= len(rows) <= L.MAX_DOF:
        got = f"{len(rows)} rows" if isinstance(rows, list) else _show(rows)
        raise RobotFileError(f"{source}: dh.rows: expected a non-empty list 'rows' of at most "
                             f"{L.MAX_DOF} rows, got {got}")
    for i, row in enumerate(rows):
        where = f"{source}: dh.rows[{i}]"
        if not isinstance(row, dict):
            raise RobotFileError(f"{where}: expected an object, got {_show(row)}")
        prismatic = row.get("prismatic", False)
        if not isinstance(prismatic, bool):
            raise RobotFileError(f"{where}.prismatic: expected true or false, got "
                                 f"{_show(prismatic)}")
        keys = PRISMATIC_KEYS if prismatic else REVOLUTE_KEYS
        lo_key, hi_key = ("q_min", "q_max") if prismatic else ("theta_min_deg", "theta_max_deg")
        for key, value in row.items():
            if key not in keys:
                raise RobotFileError(f"{where}: expected keys {', '.join(keys)}, got "
                                     f"{_show(key)}")
            if key == "prismatic":
                continue
            bound = L.MAX_MAGNITUDE if key in _LENGTHS else L.MAX_ANGLE_DEG
            check_number(value, f"{where}.{key}", bound, null=key in (lo_key, hi_key))
        lo, hi = row.get(lo_key), row.get(hi_key)
        if lo is not None and hi is not None and lo > hi:
            raise RobotFileError(f"{where}: expected {lo_key} <= {hi_key}, got {lo} > {hi}")
    for key in ("base", "tool"):
        check_matrix(doc.get(key), f"{source}: {key}")


# --------------------------------------------------------------------------- D-H chains

def chain_to_dict(chain: DHChain) -> dict:
    """The ``dh``, ``base`` and ``tool`` keys of docs/DESIGN.md for a chain.

    A revolute row: ``d, a, alpha_deg, theta_offset_deg, theta_min_deg, theta_max_deg``
    (``locked_deg`` when locked); a prismatic row: ``d, a, alpha_deg, theta_offset_deg,
    "prismatic": true, q_min, q_max`` (lengths added to ``d``; ``locked`` when locked).
    Infinite limits are written as ``null``.
    """
    def finite(x, f=float):
        return f(x) if math.isfinite(x) else None

    rows = []
    for i in range(chain.n):
        row = {
            "d": float(chain.d[i]),
            "a": float(chain.a[i]),
            "alpha_deg": math.degrees(chain.alpha[i]),
            "theta_offset_deg": math.degrees(chain.theta_offset[i]),
        }
        if chain.prismatic[i]:
            row.update(prismatic=True, q_min=finite(chain.q_min[i]),
                       q_max=finite(chain.q_max[i]))
            if chain.locked[i]:
                row["locked"] = float(chain.locked_q[i])
        else:
            row.update(theta_min_deg=finite(chain.q_min[i], math.degrees),
                       theta_max_deg=finite(chain.q_max[i], math.degrees))
            if chain.locked[i]:
                row["locked_deg"] = math.degrees(chain.locked_q[i])
        rows.append(row)
    return {
        "dh": {"convention": "standard", "rows": rows},
        "base": np.asarray(chain.world_T_base).tolist(),
        "tool": np.asarray(chain.n_T_tool).tolist(),
    }


def robot_payload(chain: DHChain, **extra) -> dict:
    """A whole ``modarm.robot/1`` document for a chain."""
    return {"schema": ROBOT_SCHEMA, **chain_to_dict(chain), **extra}


def _rigid(value, where: str) -> np.ndarray:
    M = np.array(value, dtype=float)
    R = M[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or not np.allclose(M[3], [0, 0, 0, 1]):
        raise RobotFileError(f"{where}: expected a rigid transform (rotation + translation)")
    return M


def chain_from_dict(doc: dict, source: str = "<dict>") -> DHChain:
    """A DHChain from a dict with the ``dh`` (and optional ``base``, ``tool``) keys of
    :func:`chain_to_dict`, checked first by :func:`check_chain_document`."""
    check_chain_document(doc, source)
    cols = {k: [] for k in ("d", "a", "alpha", "theta_offset", "q_min", "q_max", "locked",
                            "locked_q", "prismatic")}
    rad = math.radians
    for row in doc["dh"]["rows"]:
        prismatic = bool(row.get("prismatic", False))
        cols["d"].append(float(row.get("d", 0.0)))
        cols["a"].append(float(row.get("a", 0.0)))
        cols["alpha"].append(rad(row.get("alpha_deg", 0.0)))
        cols["theta_offset"].append(rad(row.get("theta_offset_deg", 0.0)))
        cols["prismatic"].append(prismatic)
        if prismatic:
            lo, hi = row.get("q_min"), row.get("q_max")
            cols["q_min"].append(-math.inf if lo is None else float(lo))
            cols["q_max"].append(math.inf if hi is None else float(hi))
            cols["locked"].append("locked" in row)
            cols["locked_q"].append(float(row.get("locked", 0.0)))
        else:
            lo, hi = row.get("theta_min_deg"), row.get("theta_max_deg")
            cols["q_min"].append(-math.inf if lo is None else rad(lo))
            cols["q_max"].append(math.inf if hi is None else rad(hi))
            cols["locked"].append("locked_deg" in row)
            cols["locked_q"].append(rad(row.get("locked_deg", 0.0)))
    base = (_rigid(doc["base"], f"{source}: base") if doc.get("base") is not None
            else np.eye(4))
    tool = (_rigid(doc["tool"], f"{source}: tool") if doc.get("tool") is not None
            else np.eye(4))
    return DHChain(d=cols["d"], a=cols["a"], alpha=cols["alpha"],
                   theta_offset=cols["theta_offset"], q_min=cols["q_min"], q_max=cols["q_max"],
                   world_T_base=base, n_T_tool=tool, locked=cols["locked"],
                   locked_q=cols["locked_q"], prismatic=cols["prismatic"], name=str(source))


def check_schema(doc: Any, source: str, allowed=(ROBOT_SCHEMA, DESIGN_SCHEMA)) -> str:
    """The document's ``schema`` (``modarm.robot/1`` when absent), one of ``allowed``'s kinds."""
    if not isinstance(doc, dict):
        raise RobotFileError(f"{source}: expected a JSON object with a 'dh' key, got "
                             f"{type(doc).__name__}")
    schema = doc.get("schema", ROBOT_SCHEMA)
    kinds = {s.split("/")[0] for s in allowed}
    if not isinstance(schema, str) or schema.split("/")[0] not in kinds:
        want = " or ".join(repr(s) for s in allowed)
        raise RobotFileError(f"{source}: schema: expected {want}, got {_show(schema)}")
    return schema


def load_robot_file(path) -> DHChain:
    """The DHChain of a ``modarm.robot/1`` file (JSON/TOML) or a ``modarm.design/1`` result."""
    doc = read_document(path)
    check_schema(doc, str(path))
    return chain_from_dict(doc, str(path))
