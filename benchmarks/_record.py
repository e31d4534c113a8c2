"""Benchmark records: what a benchmark measured, saved with where and when (issue 16).

A benchmark run with ``--record`` saves ``benchmarks/results/NAME.json``: its rows of the
README's performance table (``what``, ``measured``, ``target``), any table of its own, the
command that made them, the date, the machine, the load average before and after, the
package versions and the commit. ``benchmarks/results.py`` turns the records into
``benchmarks/RESULTS.md`` and the README's tables; ``make bench`` runs both, and a test
fails when the README's tables are not what the records give. No number is typed.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
ROOT = HERE.parent
_LOAD0 = os.getloadavg()[0]
_T0 = datetime.datetime.now(datetime.timezone.utc)


def machine() -> dict:
    """CPU model, cores, memory of this machine."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:  # pragma: no cover
        pass
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem = round(int(line.split()[1]) / 2**20, 1)
    except OSError:  # pragma: no cover
        pass
    return {"cpu": cpu, "cores": len(os.sched_getaffinity(0)), "memory_gib": mem}


def versions() -> dict:
    """Python and the packages the numbers depend on."""
    out = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "numba", "llvmlite"):
        try:
            out[name] = __import__(name).__version__
        except ImportError:  # pragma: no cover
            out[name] = None
    return out


def _head() -> str:
    return commit()


def fresh_clone(tmp: str) -> tuple[Path, str, dict]:
    """A clone of this repository's HEAD in ``tmp`` for a fresh-machine benchmark: its path,
    its commit (the one measured; the checkout may move on while the benchmark runs) and an
    environment without this checkout's venv and paths (``VIRTUAL_ENV``, ``PYTHONPATH``,
    ``NUMBA_*``)."""
    clone = Path(tmp) / "modarm"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    head = subprocess.run(["git", "-C", str(clone), "rev-parse", "--short=10", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("VIRTUAL_ENV", "PYTHONPATH", "NUMBA_"))}
    return clone, head, env


def commit() -> str:
    """The commit measured; ``+dirty`` when src/ or benchmarks/ (but the records themselves)
    differ from it."""
    def git(*a):
        return subprocess.run(["git", "-C", str(ROOT), *a], capture_output=True, text=True,
                              check=False).stdout.strip()
    head = git("rev-parse", "--short=10", "HEAD") or "unknown"
    dirty = git("status", "--porcelain", "--", "src", "benchmarks", ":!benchmarks/results",
                ":!benchmarks/RESULTS.md")
    return head + ("+dirty" if dirty else "")


class Recorder:
    """Rows and tables of one benchmark run; :meth:`save` writes the record.

    ``name`` is the record's file stem (the benchmark script's, or a variant such as
    ``design-baseline``)."""

    def __init__(self, name: str):
        self.name = name
        self.rows: list[dict] = []
        self.tables: dict[str, list[str]] = {}
        self.data: dict = {}   # numbers results.py combines across records (JSON values)

    def row(self, what: str, measured: str, target: str) -> None:
        """One row of the README's performance table."""
        self.rows.append({"what": what, "measured": measured, "target": target})

    def table(self, key: str, lines: list[str]) -> None:
        """A markdown table of the benchmark's own (embedded in the README by ``key``)."""
        self.tables[key] = list(lines)

    def save(self, argv: list[str] | None = None, commit: str | None = None) -> Path:
        """Write the record; ``commit``: the commit measured when it is not this checkout's
        HEAD (a fresh clone's)."""
        argv = sys.argv if argv is None else argv
        script = Path(argv[0]).name
        args = [a for a in argv[1:] if a != "--record"]   # the command that measures
        # a baseline checkout's path is the reader's own: shown as DIR
        args = ["DIR" if prev == "--baseline" else a for prev, a in zip([""] + args, args)]
        doc = {"benchmark": self.name,
               "command": " ".join(["python", f"benchmarks/{script}", *args]),
               "date": _T0.strftime("%Y-%m-%d"),
               "started_utc": _T0.strftime("%Y-%m-%dT%H:%M:%SZ"),
               "machine": machine(), "load": [round(_LOAD0, 2), round(os.getloadavg()[0], 2)],
               "versions": versions(), "commit": commit or _head(),
               "rows": self.rows, "tables": self.tables}
        if self.data:
            doc["data"] = self.data
        RESULTS.mkdir(exist_ok=True)
        path = RESULTS / f"{self.name}.json"
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
        os.replace(tmp, path)
        print(f"recorded {path.relative_to(ROOT)}")
        return path


def fmt(x: float, digits: int = 3) -> str:
    """A number as the tables print it: thousands separated, ``digits`` significant."""
    if x >= 1000:
        return f"{x:,.0f}"
    return f"{x:.{digits}g}"
