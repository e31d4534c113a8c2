"""Ctrl-C for the command line: a SIGINT is never swallowed.

:func:`install` (called by :func:`modarm.cli.main`) makes SIGINT raise KeyboardInterrupt as
Python's default handler does, also when the process inherited SIGINT *ignored* (a job
started with ``&`` by a non-interactive shell, where Python would otherwise drop every
Ctrl-C), and remembers that it came: :func:`requested` stays True even if some library
catches the KeyboardInterrupt, so that long loops can stop (the design search's chains
check it) and the command still ends with exit status 130.

The library itself never installs a handler; only the command line does.
"""

from __future__ import annotations

import signal
import threading

_state = {"count": 0, "installed": False, "previous": None}


def _handler(signum, frame):
    _state["count"] += 1
    raise KeyboardInterrupt


def install() -> None:
    """Make SIGINT raise KeyboardInterrupt and be remembered (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        return
    _state["count"] = 0
    _state["previous"] = signal.signal(signal.SIGINT, _handler)
    _state["installed"] = True


def uninstall() -> None:
    """Put back the handler :func:`install` replaced."""
    if _state["installed"] and threading.current_thread() is threading.main_thread():
        previous = _state["previous"]
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
        _state["installed"] = False


def requested() -> bool:
    """A SIGINT came since :func:`install` (False when not installed: library use)."""
    return _state["installed"] and _state["count"] > 0


def ignore_in_worker() -> None:
    """In a worker process: ignore SIGINT (the parent stops the workers itself).

    A Ctrl-C in a terminal goes to the whole process group; a pool worker that raised
    KeyboardInterrupt in its idle loop would print a traceback and die under the pool.
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


__all__ = ["ignore_in_worker", "install", "requested", "uninstall"]
