"""The ``dualweld`` command: subcommands register themselves from their own modules.

Exit codes: 0 success (every check passed), 1 checks failed, 2 bad input.
"""
from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable

from .errors import DualweldError, InputError

#: (module path, attribute) of each subcommand's ``add_parser(subparsers) -> None``; a subcommand
#: sets ``func`` on its parser, which takes the parsed args and returns the exit code
_SUBCOMMANDS = (
    "dualweld_sim.calibration.command",
    "dualweld_sim.run_command",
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


def main(argv: list[str] | None = None) -> int:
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
        sys.stderr.write(f"dualweld: error: {exc}\n")
        return 2
    except DualweldError as exc:
        sys.stderr.write(f"dualweld: failed: {exc}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("dualweld: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
