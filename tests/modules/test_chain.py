"""Chains of general modules: validation, the text and JSON forms, joints passed child to
parent, the size of the space (checked by brute force) and uniform random chains."""

import collections
import itertools
import json
import math

import numpy as np
import pytest
from kit_data import GEOMETRIC, IMPROV, random_db_json

from modarm.modules import (
    Body,
    Chain,
    ChainElement,
    ChainError,
    Connector,
    Joint,
    Module,
    ModuleDB,
    ModuleHeader,
    chain_from_json,
    count_chains,
    db_from_json,
    format_chain,
    make_chain,
    parse_chain,
    random_chain,
    read_db,
    validate_chain,
)
from modarm.modules.chain import walk

FLIP = np.diag([1.0, -1, -1, 1])


@pytest.fixture(scope="module")
def geo():
    return read_db(GEOMETRIC)


@pytest.fixture(scope="module")
def improv():
    return read_db(IMPROV)


def test_parse_infers_connectors(geo):
    c = parse_chain("base J2 i_30 J2@0 l_15 J1 eef", geo)
    assert c.modules == ("base", "J2", "i_30", "J2", "l_15", "J1", "eef")
    assert c[0] == ChainElement("base", None, "base2robot", 0, 1)
    assert c[1] == ChainElement("J2", "J2_proximal", "J2_distal", 0, 1)
    assert c[2] == ChainElement("i_30", "8-0", "8-1", 0, 1)
    assert c[-1] == ChainElement("eef", "robot2eef", None, 0, 1)
    assert format_chain(c, geo) == "base J2 i_30 J2 l_15 J1 eef"
    assert parse_chain(str(c), geo) == c  # the fully explicit form reads back too


def _bad(geo, text_or_chain):
    with pytest.raises(ChainError) as e:
        if isinstance(text_or_chain, str):
            parse_chain(text_or_chain, geo)
        else:
            validate_chain(text_or_chain, geo)
    assert "\n" not in str(e.value)
    return str(e.value)


def test_invalid_chains_are_refused_with_one_line(geo):
    src = str(GEOMETRIC)
    assert _bad(geo, "base J9 eef") == f"chain element 2: no module 'J9' in {src}"
    assert _bad(geo, "J2 i_30 eef") == (
        "chain element 1 (J2): the first module must be a base: module 'J2' is not a base "
        "(no connector of type 'base')")
    assert _bad(geo, "base J2 i_30") == (
        "chain element 3 (i_30): the last module must be an end effector: module 'i_30' is "
        "not an end effector (no connector of type 'eef')")
    assert _bad(geo, "base J2[J2_distal>J2_proximal] eef").startswith(
        "chain element 2 (J2): connector J2_distal (m default [0.08]) does not mate with "
        "connector base2robot (m default [0.08]) of chain element 1 (base): genders m and m "
        "do not fit (m-f, f-m, h-h)")
    assert _bad(geo, "base J2[x>J2_distal] eef") == (
        "chain element 2 (J2): no connector 'x' in module 'J2' (it has J2_distal, J2_proximal)")
    assert _bad(geo, "base J2@1 eef") == (
        "chain element 2 (J2): expected an orientation in 0..0, got 1")
    assert _bad(geo, "base J2 eef@x") == (
        "chain element 3: expected MODULE, MODULE[IN>OUT] or MODULE@K, got 'eef@x'")
    assert _bad(geo, "   ") == "chain: expected modules like 'base J2 i_30 J2 eef', got nothing"
    ok = parse_chain("base J2 eef", geo)
    assert _bad(geo, ok.replace_element(1, symmetry=2)) == (
        "chain element 2 (J2): expected symmetry 1 for this connection, got 2")
    assert _bad(geo, ok.replace_element(0, in_connector="base")) == (
        "chain element 1 (base): expected in = null for the base (it stands on the world by "
        "its connector 'base'), got 'base'")
    assert _bad(geo, ok.replace_element(2, out_connector="end-effector")) == (
        "chain element 3 (eef): expected out = null for the end effector (its tool is "
        "connector 'end-effector'), got 'end-effector'")
    assert _bad(geo, ok.replace_element(1, out_connector="J2_proximal")) == (
        "chain element 2 (J2): expected different in and out connectors, got 'J2_proximal' twice")
    assert _bad(geo, ok.replace_element(2, in_connector="end-effector")) == (
        "chain element 3 (eef): the end effector's in connector cannot be its TCP 'end-effector'")
    assert _bad(geo, Chain(())) == "chain: expected at least one module (a base and an end effector)"


@pytest.mark.parametrize("kind,size,why", [("default", (0.05,), "sizes [0.08] and [0.05] differ"),
                                           ("other", (0.08,), "types 'default' and 'other' differ")])
def test_type_and_size_mismatch_are_named(geo, kind, size, why):
    changed = geo.replace(modules=tuple(
        m if m.id != "eef" else Module(m.header, (Body(
            "EEF", connectors=(m.connector("end-effector"),
                               Connector("robot2eef", FLIP, "f", kind, size))),))
        for m in geo.modules))
    msg = _bad(changed, "base J2 eef[robot2eef>]")
    assert msg == ("chain element 3 (eef): connector robot2eef (f " + kind + " ["
                   + " ".join(f"{x:g}" for x in size) + "]) does not mate with connector "
                   "J2_distal (m default [0.08]) of chain element 2 (J2): " + why)


def test_improv_chain_and_unique_inference(improv):
    c = parse_chain("1 21 4 22 5 23 12", improv)
    assert c[1] == ChainElement("21", "21_proximal_connector", "21_distal_connector")
    assert sum(improv[m].dof for m in c.modules) == 6
    assert format_chain(c, improv) == "1 21 4 22 5 23 12"


def test_design_assembly_contract_round_trips(geo):
    from modarm.modules import assembly_from_json, assembly_to_json

    c = parse_chain("base J2 l_30 J1 eef", geo)
    T = np.eye(4)
    T[:3, 3] = [0.5, -1, 0.25]
    d = assembly_to_json(c, "kits/geo/modules.json", T)
    assert set(d) == {"catalog", "modules_file", "base_pose", "chain"}
    back, path, pose = assembly_from_json(json.loads(json.dumps(d)))
    assert back == c and path == "kits/geo/modules.json" and np.array_equal(pose, T)
    bad = dict(d, base_pose=[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    with pytest.raises(ChainError, match=r"^assembly\.base_pose: expected an orthonormal"):
        assembly_from_json(bad)
    with pytest.raises(ChainError, match=r'^assembly\.catalog: expected "modules", got \'paper\''):
        assembly_from_json(dict(d, catalog="paper"))
    with pytest.raises(ChainError, match=r"^assembly\.chain\[2\]\.module: expected a module ID"):
        assembly_from_json(dict(d, chain=d["chain"][:2] + [{"module": 3}]))


def test_json_form_round_trips_and_checks_types(geo):
    c = parse_chain("base J2 l_30 J1 eef", geo)
    assert chain_from_json(c.to_json()) == c
    assert c.to_json()[0] == {"module": "base", "in": None, "out": "base2robot",
                              "orientation": 0, "symmetry": 1}
    with pytest.raises(ChainError, match=r"^chain\[1\]\.orientation: expected an integer, got '1'$"):
        chain_from_json([{"module": "base", "out": "x"}, {"module": "J2", "orientation": "1"}])
    with pytest.raises(ChainError, match=r"^chain\[0\]: unknown key 'inn'"):
        chain_from_json([{"module": "base", "inn": "x"}])
    with pytest.raises(ChainError, match=r"^chain: expected a non-empty list"):
        chain_from_json({})


@pytest.mark.parametrize("seed", range(30))
def test_text_form_round_trips_on_random_chains(seed, geo, improv, tmp_path):
    rng = np.random.default_rng(seed)
    db = (geo, improv, db_from_json(random_db_json(rng), symmetry={"t1": 3, "t2": 2}))[seed % 3]
    c = random_chain(db, rng, max_modules=int(rng.integers(2, 9)))
    validate_chain(c, db)
    text = format_chain(c, db)
    assert parse_chain(text, db) == c
    assert chain_from_json(c.to_json()) == c


# -- joints passed child to parent ------------------------------------------------------------
def _hh_db(kind="revolute"):
    """A base, a two-body module with hermaphroditic connectors at both ends, a tool."""
    rng = np.random.default_rng(7)
    from kit_data import random_pose

    base = Module(ModuleHeader("base"), (Body("b", connectors=(
        Connector("world", FLIP, "f", "base"), Connector("out", random_pose(rng), "h", "x"))),))
    m = Module(ModuleHeader("M"), (
        Body("p", connectors=(Connector("a", random_pose(rng), "h", "x"),)),
        Body("c", connectors=(Connector("b", random_pose(rng), "h", "x"),))),
        (Joint("j", kind, "p", "c", random_pose(rng), random_pose(rng), q_min=-1.0, q_max=2.0),))
    tool = Module(ModuleHeader("tool"), (Body("t", connectors=(
        Connector("in", random_pose(rng), "h", "x"), Connector("tcp", np.eye(4), "m", "eef"))),))
    return ModuleDB((base, m, tool))


@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
def test_a_joint_passed_child_to_parent_keeps_the_modules_joint_value(kind):
    """Mounted either way round, the module at joint value q has the same shape: the pose of
    body c in body p is poseParent M(q) poseChild in both chains."""
    db = _hh_db(kind)
    j = db["M"].joints[0]
    fwd = parse_chain("base M[a>b] tool", db)
    rev = parse_chain("base M[b>a] tool", db)
    q = np.linspace(-1, 2, 7)[:, None]
    expect = j.pose_parent @ j.motion(q[:, 0]) @ j.pose_child
    for chain in (fwd, rev):
        w = walk(chain, db, q)
        poses = {bid: T for i, bid, _, T in w.bodies if i == 1}
        np.testing.assert_allclose(np.linalg.inv(poses["p"]) @ poses["c"], expect, atol=1e-12)
    # and the reversed chain's joint frame turns (slides) the other way about its z axis
    (_, _, _, F_fwd, _), = walk(fwd, db).joints
    (_, _, _, F_rev, _), = walk(rev, db).joints
    assert not np.allclose(F_fwd, F_rev)


def test_movable_joints_off_the_way_and_passive_joints_are_refused():
    db = _hh_db()
    m = db["M"]
    extra = Module(m.header, m.bodies + (Body("x"),), m.joints + (
        Joint("k", "revolute", "c", "x", np.eye(4), np.eye(4)),))
    db2 = db.replace(modules=(db["base"], extra, db["tool"]))
    with pytest.raises(ChainError, match=r"^chain element 2 \(M\): module 'M': joint 'k' is not on "
                                         r"the way from body 'p' to body 'c'"):
        parse_chain("base M[a>b] tool", db2)
    passive = Module(m.header, m.bodies, (Joint("j", "revolute", "p", "c", passive=True),))
    db3 = db.replace(modules=(db["base"], passive, db["tool"]))
    with pytest.raises(ChainError, match=r"joint 'j' is passive"):
        parse_chain("base M[a>b] tool", db3)


# -- mounting orientations --------------------------------------------------------------------
def test_connection_symmetry_is_the_larger_order_when_one_divides_the_other():
    db = _hh_db()

    def with_sym(ra, rb):
        b = db["base"]
        out = b.connector("out")
        base = Module(b.header, (Body("b", connectors=(
            b.connector("world"), Connector("out", out.pose, "h", "x", symmetry=ra))),))
        m = db["M"]
        a = m.connector("a")
        mm = Module(m.header, (Body("p", connectors=(Connector("a", a.pose, "h", "x",
                                                                symmetry=rb),)),) + m.bodies[1:],
                    m.joints)
        return ModuleDB((base, mm, db["tool"]))

    assert make_chain(with_sym(4, 2), [("base", None, "out"), ("M", "a", "b", 3),
                                       ("tool", "in", None)])[1].symmetry == 4
    assert make_chain(with_sym(1, 6), [("base", None, "out"), ("M", "a", "b", 5),
                                       ("tool", "in", None)])[1].symmetry == 6
    with pytest.raises(ChainError, match=r"connectors 'out' and 'a' have 4 and 6 mounting "
                                         r"orientations; one must divide the other"):
        validate_chain(Chain((ChainElement("base", None, "out"), ChainElement("M", "a", "b", 0, 12),
                              ChainElement("tool", "in", None, 0, 1))), with_sym(4, 6))
    # orientation k turns the child about the parent's connector axis by 360 k / R degrees
    db6 = with_sym(1, 6)
    T = [walk(make_chain(db6, [("base", None, "out"), ("M", "a", "b", k), ("tool", "in", None)]),
              db6, np.zeros(1)).bodies[1][3] for k in range(6)]
    C = db6["base"].connector("out").pose
    for k in range(6):
        rel = np.linalg.inv(C) @ T[k] @ np.linalg.inv(np.linalg.inv(C) @ T[0])
        a = 2 * math.pi * k / 6
        np.testing.assert_allclose(rel[:3, :3], [[math.cos(a), -math.sin(a), 0],
                                                 [math.sin(a), math.cos(a), 0], [0, 0, 1]],
                                   atol=1e-12)


# -- the size of the space --------------------------------------------------------------------
def _brute_force(db, max_modules, lo, hi):
    """Every sequence of (module, in, out, k) judged by validate_chain: counts by size."""
    opts = []
    for m in db:
        cs = [None] + [c.id for c in m.connectors]
        for cin, cout in itertools.product(cs, cs):
            opts.append((m.id, cin, cout))
    counts = collections.Counter()

    def extend(prefix):
        n = len(prefix)
        if n:
            try:
                res = validate_chain(Chain(tuple(prefix)), db)
            except ChainError:
                res = None
            if res is not None:
                d = sum(r.passage.dof for r in res)
                if lo <= d <= hi:
                    counts[(n, d)] += 1
        if n == max_modules:
            return
        if n:  # only a valid beginning of a chain can be continued
            try:
                validate_chain(Chain(tuple(prefix)), db, prefix=True)
            except ChainError:
                return
        for mid, cin, cout in opts:
            if n == 0 and cin is not None:
                continue
            R = 1
            if n:
                p = db[prefix[-1].module]
                if prefix[-1].out_connector is None or cin is None:
                    continue
                a, b = p.connector(prefix[-1].out_connector), db[mid].connector(cin)
                if not a.fits(b):
                    continue
                R = max(a.symmetry, b.symmetry)
            for k in range(R):
                extend(prefix + [ChainElement(mid, cin, cout, k, R)])

    extend([])
    return counts


@pytest.mark.parametrize("seed", range(8))
def test_count_equals_brute_force_enumeration(seed):
    rng = np.random.default_rng(100 + seed)
    db = db_from_json(random_db_json(rng, n_mid=3), symmetry={"t1": 2, "t2": 1 + seed % 3})
    lo, hi = seed % 2, 3
    space = count_chains(db, max_modules=4, min_dof=lo, max_dof=hi)
    brute = _brute_force(db, 4, lo, hi)
    assert space.by_size == dict(sorted(brute.items()))
    assert space.total == sum(brute.values()) > 0


def test_count_of_the_geometric_set_small_bounds_by_hand(geo):
    # base - eef directly: 1; base - X - eef: X any module with f in, m out (8 modules) ...
    s = count_chains(geo, max_modules=3)
    # 3 modules: J1, J2 (1 DOF), i_15/30/45, l_15/30/45 (0 DOF): 2 + 6; 2 modules: base-eef
    assert s.by_size == {(2, 0): 1, (3, 0): 6, (3, 1): 2}
    assert count_chains(geo, max_modules=3, dof=1).total == 2
    with pytest.raises(ChainError, match="infinitely many chains"):
        count_chains(geo, max_dof=2)
    with pytest.raises(ChainError, match="infinitely many chains"):
        count_chains(geo)


def test_count_names_its_bases_and_end_effectors(geo):
    assert count_chains(geo, max_modules=3, bases=["base"], end_effectors=["eef"]).total == 9
    with pytest.raises(ChainError, match=r"^module 'J2' is not an end effector$"):
        count_chains(geo, max_modules=3, end_effectors=["J2"])
    with pytest.raises(ChainError, match=r"^no module 'nope' in "):
        random_chain(geo, 0, max_modules=3, bases=["nope"])
    with pytest.raises(ChainError, match=r"^expected a list of base module IDs, got the string"):
        count_chains(geo, max_modules=3, bases="base")


def test_any_text_parses_or_raises_chain_error(geo):
    """Hypothesis: any text built from module IDs, connector IDs and the syntax characters
    either parses to a valid chain or raises ChainError."""
    hypothesis = pytest.importorskip("hypothesis")
    st = hypothesis.strategies
    words = list(geo.ids) + ["J2_proximal", "J2_distal", "8-0", "8-1", "base2robot",
                             "robot2eef", "end-effector", "x"]
    piece = st.sampled_from(words + ["[", "]", ">", "@", "@0", "@1", " ", "  "])

    @hypothesis.settings(max_examples=300, deadline=None, derandomize=True)
    @hypothesis.given(st.lists(piece, max_size=14))
    def check(pieces):
        text = "".join(pieces)
        try:
            c = parse_chain(text, geo)
        except ChainError as e:
            assert "\n" not in str(e)
        else:
            validate_chain(c, geo)
            assert parse_chain(format_chain(c, geo), geo) == c

    check()


def test_random_chains_are_uniform_and_reproducible():
    rng = np.random.default_rng(5)
    db = db_from_json(random_db_json(rng, n_mid=2), symmetry={"t1": 2, "t2": 3})
    space = count_chains(db, max_modules=4, max_dof=2)
    assert 5 < space.total < 200
    draws = collections.Counter(random_chain(db, rng, max_modules=4, max_dof=2)
                                for _ in range(60 * space.total))
    assert len(draws) == space.total  # every chain drawn
    expected = 60
    chi2 = sum((n - expected) ** 2 / expected for n in draws.values())
    # chi-square with total - 1 degrees of freedom: far below this bound if uniform
    assert chi2 < space.total - 1 + 5 * math.sqrt(2 * (space.total - 1))
    for c in draws:
        validate_chain(c, db)
    assert random_chain(db, 11, max_modules=4) == random_chain(db, 11, max_modules=4)
    with pytest.raises(ChainError, match="no chain of the catalog meets the bounds"):
        random_chain(db, 0, max_modules=1)
