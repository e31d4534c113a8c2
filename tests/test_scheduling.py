"""tests/conftest.py's grouping for ``--dist loadgroup``: each test in one group, a file's
tests together unless they name their own group, and every name of ``LONG_FIRST`` a group."""

from collections import defaultdict
from pathlib import Path

TOP = Path(__file__).resolve().parent / "conftest.py"


def test_every_long_first_name_is_a_group_and_files_stay_together(request):
    # tests/conftest.py as pytest loaded it (``import conftest`` may give a subfolder's)
    (conftest,) = [m for m in request.config.pluginmanager.get_plugins()
                   if Path(getattr(m, "__file__", "") or "").resolve() == TOP]
    items = request.session.items
    groups = defaultdict(set)
    for item in items:
        marks = list(item.iter_markers("xdist_group"))
        assert len(marks) == 1, item.nodeid
        groups[conftest.group_of(item)].add(item.nodeid.split("::")[0])
    if len(groups) < 20:  # a run of a few files: the whole suite's groups are not here
        return
    missing = [g for g in conftest.LONG_FIRST if g not in groups]
    assert not missing, f"LONG_FIRST names no group: {missing}"
    for name, files in groups.items():
        if not name.startswith("readme-"):
            assert files == {name}, (name, files)
    # the long groups come first, in LONG_FIRST's order
    order = list(dict.fromkeys(conftest.group_of(it) for it in items))
    assert order[:len(conftest.LONG_FIRST)] == list(conftest.LONG_FIRST)
