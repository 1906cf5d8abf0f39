"""The `enumjam` command line: one subcommand per module of `enumjam.commands`.

Every user error (bad input, missing or corrupt file) is one line on stderr and exit status 2;
an interrupt is one line and exit status 130.  No traceback reaches the user for either.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from .errors import EnumjamError

# subcommand name -> module in enumjam.commands providing register(subparsers) and run(args)
COMMANDS = ("jam", "enumerate", "catalog", "modes", "modulus", "analyze", "tessellate", "survey")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage block
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="enumjam", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"enumjam.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"enumjam.commands.{name}":
                continue
            raise
        p = mod.register(sub)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except EnumjamError as exc:
        print(f"enumjam: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("enumjam: interrupted; finished work is saved", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
