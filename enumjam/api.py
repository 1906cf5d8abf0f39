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


class Record(dict):
    """A command's JSON document, with its keys also readable as attributes (``rec.phi`` is
    ``rec["phi"]``).  ``rec.ok``: the command succeeded (a failed jam raises `EnumjamError`, so a
    returned record is always ok); ``rec.seconds``: its run time where the command reports one."""

    def __getattr__(self, key):
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key) from None

    @property
    def ok(self) -> bool:
        return True


def jam(bc=None, n=None, **kwargs) -> Record:
    """``enumjam jam --json``: jam one seeded cell, ``jam("pbc", 6, seed=2, protocol="discover")``
    (bc, n, seed=, ratio=, p_target=, protocol= paper | fast | discover, eps_pb=, eps_bb=, ...).
    Returns the `Record` the CLI prints (``.ok``, ``.seconds``, ``.phi``, ``.contacts``, ...); the
    engine-level result with the `Cell` is `enumjam.protocols.jam`."""
    return Record(run_command("jam", bc=bc, n=n, **kwargs))


def modulus(**kwargs) -> dict:
    """``enumjam modulus --json``: G(theta, p), G0, lambda of one packing (catalog= and id=, or cell=)."""
    return run_command("modulus", **kwargs)


def tessellate(**kwargs) -> dict:
    """``enumjam tessellate --json``: an assembly of flw cells (catalog=, id=, size=, ...)."""
    return run_command("tessellate", **kwargs)
