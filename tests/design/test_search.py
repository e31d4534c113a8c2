"""Moves, search determinism and accounting, and the ``modarm design`` command."""

import json

import numpy as np
import pytest

from modarm.assembly import validate_for_task
from modarm.cli import main
from modarm.design.annealing import Stop, anneal
from modarm.design.moves import MoveSpace
from modarm.design.search import SearchOptions, design, run_chain

SMALL = SearchOptions(chain_budget=40)


def _fields(a, b):
    return [(i, k) for i, (ra, rb) in enumerate(zip(a.rows, b.rows))
            for k in ("link", "orientation", "joint") if getattr(ra, k) != getattr(rb, k)]


def test_random_starts_and_moves_are_valid(fig4_task):
    space = MoveSpace.for_task(fig4_task)
    rng = np.random.default_rng(0)
    firsts = set()
    for _ in range(200):
        a = space.random(rng)
        validate_for_task(a, fig4_task)
        b = space.neighbour(a, rng)
        validate_for_task(b, fig4_task)
        assert len(_fields(a, b)) == 1
        firsts.add(fig4_task.catalog.joint(b.rows[0].joint).type)
    assert firsts == {0, 1}  # paper Sec. 2.1: first joint vertical


def test_neighbourhood_size_matches_the_catalog(fig4_task):
    space = MoveSpace.for_task(fig4_task)
    a = space.random(np.random.default_rng(1))
    # 5 rows x (15 other links + 7 other orientations) + 1 + 3 + 3 + 3 other joints, no wrist
    assert len(set(space.neighbours(a))) == 5 * (15 + 7) + 1 + 3 * 3


def test_bounded_annealing_equals_exact_annealing():
    """Early stop at the Eq. 2 threshold does not change the run (same states, same best)."""
    def f(x):
        return float(sum((v - 3) ** 2 for v in x)) + 0.5

    def nb(x, rng):
        i = int(rng.integers(len(x)))
        y = list(x)
        y[i] += int(rng.choice((-1, 1)))
        return tuple(y)

    exact = anneal(lambda x, bound: f(x), (9, 9, 9), nb, rng=4, stop=Stop(budget=600),
                   bounded=True)
    early = anneal(lambda x, bound: min(f(x), bound) if f(x) >= bound else f(x), (9, 9, 9), nb,
                   rng=4, stop=Stop(budget=600), bounded=True)
    assert exact.x == early.x and exact.fun == early.fun
    assert exact.history["current"] == early.history["current"]


def test_same_seed_same_result_and_budget(fig4_task):
    a = design(fig4_task, seed=5, budget=60, options=SMALL)
    b = design(fig4_task, seed=5, budget=60, options=SMALL)
    assert str(a.assembly) == str(b.assembly) and a.penalty == b.penalty
    assert a.evaluations == b.evaluations
    np.testing.assert_equal(a.history, b.history)
    # a 60-evaluation search of the Fig. 4 task ends with its budget spent, not solved
    assert not a.success and a.evaluations == 60 and a.message == "budget" and a.status == 2
    assert a.history["evaluation"][-1] == a.evaluations
    assert a.penalty == pytest.approx(a.breakdown.terms.sum())


def test_chain_evaluations_count_distinct_penalties(fig4_task):
    r = run_chain(fig4_task, 3, 0, 30, SMALL)
    assert r.evaluations <= 30 and r.trials >= r.evaluations
    assert r.history["evaluation"] == sorted(r.history["evaluation"])


def test_workers_do_not_change_the_result(fig4_task):
    one = design(fig4_task, seed=11, budget=100, options=SMALL, workers=1)
    two = design(fig4_task, seed=11, budget=100, options=SMALL, workers=2)
    assert str(one.assembly) == str(two.assembly)
    assert one.penalty == two.penalty and one.evaluations == two.evaluations
    assert one.chains == two.chains
    np.testing.assert_equal(one.history, two.history)  # NaN temperatures compare equal here


def test_cli_unreachable_task_fails_with_a_reason(unreachable_path, tmp_path, capsys):
    out = tmp_path / "r.json"
    rc = main(["design", str(unreachable_path), "--seed", "1", "--budget", "25", "-o", str(out),
               "--quiet"])
    assert rc == 1
    doc = json.loads(out.read_text())
    assert doc["success"] is False and doc["penalty"] > 10.0
    assert doc["evaluations"] <= 25 and doc["stop_reason"] == "budget"
    assert doc["breakdown"][2]["reachability"] > 10.0
    err = capsys.readouterr().err
    assert "point 3: reachability" in err
    assert len(doc["postures"]) == 8 and len(doc["dh"]["rows"]) == 7


def test_bad_budget_is_a_user_error(fig4_path, capsys):
    assert main(["design", str(fig4_path), "--budget", "0", "--quiet"]) == 2
    assert "budget" in capsys.readouterr().err


def test_progress_line_without_a_terminal():
    import io

    from modarm.design.commands import Progress

    buf = io.StringIO()
    p = Progress(100, stream=buf, interval=3600.0)
    info = {"evaluations": 5, "best": 0.25, "temperature": 0.5, "chain": 0}
    p(info)
    p({**info, "evaluations": 6})  # within the interval: no new line
    p.close()
    lines = buf.getvalue().splitlines()
    assert len(lines) == 1 and "\r" not in buf.getvalue()
    assert "evaluations      5/100" in lines[0] and "best penalty 0.25" in lines[0]
    assert "temperature 0.5" in lines[0]
