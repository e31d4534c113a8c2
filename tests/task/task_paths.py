"""Paths shared by the task-file tests (a plain module, not a conftest, so that its name
cannot clash with other test directories' conftest files)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "task"
FIG4 = ROOT / "examples" / "paper-fig4.task"
FIG4_TOML = ROOT / "examples" / "paper-fig4.toml"
