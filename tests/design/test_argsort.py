"""The design kernel's one-kernel argsort gives numba's quicksort permutation, ties included.

The oracle is numba's own ``np.argsort`` (the kernel the design used before), compiled here
in a test-only kernel: P_conf refines postures in this order, so a different tie order
would change designs.
"""

import numpy as np
import pytest
from numba import njit

from modarm.design._kernels import _argsort


@njit(cache=False)
def _numba_argsort(a):
    return np.argsort(a)


def _cases():
    rng = np.random.default_rng(20261218)
    yield np.empty(0)
    yield np.array([3.0])
    yield np.array([2.0, 1.0])
    for n in (3, 15, 16, 17, 31, 48, 64, 200):
        yield rng.random(n)
        yield rng.integers(0, 3, n).astype(float)          # many ties
        yield np.full(n, 0.25)                             # all tied
        yield np.sort(rng.integers(0, 5, n).astype(float))  # sorted, with ties
        yield np.sort(rng.integers(0, 5, n).astype(float))[::-1].copy()
        a = rng.integers(0, 4, n).astype(float)
        a[rng.random(n) < 0.2] = np.nan                    # NaNs last, in numba's order
        a[rng.random(n) < 0.1] = np.inf
        yield a


@pytest.mark.parametrize("a", list(_cases()), ids=lambda a: f"n{a.size}")
def test_argsort_is_numbas_permutation(a):
    got = _argsort(a)
    want = _numba_argsort(a)
    assert got.dtype == np.int64
    np.testing.assert_array_equal(got, want)
    # and it sorts (NaNs last), so the oracle is not compared with itself only
    s = a[got]
    fin = s[~np.isnan(s)]
    assert np.all(fin[:-1] <= fin[1:]) and np.all(np.isnan(s[fin.size:]))


def test_ties_are_not_in_index_order_for_long_arrays():
    """The case that needs the replica: above 16 elements numba's partition reorders ties,
    so a stable sort (np.argsort(kind='stable')) would give another permutation."""
    a = np.random.default_rng(3).integers(0, 3, 48).astype(float)
    assert not np.array_equal(_numba_argsort(a), np.argsort(a, kind="stable"))
    np.testing.assert_array_equal(_argsort(a), _numba_argsort(a))
