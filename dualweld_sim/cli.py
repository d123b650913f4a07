"""The ``dualweld`` command: subcommands register themselves from their own modules.

Exit codes: 0 success (every check passed), 1 checks failed, 2 bad input (scene, CSV, options,
an output folder that cannot be written), 3 internal error (a bug: one line, ``-v`` for the
traceback), 130 SIGINT, 143 SIGTERM (129 SIGHUP). Never a traceback on stderr: every outcome is
one ``dualweld: ...`` line. A signal unwinds the run, so its staged outputs are removed and DIR
keeps the previous run's (see report.atomic).
"""
from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import traceback
from collections.abc import Callable

from .errors import DualweldError, InputError, Terminated
from .report.atomic import abandoned_workers, handle_signals, signal_seen

EXIT_INTERNAL = 3

#: (module path, attribute) of each subcommand's ``add_parser(subparsers) -> None``; a subcommand
#: sets ``func`` on its parser, which takes the parsed args and returns the exit code
_SUBCOMMANDS = (
    "dualweld_sim.calibration.command",
    "dualweld_sim.program.check_command",
    "dualweld_sim.program.export_command",
    "dualweld_sim.run_command",
    "dualweld_sim.scene_command",
    "dualweld_sim.sweep.command",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse exits 2 as well; keep one line, no usage dump
        self.print_usage(sys.stderr)
        sys.stderr.write(f"dualweld: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    import importlib

    parser = _Parser(prog="dualweld", description="Coordinated robotic arc-welding simulation")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    parser.add_argument("--version", action="version", version=f"dualweld {_version()}",
                        help="print the installed version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for modname in _SUBCOMMANDS:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:
                continue  # subcommand not built yet
            raise
        mod.add_parser(sub)
    return parser


def _version() -> str:
    from . import __version__

    return __version__


def main(argv: list[str] | None = None) -> int:
    with handle_signals():
        try:
            code = _main(argv)
            signum = signal_seen()
            if signum is not None:   # its exception was swallowed by a library: still stop
                raise KeyboardInterrupt if signum == signal.SIGINT else Terminated(signum)
            return code
        except KeyboardInterrupt:
            sys.stderr.write("dualweld: interrupted (SIGINT); outputs left as they were\n")
            return _exit_now_if_abandoned(130)
        except Terminated as exc:
            sys.stderr.write(f"dualweld: terminated ({exc}); outputs left as they were\n")
            return _exit_now_if_abandoned(128 + exc.signum)


def _exit_now_if_abandoned(code: int) -> int:
    """``code``, or, when a signal left a worker thread inside a long C call (qhull, V-HACD,
    a spline fit: report.atomic.interruptible), exit the process now with it: the interpreter's
    shutdown would wait for that call to give up the GIL. The outputs were already unwound."""
    if abandoned_workers():
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        logging.shutdown()
        os._exit(code)
    return code


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(func(args))
    except InputError as exc:
        sys.stderr.write(f"dualweld: error: {_one_line(exc)}\n")
        return 2
    except DualweldError as exc:
        sys.stderr.write(f"dualweld: failed: {_one_line(exc)}\n")
        return 1
    except OSError as exc:  # the file system refused: a path given on the command line
        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(f"dualweld: error: {where}{exc.strerror or exc}\n")
        return 2
    except Exception as exc:  # a bug: say so in one line, the traceback only with -v
        if args.verbose:
            traceback.print_exc(file=sys.stderr)
        sys.stderr.write(f"dualweld: internal error: {type(exc).__name__}: {_one_line(exc)}"
                         f"{'' if args.verbose else ' (run with -v for the traceback)'}\n")
        return EXIT_INTERNAL


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":
    raise SystemExit(main())
