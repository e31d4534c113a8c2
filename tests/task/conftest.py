"""Shared paths for the task-file tests."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "task"
FIG4 = ROOT / "examples" / "paper-fig4.task"
FIG4_TOML = ROOT / "examples" / "paper-fig4.toml"


@pytest.fixture
def fig4_text() -> str:
    return FIG4.read_text()
