"""Every snippet of the README runs, in the README's order, from a wheel install in an empty
folder outside the repository, as a user would run it: the wheel is built from the sources
(``pip wheel --no-deps``), installed into a fresh virtual environment (its dependencies
are this interpreter's, reached through a ``.pth`` file: no download), and the README's
first command, ``modarm examples --copy examples``, puts the shipped examples there. So a
README command that names a file the wheel does not ship fails here. Each ```python block
runs in a new interpreter of that environment, each ``modarm`` command of a ```sh,
```console or plain block in a shell, all sharing one numba cache: ``NUMBA_CACHE_DIR``'s when
it is set (``make test`` sets it for the whole run: the wheel's kernels are the checkout's,
filed under their place in the package, so what the other tests compiled loads here), else a
fresh one (every kernel compiles, as on a user's first run). Printed output shown in
the README is compared line by line: a ```console block's lines after ``$ COMMAND``, and
the plain block right after a ```python block. The README may show an excerpt: its lines
must appear in the output in order, one after another (a console block often shows the
table only); a line ending in ``...`` matches any line that starts with the text before it
(a run time follows). A command's expected exit status is the ``exit N`` of its comment
(else 0).

Not run, by rule: lines that are not ``modarm`` commands (``make``, ``pip``, ``dask``,
``export``) and blocks that address a Dask scheduler at ``HOST`` (a placeholder for the
reader's own cluster).

The steps fall into chains (:func:`chains`): steps that name a common ``out/`` path (one
writes what another reads, or a folder and a file in it) are one chain, every other step is
a chain of its own. Each chain runs, in the README's order, in its own empty folder after
the README's first command, so a chain needs nothing that another chain wrote (a README
section a reader runs alone works too), and the chains are ``xdist_group``s that
``--dist loadgroup`` spreads over the workers (each worker builds its own wheel install).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


@dataclass(frozen=True)
class Step:
    kind: str             # "python" or "shell"
    code: str
    line: int             # README line of the block / command
    expected: str | None  # printed output the README shows, if any
    status: int = 0


def _blocks(text: str):
    """(language, code, first line of the code) of every fenced block, in order."""
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        m = re.match(r"^```(\w*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        start = i + 1
        j = start
        while not lines[j].startswith("```"):
            j += 1
        yield m.group(1), "\n".join(lines[start:j]), start + 1, j
        i = j + 1


def _status(command: str) -> tuple[str, int]:
    m = re.search(r"#.*\bexit (\d+)", command)
    status = int(m.group(1)) if m else 0
    return re.sub(r"\s+#.*$", "", command).strip(), status


def steps(text: str) -> list[Step]:
    out: list[Step] = []
    blocks = list(_blocks(text))
    skip_next = False
    for k, (lang, code, line, end) in enumerate(blocks):
        if skip_next:
            skip_next = False
            continue
        if "HOST" in code:
            continue
        if lang == "python":
            expected = None
            if k + 1 < len(blocks):
                nlang, ncode, nline, _ = blocks[k + 1]
                between = text.split("\n")[end + 1:nline - 2]
                if nlang == "" and not any(x.strip() for x in between) \
                        and not ncode.lstrip().startswith("modarm"):
                    expected = ncode
                    skip_next = True
            out.append(Step("python", code, line, expected))
        elif lang == "console":
            cmd, exp = None, []
            for offset, row in enumerate(code.split("\n") + ["$ "]):
                if row.startswith("$ "):
                    if cmd is not None:
                        command, status = _status(cmd[0])
                        out.append(Step("shell", command, cmd[1], "\n".join(exp), status))
                    cmd, exp = (row[2:], line + offset), []
                else:
                    exp.append(row)
        elif lang in ("sh", ""):
            for offset, row in enumerate(code.split("\n")):
                if row.startswith("modarm "):
                    command, status = _status(row)
                    out.append(Step("shell", command, line + offset, None, status))
    return out


STEPS = steps(README.read_text(encoding="utf-8"))

_OUT_PATH = re.compile(r"\bout/[\w./-]*")


def chains(steps: list[Step]) -> list[int]:
    """Each step's chain: the index of the chain's first step. Two steps are in one chain
    when they name a common ``out/`` path, or one names a folder the other's path is in."""
    paths = [{m.rstrip("/") for m in _OUT_PATH.findall(s.code)} for s in steps]
    parent = list(range(len(steps)))

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i

    def related(a, b):
        return a == b or a.startswith(b + "/") or b.startswith(a + "/")

    for i in range(len(steps)):
        for j in range(i):
            if any(related(a, b) for a in paths[i] for b in paths[j]):
                ri, rj = root(i), root(j)
                parent[max(ri, rj)] = min(ri, rj)
    return [root(i) for i in range(len(steps))]


CHAINS = chains(STEPS)


def test_the_readme_has_snippets_of_both_kinds():
    kinds = {s.kind for s in STEPS}
    assert kinds == {"python", "shell"} and len(STEPS) > 30
    assert sum(s.expected is not None for s in STEPS) >= 8


def test_the_first_command_copies_the_examples():
    """What makes the README's examples/ paths work from a wheel, before any other command."""
    first = next(s for s in STEPS if s.kind == "shell")
    assert first.code == "modarm examples --copy examples" and STEPS.index(first) == 0


def _named_example_files(steps) -> set[str]:
    """The ``examples/...`` files the README's steps name."""
    found = set()
    for step in steps:
        for m in re.finditer(r"\bexamples/([\w.-]+(?:/[\w.-]+)*)", step.code):
            found.add(m.group(1))
    return found


def test_the_wheel_ships_every_file_the_readme_names(install):
    """Each examples/ file a README step names is in the wheel (under modarm/data/examples)
    and, after the first step, in the folder the README runs in."""
    import zipfile

    (wheel,) = install.bin.parent.parent.glob("dist/modarm-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    wanted = _named_example_files(STEPS)
    assert {"paper-fig4.task", "ft-task.points.csv", "paths/planar-circle-ok.csv"} <= wanted
    missing = sorted(f for f in wanted if f"modarm/data/examples/{f}" not in names)
    assert not missing, f"named by the README, not in the wheel: {missing}"
    from modarm import data

    for ex in data.EXAMPLES:
        assert f"modarm/data/{ex.path}" in names, ex.name
    # the check can fail: a file the README would name but the wheel does not ship
    assert _named_example_files([Step("shell", "modarm check examples/nope.toml", 1, None)]) \
        - {n.removeprefix("modarm/data/examples/") for n in names} == {"nope.toml"}


def test_steps_that_share_an_out_file_are_one_chain():
    """What makes running the chains in separate folders sound: a step that reads an out/
    file runs after the step that writes it, in its folder."""
    def sh(code):
        return Step("shell", code, 1, None)

    got = chains([sh("modarm examples --copy examples"), sh("modarm design t -o out/a.json"),
                  sh("modarm dh t --json out/b.json"), sh("modarm render out/a.json -o x.png"),
                  sh("modarm sweep t -o out/runs/"), sh("modarm view out/b.json out/c.json"),
                  sh("modarm sweep u -o out/runs"), sh("modarm x out/runs/t/seed-1.json")])
    assert got == [0, 1, 2, 1, 4, 2, 4, 4]
    # in the README: the kit workflow's design and the commands that read its file
    by_line = {s.line: c for s, c in zip(STEPS, CHAINS)}
    at = {s.line: s for s in STEPS}
    design = next(ln for ln, s in at.items() if "-o out/improv.json" in s.code)
    readers = [ln for ln, s in at.items() if "out/improv.json" in s.code and ln != design]
    assert readers and all(by_line[ln] == by_line[design] for ln in readers)
    assert len(set(CHAINS)) > 5 and CHAINS[0] == 0 and CHAINS.count(0) == 1


def test_excerpts_are_matched_in_order():
    out = "a 1\nb 2\nc 3 (0.4 s)\nd 4\n"
    assert _shown(out, "b 2\nc 3 ...") and _shown(out, "a 1")
    assert not _shown(out, "b 2\nd 4") and not _shown(out, "c 3") and not _shown(out, "e")


#: what the wheel is built from (a copy, so that the build writes nothing into the checkout)
BUILD_INPUTS = ("pyproject.toml", "README.md", "src", "examples")


def _copy_sources(dest: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.nbi", "*.nbc", "figures")
    for name in BUILD_INPUTS:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, symlinks=True, ignore=ignore)
        else:
            shutil.copy2(src, dest / name)


def _can_build_without_isolation() -> bool:
    """The build backend pyproject.toml asks for is importable here (setuptools >= 77)."""
    try:
        import setuptools
    except ImportError:
        return False
    return int(setuptools.__version__.split(".")[0]) >= 77


def build_wheel(dest: Path) -> Path:
    """The wheel of a copy of the sources (without build isolation when this interpreter
    has the build backend, as ``make test``'s venv does; else pip fetches it)."""
    tree = dest / "tree"
    tree.mkdir()
    _copy_sources(tree)
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dest / "dist")]
    if _can_build_without_isolation():
        cmd.append("--no-build-isolation")
    subprocess.run([*cmd, str(tree)], check=True, capture_output=True, text=True, timeout=600)
    (wheel,) = (dest / "dist").glob("modarm-*.whl")
    return wheel


def install_wheel(wheel: Path, venv: Path) -> Path:
    """A fresh venv with the wheel installed; its dependencies are this interpreter's (a
    ``.pth`` file adds their site-packages after the venv's own). Returns its bin folder."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=300)
    bin_dir = venv / ("Scripts" if os.name == "nt" else "bin")
    py = bin_dir / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                                "['purelib'])"], check=True, capture_output=True, text=True,
                               env=_clean_env()).stdout.strip())
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "_modarm_test_deps.pth").write_text("".join(f"{d}\n" for d in sorted(deps)))
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                    "--no-deps", "--no-index", str(wheel)], check=True, capture_output=True,
                   text=True, timeout=600, env=_clean_env())
    return bin_dir


def _clean_env() -> dict:
    """This environment without what would point Python at the checkout."""
    env = dict(os.environ)
    for key in ("PYTHONPATH", "PYTHONHOME", "MODARM_EXECUTOR", "VIRTUAL_ENV", "PYTHONSTARTUP"):
        env.pop(key, None)
    return env


@dataclass(frozen=True)
class Install:
    bin: Path      # the venv's bin folder (python, modarm)
    folder: Path   # the empty folder outside the repository the README's chains run in
    numba: Path    # the numba cache every step shares


# session scope: one wheel install per worker, however loadgroup interleaves the chains
# with other files' tests
@pytest.fixture(scope="session")
def install(tmp_path_factory):
    base = tmp_path_factory.mktemp("wheel")
    assert ROOT not in base.resolve().parents
    bin_dir = install_wheel(build_wheel(base), base / "venv")
    folder = base / "run"
    folder.mkdir()
    shared = os.environ.get("NUMBA_CACHE_DIR")
    inst = Install(bin_dir, folder, Path(shared) if shared else base / "numba-cache")
    where = subprocess.run([str(bin_dir / "python"), "-c", "import modarm; print(modarm.__file__)"],
                           cwd=folder, env=_env(inst), capture_output=True, text=True,
                           check=True).stdout.strip()
    assert Path(where).resolve().is_relative_to((base / "venv").resolve()), where
    return inst


def _env(inst: Install) -> dict:
    env = _clean_env()
    env["PATH"] = f"{inst.bin}{os.pathsep}{env.get('PATH', '')}"
    env["VIRTUAL_ENV"] = str(inst.bin.parent)
    env["MPLBACKEND"] = "Agg"
    env["NUMBA_CACHE_DIR"] = str(inst.numba)
    return env


def _line_matches(got: str, want: str) -> bool:
    if want.endswith("..."):
        return got.startswith(want[:-3])
    return got == want


def _shown(out: str, expected: str) -> bool:
    """The expected lines appear in ``out`` one after another (see the module docstring)."""
    got = [x.rstrip() for x in out.rstrip("\n").split("\n")]
    want = [x.rstrip() for x in expected.rstrip("\n").split("\n")]
    return any(all(_line_matches(g, w) for g, w in zip(got[i:i + len(want)], want))
               for i in range(len(got) - len(want) + 1))


def _run(step: Step, install: Install, cwd: Path) -> subprocess.CompletedProcess:
    if step.kind == "python":
        argv = [str(install.bin / "python"), "-c", step.code]
    else:
        argv = ["bash", "-c", step.code]
    return subprocess.run(argv, cwd=cwd, env=_env(install), capture_output=True, text=True,
                          check=False, timeout=1800)


def _chain_folder(install: Install, chain: int) -> Path:
    """The chain's folder: empty for the first step's chain (that step is the README's first
    command), else a copy of what the README's first command made (run once per install,
    in ``first``)."""
    folder = install.folder / f"chain-line{STEPS[chain].line}"
    if not folder.exists():
        if chain == 0:
            folder.mkdir()
            return folder
        first = install.folder / "first-command"
        if not first.exists():
            first.mkdir()
            r = _run(STEPS[0], install, first)
            assert r.returncode == 0, f"README.md:{STEPS[0].line}: {r.stdout}\n{r.stderr}"
        shutil.copytree(first, folder, symlinks=True)
    return folder


#: the chain of each step is its xdist_group (run in the README's order, on one worker)
_PARAMS = [pytest.param(s, marks=pytest.mark.xdist_group(f"readme-line{STEPS[c].line}"),
                        id=f"line{s.line}") for s, c in zip(STEPS, CHAINS)]


@pytest.mark.slow
@pytest.mark.parametrize("step", _PARAMS)
def test_readme_snippet(step, install):
    folder = _chain_folder(install, CHAINS[STEPS.index(step)])
    r = _run(step, install, folder)
    where = f"README.md:{step.line}: {step.code.splitlines()[0]}"
    assert r.returncode == step.status, f"{where}\n{r.stdout}\n{r.stderr}"
    assert "Traceback" not in r.stderr, f"{where}\n{r.stderr}"
    if step.expected is not None:
        assert _shown(r.stdout, step.expected), f"{where}\ngot:\n{r.stdout}"
