"""JSON form of a cell: what `enumjam jam --json` prints and what `--cell FILE` reads back.

Floats are written with repr (17 significant digits), so a cell read back is bit-identical.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .cell import Cell
from .errors import EnumjamError


def cell_to_dict(cell: Cell) -> dict:
    return {
        "bc": cell.bc,
        "n": cell.n,
        "radii": cell.radii.tolist(),
        "positions": cell.pos.tolist(),
        "vertices": cell.verts.tolist(),
        "lattice": cell.lattice.tolist() if cell.periodic else [],
        "cell_start": cell.cell_start.tolist(),
        "cell_verts": cell.cell_verts.tolist(),
        "springs": cell.springs.tolist(),
        "rest": cell.rest.tolist(),
        "free": cell.free.astype(int).tolist(),
        "eps_pp": cell.eps_pp,
        "eps_pb": cell.eps_pb,
        "eps_bb": cell.eps_bb,
    }


def _num(v):
    """Numbers may be stored as decimal strings (catalog files) or floats."""
    return np.array(v, dtype=object).astype(np.float64) if len(v) else np.zeros(0)


def cell_from_dict(d: dict) -> Cell:
    try:
        bc = d["bc"]
        pos = _num(d["positions"]).reshape(-1, 2)
        verts = _num(d.get("vertices", [])).reshape(-1, 2)
        n = len(pos)
        kw = dict(eps_pp=float(d.get("eps_pp", 1.0)), eps_pb=float(d.get("eps_pb", 1.0)),
                  eps_bb=float(d.get("eps_bb", 1.0)))
        if bc == "pbc":
            cell = Cell("pbc", _num(d["radii"]), pos, lattice=_num(d["lattice"]).reshape(2, 2),
                        cell_start=d.get("cell_start", [0, n]), **kw)
        else:
            cv = d.get("cell_verts") or [[0, 1, 2, 3]]
            springs = d.get("springs")
            if springs is None:
                springs = [[0, 1], [1, 2], [2, 3], [3, 0]] if bc == "flw" else []
            rest = _num(d.get("rest", []))
            cell = Cell(bc, _num(d["radii"]), pos, verts=verts, cell_start=d.get("cell_start", [0, n]),
                        cell_verts=cv, springs=np.array(springs, dtype=np.int64).reshape(-1, 2), rest=rest, **kw)
            if "free" not in d and bc == "fxw":
                cell.clamp_vertices()
        if "free" in d:
            cell.free = np.array(d["free"], dtype=bool)
        if len(cell.free) != cell.ndof_total:
            raise EnumjamError("cell file: 'free' does not match the number of degrees of freedom")
        return cell
    except EnumjamError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise EnumjamError(f"cell data is malformed ({type(exc).__name__}: {exc})") from None


def read_json(path) -> dict:
    p = Path(path)
    if not p.is_file():
        raise EnumjamError(f"file not found: {p}")
    try:
        return json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise EnumjamError(f"{p} is not valid JSON: {exc}") from None


def load_cell(path) -> Cell:
    """Read the JSON that `enumjam jam --json` printed (or a cell dict) into a Cell."""
    return cell_from_dict(read_json(path))
