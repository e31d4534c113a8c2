"""modarm._jit: one specialization per argument types (not per constant), a cache key that
changes with any kernel source, and kernel arrays of one type whatever their flags."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from modarm import _jit
from modarm._jit import kernel_array, njit

SRC = Path(__file__).resolve().parents[1] / "src" / "modarm"


def test_constants_at_call_sites_share_one_specialization():
    @njit(cache=False)
    def callee(x, flag, n):
        return x + n if flag else x - n

    @njit(cache=False)
    def caller(y):
        return callee(y, True, 3) + callee(y, False, 100) + callee(2.0, True, 7)

    assert caller(1.0) == (1.0 + 3) + (1.0 - 100) + (2.0 + 7)
    # numba's own njit compiles callee three times here (Literal[bool], Literal[int] each)
    assert len(_jit.signatures(callee)) == 1
    assert [str(t) for t in _jit.signatures(callee)[0]] == ["float64", "bool", "int64"]


def test_numba_alone_would_specialize_per_constant():
    """The behaviour _jit removes, so that the test above means something."""
    from numba import njit as numba_njit

    @numba_njit
    def callee(x, n):
        return x + n

    @numba_njit
    def caller(y):
        return callee(y, 3) + callee(y, 100)

    caller(1.0)
    assert len(callee.signatures) == 2


def test_a_kernel_calls_the_twin_without_wrappers_python_the_kernel_itself():
    @njit(cache=False)
    def callee(x):
        return 2.0 * x

    @njit(cache=False)
    def caller(y):
        return callee(y) + 1.0

    assert caller(3.0) == 7.0
    # the call from a kernel compiled the twin only, without numba's wrappers
    assert callee.signatures == [] and len(callee.kernel_call.signatures) == 1
    twin = callee.kernel_call.overloads[callee.kernel_call.signatures[0]]
    assert twin.fndesc is not None and twin.library.get_pointer_to_function(
        twin.fndesc.llvm_cpython_wrapper_name) == 0
    # Python compiles (and calls) the kernel itself, with its wrapper
    assert callee(3.0) == 6.0 and len(callee.signatures) == 1
    own = callee.overloads[callee.signatures[0]]
    assert own.library.get_pointer_to_function(own.fndesc.llvm_cpython_wrapper_name) != 0
    assert len(_jit.signatures(callee)) == 2 and _jit.signatures(caller) == caller.signatures
    with pytest.raises(TypeError, match="only inside kernels"):
        callee.kernel_call(3.0)


def test_the_twins_never_load_each_others_cache(tmp_path):
    """A fresh process that caches the twin (a kernel's call) and then one that calls the
    kernel from Python first: it must not load the twin's machine code (no Python wrapper:
    a null entry point), and both twins load from the cache afterwards."""
    import os
    import subprocess
    import sys

    (tmp_path / "kmod.py").write_text(
        "from modarm._jit import njit\n\n\n@njit\ndef callee(x):\n    return 2.0 * x\n\n\n"
        "@njit\ndef caller(y):\n    return callee(y) + 1.0\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp_path), str(SRC.parent)]))

    def run(code: str) -> str:
        r = subprocess.run([sys.executable, "-c", "import kmod\n" + code], env=env,
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        return r.stdout.strip()

    hits = ("import numba.core.event as E\n"
            "n = []\n"
            "class L(E.Listener):\n"
            "    def on_start(s, ev): n.append(ev.data['dispatcher'])\n"
            "    def on_end(s, ev): pass\n"
            "E.register('numba:compile', L())\n")
    assert run(hits + "print(kmod.caller(3.0), len(n))") == "7.0 2"    # caller, twin
    assert run(hits + "print(kmod.callee(3.0), len(n))") == "6.0 1"    # its own compile
    assert run(hits + "print(kmod.callee(3.0), kmod.caller(3.0), len(n))") == "6.0 7.0 0"


def test_the_twins_cache_keys_differ():
    @njit(cache=False)
    def f(x):
        return x

    f(1)
    sig, codegen = f.signatures[0], f.targetctx.codegen()
    own = _jit._Cache(f.py_func)._index_key(sig, codegen)
    twin = _jit._Cache(f.py_func, "kernel-call")._index_key(sig, codegen)
    assert own != twin and own[:-1] == twin[:-1]


def test_cache_key_holds_the_digest_of_every_kernel_source(tmp_path, monkeypatch):
    (tmp_path / "a.py").write_text("from modarm._jit import njit\n")
    (tmp_path / "b.py").write_text("x = 1\n")            # no kernels: not in the digest
    (tmp_path / "_jit.py").write_text("# the decorator\n")
    monkeypatch.setattr(_jit, "_PACKAGE", tmp_path)
    _jit.kernel_sources_digest.cache_clear()
    try:
        d1 = _jit.kernel_sources_digest()
        (tmp_path / "b.py").write_text("x = 2\n")
        _jit.kernel_sources_digest.cache_clear()
        assert _jit.kernel_sources_digest() == d1
        (tmp_path / "a.py").write_text("from modarm._jit import njit\n# edited\n")
        _jit.kernel_sources_digest.cache_clear()
        d2 = _jit.kernel_sources_digest()
        assert d2 != d1

        @njit(cache=False)
        def f(x):
            return x

        f(1)
        key = _jit._Cache(f.py_func)._index_key(f.signatures[0], f.targetctx.codegen())
        assert key[-2] == d2
    finally:
        _jit.kernel_sources_digest.cache_clear()


def test_kernel_array_is_writable_and_contiguous_copying_only_when_needed():
    a = np.arange(6.0)
    assert kernel_array(a) is a
    ro = np.arange(6.0)
    ro.setflags(write=False)
    b = kernel_array(ro)
    assert b is not ro and b.flags.writeable and np.array_equal(b, ro)
    c = kernel_array(np.arange(12.0).reshape(3, 4).T, np.int64)
    assert c.flags.c_contiguous and c.dtype == np.int64


def test_every_kernel_module_uses_the_project_decorator():
    """A kernel module importing numba's njit would bring back the duplicate compiles and
    the stale cache (it is skipped by the cache digest too)."""
    offenders = []
    for f in sorted(SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module == "numba" \
                    and any(a.name in ("njit", "jit") for a in node.names):
                offenders.append(str(f.relative_to(SRC)))
    assert offenders == []


def test_the_first_compile_says_so_once_where_the_command_line_asks(monkeypatch):
    import io

    buf = io.StringIO()
    _fresh_notice(monkeypatch, buf)

    @njit(cache=False)
    def one(x):
        return x + 1

    @njit(cache=False)
    def two(x):
        return x + 2

    assert one(1) == 2 and two(1) == 3
    assert buf.getvalue() == _jit.COMPILE_NOTICE + "\n"


def test_the_library_compiles_silently(monkeypatch, capsys):
    _fresh_notice(monkeypatch, None)

    @njit(cache=False)
    def three(x):
        return x + 3

    assert three(1) == 4
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""


def _fresh_notice(monkeypatch, stream):
    """The compile notice not yet shown in this process, going to ``stream``."""
    from numba.core import event

    from modarm import _io

    listener = next(x for x in event._registered.get("numba:compile", [])
                    if isinstance(x, _jit._CompileNotice))
    monkeypatch.setattr(listener, "shown", False)
    monkeypatch.setattr(_io, "compile_notice_stream", stream)


def test_a_kernel_is_cached_under_its_place_in_the_package(tmp_path, monkeypatch):
    """With NUMBA_CACHE_DIR, a modarm kernel's cache is NUMBA_CACHE_DIR/modarm-DIGEST/FOLDER
    (DIGEST of the kernel sources), the same for every install of the same sources (the
    README's wheel and the checkout); a function outside the package keeps numba's own place
    (a folder named by a digest of its folder's path)."""
    from numba.core import config

    from modarm.kinematics import _kernels as kk

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path))
    here = _jit._CacheImpl(kk.ik_solve_one.py_func)
    assert isinstance(here.locator, _jit._PackageCacheLocator)
    digest = _jit.kernel_sources_digest()
    assert Path(here.locator.get_cache_path()) == tmp_path / f"modarm-{digest[:16]}" / "kinematics"

    def outside(x):
        return x

    there = _jit._CacheImpl(outside)
    assert not isinstance(there.locator, _jit._PackageCacheLocator)
    assert Path(there.locator.get_cache_path()).parent == tmp_path
    monkeypatch.setattr(config, "CACHE_DIR", "")
    assert not isinstance(_jit._CacheImpl(kk.ik_solve_one.py_func).locator,
                          _jit._PackageCacheLocator)


def test_a_child_of_the_command_line_says_so_when_it_compiles_not_when_it_loads(tmp_path):
    """The notice follows NOTICE_ENV into child processes (a pool's forkserver), and only
    a compile shows it: the same kernel loaded from numba's cache is silent."""
    import os
    import subprocess
    import sys

    (tmp_path / "kmod.py").write_text("from modarm._jit import njit\n\n\n@njit\n"
                                      "def f(x):\n    return x + 1\n")
    code = "import kmod; assert kmod.f(1) == 2"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp_path), str(SRC.parent)]))

    def stderr(notice: str | None) -> str:
        e = dict(env)
        e.pop(_jit.NOTICE_ENV, None)
        if notice is not None:
            e[_jit.NOTICE_ENV] = notice
        return subprocess.run([sys.executable, "-c", code], env=e, capture_output=True,
                              text=True, check=True, timeout=300).stderr

    assert stderr(None) == ""                                  # compiles, silently
    (tmp_path / "kmod.py").write_text((tmp_path / "kmod.py").read_text() + "# edited\n")
    assert stderr("1") == _jit.COMPILE_NOTICE + "\n"           # compiles again, says so
    assert stderr("1") == ""                                   # loads: silent


def test_the_command_line_names_the_notice_variable_of_the_decorator():
    from modarm import cli

    assert cli._NOTICE_ENV == _jit.NOTICE_ENV
    assert _jit.COMPILE_NOTICE == "compiling kernels (first run only)"
