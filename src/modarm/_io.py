"""Files in and out: bounded reads, atomic writes, and no output written over an input.

- :func:`read_input`: a whole input file, at most :data:`~modarm.limits.MAX_INPUT_BYTES`
  (``/dev/zero`` or a 10 GB log given by mistake is refused at once, not read).
- :func:`write_text_atomic` / :func:`atomic_path`: a result is either whole or absent, never
  half written; a Ctrl-C during the write is held back until the file is complete.
- :func:`check_outputs`: every command calls it with its inputs and outputs before any work,
  and it refuses (one line, exit 2) an output that resolves to an input: the same path, the
  same file through a symbolic or hard link, or a file of an output directory that would
  replace an input; and an output that would replace an existing file that is not what
  modarm writes there (``modarm ftws ... -o fig4.task`` leaves the task file alone).
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import signal
import stat
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from modarm.errors import OutputError
from modarm.limits import MAX_INPUT_BYTES

#: where one line goes when numba starts compiling modarm's kernels (a first run, or the
#: first after an upgrade): the command line sets its standard error; the library says nothing
compile_notice_stream = None


class OutputWriteError(OutputError, OSError):
    """An output file that cannot be written (permission, a directory in the way, disk full).

    Both a :class:`~modarm.errors.ModarmError` (the CLI prints it as one line, exit 2) and an
    :class:`OSError` (what a library caller of a write expects).
    """


class InputReadError(Exception):
    """An input file that cannot be read as a whole; the reader turns it into its own error.

    Attributes
    ----------
    expected, got : str
        What was expected of the file and what was found (for ``FILE: expected ..., got ...``).
    """

    def __init__(self, expected: str, got: str):
        super().__init__(f"expected {expected}, got {got}")
        self.expected = expected
        self.got = got


def _size(n: int) -> str:
    return f"{n / 1024 / 1024:.1f} MiB" if n >= 1024 * 1024 else f"{n:,} bytes"


def read_input(path: str | os.PathLike, what: str = "file",
               limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of an input file of at most ``limit`` bytes.

    Parameters
    ----------
    path : str or PathLike
    what : str
        What the file should be, for messages ("task file", "CSV table", ...).
    limit : int
        Largest size accepted; a larger file (or an endless device) is refused without
        reading more than ``limit + 1`` bytes.

    Raises
    ------
    InputReadError
        No such file, a directory, permission denied, another OS error, or too large.
    """
    file = os.fspath(path)
    try:
        with open(file, "rb") as fh:
            st = os.fstat(fh.fileno())
            if stat.S_ISDIR(st.st_mode):
                raise InputReadError(f"a {what}", "a directory")
            if stat.S_ISREG(st.st_mode) and st.st_size > limit:
                raise InputReadError(f"a {what} of at most {_size(limit)}",
                                     f"{_size(st.st_size)}")
            data = fh.read(limit + 1)
    except FileNotFoundError:
        raise InputReadError(f"an existing {what}", "no such file") from None
    except IsADirectoryError:
        raise InputReadError(f"a {what}", "a directory") from None
    except PermissionError:
        raise InputReadError(f"a readable {what}", "permission denied") from None
    except OSError as exc:
        raise InputReadError(f"a readable {what}", exc.strerror or str(exc)) from None
    except ValueError:  # a NUL byte in the name
        raise InputReadError(f"the name of a {what}", "a name with a NUL byte") from None
    if len(data) > limit:
        raise InputReadError(f"a {what} of at most {_size(limit)}", "more")
    return data


# --------------------------------------------------------------------------- Ctrl-C held back

@contextlib.contextmanager
def deferred_sigint() -> Iterator[None]:
    """Hold a SIGINT back while the block runs, then deliver it (a KeyboardInterrupt).

    In the main thread only (elsewhere Python delivers no signal anyway). A SIGINT is never
    lost: after the block the previous handler is restored and, if a SIGINT came, called
    (the default one raises KeyboardInterrupt); an ignored SIGINT stays ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    try:
        previous = signal.getsignal(signal.SIGINT)
    except (ValueError, OSError):  # pragma: no cover - no signals here (embedded Python)
        yield
        return
    if previous in (signal.SIG_IGN, None):
        yield
        return
    came: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: came.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if came:
            if callable(previous):
                previous(signal.SIGINT, None)
            else:  # SIG_DFL: die of the signal as the user asked
                os.kill(os.getpid(), signal.SIGINT)


# --------------------------------------------------------------------------- atomic writes

@functools.cache
def _file_mode() -> int:
    """The mode ``open()`` would give a new file: ``0o666`` less the process's umask.

    (``mkstemp`` creates its file ``0o600``, which a rename would carry to the result: a
    colleague could not read a shared sweep directory.) The umask can only be read by
    setting it; it is read once, on the first write.
    """
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def _write_error(path: Path, exc: OSError) -> OutputWriteError:
    reason = exc.strerror or str(exc) or type(exc).__name__
    if isinstance(exc, IsADirectoryError) or path.is_dir():
        reason = "it is a directory"
    return OutputWriteError(f"{path}: cannot write ({reason})")


def _parent(path: Path) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputWriteError(f"{path}: cannot create its folder {path.parent} "
                               f"({exc.strerror or exc})") from None


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` via a temporary file and a rename.

    The temporary file sits beside the target (same file system, so the rename is atomic)
    and is removed if anything fails. Parent folders are created. A Ctrl-C during the write
    is delivered once the file is complete (:func:`deferred_sigint`).

    Raises
    ------
    OutputWriteError
        The file or its folder cannot be written (one line; also an OSError).
    """
    path = Path(path)
    if _special(path):  # a rename would replace /dev/null itself
        raise OutputWriteError(f"{path}: cannot write (it is a device, pipe or socket, "
                               "not a file)")
    with deferred_sigint():
        _parent(path)
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        except OSError as exc:
            raise _write_error(path, exc) from None
        try:
            os.fchmod(fd, _file_mode())
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException as exc:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            if isinstance(exc, OSError):
                raise _write_error(path, exc) from None
            raise
    return path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) that becomes ``path`` when the block ends.

    For writers that want a file name, not text (``savefig``): the picture appears whole or
    not at all. On an exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    if _special(path):
        raise OutputWriteError(f"{path}: cannot write (it is a device, pipe or socket, "
                               "not a file)")
    _parent(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix or ".tmp",
                                   dir=path.parent)
    except OSError as exc:
        raise _write_error(path, exc) from None
    os.close(fd)
    try:
        yield Path(tmp)
        with deferred_sigint():
            os.chmod(tmp, _file_mode())
            os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise _write_error(path, exc) from None
        raise


# --------------------------------------------------------------------------- outputs vs inputs

def _identity(path: str | os.PathLike) -> tuple[str, tuple[int, int] | None]:
    """(resolved real path, (device, inode) if the file exists) of a path."""
    try:
        real = os.path.realpath(os.fspath(path))
    except (OSError, ValueError):
        return os.fspath(path), None
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return real, None
    return real, (st.st_dev, st.st_ino)


def _special(path: Path) -> bool:
    """``path`` itself (not a link's target) is a device, pipe or socket."""
    try:
        mode = os.lstat(path).st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISLNK(mode) or stat.S_ISDIR(mode))


def _writable_place(path: Path) -> str | None:
    """Why a file could not be created at ``path`` (None when it looks possible)."""
    if path.is_dir():
        return "it is a directory"
    if _special(path):
        return "it is a device, pipe or socket, not a file"
    parent = path.parent
    while not parent.exists():
        if parent == parent.parent:
            return None
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is not a directory"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"the folder {parent} is not writable"
    return None


#: What an existing output file must look like to be replaced: the start of a file modarm
#: writes there (a result document, a picture, a URDF, a sweep summary). Anything else (a
#: task file, a CSV, a file of another program) is not replaced.
_OURS = {
    "json": (re.compile(rb'\A\s*\{\s*"schema"\s*:\s*"modarm\.'),
             "a result modarm wrote (JSON with a modarm schema)"),
    "picture": (re.compile(rb"\A(?:\x89PNG|%PDF|%!PS|\s*<\?xml[^>]*>\s*<svg|\s*<svg"
                           rb"|\s*<\?xml[^>]*>\s*<!DOCTYPE svg)"), "a picture modarm drew"),
    "urdf": (re.compile(rb"\A\s*(?:<\?xml[^>]*>\s*)?(?:<!--.*?-->\s*)*<robot\b", re.DOTALL),
             "a URDF modarm wrote"),
    "markdown": (re.compile(rb"\A# modarm "), "a sweep summary modarm wrote"),
}
_HEAD_BYTES = 4096


def _replaceable(path: Path, kind: str | None) -> str | None:
    """Why an existing ``path`` may not be replaced by an output of ``kind`` (None: it may,
    or it does not exist, or ``kind`` is None)."""
    if kind is None:
        return None
    try:
        with open(path, "rb") as f:
            head = f.read(_HEAD_BYTES)
    except FileNotFoundError:
        return None
    except OSError:
        return None  # a file that cannot be read cannot be checked: the write will say
    pattern, what = _OURS[kind]
    if not head.strip() or pattern.match(head):
        return None
    return f"it exists and is not {what}; delete it or choose another output"


Labelled = Iterable[tuple]


def check_outputs(inputs: Labelled, outputs: Labelled) -> None:
    """Refuse, before any work, outputs that would destroy a file or cannot be written.

    Parameters
    ----------
    inputs : iterable of (label, path or None)
        The command's input files (``None`` entries and non-existing files are skipped),
        labelled as the user gave them (``"TASK"``, ``"--task"``).
    outputs : iterable of (label, path or None[, kind])
        Every file the command will write, labelled by its option (``"-o"``, ``"--png"``):
        for an output directory, each file the command writes into it. ``kind`` (``"json"``,
        ``"picture"``, ``"urdf"``, ``"markdown"``; default: by suffix, see
        :func:`output_kind`) says what an existing file there must look like to be replaced.

    Raises
    ------
    OutputError
        An output that is an input (same resolved path, or the same file through a symbolic
        or hard link); an existing file that is not what modarm writes there (a task file
        given as ``-o``); a directory, a device, or a place in an unwritable folder.
    """
    known: dict[str, tuple[str, str]] = {}
    inodes: dict[tuple[int, int], tuple[str, str]] = {}
    for label, p in inputs:
        if p is None:
            continue
        real, ino = _identity(p)
        known.setdefault(real, (label, os.fspath(p)))
        if ino is not None:
            inodes.setdefault(ino, (label, os.fspath(p)))
    for label, p, *rest in outputs:
        if p is None:
            continue
        kind = rest[0] if rest else output_kind(p)
        real, ino = _identity(p)
        hit = known.get(real) or (inodes.get(ino) if ino is not None else None)
        if hit is not None:
            what = "is" if os.fspath(p) == hit[1] else "resolves to"
            raise OutputError(f"{label} {os.fspath(p)}: refusing to write over an input "
                              f"(it {what} {hit[0]} {hit[1]}); choose another output")
        why = _writable_place(Path(p)) or _replaceable(Path(p), kind)
        if why is not None:
            raise OutputError(f"{label} {os.fspath(p)}: cannot write there ({why})")


def output_kind(path) -> str | None:
    """What modarm writes at ``path``, by its suffix (for :func:`check_outputs`)."""
    suffix = Path(os.fspath(path)).suffix.lower()
    if suffix == ".json":
        return "json"
    if suffix in (".png", ".pdf", ".svg", ".eps", ".ps"):
        return "picture"
    if suffix == ".urdf":
        return "urdf"
    if suffix == ".md":
        return "markdown"
    return "json"  # any other name given as a result file (-o out.task) holds a result


__all__ = ["InputReadError", "OutputWriteError", "atomic_path", "check_outputs",
           "deferred_sigint", "output_kind", "read_input", "write_text_atomic"]
