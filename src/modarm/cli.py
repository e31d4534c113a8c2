"""The ``modarm`` command line: a thin dispatcher.

Each subcommand lives beside the code it drives, in a module with two functions::

    register(subparsers) -> None      # adds its parser; must import nothing heavy
    run(args) -> int                  # does the work, returns the exit status

What every command guarantees (README, "Reliability"):

- user errors (:class:`modarm.errors.ModarmError`, a bad option included) are one line on
  stderr, ``modarm CMD: error: ...``, and exit status 2;
- Ctrl-C (SIGINT) gives exit status 130 and one line, at any moment after start-up, also
  when the process inherited SIGINT ignored and when a library swallowed the
  KeyboardInterrupt (:mod:`modarm._signals`); a command that had a result so far writes it;
- an unexpected exception (a bug) is one line too, ``modarm CMD: internal error: ...``,
  exit status 3; a command that declared its result file (``args.result_file``) writes
  there a document with ``"success": false`` and the error. ``MODARM_TRACEBACK=1`` shows
  the traceback instead, for debugging.
"""

from __future__ import annotations

import os
import signal
import sys


def _interrupted_while_starting(signum, frame):  # pragma: no cover - timing
    os.write(2, b"modarm: interrupted\n")
    os._exit(130)


# Run as the ``modarm`` script, Ctrl-C is this program's from its first line on: before
# main() takes over (below), a SIGINT ends it at once, quietly, with exit status 130. (A
# library importing this module keeps its own handler.)
if os.path.basename(sys.argv[0] if sys.argv else "") == "modarm":
    signal.signal(signal.SIGINT, _interrupted_while_starting)

import argparse  # after the handler: these imports take tens of ms
import importlib
import logging
import re

from modarm import _io, _signals
from modarm._version import __version__
from modarm.errors import ModarmError

#: subcommand modules, in the order ``modarm --help`` lists them
COMMAND_MODULES = (
    "modarm.data.commands",        # examples
    "modarm.task.commands",        # check
    "modarm.assembly.commands",    # count, dh
    "modarm.design.commands",      # design
    "modarm.render.commands",      # render
    "modarm.view.commands",        # view
    "modarm.export.commands",      # export
    "modarm.faults.commands",      # ftws, ft-check, template
    "modarm.faults.traj_commands",  # trajectory
    "modarm.scale.commands",       # sweep
    "modarm.reproduce",            # reproduce
)

#: exit status of an unexpected exception (a bug in modarm, not a user error)
EXIT_INTERNAL = 3
#: exit status after Ctrl-C (128 + SIGINT, what a shell reports for a job killed by it)
EXIT_INTERRUPTED = 130


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (``PROG: error: MESSAGE``), exit 2."""

    def error(self, message: str):  # argparse's hook for every parse error
        first = " ".join(str(message).split())
        # a missing input file is the file's own one-line error, as the loaders word it
        first = re.sub(r"^argument [A-Z_/]+: (?=\S.*: expected an existing )", "", first)
        self.exit(2, f"{self.prog}: error: {first} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="modarm",
        description="Design modular fault tolerant manipulators (Paredis & Khosla).",
    )
    parser.add_argument("--version", action="version", version=f"modarm {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _no_traceback(record: logging.LogRecord) -> bool:
    """Drop a Dask client's log record that carries a traceback (keep one-line ones)."""
    return not record.exc_info


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _write_failure(args, exc: BaseException) -> str:
    """Write the declared result file with ``success: false`` and the error; a note for
    the message (empty when nothing was written)."""
    written = getattr(args, "result_written", None)
    if written:  # the command wrote its result so far itself
        return f" (wrote {written} with success false)"
    target = getattr(args, "result_file", None)
    if not target:
        return ""
    path, schema = target
    try:
        from modarm.export.results import write_json_atomic

        inputs = {k: v for k, v in vars(args).items()
                  if k not in ("run", "result_file", "result_written") and isinstance(v, (str, int, float, bool,
                                                                         list, type(None)))}
        write_json_atomic(path, {"schema": schema, "success": False,
                                 "error": _one_line(exc), "inputs": inputs})
    except Exception:  # noqa: BLE001 - the error line below is what matters now
        return ""
    return f" (wrote {path} with success false)"


#: modarm._jit.NOTICE_ENV (not imported: importing numba would slow ``--help``)
_NOTICE_ENV = "MODARM_COMPILE_NOTICE"


def main(argv: list[str] | None = None) -> int:
    """Run ``modarm ARGS``; return the exit status (see the module docstring)."""
    _signals.install()
    _io.compile_notice_stream = sys.stderr
    notice_env = os.environ.get(_NOTICE_ENV)
    os.environ[_NOTICE_ENV] = "1"  # a process pool's forkserver and workers say so too
    try:
        return _main(argv)
    except KeyboardInterrupt:  # a second Ctrl-C while the first one was being handled
        with _suppress_all():
            print("modarm: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        _io.compile_notice_stream = None
        if notice_env is None:
            os.environ.pop(_NOTICE_ENV, None)
        else:
            os.environ[_NOTICE_ENV] = notice_env
        _signals.uninstall()


class _suppress_all:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return True


def _main(argv: list[str] | None) -> int:
    args = None
    command = "modarm"
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "run", None):
            parser.print_help()
            return 2
        command = f"modarm {args.command}"
        # a Dask client that loses its scheduler logs the retries' tracebacks; modarm says
        # what happened in one line itself (the library leaves logging as the caller set it)
        client_log = logging.getLogger("distributed.client")
        if _no_traceback not in client_log.filters:
            client_log.addFilter(_no_traceback)
        status = int(args.run(args) or 0)
        if _signals.requested():  # a KeyboardInterrupt that something swallowed
            print(f"{command}: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        return status
    except ModarmError as exc:
        if _signals.requested():
            print(f"{command}: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        print(f"{command}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _quiet_stdout()
        return 0
    except SystemExit:
        raise
    except Exception as exc:  # a bug: one line, and the result file says so
        if os.environ.get("MODARM_TRACEBACK"):
            raise
        if _signals.requested():
            print(f"{command}: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        note = _write_failure(args, exc) if args is not None else ""
        print(f"{command}: internal error: {_one_line(exc)}{note} (a bug in modarm "
              f"{__version__}; MODARM_TRACEBACK=1 shows where)", file=sys.stderr)
        return EXIT_INTERNAL


def _quiet_stdout() -> None:
    """After a broken pipe (``modarm ... | head``), keep Python's exit flush from raising."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
