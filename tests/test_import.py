"""Importing modarm has no side effects (STYLE.md principle 10) and every module imports.

The layers (no module importing a higher one) are checked from the source by
tests/test_layers.py."""

import pkgutil
import subprocess
import sys

import modarm

CHECK = r"""
import os, socket, sys, builtins
opened = []
real_open = builtins.open
def spy_open(file, mode="r", *a, **k):
    if any(c in mode for c in "wax+"):
        opened.append(file)
    return real_open(file, mode, *a, **k)
builtins.open = spy_open
def no_net(*a, **k):
    raise AssertionError("network touched at import")
socket.socket.connect = no_net
socket.create_connection = no_net
import modarm, modarm.cli
modarm.cli.build_parser()
bad = [m for m in ("matplotlib", "matplotlib.pyplot", "dask", "pinocchio", "yourdfpy")
       if m in sys.modules]
assert not bad, bad
assert not opened, opened
print("clean")
"""


def test_import_has_no_side_effects(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    work = tmp_path / "work"
    work.mkdir()
    r = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, check=False,
                       cwd=work, env={"PATH": "", "HOME": str(home), "MPLBACKEND": ""})
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "clean"
    assert list(work.iterdir()) == [], "import wrote files in the working directory"
    assert list(home.iterdir()) == [], "import wrote files in the home directory"


def test_every_module_imports():
    """Import every module of the package (optional extras are imported lazily inside)."""
    import importlib

    names = [m.name for m in pkgutil.walk_packages(modarm.__path__, "modarm.")
             if not m.name.endswith("__main__")]
    assert len(names) > 20
    for name in names:
        assert importlib.import_module(name).__name__ == name
