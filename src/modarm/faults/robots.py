"""Robots for the analysis commands: built-in names and robot files, as one :class:`DHChain`.

A robot spec (the ``ROBOT`` argument of ``modarm ftws``, ``ft-check``, ``trajectory``...) is

``planar:l1,l2,...,ln``
    A planar revolute chain with the given link lengths: every ``alpha = 0``, ``d = 0``,
    ``a_i = l_i``, the tool at the tip of the last link, no joint limits.
``template:5dof?a=0.3&b=0.2&scale=1``
    The 5-DOF positional fault tolerant template of the paper's Table 3 (Sec. 4.5). ``a``
    and ``b`` are the joint offsets (defaults 0.3 and 0.2: any values give the same FTWS),
    ``scale`` multiplies every length (default 1).
``template:8dof?a=0.3&b=0.2&scale=1``
    The 8-DOF template of Table 4: Table 3's robot with a zero-length 3-roll wrist.
anything else
    A path to a ``modarm.robot/1`` file (JSON or TOML) or a ``modarm.design/1`` result,
    read by :func:`modarm.export.results.load_robot_file`.

Templates and planar chains have no joint limits (the paper's fault tolerance theory).
:func:`load_robot` gives the D-H chain only; :func:`modarm.load_robot` gives the whole
robot (a design's assembly, postures and task too) and uses this module for built-ins.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from urllib.parse import parse_qsl

import numpy as np

from modarm import limits as L
from modarm.errors import RobotFileError
from modarm.export.results import load_robot_file
from modarm.kinematics.dh import DHChain

#: default offsets of the Table 3/4 templates (any values give the same FTWS)
TEMPLATE_DEFAULTS = {"a": 0.3, "b": 0.2, "scale": 1.0}

_DEG = np.pi / 180.0


def planar_chain(lengths) -> DHChain:
    """A planar revolute chain with link lengths ``lengths`` (no limits, tool at the tip).

    Parameters
    ----------
    lengths : array_like, shape (n,)
        Link lengths ``l_1..l_n`` (>= 0).

    Returns
    -------
    DHChain
        ``d = 0``, ``a = lengths``, ``alpha = 0``, ``theta_offset = 0``.
    """
    lengths = np.asarray(lengths, dtype=float).reshape(-1)
    n = lengths.shape[0]
    if n == 0:
        raise RobotFileError("planar robot: expected at least one link length, got none")
    if not np.all(np.isfinite(lengths)) or np.any(lengths < 0):
        raise RobotFileError(f"planar robot: expected link lengths >= 0, got {lengths.tolist()}")
    z = np.zeros(n)
    return DHChain(d=z, a=lengths, alpha=z, theta_offset=z,
                   name="planar:" + ",".join(f"{v:g}" for v in lengths))


def template_5dof(a: float = 0.3, b: float = 0.2, scale: float = 1.0) -> DHChain:
    """The paper's Table 3: a 5-DOF first order fault tolerant positional spatial robot.

    Rows ``(d, a, alpha)``: ``(0, 1, 90), (a, 1, 0), (-a, 1, 90), (b, 1, 0), (-b, 1, 0)``
    (the table leaves alpha_5 blank; it does not affect the tool point), every length
    multiplied by ``scale``. The tool is the origin of frame 5.
    """
    s = float(scale)
    d = s * np.array([0.0, a, -a, b, -b])
    aa = s * np.ones(5)
    alpha = _DEG * np.array([90.0, 0.0, 90.0, 0.0, 0.0])
    return DHChain(d=d, a=aa, alpha=alpha, theta_offset=np.zeros(5),
                   name=f"template:5dof?a={a:g}&b={b:g}&scale={s:g}")


def template_8dof(a: float = 0.3, b: float = 0.2, scale: float = 1.0) -> DHChain:
    """The paper's Table 4: Table 3's robot with a zero-length 3-roll wrist (8 DOF).

    Rows ``(d, a, alpha)``: ``(0, 1, 90), (a, 1, 0), (-a, 1, 90), (b, 1, 0), (-b, 0, 90),
    (1, 0, 90), (0, 0, 90), (0, 0, 0)``, lengths times ``scale``. Joint 6 rolls about the
    last link, joints 6-8 meet at its tip, the wrist centre, which is the tool point.
    """
    s = float(scale)
    d = s * np.array([0.0, a, -a, b, -b, 1.0, 0.0, 0.0])
    aa = s * np.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    alpha = _DEG * np.array([90.0, 0.0, 90.0, 0.0, 90.0, 90.0, 90.0, 0.0])
    return DHChain(d=d, a=aa, alpha=alpha, theta_offset=np.zeros(8),
                   name=f"template:8dof?a={a:g}&b={b:g}&scale={s:g}")


_TEMPLATES = {"5dof": template_5dof, "8dof": template_8dof}


def _parse_template(spec: str) -> DHChain:
    body = spec[len("template:"):]
    name, _, query = body.partition("?")
    if name not in _TEMPLATES:
        raise RobotFileError(f"robot {spec!r}: expected template:5dof or template:8dof, "
                             f"got template:{name}")
    params = dict(TEMPLATE_DEFAULTS)
    for key, value in parse_qsl(query, keep_blank_values=True, strict_parsing=False):
        if key not in params:
            raise RobotFileError(f"robot {spec!r}: expected parameters a, b, scale, got {key!r}")
        try:
            params[key] = float(value)
        except ValueError:
            raise RobotFileError(f"robot {spec!r}: expected a number for {key}, "
                                 f"got {value!r}") from None
        if not np.isfinite(params[key]):
            raise RobotFileError(f"robot {spec!r}: expected a finite {key}, got {value!r}")
    if query and not parse_qsl(query):
        raise RobotFileError(f"robot {spec!r}: expected key=value parameters, got {query!r}")
    if params["scale"] <= 0:
        raise RobotFileError(f"robot {spec!r}: expected scale > 0, got {params['scale']:g}")
    return _TEMPLATES[name](**params)


def _parse_planar(spec: str) -> DHChain:
    body = spec[len("planar:"):]
    try:
        lengths = [float(v) for v in body.split(",") if v.strip() != ""]
    except ValueError:
        raise RobotFileError(f"robot {spec!r}: expected comma-separated link lengths, "
                             f"got {body!r}") from None
    if not lengths:
        raise RobotFileError(f"robot {spec!r}: expected comma-separated link lengths, got none")
    return planar_chain(lengths)


def _show(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_builtin(spec: str) -> None:
    """Bounds of ``planar:...`` and ``template:...`` (:mod:`modarm.limits`) beyond what
    their parsers check: at most ``MAX_DOF`` links, lengths within ``MAX_MAGNITUDE``,
    Table 3's offsets ``a``, ``b`` >= 0 and a scale > 0."""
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


def is_builtin(spec) -> bool:
    """``planar:...`` or ``template:...`` (not a file)."""
    return str(spec).strip().startswith(("planar:", "template:"))


def builtin_robot(spec: str) -> DHChain:
    """The chain of a built-in spec (``planar:...``, ``template:...``); the command line
    also applies :func:`check_builtin` (:func:`modarm.cli_inputs.load_robot_spec`)."""
    spec = str(spec).strip()
    if spec.startswith("planar:"):
        chain = _parse_planar(spec)
    elif spec.startswith("template:"):
        chain = _parse_template(spec)
    else:
        raise RobotFileError(f"robot {_show(spec)}: expected planar:L1,L2,..., template:5dof "
                             "or template:8dof")
    check_chain(chain, spec)
    return chain


def robot_file(spec) -> Path:
    """The file a robot spec that is not a built-in names (RobotFileError if there is none)."""
    text = str(os.fspath(spec)).strip()
    path = Path(text)
    try:
        is_file, is_dir = path.is_file(), path.is_dir()
    except (OSError, ValueError):  # a name too long for the system, a NUL byte
        is_file = is_dir = False
    if not is_file:
        name = text if len(text) <= 80 else text[:77] + "..."
        raise RobotFileError(f"{name}: expected a robot file or a built-in robot "
                             f"(planar:L1,L2,..., template:5dof, template:8dof), got "
                             f"{'a directory' if is_dir else 'no such file'}")
    return path


def load_robot(spec) -> DHChain:
    """The D-H chain a robot spec names (see the module docstring for the forms).

    Parameters
    ----------
    spec : str or path
        ``planar:1,1,1,1``, ``template:5dof?a=0.3&b=0.2``, ``template:8dof`` or a path to a
        ``modarm.robot/1`` / ``modarm.design/1`` file.

    Returns
    -------
    DHChain
        Checked by :func:`check_chain` (a free joint, some length).

    Raises
    ------
    RobotFileError
        Unknown built-in, bad parameters, missing or malformed file (one line).
    """
    if is_builtin(spec):
        return builtin_robot(spec)
    path = robot_file(spec)
    chain = load_robot_file(path)
    check_chain(chain, str(spec).strip())
    return chain


def check_chain(chain: DHChain, source: str) -> None:
    """A chain the analyses can use: a free joint, and some length > 0 (a reach)."""
    if chain.dof < 1:
        raise RobotFileError(f"{source}: expected a robot with a free joint, got every joint "
                             "locked")
    reach = (np.abs(chain.a).sum() + np.abs(chain.d).sum()
             + np.linalg.norm(np.asarray(chain.n_T_tool)[:3, 3])
             + sum(max(abs(lo), abs(hi)) for lo, hi, p in
                   zip(chain.q_min, chain.q_max, chain.prismatic) if p and np.isfinite(lo + hi)))
    if not reach > 0.0:
        raise RobotFileError(f"{source}: expected a robot that reaches beyond its base (some "
                             "link length, offset or tool length > 0), got every length 0")


def is_planar(chain: DHChain, tol: float = 1e-12) -> bool:
    """Whether every joint axis is parallel to the base z axis and the tool moves in a plane.

    True when every ``alpha`` is 0 or pi, every ``d`` is 0, and the base is the identity
    (then the tool point moves in the base x-y plane and its heading is the angle sum).
    """
    alpha = np.mod(np.asarray(chain.alpha), np.pi)
    alpha_ok = np.all((alpha < tol) | (np.pi - alpha < tol))
    return bool(alpha_ok and np.all(np.abs(chain.d) < tol)
                and np.allclose(chain.world_T_base, np.eye(4), atol=tol)
                and np.allclose(chain.n_T_tool[2, 3], 0.0, atol=tol))


def robot_space_default(chain: DHChain) -> str:
    """The task space a chain naturally works in.

    ``"planar-position"`` for a planar chain (:func:`is_planar`), ``"position"`` for a
    spatial chain with fewer than 6 DOF (e.g. Table 3), ``"pose"`` otherwise (Table 4).
    """
    if is_planar(chain):
        return "planar-position"
    if chain.dof < 6:
        return "position"
    return "pose"
