"""The Python API: the committed catalogs and the subcommands as functions.

    import enumjam
    cat = enumjam.load_catalog("fxw", 4)          # committed catalog, from any directory
    rec = enumjam.jam(bc="pbc", n=6, seed=2)       # the dict `enumjam jam --json` prints
    rec = enumjam.modulus(catalog="fxw/N4", id=0, theta_steps=4, pressures="1e-7:1e-3:3")
    rec = enumjam.tessellate(catalog="flw/N4", id=0, size=2, theta_steps=2, pressures="1e-6:1e-4:2")

`jam`, `modulus` and `tessellate` take the command's options as keyword arguments (``--p-target``
is ``p_target=``; a flag is ``True``) and run the command itself through the CLI's parser, so the
defaults, the validation and the result are those of ``enumjam <command> ... --json``: one
implementation.  ``catalog=`` accepts a committed catalog's short name ("fxw/N4") besides a path.
Bad input raises `enumjam.errors.EnumjamError` with the CLI's one-line message.
"""
from __future__ import annotations

import contextlib
import io
import json

from .errors import EnumjamError
from .library import Catalog, Packing, load_catalog  # noqa: F401  (re-exported)


def _argv(command: str, kwargs: dict) -> list:
    argv = [command]
    for key, val in kwargs.items():
        if val is None or val is False:
            continue
        opt = "--" + key.replace("_", "-")
        if val is True:
            argv.append(opt)
        elif isinstance(val, (list, tuple)):
            argv += [opt, ",".join(str(v) for v in val)]
        else:
            argv += [opt, str(val)]
    return argv


def run_command(command: str, **kwargs) -> dict:
    """Run ``enumjam <command> --json`` with ``kwargs`` as its options; return the printed JSON."""
    from .cli import build_parser

    if kwargs.get("catalog") is not None:
        from .library import resolve
        kwargs["catalog"] = str(resolve(kwargs["catalog"]))
    if "json" in kwargs:
        raise EnumjamError(f"{command}(): json= is implied (the result is the JSON)")
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            args = build_parser().parse_args(_argv(command, {**kwargs, "json": True}))
    except SystemExit:
        msg = err.getvalue().strip().splitlines()
        raise EnumjamError(msg[-1] if msg else f"bad arguments for {command}") from None
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        args._run(args)
    return json.loads(out.getvalue())


def jam(**kwargs) -> dict:
    """``enumjam jam --json``: jam one seeded cell (bc=, n=, seed=, ratio=, p_target=, protocol=, ...)."""
    return run_command("jam", **kwargs)


def modulus(**kwargs) -> dict:
    """``enumjam modulus --json``: G(theta, p), G0, lambda of one packing (catalog= and id=, or cell=)."""
    return run_command("modulus", **kwargs)


def tessellate(**kwargs) -> dict:
    """``enumjam tessellate --json``: an assembly of flw cells (catalog=, id=, size=, ...)."""
    return run_command("tessellate", **kwargs)
