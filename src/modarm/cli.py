"""The ``modarm`` command line: a thin dispatcher.

Each subcommand lives beside the code it drives, in a module with two functions::

    register(subparsers) -> None      # adds its parser; must import nothing heavy
    run(args) -> int                  # does the work, returns the exit status

User errors (:class:`modarm.errors.ModarmError`) are printed as one line on stderr and give
exit status 2; Ctrl-C gives 130.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from modarm._version import __version__
from modarm.errors import ModarmError

#: subcommand modules, in the order ``modarm --help`` lists them
COMMAND_MODULES = (
    "modarm.task.commands",        # check
    "modarm.assembly.commands",    # count, dh
    "modarm.design.commands",      # design
    "modarm.render.commands",      # render
    "modarm.export.commands",      # export
    "modarm.faults.commands",      # ftws, ft-check, template
    "modarm.faults.traj_commands",  # trajectory
    "modarm.scale.commands",       # sweep
    "modarm.reproduce",            # reproduce
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="modarm",
        description="Design modular fault tolerant manipulators (Paredis & Khosla).",
    )
    parser.add_argument("--version", action="version", version=f"modarm {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:  # a capability not built yet
            if exc.name and (name == exc.name or name.startswith(exc.name + ".")):
                continue
            raise
        module.register(sub)
    return parser


def _no_traceback(record: logging.LogRecord) -> bool:
    """Drop a Dask client's log record that carries a traceback (keep one-line ones)."""
    return not record.exc_info


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_help()
        return 2
    # a Dask client that loses its scheduler logs the retries' tracebacks; modarm says what
    # happened in one line itself (the library leaves logging as the caller set it)
    client_log = logging.getLogger("distributed.client")
    if _no_traceback not in client_log.filters:
        client_log.addFilter(_no_traceback)
    try:
        return int(args.run(args) or 0)
    except ModarmError as exc:
        print(f"modarm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"modarm {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
