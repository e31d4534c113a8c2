"""The summary of a design sweep (``summary.json``, ``modarm.sweep/1``, and ``summary.md``)
and its result, :class:`SweepResult`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from modarm.scale.jobs import SweepJob

SWEEP_SCHEMA = "modarm.sweep/1"


def _row(job: SweepJob, doc: dict | None, status: str, error: str | None = None) -> dict:
    row: dict[str, Any] = {"task": job.stem, "seed": job.seed, "status": status,
                           "file": job.relpath() if doc is not None else None}
    if doc is not None:
        row.update(success=bool(doc.get("success")), evaluations=doc.get("evaluations"),
                   wall_s=doc.get("wall_s"), penalty=doc.get("penalty"))
    else:
        row.update(success=None, evaluations=None, wall_s=None, penalty=None)
    if error is not None:
        row["error"] = error
    return row


def _fmt(v, spec: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float) and spec:
        return format(v, spec)
    return str(v)


def summary_markdown(summary: dict) -> str:
    """The Markdown table of a ``modarm.sweep/1`` summary."""
    c = summary["counts"]
    title = (f"# modarm sweep: {c['done']} of {c['jobs']} jobs done, {c['failed']} failed, "
             f"{c['pending']} pending")
    lines = [title, "",
             f"budget: {_fmt(summary['budget'])}, executor: {summary['executor']}", "",
             "| task | seed | status | success | evaluations | wall time (s) | penalty |",
             "|---|---:|---|---|---:|---:|---:|"]
    for r in summary["rows"]:
        lines.append(f"| {r['task']} | {r['seed']} | {r['status']} | {_fmt(r['success'])} | "
                     f"{_fmt(r['evaluations'])} | {_fmt(r['wall_s'], '.2f')} | "
                     f"{_fmt(r['penalty'], '.4g')} |")
    if summary["failed"]:
        lines += ["", "## Failed jobs", ""]
        for f in summary["failed"]:
            lines.append(f"- {f['task']} seed {f['seed']} ({f['attempts']} attempts): "
                         f"{f['error']}")
    return "\n".join(lines) + "\n"


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    summary : dict
        The ``modarm.sweep/1`` document written to ``summary.json``.
    ran : list of (str, int)
        (task stem, seed) of the jobs that finished in this run.
    skipped : list of (str, int)
        Jobs already done before this run (not run again).
    failed : list of (str, int)
        Jobs that failed every attempt.
    """

    summary: dict
    ran: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    failed: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Every job of the sweep is done."""
        return self.summary["counts"]["done"] == self.summary["counts"]["jobs"]

    @property
    def success(self) -> bool:
        """Every job is done (scipy's name of :attr:`ok`)."""
        return self.ok

    @property
    def status(self) -> int:
        """0 when every job is done, 1 when some failed (the exit status of the command)."""
        return 0 if self.ok else 1

    @property
    def message(self) -> str:
        """``"40 of 40 jobs done (12 in this run, 28 before), 0 failed"``."""
        c = self.summary["counts"]
        return (f"{c['done']} of {c['jobs']} jobs done ({len(self.ran)} in this run, "
                f"{len(self.skipped)} before), {c['failed']} failed")

    def to_dict(self) -> dict:
        """The ``modarm.sweep/1`` summary (what ``summary.json`` holds)."""
        return dict(self.summary)

    def write(self, path) -> Path:
        """Write :meth:`to_dict` atomically; returns the path."""
        from modarm.export.results import write_json_atomic

        return write_json_atomic(path, self.to_dict())


__all__ = ["SWEEP_SCHEMA", "SweepResult", "summary_markdown"]
