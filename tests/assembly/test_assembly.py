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
    validate_assembly(parse_assembly("10/4/1 14/4/3 3/3/0 12/6/3 14/0/W"), catalog, dof=7,
                      first_joint_vertical=True)


def test_eq1_small_cases():
    """Paper Eq. 1 by hand: N=1 -> 1; N=2, R=1 -> 2 + 2 = 4; N=3, R=2 -> 3 + 2*6 + 4*6."""
    assert eq1_configurations(1, 5) == 1
    assert eq1_configurations(2, 1) == 4
    assert eq1_configurations(3, 2) == 3 + 12 + 24
