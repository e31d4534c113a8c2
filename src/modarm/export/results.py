"""Result and robot files (DESIGN.md's JSON contracts), written atomically.

- ``write_json_atomic(path, payload)``: adds ``modarm_version``, writes a temporary file beside
  the target and renames it, so a result is either whole or absent.
- ``chain_to_dict(chain)`` / ``chain_from_dict(d)``: the ``dh``, ``base``, ``tool`` keys shared
  by ``modarm.robot/1`` and ``modarm.design/1`` (angles in degrees).
- ``load_robot_file(path)``: a ``modarm.robot/1`` file (JSON or TOML) or a design result.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from modarm._io import write_text_atomic
from modarm._version import __version__
from modarm.errors import RobotFileError
from modarm.kinematics.dh import DHChain

ROBOT_SCHEMA = "modarm.robot/1"


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        if math.isinf(f):  # JSON has no infinity: unlimited joints are written as null
            return None
        if math.isnan(f):
            return None
        return f
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json_atomic(path, payload: dict) -> Path:
    """Write ``payload`` (plus ``modarm_version``) as JSON to ``path`` atomically.

    Infinite and NaN floats become ``null``; numpy values become plain JSON.
    """
    path = Path(path)
    data = dict(payload)
    data.setdefault("modarm_version", __version__)
    return write_text_atomic(path, json.dumps(_jsonable(data), indent=1) + "\n")


def chain_to_dict(chain: DHChain) -> dict:
    """The ``dh``, ``base`` and ``tool`` keys of DESIGN.md for a chain (degrees).

    Locked joints (a reduced-order derivative) carry ``"locked_deg"``.
    """
    rows = []
    for i in range(chain.n):
        row = {
            "d": float(chain.d[i]),
            "a": float(chain.a[i]),
            "alpha_deg": math.degrees(chain.alpha[i]),
            "theta_offset_deg": math.degrees(chain.theta_offset[i]),
            "theta_min_deg": math.degrees(chain.q_min[i]),
            "theta_max_deg": math.degrees(chain.q_max[i]),
        }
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


def _num(v, where, default=None):
    if v is None:
        if default is not None:
            return default
        raise RobotFileError(f"{where}: expected a number, got null")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise RobotFileError(f"{where}: expected a number, got {v!r}")
    f = float(v)
    if math.isnan(f):
        raise RobotFileError(f"{where}: expected a number, got NaN")
    return f


def _matrix(v, where):
    try:
        M = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise RobotFileError(f"{where}: expected a 4x4 matrix of numbers, got {v!r}") from None
    if M.shape != (4, 4) or not np.all(np.isfinite(M)):
        raise RobotFileError(f"{where}: expected a finite 4x4 matrix, got shape {M.shape}")
    R = M[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or not np.allclose(M[3], [0, 0, 0, 1]):
        raise RobotFileError(f"{where}: expected a rigid transform (rotation + translation)")
    return M


def chain_from_dict(doc: dict, source: str = "<dict>") -> DHChain:
    """A DHChain from a dict with DESIGN.md's ``dh`` (and optional ``base``, ``tool``) keys."""
    if not isinstance(doc, dict):
        raise RobotFileError(f"{source}: expected an object with a 'dh' key")
    dh = doc.get("dh")
    if not isinstance(dh, dict) or not isinstance(dh.get("rows"), list) or not dh["rows"]:
        raise RobotFileError(f"{source}: expected 'dh' with a non-empty list 'rows'")
    conv = dh.get("convention", "standard")
    if conv != "standard":
        raise RobotFileError(f"{source}: dh.convention: expected 'standard', got {conv!r}")
    cols = {k: [] for k in ("d", "a", "alpha", "theta_offset", "q_min", "q_max", "locked",
                            "locked_q")}
    for i, row in enumerate(dh["rows"]):
        where = f"{source}: dh.rows[{i}]"
        if not isinstance(row, dict):
            raise RobotFileError(f"{where}: expected an object, got {row!r}")
        unknown = set(row) - {"d", "a", "alpha_deg", "theta_offset_deg", "theta_min_deg",
                              "theta_max_deg", "locked_deg"}
        if unknown:
            raise RobotFileError(f"{where}: unknown key(s) {sorted(unknown)}")
        cols["d"].append(_num(row.get("d", 0.0), f"{where}.d"))
        cols["a"].append(_num(row.get("a", 0.0), f"{where}.a"))
        cols["alpha"].append(math.radians(_num(row.get("alpha_deg", 0.0), f"{where}.alpha_deg")))
        cols["theta_offset"].append(
            math.radians(_num(row.get("theta_offset_deg", 0.0), f"{where}.theta_offset_deg")))
        lo = _num(row.get("theta_min_deg"), f"{where}.theta_min_deg", -math.inf)
        hi = _num(row.get("theta_max_deg"), f"{where}.theta_max_deg", math.inf)
        if lo > hi:
            raise RobotFileError(f"{where}: theta_min_deg {lo} > theta_max_deg {hi}")
        cols["q_min"].append(math.radians(lo) if math.isfinite(lo) else -math.inf)
        cols["q_max"].append(math.radians(hi) if math.isfinite(hi) else math.inf)
        locked = "locked_deg" in row
        cols["locked"].append(locked)
        cols["locked_q"].append(
            math.radians(_num(row["locked_deg"], f"{where}.locked_deg")) if locked else 0.0)
    base = _matrix(doc["base"], f"{source}: base") if doc.get("base") is not None else np.eye(4)
    tool = _matrix(doc["tool"], f"{source}: tool") if doc.get("tool") is not None else np.eye(4)
    return DHChain(d=cols["d"], a=cols["a"], alpha=cols["alpha"],
                   theta_offset=cols["theta_offset"], q_min=cols["q_min"], q_max=cols["q_max"],
                   world_T_base=base, n_T_tool=tool, locked=cols["locked"],
                   locked_q=cols["locked_q"], name=str(source))


def read_document(path) -> dict:
    """Read a JSON or TOML document, raising RobotFileError (one line) when it cannot."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except IsADirectoryError:
        raise RobotFileError(f"{path}: expected a file, got a directory") from None
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise RobotFileError(f"{path}: expected UTF-8 text, got binary data") from None
    if path.suffix.lower() == ".toml":
        import tomllib

        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise RobotFileError(f"{path}: invalid TOML ({exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise RobotFileError(
            f"{path}:{exc.lineno}: expected JSON ({exc.msg}, column {exc.colno})") from None


def load_robot_file(path) -> DHChain:
    """A DHChain from a ``modarm.robot/1`` file (JSON/TOML) or a ``modarm.design/1`` result."""
    doc = read_document(path)
    if not isinstance(doc, dict):
        raise RobotFileError(f"{path}: expected an object with a 'dh' key")
    schema = doc.get("schema", ROBOT_SCHEMA)
    if not isinstance(schema, str) or schema.split("/")[0] not in ("modarm.robot",
                                                                     "modarm.design"):
        raise RobotFileError(
            f"{path}: schema: expected 'modarm.robot/1' or 'modarm.design/1', got {schema!r}")
    return chain_from_dict(doc, str(path))


def assembly_to_list(assembly) -> list[dict]:
    """DESIGN.md's ``assembly`` list: ``[{"link", "orientation", "joint"}, ...]``.

    The wrist row has ``"joint": "wrist"`` (and ``"wrist": number`` when it is not 0).
    """
    out = []
    for row in assembly.rows:
        item = {"link": row.link, "orientation": row.orientation}
        if row.is_wrist:
            item["joint"] = "wrist"
            if row.joint != 0:
                item["wrist"] = row.joint
        else:
            item["joint"] = row.joint
        out.append(item)
    return out


def assembly_from_list(items, source: str = "<list>"):
    """The inverse of :func:`assembly_to_list`."""
    from modarm.assembly.assembly import Assembly, Row

    if not isinstance(items, list) or not items:
        raise RobotFileError(f"{source}: assembly: expected a non-empty list of rows")
    rows = []
    for i, it in enumerate(items):
        where = f"{source}: assembly[{i}]"
        if not isinstance(it, dict) or not {"link", "orientation", "joint"} <= set(it):
            raise RobotFileError(f"{where}: expected {{link, orientation, joint}}, got {it!r}")
        link, orient, joint = it["link"], it["orientation"], it["joint"]
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in (link, orient)):
            raise RobotFileError(f"{where}: link and orientation must be integers")
        if joint == "wrist":
            w = it.get("wrist", 0)
            if not isinstance(w, int) or isinstance(w, bool):
                raise RobotFileError(f"{where}: wrist must be an integer")
            rows.append(Row(link, orient, w, True))
        elif isinstance(joint, int) and not isinstance(joint, bool):
            rows.append(Row(link, orient, joint, False))
        else:
            raise RobotFileError(f"{where}: joint: expected an integer or 'wrist', got {joint!r}")
    return Assembly(tuple(rows))
