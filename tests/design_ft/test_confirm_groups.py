"""The FT design's independent confirmation checks each point at its own tolerance
(:func:`modarm.design.ft_model._check_groups`, :func:`modarm.design.ft_model._joined`)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from modarm.design.ft_model import _check_groups, _joined
from modarm.design.penalty import PointTolerances
from modarm.faults.ftcheck import FaultCheck


def _tolerances(sph, rows):
    K = len(sph)
    R = np.tile(np.arange(6, dtype=np.int64), (K, 1))
    n = np.full(K, 6, dtype=np.int64)
    for k, r in enumerate(rows):
        R[k, :len(r)] = r
        n[k] = len(r)
    mode = np.array([0 if len(r) == 6 and k < 2 else 1 for k, r in enumerate(rows)])
    z = np.zeros((K, 1))
    return PointTolerances(mode, np.asarray(sph, float), np.full((K, 1), -1), z, z,
                           np.zeros((K, 1), dtype=np.int64), np.zeros((K, 1, 3, 3)), R, n,
                           (None,) * K)


def test_points_are_grouped_by_their_own_tolerance_and_space():
    task = SimpleNamespace(options=SimpleNamespace(tolerance_position=1e-3,
                                                   tolerance_angle=0.01))
    sph = [[1e-3, 0.01], [0.02, 0.05], [1e-3, 0.01], [1e-3, 0.01], [1e-3, 0.01]]
    rows = [range(6), range(6), (0, 1, 2), (3, 4, 5), range(6)]
    prob = SimpleNamespace(targets=np.zeros((5, 4, 4)),
                           tolerances=_tolerances(sph, [tuple(r) for r in rows]))
    g = {k: v.tolist() for k, v in _check_groups(task, prob).items()}
    assert g == {("pose", 1e-4, 1e-3): [0, 4], ("pose", 0.1 * 0.02, 0.1 * 0.05): [1],
                 ("position", 1e-4, 1e-3): [2], (None, 1e-4, 1e-3): [3]}
    # a Problem built in code (no per-point tolerances): the task-wide ones, as before
    g = _check_groups(task, SimpleNamespace(targets=np.zeros((2, 4, 4)), tolerances=None))
    assert list(g) == [("pose", 1e-4, 1e-3)] and g[("pose", 1e-4, 1e-3)].tolist() == [0, 1]


def _fc(ft, space):
    n = len(ft)
    fj = np.where(np.asarray(ft)[:, None], -1, 2).astype(np.int64)
    return FaultCheck(np.asarray(ft), fj, np.where(fj >= 0, 0.5, np.nan),
                      np.where(np.asarray(ft), np.nan, 0.1), {"space": space, "order": 1},
                      None, np.asarray(ft), np.where(np.asarray(ft), 0.3, np.nan),
                      tuple("certified" if f else "fails" for f in ft))


def test_group_checks_join_in_point_order():
    one = _fc([True, False], "pose")
    assert _joined([(np.array([0, 1]), one)], 2) is one      # one group of all: unchanged
    j = _joined([(np.array([0, 3]), _fc([True, False], "pose")),
                 (np.array([1]), _fc([False], "position"))], 4)
    assert j.fault_tolerant.tolist() == [True, False, True, False]
    assert j.failing_joints[:, 0].tolist() == [-1, 2, -1, 2]
    assert j.certified.tolist() == [True, False, False, False]   # point 2: in no group
    assert j.verdicts[0] == "certified" and j.verdicts[1] == "fails"
    assert j.verdicts[2].startswith("sampled, not certified: a rotation-only tolerance")
    assert j.settings["point_spaces"] == ["pose", "position", None, "pose"]
