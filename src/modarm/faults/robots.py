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
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import parse_qsl

import numpy as np

from modarm.errors import RobotFileError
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


def load_robot(spec: str) -> DHChain:
    """The robot a command-line spec names (see the module docstring for the forms).

    Parameters
    ----------
    spec : str
        ``planar:1,1,1,1``, ``template:5dof?a=0.3&b=0.2``, ``template:8dof`` or a path to a
        ``modarm.robot/1`` / ``modarm.design/1`` file.

    Returns
    -------
    DHChain

    Raises
    ------
    RobotFileError
        Unknown built-in, bad parameters, missing or malformed file (one line).
    """
    spec = str(spec).strip()
    if spec.startswith("planar:"):
        return _parse_planar(spec)
    if spec.startswith("template:"):
        return _parse_template(spec)
    path = Path(spec)
    if not path.is_file():
        raise RobotFileError(f"{spec}: expected a robot file or a built-in robot "
                             f"(planar:L1,L2,..., template:5dof, template:8dof), "
                             f"got no such file")
    try:
        from modarm.export.results import load_robot_file
    except ImportError as exc:  # pragma: no cover - until export/results.py lands
        raise RobotFileError(f"{spec}: robot files need modarm.export.results ({exc})") from None
    return load_robot_file(path)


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
