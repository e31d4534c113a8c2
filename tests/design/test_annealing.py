"""The generic annealer (paper Sec. 2.2, Eq. 2) on toy problems with known optima."""

import math

import numpy as np
import pytest

from modarm.design.annealing import STATUS, Geometric, Stop, anneal

CENTRE = (3, -7, 11, 0, 5)


class Counted:
    """Wraps an objective and counts its calls (scipy's test_nb_fun_call idea)."""

    def __init__(self, f):
        self.f = f
        self.calls = 0

    def __call__(self, x):
        self.calls += 1
        return self.f(x)


def quadratic(x):
    return float(sum((xi - ci) ** 2 for xi, ci in zip(x, CENTRE)))


def step(x, rng):
    i = int(rng.integers(len(x)))
    y = list(x)
    y[i] += int(rng.choice((-1, 1)))
    return tuple(y)


def start(rng):
    return tuple(int(v) for v in rng.integers(-20, 21, len(CENTRE)))


def test_quadratic_reaches_known_optimum_reliably():
    for seed in range(10):
        res = anneal(quadratic, start(np.random.default_rng(100 + seed)), step, rng=seed,
                     stop=Stop(budget=20_000))
        assert res.success and res.fun == 0.0 and res.x == CENTRE, (seed, res.message)
        assert res.message == "zero penalty" and res.status == 0


def test_same_seed_same_result_and_different_seed_differs():
    x0 = (20, 20, 20, 20, 20)
    a = anneal(quadratic, x0, step, rng=7, stop=Stop(budget=5000))
    b = anneal(quadratic, x0, step, rng=7, stop=Stop(budget=5000))
    c = anneal(quadratic, x0, step, rng=8, stop=Stop(budget=5000))
    assert a.x == b.x and a.nfev == b.nfev and a.history == b.history
    assert a.history["fun"] != c.history["fun"]


@pytest.mark.parametrize("budget", [1, 2, 9, 10, 57])
def test_nfev_equals_calls_and_budget_respected(budget):
    f = Counted(lambda x: 1.0 + quadratic(x))  # never reaches zero
    res = anneal(f, (0, 0, 0, 0, 0), step, rng=0, stop=Stop(budget=budget))
    assert res.nfev == f.calls == budget
    assert res.message == "budget" and not res.success
    assert len(res.history["fun"]) == res.nfev
    assert res.fun == min(res.history["fun"])


def test_nfev_equals_calls_when_solved():
    f = Counted(quadratic)
    res = anneal(f, (0, 0, 0, 0, 0), step, rng=1, stop=Stop(budget=50_000))
    assert res.success and res.nfev == f.calls


def _tsp():
    # 9 cities on a unit circle in scrambled order: the optimum tour is the polygon
    n = 9
    perm = np.random.default_rng(3).permutation(n)
    ang = 2 * np.pi * perm / n
    pts = np.stack([np.cos(ang), np.sin(ang)], 1)
    optimum = n * 2 * math.sin(math.pi / n)
    return pts, optimum


def test_small_tsp_finds_the_polygon():
    pts, optimum = _tsp()

    def length(tour):
        p = pts[list(tour)]
        return float(np.linalg.norm(p - np.roll(p, -1, 0), axis=1).sum())

    def two_opt(tour, rng):
        i, j = sorted(rng.choice(len(tour), 2, replace=False))
        t = list(tour)
        t[i:j + 1] = reversed(t[i:j + 1])
        return tuple(t)

    solved = 0
    for seed in range(5):
        res = anneal(lambda t: length(t) - optimum - 1e-9, tuple(range(len(pts))), two_opt,
                     rng=seed, stop=Stop(budget=20_000), schedule=Geometric(0.995))
        solved += res.success
        assert res.fun >= -1e-9
    assert solved == 5


def test_frozen_and_restarts():
    # a deceptive 1-D landscape: local minimum at 0 far from the global one at 40
    def f(x):
        return 1.0 + abs(x[0]) * 0.01 if x[0] < 30 else abs(x[0] - 40) * 0.5

    def nb(x, rng):
        return (x[0] + int(rng.choice((-1, 1))),)

    res = anneal(f, (0,), nb, rng=0, stop=Stop(budget=100_000), t0=1e-6, patience=20)
    assert res.message == "frozen" and not res.success and res.restarts == 0
    assert res.nfev < 100_000
    res2 = anneal(f, (0,), nb, rng=0, stop=Stop(budget=100_000), t0=1e-6, patience=20,
                  restarts=50,
                  restart=lambda rng: (int(rng.integers(0, 60)),))
    assert res2.success and res2.x == (40,) and res2.restarts >= 1


def test_cancel_interrupts_and_the_callback_only_observes():
    seen = []
    res = anneal(lambda x: 1.0 + quadratic(x), (0, 0, 0, 0, 0), step, rng=0,
                 stop=Stop(budget=1000, cancel=lambda: len(seen) >= 5),
                 callback=lambda info: seen.append(info["nit"]) or True)
    assert res.message == "interrupted" and res.nit == 5 and STATUS[res.status] == res.message
    assert seen == [1, 2, 3, 4, 5]


def test_costs_decides_what_counts_toward_the_budget():
    """A cached objective: revisits are free, ``evaluations`` counts the rest, ``nfev`` all
    calls; the run ends when the next counted evaluation would exceed the budget, or at
    ``calls`` calls in all."""
    seen = set()

    def f(x):
        seen.add(x)
        return 1.0 + quadratic(x)

    res = anneal(f, (0, 0, 0, 0, 0), step, rng=3,
                 stop=Stop(budget=40, calls=10_000, costs=lambda x, bound: x not in seen))
    assert res.message == "budget" and res.evaluations == 40 == len(seen)
    assert res.nfev > res.evaluations  # the walk revisited states for free
    res = anneal(f, (0, 0, 0, 0, 0), step, rng=3,
                 stop=Stop(budget=10_000, calls=25, costs=lambda x, bound: False))
    assert res.message == "budget" and res.nfev == 25 and res.evaluations == 0


def test_stop_at_a_target_value():
    res = anneal(quadratic, (9, 9, 9, 9, 9), step, rng=0, stop=Stop(budget=50_000, at=30.0))
    assert res.success and res.message == "zero penalty" and 0 <= res.fun <= 30.0


def test_ctrl_c_in_the_objective_keeps_the_best():
    calls = {"n": 0}

    def f(x):
        calls["n"] += 1
        if calls["n"] == 40:
            raise KeyboardInterrupt
        return 1.0 + quadratic(x)

    res = anneal(f, (9, 9, 9, 9, 9), step, rng=0, stop=Stop(budget=1000))
    assert res.message == "interrupted" and not res.success
    assert res.nfev == 39 and res.fun == min(res.history["fun"])
