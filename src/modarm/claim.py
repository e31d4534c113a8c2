"""One row of ``modarm reproduce``: what the paper says, what modarm measures now.

The claims themselves live beside the code they measure (``modarm.assembly.claims``,
``modarm.design.claims``, ``modarm.design.ft_claims``, ``modarm.faults.claims``,
``modarm.faults.traj_claims``), each a list ``CLAIMS`` of functions returning a
:class:`Claim`; :mod:`modarm.reproduce` runs them. This record sits at the bottom of the
layers so that every claim module can build one without importing the command line.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Claim:
    """One row: what the paper says, what modarm measures now, and whether they agree.

    ``deviation`` is set only for a claim that modarm has measured to be *false as the paper
    states it*, and says why (documented in the README). Such a row prints ``DEVIATES``
    when the measurement still disagrees with the paper, and does not fail the run. A
    claim without it that disagrees is a ``FAIL`` and the run exits 1.
    """

    name: str
    paper: str
    measured: str
    ok: bool
    deviation: str = ""

    @property
    def status(self) -> str:
        """``"PASS"``, ``"DEVIATES"`` (a documented deviation) or ``"FAIL"``."""
        if self.ok:
            return "PASS"
        return "DEVIATES" if self.deviation else "FAIL"
