"""The `enumjam` command line: one subcommand per module of `enumjam.commands`.

Every user error (bad input, missing, corrupt or refused file) is one line on stderr and exit status 2;
an interrupt saves the finished work and is one line and exit status 130 (SIGINT) or 143 (SIGTERM); a
run that lost its workers or dask scheduler saves and exits 75.  No traceback reaches the user for any
of them (docs/reliability.md).
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys

from .errors import EnumjamError

# subcommand name -> module in enumjam.commands providing register(subparsers) and run(args)
COMMANDS = ("jam", "enumerate", "catalog", "modes", "modulus", "analyze", "tessellate", "survey", "gallery")
# subcommands that run the Numba kernels (the others only read files)
COMPUTES = {"jam", "enumerate", "modes", "modulus", "analyze", "tessellate", "survey"}


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option shows its default (and its choices through the metavar); ``None`` defaults and
    flags show nothing extra."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default is None or action.default is False or action.default in ("", argparse.SUPPRESS) \
                or "%(default)" in text or action.required:
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            text += " (default: %(default)s)"
        return text


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)
        # '-1e-7' is a (negative) number, not an option: argparse's own pattern misses exponents
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.IGNORECASE)

    def add_argument(self, *args, **kwargs):
        if args and str(args[0]).startswith("-") and kwargs.get("help") is None:
            kwargs["help"] = " "          # so that the default is shown for every option
        return super().add_argument(*args, **kwargs)

    def error(self, message):  # one line, no usage block
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(prog="enumjam", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"enumjam {__version__}",
                        help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        mod = importlib.import_module(f"enumjam.commands.{name}")
        p = mod.register(sub)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv=None) -> int:
    from .guard import Terminated, install_signal_handlers

    install_signal_handlers()
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:       # an argument error (2) or --help (0): main returns the status
        return exc.code if isinstance(exc.code, int) else 2
    if args.command in COMPUTES:
        from .progress import compile_notice
        compile_notice()
    try:
        return int(args._run(args) or 0)
    except EnumjamError as exc:
        print(f"enumjam: error: {exc}", file=sys.stderr)
        return getattr(exc, "exit_code", 2)
    except BrokenPipeError:      # output piped into head & co.: not an error
        sys.stderr.close()
        return 0
    except Terminated:
        print("enumjam: terminated (SIGTERM); finished work is saved", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("enumjam: interrupted; finished work is saved", file=sys.stderr)
        return 130
    except MemoryError:
        print("enumjam: error: out of memory (see the size limits in docs/reliability.md)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
