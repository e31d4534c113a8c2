"""Paper claims reproduced by the module model: Eq. 6 and Table 1 -> Table 2."""

from __future__ import annotations

import numpy as np

from modarm.claim import Claim


def _fig4_task():
    from modarm.data import paper_fig4_path
    from modarm.task import load_task

    return load_task(paper_fig4_path())


def claim_eq6() -> Claim:
    """Eq. 6: the Fig. 4 task's assembly space has 16^5 4^3 2 1 8^5 members."""
    from modarm.assembly.space import eq6_configurations

    n = eq6_configurations(_fig4_task()).total
    return Claim("Eq. 6: assemblies of the Fig. 4 task", "16^5 4^3 2 1 8^5 = 4,398,046,511,104",
                 f"{n:,}", n == 16**5 * 4**3 * 2 * 1 * 8**5)


def claim_table2() -> Claim:
    """Table 1 -> Table 2: the 7-DOF design's D-H parameters."""
    from modarm.assembly import parse_assembly, to_dh

    chain = to_dh(parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"), _fig4_task().catalog)
    d = [1.1, 0.1, 1.8, 0.1, 1.6, 0.0, 0.05]
    a = [1.6, 0, 0, 0, 0, 0, 0]
    alpha = [180, 90, 90, 90, 90, 90]
    ok = (np.allclose(chain.d, d, atol=1e-12) and np.allclose(chain.a, a, atol=1e-12)
          and np.allclose(np.abs(np.degrees(chain.alpha[:6])), alpha, atol=1e-9))
    fmt = lambda v: ", ".join(f"{x:g}" for x in v)
    return Claim("Table 1 -> Table 2: D-H of the 7-DOF design",
                 "d=1.1,.1,1.8,.1,1.6,0,.05 a=1.6,0.. |alpha|=180,90x5",
                 f"d={fmt(chain.d)} a={fmt(chain.a)} |alpha|={fmt(np.abs(np.degrees(chain.alpha[:6])))}",
                 bool(ok))


CLAIMS = [claim_eq6, claim_table2]
