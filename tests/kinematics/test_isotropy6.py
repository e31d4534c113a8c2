"""isotropy6 (the design penalty's isotropy) against isotropy_one, bit for bit."""

import numpy as np

from modarm._jit import njit
from modarm.kinematics.manipulability import isotropy6, isotropy_one


@njit(cache=False)
def _both(J):
    return isotropy_one(J), isotropy6(J)


def test_isotropy6_same_bits():
    rng = np.random.default_rng(5)
    zeros = 0
    for i in range(5000):
        n = int(rng.integers(4, 10))
        J = rng.normal(size=(6, n)) * 10.0 ** rng.uniform(-3, 3, size=(6, 1))
        if i % 5 == 0:
            J[:, rng.integers(0, n)] = J[:, 0]          # repeated columns
        if i % 11 == 0:
            J[rng.integers(0, 6)] = 0.0                  # a zero row: singular
        if i % 13 == 0:
            J[:] = 0.0
        a, b = _both(np.ascontiguousarray(J))
        assert np.float64(a).view(np.int64) == np.float64(b).view(np.int64), (i, a, b)
        zeros += a == 0.0
    assert 0 < zeros < 5000
