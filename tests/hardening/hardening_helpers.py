"""Paths and helpers shared by the hardening tests (issue 11): a plain module, not a
conftest, so that its name cannot clash with other test directories' files."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

from modarm._jit import COMPILE_NOTICE

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
FIG4 = EXAMPLES / "paper-fig4.task"
FIG4_TOML = EXAMPLES / "paper-fig4.toml"
CIRCLE = EXAMPLES / "paths" / "planar-circle-ok.csv"
SPATIAL_ROBOT = EXAMPLES / "paths" / "spatial4.robot.json"
POINTS5 = EXAMPLES / "template5-points.csv"
POSE_POINTS = EXAMPLES / "ft-task.points.csv"
UNREACHABLE = ROOT / "tests" / "data" / "design" / "unreachable.task"
#: the paper's Table 1 assembly (DESIGN.md)
TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"


def digest(path) -> str:
    """sha256 of a file's bytes (inputs must be byte-identical after a refused command)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def copy(src, dst_dir, name=None) -> Path:
    """A copy of ``src`` in ``dst_dir`` (tests never touch the repository's files)."""
    dst = Path(dst_dir) / (name or Path(src).name)
    shutil.copyfile(src, dst)
    return dst


def replace_line(path, old_start: str, new: str) -> None:
    """Replace the first line of ``path`` that starts with ``old_start`` by ``new``."""
    lines = Path(path).read_text().split("\n")
    i = next(k for k, line in enumerate(lines) if line.startswith(old_start))
    lines[i] = new
    Path(path).write_text("\n".join(lines))


def one_error_line(err: str, command: str) -> str:
    """The single stderr line of a failed command (asserts there is exactly one, no
    traceback; the notice of a first numba compile aside)."""
    lines = [line for line in err.splitlines()
             if line.strip() and line != COMPILE_NOTICE]
    assert len(lines) == 1, err
    assert "Traceback" not in err, err
    assert lines[0].startswith(f"modarm {command}: "), err
    return lines[0]


def modarm_cmd() -> list[str]:
    """How to start the ``modarm`` command in a child process (the installed script when
    it is beside this Python, else ``python -c`` on :func:`modarm.cli.main`)."""
    script = Path(sys.executable).with_name("modarm")
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from modarm.cli import main; sys.exit(main())"]


def child_env(**extra) -> dict:
    """The environment of a child modarm: this one, unbuffered, plus ``extra``."""
    env = dict(os.environ)
    env.pop("MODARM_EXECUTOR", None)
    env.pop("MODARM_TRACEBACK", None)
    env["PYTHONUNBUFFERED"] = "1"
    env.update({k: str(v) for k, v in extra.items()})
    return env


def run_modarm(args, cwd, timeout=300, **env) -> subprocess.CompletedProcess:
    """Run ``modarm ARGS`` in a child process and wait for it."""
    return subprocess.run(modarm_cmd() + [str(a) for a in args], cwd=cwd, env=child_env(**env),
                          capture_output=True, text=True, timeout=timeout, check=False)
