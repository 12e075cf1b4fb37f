"""``weldcosim``: run and check scenarios of the welding mobile manipulator.

The top-level parser (``--version``, ``-v``/``-q``) and the entry point; the subcommands are in
:mod:`weldcosim.commands` (``weldcosim --help`` lists them).  Where the FMUs go by default:
:func:`weldcosim.paths.default_fmu_dir`.

Exit status: 0 done and within the scenario's tolerances (or stopped on purpose
before the seam end: not judged), 1 the run stopped early (a failure, Ctrl-C,
SIGTERM; results until then are written) or a file could not be written, 2 a
wrong scenario, option or FMU, 3 done but out of tolerance (the weld verdict
failed).
"""
from __future__ import annotations

import time

_IMPORTED: float | None = time.perf_counter()       # the command's wall time counts its imports too

import argparse
import logging
import os
import sys
from typing import Sequence

from . import __version__
from .commands import COMMANDS, EPILOG, CommandParser, Parser, add_command

logger = logging.getLogger("weldcosim")
"""The command line's messages: errors, warnings, progress and debug lines on stderr (``-q``, ``-v``)."""

__all__ = ["main", "entry", "parser", "setup_logging", "EPILOG"]


def parser(load: bool = True) -> argparse.ArgumentParser:
    """The command line's argument parser.

    Parameters
    ----------
    load : bool
        Import every command's module and add its arguments now; else each when it is parsed or
        its help shown (:func:`main`: ``--version`` and ``--help`` then import none of them).

    Returns
    -------
    argparse.ArgumentParser
        With every subcommand of :data:`weldcosim.commands.COMMANDS`.
    """
    ap = Parser(
        prog="weldcosim",
        description="Co-simulation of the decentralized control of a welding mobile manipulator "
                    "(four FMI 2.0 FMUs: plant, sensor, manipulator controller, platform controller).",
        epilog=EPILOG)
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    loud = ap.add_mutually_exclusive_group()
    loud.add_argument("-v", "--verbose", action="store_const", dest="log_level", const=logging.DEBUG,
                      default=logging.INFO, help="say more on stderr (debug messages)")
    loud.add_argument("-q", "--quiet", action="store_const", dest="log_level", const=logging.WARNING,
                      help="say less on stderr: no progress, only warnings and errors")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=CommandParser)
    for command in COMMANDS:
        add_command(sub, command, load)
    return ap


class _Format(logging.Formatter):
    """Messages as the command line always printed them: ``warning: ...``, ``error: ...``, else bare."""

    def format(self, record: logging.LogRecord) -> str:
        text = super().format(record)
        return text if record.levelno < logging.WARNING else f"{record.levelname.lower()}: {text}"


class _Stderr(logging.Handler):
    """To whatever ``sys.stderr`` is when a record comes (pytest's capture swaps it per test)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except Exception:           # as logging's own handlers: a failing stream does not end the run
            self.handleError(record)


def setup_logging(level: int) -> None:
    """The ``weldcosim`` logger at ``level``, to stderr (once per process; later calls set the level).

    Parameters
    ----------
    level : int
        ``logging.INFO`` by default, DEBUG with ``-v``, WARNING with ``-q``.
    """
    if not any(isinstance(h, _Stderr) for h in logger.handlers):
        handler = _Stderr()
        handler.setFormatter(_Format("%(message)s"))
        logger.addHandler(handler)
        logger.propagate = False
    logger.setLevel(level)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 done; 1 the run stopped early; 2 a wrong scenario file, option or FMU; 3 out of tolerance.
    """
    global _IMPORTED
    started, _IMPORTED = (_IMPORTED if _IMPORTED is not None else time.perf_counter()), None
    args = parser(load=False).parse_args(argv)
    args.started = started
    setup_logging(args.log_level)
    logger.debug(f"weldcosim {__version__} {args.command}, Python {sys.version.split()[0]} ({sys.executable}); "
                 f"parsed {time.perf_counter() - started:.3f} s (wall) after the command line was imported")
    # the errors a command may raise: their modules import fmpy, pandas (0.6 s CPU), so not before a command runs
    from .build import BuildError
    from .master import MasterError
    from .safeio import UnsafePathError, clean_stale_temp_dirs
    from .scenario import ScenarioError
    clean_stale_temp_dirs()          # what a killed run (SIGKILL) left in the temporary directory
    try:
        return args.func(args)
    except (ScenarioError, MasterError, UnsafePathError, BuildError) as exc:
        logger.error(exc)
        return 2
    except BrokenPipeError:          # `weldcosim run | head -1`: the reader left; say nothing, as Unix tools
        _stdout_gone()
        return 128 + 13               # as if killed by SIGPIPE


def _stdout_gone() -> None:
    """The reader of stdout has left: later writes and the final flush go nowhere, quietly."""
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)
    except (OSError, ValueError):
        pass


def entry() -> None:
    """The console script: :func:`main`, then leave without the interpreter's teardown.

    The FMUs' native code (pythonfmu in this process) can corrupt the heap while the
    interpreter shuts down after a run whose results are already written; ending the process
    here gives the command's exit status instead of a crash.
    """
    status = main()
    try:
        sys.stdout.flush()
    except BrokenPipeError:        # the reader left (| head): quietly, as if killed by SIGPIPE
        _stdout_gone()
        status = 128 + 13
    try:
        sys.stderr.flush()
    except OSError:
        pass
    os._exit(status)


if __name__ == "__main__":
    entry()
