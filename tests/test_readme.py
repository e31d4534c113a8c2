"""Every snippet of the README runs, in the README's order, in a fresh folder that sees the
repository's ``examples/`` (and ``src/``, which an example task names), as a user would run
it: each ```python block in a new interpreter, each ``modarm`` command of a ```sh,
```console or plain block in a shell. Printed output shown in the README is compared line by
line: a ```console block's lines after ``$ COMMAND``, and the plain block right after a
```python block. The README may show an excerpt: its lines must appear in the output in
order, one after another (a console block often shows the table only); a line ending in
``...`` matches any line that starts with the text before it (a run time follows). A command's expected exit status is the ``exit N`` of its comment (else 0).

Not run, by rule: lines that are not ``modarm`` commands (``make``, ``pip``, ``dask``,
``export``) and blocks that address a Dask scheduler at ``HOST`` (a placeholder for the
reader's own cluster).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BIN = Path(sys.executable).parent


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


def test_the_readme_has_snippets_of_both_kinds():
    kinds = {s.kind for s in STEPS}
    assert kinds == {"python", "shell"} and len(STEPS) > 30
    assert sum(s.expected is not None for s in STEPS) >= 8


def test_excerpts_are_matched_in_order():
    out = "a 1\nb 2\nc 3 (0.4 s)\nd 4\n"
    assert _shown(out, "b 2\nc 3 ...") and _shown(out, "a 1")
    assert not _shown(out, "b 2\nd 4") and not _shown(out, "c 3") and not _shown(out, "e")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("readme")
    for name in ("examples", "src"):
        (d / name).symlink_to(ROOT / name)
    return d


def _env():
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env.pop("MODARM_EXECUTOR", None)
    env["MPLBACKEND"] = "Agg"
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


@pytest.mark.slow
@pytest.mark.parametrize("step", STEPS, ids=[f"line{s.line}" for s in STEPS])
def test_readme_snippet(step, folder):
    if step.kind == "python":
        argv = [sys.executable, "-c", step.code]
    else:
        argv = ["bash", "-c", step.code]
    r = subprocess.run(argv, cwd=folder, env=_env(), capture_output=True, text=True, check=False,
                       timeout=1800)
    where = f"README.md:{step.line}: {step.code.splitlines()[0]}"
    assert r.returncode == step.status, f"{where}\n{r.stdout}\n{r.stderr}"
    assert "Traceback" not in r.stderr, f"{where}\n{r.stderr}"
    if step.expected is not None:
        assert _shown(r.stdout, step.expected), f"{where}\ngot:\n{r.stdout}"
