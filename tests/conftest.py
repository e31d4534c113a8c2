"""Shared by every test folder: tests/ itself on the import path, for the oracles kept here
(coal_oracle)."""

import sys
from pathlib import Path

_HERE = str(Path(__file__).parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)
