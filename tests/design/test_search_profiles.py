"""The design search's profiles (issue 16): ``default`` is the reference search, pinned bit
for bit (to the code as of the exact 1-D LP inside part of the segment-box depth, which
changed the last bits of some depths of the search before the option existed, 9cb3a9a);
``fast`` changes only the penalty's settings, and is reachable from the API, the CLI and a
TOML task's ``options.search``.

The recheck of a fast design by an independent checker is in ``test_recheck.py``."""

import dataclasses
import hashlib
import json

import numpy as np
import pytest

from modarm import api
from modarm.assembly import parse_assembly
from modarm.cli import main
from modarm.design.moves import MoveSpace
from modarm.design.penalty import PenaltyModel, Settings, posture_terms_ref
from modarm.design.search import (
    FAST_SETTINGS,
    SearchOptions,
    design,
    profile_options,
)
from modarm.errors import RequestError, TaskFileError
from modarm.task import format_toml, parse_toml

TABLE1 = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"

#: P_conf (float.hex) and a digest of the best postures of the Table 1 assembly and five
#: random assemblies (``MoveSpace.random`` with ``default_rng(16)``), computed by the code
#: as of the LP inside part (branch s25-lp on fe717bf; the code of commit 9cb3a9a, before the
#: search profiles, gave the same assemblies and postures up to the last bits of P_conf and
#: of four digests): the default penalty must keep every bit
PINNED = [
    ("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W", "0x1.73b8734aed508p+1", "a5f226cdea14caa9"),
    ("8/4/1 6/6/0 8/2/0 9/3/0 4/6/W", "0x1.7906b7f6e367ep+4", "d4679921dec89eb5"),
    ("1/6/1 0/1/3 0/1/3 11/4/0 3/5/W", "0x1.2870612a1fe1ep+3", "a44e5eff0736173b"),
    ("4/7/0 15/2/2 2/1/3 6/6/1 0/7/W", "0x1.46faeef80e5f6p+3", "8942bef57529ba06"),
    ("15/2/1 8/3/1 11/1/3 6/1/3 15/3/W", "0x1.dbbc61718df14p+2", "0b34ab42368bc95a"),
    ("15/5/1 9/5/0 2/5/2 10/3/3 8/1/W", "0x1.0bd87006162ccp+3", "98c98bdf1af42263"),
]
#: ``design(fig4, seed=5, budget=60, options=SearchOptions(chain_budget=40))`` as of the LP
#: inside part (9cb3a9a: the same assembly, evaluations and trials, penalty 0x1.1056f529bcc78p+3)
PINNED_DESIGN = ("2/4/1 15/7/3 5/7/3 13/2/3 9/5/W", "0x1.1056f529bcc74p+3", 60, 60)


def _digest(q) -> str:
    return hashlib.sha1(np.ascontiguousarray(q).tobytes()).hexdigest()[:16]


def test_default_penalty_keeps_every_bit_of_the_pinned_code(fig4_task):
    """The default penalty of six assemblies: P_conf and the postures, bit for bit."""
    model = PenaltyModel(fig4_task)
    space = MoveSpace.for_task(fig4_task)
    rng = np.random.default_rng(16)
    assemblies = [parse_assembly(TABLE1)] + [space.random(rng) for _ in range(5)]
    got = []
    for a in assemblies:
        bd = model.breakdown(a)
        got.append((str(a), bd.total.hex(), _digest(bd.q)))
    assert got == PINNED


def test_default_search_keeps_every_bit_of_the_pinned_code(fig4_task):
    """A short default search (seed 5): its assembly, penalty bits, evaluations, trials."""
    r = design(fig4_task, seed=5, budget=60, options=SearchOptions(chain_budget=40))
    assert (str(r.assembly), r.penalty.hex(), r.evaluations, r.trials) == PINNED_DESIGN
    assert "search" not in r.inputs     # a default design's file is what it was


def test_profiles_differ_only_in_the_penalty_settings():
    assert profile_options("default") == SearchOptions()
    assert Settings().refine_min_step == 1e-4     # the constant the refinement had
    fast = profile_options("fast")
    assert fast.settings == FAST_SETTINGS and fast.profile == "fast"
    assert FAST_SETTINGS != Settings()
    same = {f.name for f in dataclasses.fields(SearchOptions)} - {"settings", "profile"}
    assert all(getattr(fast, k) == getattr(SearchOptions(), k) for k in same)
    assert profile_options("fast", chain_budget=7).chain_budget == 7
    with pytest.raises(RequestError, match="search: expected one of default, fast, got 'quick'"):
        profile_options("quick")


def test_fast_penalty_values_are_true_posture_penalties(fig4_task):
    """Every point's value under the fast settings is the reference (NumPy) posture penalty
    of the posture it returns: the fast profile searches less, it does not score differently."""
    fast = PenaltyModel(fig4_task, FAST_SETTINGS)
    ref = PenaltyModel(fig4_task)
    space = MoveSpace.for_task(fig4_task)
    rng = np.random.default_rng(3)
    for a in [parse_assembly(TABLE1)] + [space.random(rng) for _ in range(3)]:
        bd = fast.breakdown(a)
        chain, anchors = fast.compiled(a)
        for k in range(len(fig4_task.points)):
            terms = posture_terms_ref(chain, anchors, fast.problem, k, bd.q[k])
            np.testing.assert_allclose(terms[:3], bd.terms[k, :3], rtol=1e-9, atol=1e-12)
            # isotropy at (near) singular postures is round-off in both, up to
            # (1e-16)^(1/6) ~ 2e-3 (see test_penalty.py); away from them they agree closely
            tol = 1e-9 if bd.isotropy[k] > 0.05 else 2e-3
            np.testing.assert_allclose(terms[3], bd.terms[k, 3], rtol=1e-9, atol=tol)
        assert bd.total == pytest.approx(bd.terms.sum(), rel=1e-12)
        assert np.isfinite(ref.breakdown(a).total)


def test_api_search_profile(fig4_task):
    r = api.design(fig4_task, seed=2, budget=3, search="fast")
    assert r.inputs["search"] == "fast" and r.evaluations == 3
    with pytest.raises(RequestError, match="not both"):
        api.design(fig4_task, seed=2, budget=3, search="fast", options=SearchOptions())
    with pytest.raises(RequestError, match="search: expected one of default, fast"):
        api.design(fig4_task, seed=2, budget=3, search="slow")


def test_toml_search_key_selects_the_profile(fig4_task):
    text = format_toml(fig4_task)
    assert "search" not in text          # the default is not written: old files unchanged
    fast_text = text.replace("[options]\n", '[options]\nsearch = "fast"\n')
    task = parse_toml(fast_text, "t.toml")
    assert task.options.search == "fast"
    assert parse_toml(format_toml(task), "t.toml") == task   # round trip keeps it
    r = design(task, seed=2, budget=3)   # no options: the task's profile
    assert r.inputs["search"] == "fast"
    bad = text.replace("[options]\n", '[options]\nsearch = "quick"\n')
    with pytest.raises(TaskFileError) as err:
        parse_toml(bad, "t.toml")
    msg = str(err.value)
    assert msg.startswith("t.toml:") and "'default' or 'fast'" in msg and "quick" in msg
    assert "\n" not in msg


def test_cli_search_option(fig4_path, fig4_task, tmp_path, capsys):
    out = tmp_path / "d.json"
    rc = main(["design", str(fig4_path), "--search", "fast", "--seed", "2", "--budget", "3",
               "-o", str(out), "--quiet"])
    assert rc == 1       # 3 evaluations do not solve the task
    doc = json.loads(out.read_text())
    assert doc["inputs"]["search"] == "fast" and doc["evaluations"] == 3
    rc = main(["design", str(fig4_path), "--seed", "2", "--budget", "3", "-o", str(out),
               "--quiet"])
    assert "search" not in json.loads(out.read_text())["inputs"]
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        main(["design", str(fig4_path), "--search", "quick", "-o", str(out)])
    assert exit_.value.code == 2
    assert "--search" in capsys.readouterr().err
