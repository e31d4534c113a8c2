import pytest

from modarm.assembly import eq1_configurations, parse_assembly, validate_assembly
from modarm.errors import AssemblyError


def test_parse_and_format_round_trip():
    text = "10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"
    A = parse_assembly(text)
    assert str(A) == text
    assert A.dof == 7
    assert A.rows[-1].is_wrist and A.rows[0].joint == 1
    assert str(parse_assembly("1/2/3,4/5/W2")) == "1/2/3 4/5/W2"


@pytest.mark.parametrize("bad", ["", "10/4", "10/4/1/2", "a/b/c", "10/4/X", "-1/0/0"])
def test_parse_errors_are_clear(bad):
    with pytest.raises(AssemblyError, match="assembly"):
        parse_assembly(bad)


@pytest.mark.parametrize("text, rule, msg", [
    ("10/4/1 14/4/3 3/3/0 12/6/3 16/0/W", False, "no link module number 16"),
    ("10/8/1 14/4/3 3/3/0 12/6/3 14/0/W", False, "relative orientation in 0..7"),
    ("10/4/1 14/4/3 3/3/0 12/6/3 14/0/4", False, "no joint module number 4"),
    ("10/4/1 14/4/3 3/3/0 12/6/3 14/0/3", False, "last module to be a wrist"),
    ("10/4/1 14/4/W 3/3/0 12/6/3 14/0/W", False, "only be the last"),
    ("10/4/3 14/4/3 3/3/0 12/6/3 14/0/W", True, "type 0 or 1"),
    ("10/4/1 14/4/3 3/3/0 14/0/W", False, "expected 7 degrees of freedom"),
])
def test_validity_rules(catalog, text, rule, msg):
    with pytest.raises(AssemblyError, match=msg):
        validate_assembly(parse_assembly(text), catalog, dof=7, first_joint_vertical=rule)


def test_table1_is_valid(catalog):
    """The paper's Table 1 design meets every rule of its catalog (7 DOF, the wrist last, the
    first joint of type 0 or 1), and so does its JSON form read back; one row changed breaks
    exactly the rule it breaks."""
    from modarm.assembly import assembly_from_json

    table1 = parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W")
    assert validate_assembly(table1, catalog, dof=7, first_joint_vertical=True) is None
    assert table1.dof == 7 and [r.joint for r in table1.rows] == [1, 3, 0, 3, 0]
    assert catalog.joint(table1.rows[0].joint).type in (0, 1)
    back = assembly_from_json(table1.to_json())
    assert back == table1
    validate_assembly(back, catalog, dof=7, first_joint_vertical=True)
    with pytest.raises(AssemblyError, match="type 0 or 1"):
        validate_assembly(table1.replace_row(0, joint=3), catalog, dof=7,
                          first_joint_vertical=True)


@pytest.mark.parametrize("items, msg", [
    ([], "expected a non-empty list of rows"),
    ([{"link": 1, "orientation": 0}], r"assembly\[0\]: expected \{link, orientation, joint\}"),
    ([{"link": -1, "orientation": 0, "joint": 1}], r"assembly\[0\].link: expected an integer >= 0"),
    ([{"link": 1, "orientation": 0, "joint": "W"}], r"assembly\[0\].joint: expected an integer or"),
    ([{"link": 1, "orientation": 0, "joint": "wrist", "wrist": True}], r"\.wrist: expected"),
])
def test_json_rows_are_checked(items, msg):
    from modarm.assembly import assembly_from_json

    with pytest.raises(AssemblyError, match=msg):
        assembly_from_json(items, "d.json")


def test_eq1_small_cases():
    """Paper Eq. 1 by hand: N=1 -> 1; N=2, R=1 -> 2 + 2 = 4; N=3, R=2 -> 3 + 2*6 + 4*6."""
    assert eq1_configurations(1, 5) == 1
    assert eq1_configurations(2, 1) == 4
    assert eq1_configurations(3, 2) == 3 + 12 + 24
