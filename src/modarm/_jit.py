"""modarm's numba decorator: :func:`njit`, numba's ``njit`` with two changes that matter for
a package of many small kernels calling each other.

**One specialization per argument types, not per constant.** numba types a constant argument
of a call from one kernel to another as a literal (``Literal[int](100)``, ``Literal[bool]
(True)``) and compiles the callee once for every distinct constant: ``ik_solve_one`` was
compiled five times, the GJK/EPA core three times. Here a kernel called from a kernel is
typed with the constants' ordinary types (:func:`numba.core.types.unliteral`), so each kernel
compiles once per array layout. No modarm kernel dispatches on a literal value.

**A cache that cannot go stale.** numba's on-disk cache keys a kernel by its own bytecode
and its file's time stamp, not by the kernels it calls: after an edit of a callee in another
file it loads machine code built for the old callee (wrong results or a segmentation fault
when a structure changed). Here the key also holds a digest of every modarm source file that
defines kernels, so any change to any of them recompiles what depends on it.

Use it exactly like numba's: ``@njit``, ``@njit(cache=True, parallel=True)`` and so on;
``cache`` defaults to True. Arrays handed to kernels go through :func:`kernel_array`.

**One cache for every copy of the sources.** With ``NUMBA_CACHE_DIR`` set, numba files a
kernel's cache under a digest of its source file's folder, so a wheel install and the
checkout it was built from compile the same kernels twice. Here a modarm kernel is filed
under the digest above and its place in the package (``modarm-DIGEST/design``, ...)
instead: identical sources share their machine code wherever they are installed, and two
different versions of modarm never write into one folder. Without ``NUMBA_CACHE_DIR``
numba's own places are used.

**Kernels call a twin without wrappers.** numba compiles every kernel with a Python
wrapper (unboxing each argument from Python objects: for a kernel taking a
:class:`~modarm.kinematics.model.KernelModel` or a penalty problem, a tuple of many arrays,
a large piece of code) and a C wrapper, although most modarm kernels are only ever called
by other kernels. So each kernel has a twin, :attr:`KernelDispatcher.kernel_call`: the same
function compiled without either wrapper, and a kernel that calls another calls its twin
(numba types the name as the twin). A Python call compiles the kernel itself, with its
wrappers; a kernel that Python and kernels both call is compiled twice, once for each. The
two are cached under different keys. Measured on a first ``modarm design`` of the paper's
Fig. 4 task (``benchmarks/first_run.py``): about a fifth less compile time.
:func:`signatures` lists what either twin was compiled for.

**A word before a long compile.** The first compile of a process says so once, with
:data:`COMPILE_NOTICE`, on :data:`modarm._io.compile_notice_stream` (the command line's
standard error), since a first run spends many seconds compiling before any progress line.
Only a compile says so: a kernel loaded from the cache does not. A process the command line
starts (a process pool's forkserver and workers) inherits :data:`NOTICE_ENV` and says so on
its own standard error when it compiles.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import sys
from pathlib import Path

import numpy as np
from numba.core import config, event, types
from numba.core.caching import CompileResultCacheImpl, FunctionCache, UserProvidedCacheLocator
from numba.core.registry import CPUDispatcher

from modarm import _io

_PACKAGE = Path(__file__).resolve().parent
#: a module that defines kernels imports this decorator (kernel_array alone does not count)
_MARK = re.compile(rb"^from modarm\._jit import .*\bnjit\b", re.M)


@functools.lru_cache(maxsize=1)
def kernel_sources_digest() -> str:
    """sha256 of every modarm source file that defines kernels (path and bytes), in order."""
    h = hashlib.sha256()
    for f in sorted(_PACKAGE.rglob("*.py")):
        data = f.read_bytes()
        if _MARK.search(data) or f.name == "_jit.py":
            h.update(str(f.relative_to(_PACKAGE)).encode())
            h.update(data)
    return h.hexdigest()


class _PackageCacheLocator(UserProvidedCacheLocator):
    """``NUMBA_CACHE_DIR``/modarm-DIGEST/FOLDER for a kernel of modarm/FOLDER (DIGEST: the
    start of :func:`kernel_sources_digest`; see the module)."""

    @classmethod
    def get_suitable_cache_subpath(cls, py_file):
        rel = Path(py_file).resolve().parent.relative_to(_PACKAGE)
        return os.path.join(f"modarm-{kernel_sources_digest()[:16]}", *rel.parts)

    @classmethod
    def from_function(cls, py_func, py_file):
        if not config.CACHE_DIR or not Path(py_file).resolve().is_relative_to(_PACKAGE):
            return None
        return super().from_function(py_func, py_file)


class _CacheImpl(CompileResultCacheImpl):
    _locator_classes = [_PackageCacheLocator, *CompileResultCacheImpl._locator_classes]


class _Cache(FunctionCache):
    """numba's function cache, keyed also by :func:`kernel_sources_digest` and by the
    dispatcher's variant (a kernel's own machine code or its kernel-call twin's)."""

    _impl_class = _CacheImpl

    def __init__(self, py_func, variant: str = "python"):
        super().__init__(py_func)
        self._variant = variant

    def _index_key(self, sig, codegen):
        return super()._index_key(sig, codegen) + (kernel_sources_digest(), self._variant)


class KernelDispatcher(CPUDispatcher):
    """numba's CPU dispatcher, typing calls from other kernels without literal constants;
    a kernel calls its twin :attr:`kernel_call` (see the module)."""

    #: the twin that kernels call (compiled without the Python and C wrappers); None for
    #: the twin itself
    kernel_call: KernelDispatcher | None = None
    #: part of the cache key, so that the two twins never load each other's machine code
    _variant = "python"

    @property
    def _numba_type_(self):
        # what a kernel that names this one sees (numba's typeof): the twin, if any
        return types.Dispatcher(self if self.kernel_call is None else self.kernel_call)

    def get_call_template(self, args, kws):
        return super().get_call_template(
            tuple(types.unliteral(a) for a in args),
            {k: types.unliteral(v) for k, v in kws.items()})

    def enable_caching(self):
        self._cache = _Cache(self.py_func, self._variant)


class _KernelCallDispatcher(KernelDispatcher):
    """The twin of a :class:`KernelDispatcher` that other kernels call: the same function,
    compiled without numba's Python wrapper (boxing and unboxing every argument, a large
    part of a small kernel's compile) and its C wrapper. Not callable from Python: its
    entry point is a null pointer."""

    _variant = "kernel-call"

    def __call__(self, *args, **kwargs):
        raise TypeError(f"{self.py_func.__qualname__}: the kernel-call twin runs only "
                        "inside kernels; call the kernel itself")


#: what a command prints when it starts compiling (issue 16's wording)
COMPILE_NOTICE = "compiling kernels (first run only)"
#: set (to "1") by the command line while it runs: its child processes announce compiles too
NOTICE_ENV = "MODARM_COMPILE_NOTICE"


def _notice_stream():
    if _io.compile_notice_stream is not None:
        return _io.compile_notice_stream
    return sys.stderr if os.environ.get(NOTICE_ENV) == "1" else None


class _CompileNotice(event.Listener):
    """Writes :data:`COMPILE_NOTICE` at the first compile of a :class:`KernelDispatcher`
    (numba's ``numba:compile`` event: a compile, never a load from the cache)."""

    shown = False

    def on_start(self, ev):
        if self.shown or not isinstance(ev.data.get("dispatcher"), KernelDispatcher):
            return
        stream = _notice_stream()
        if stream is None:
            return
        self.shown = True
        try:
            print(COMPILE_NOTICE, file=stream, flush=True)
        except (OSError, ValueError):
            pass

    def on_end(self, ev):
        pass


event.register("numba:compile", _CompileNotice())


def njit(func=None, *, cache: bool = True, **options):
    """numba's ``njit`` (nopython mode) with a :class:`KernelDispatcher`; see the module."""

    def wrap(f):
        opts = dict(options)
        opts["nopython"] = True
        opts.setdefault("boundscheck", None)
        d = KernelDispatcher(py_func=f, locals={}, targetoptions=opts)
        d.kernel_call = _KernelCallDispatcher(
            py_func=f, locals={},
            targetoptions=dict(opts, no_cpython_wrapper=True, no_cfunc_wrapper=True))
        if cache:
            d.enable_caching()
            d.kernel_call.enable_caching()
        return d

    return wrap if func is None else wrap(func)


def signatures(d: KernelDispatcher) -> list:
    """Every signature the kernel ``d`` was compiled for: called from Python (``d``'s own)
    and called from kernels (its twin's, :attr:`KernelDispatcher.kernel_call`)."""
    twin = d.kernel_call
    return list(d.signatures) + ([] if twin is None else list(twin.signatures))


def kernel_array(a, dtype=None) -> np.ndarray:
    """``a`` as a C-contiguous, writable array (a copy only when it is not): numba types a
    read-only array differently, and one kernel compiled for both would compile twice."""
    a = np.ascontiguousarray(a, dtype=dtype)
    return a if a.flags.writeable else a.copy()
