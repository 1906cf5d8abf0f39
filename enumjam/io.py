"""JSON form of a cell: what `enumjam jam --json` prints and what `--cell FILE` reads back.

Floats are written with repr (17 significant digits), so a cell read back is bit-identical.
A cell read back is checked field by field before any work (`check_cell_fields`): a known boundary,
finite numbers everywhere, positive radii and rest lengths, (n, 2) positions, a non-singular lattice.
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


def _finite(name, a, positive=False):
    if not np.all(np.isfinite(a)):
        raise EnumjamError(f"cell data: {name} holds a value that is not a finite number")
    if positive and not np.all(a > 0):
        raise EnumjamError(f"cell data: {name} must be > 0")
    return a


def check_cell_fields(d) -> None:
    """One-line EnumjamError unless ``d`` has the fields of a cell with finite, well-shaped values."""
    from .cell import BOUNDARIES

    if not isinstance(d, dict):
        raise EnumjamError("cell data is not a JSON object (the output of enumjam jam --json)")
    if d.get("bc") not in BOUNDARIES:
        raise EnumjamError(f"cell data: bc {d.get('bc')!r} is not one of {', '.join(BOUNDARIES)}")
    for key in ("radii", "positions"):
        if not isinstance(d.get(key), list) or not d[key]:
            raise EnumjamError(f"cell data: {key!r} is missing or empty")
    for key in ("vertices", "lattice", "rest", "springs", "cell_start", "cell_verts", "free"):
        if key in d and d[key] is not None and not isinstance(d[key], list):
            raise EnumjamError(f"cell data: {key!r} is not a list")
    try:
        radii = _num(d["radii"])
        pos = _num(d["positions"])
        verts = _num(d.get("vertices") or [])
        lattice = _num(d.get("lattice") or [])
        rest = _num(d.get("rest") or [])
    except (TypeError, ValueError) as exc:
        raise EnumjamError(f"cell data: a number field is malformed ({exc})") from None
    if radii.ndim != 1:
        raise EnumjamError("cell data: radii must be a list of numbers")
    _finite("radii", radii, positive=True)
    if pos.shape != (len(radii), 2):
        raise EnumjamError(f"cell data: positions must be {len(radii)} (x, y) pairs (one per radius), "
                           f"got shape {pos.shape}")
    _finite("positions", pos)
    if verts.size and (verts.ndim != 2 or verts.shape[1] != 2):
        raise EnumjamError("cell data: vertices must be (x, y) pairs")
    _finite("vertices", verts)
    _finite("rest", rest, positive=True)
    if d["bc"] == "pbc":
        if lattice.size != 4:
            raise EnumjamError("cell data: a pbc cell needs a 2 x 2 lattice")
        _finite("lattice", lattice)
        if not abs(np.linalg.det(lattice.reshape(2, 2))) > 0:
            raise EnumjamError("cell data: the lattice is singular")
    elif verts.shape[0] < 3:
        raise EnumjamError(f"cell data: a {d['bc']} cell needs at least 3 vertices")
    for key in ("eps_pp", "eps_pb", "eps_bb"):
        v = d.get(key, 1.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or not v > 0:
            raise EnumjamError(f"cell data: {key} = {v!r} must be a finite number > 0")


def check_cell_topology(cell: Cell) -> None:
    """One-line EnumjamError unless the indices of a cell point where they should: ``cell_start``
    runs from 0 to N without decreasing, ``cell_verts`` and ``springs`` name existing vertices, there
    is one rest length per spring, and no two disks sit at the same point (the kernels index arrays
    with these without checking: a bad index reads or writes past an array)."""
    n, nv = cell.n, cell.nv
    cs = np.asarray(cell.cell_start)
    if cs.ndim != 1 or len(cs) < 2 or cs[0] != 0 or cs[-1] != n or (np.diff(cs) < 0).any():
        raise EnumjamError(f"cell data: cell_start must run from 0 to the {n} disks without decreasing, "
                           f"got {cs.tolist()}")
    if not cell.periodic:
        cv = np.asarray(cell.cell_verts)
        if cv.ndim != 2 or len(cv) != len(cs) - 1 or cv.shape[1] < 3 or cv.min() < 0 or cv.max() >= nv:
            raise EnumjamError(f"cell data: cell_verts must list, for each of the {len(cs) - 1} cells, at least "
                               f"3 of the {nv} vertices")
    sp = np.asarray(cell.springs)
    if sp.size and (sp.min() < 0 or sp.max() >= nv):
        raise EnumjamError(f"cell data: a spring joins a vertex that does not exist (there are {nv})")
    if len(sp) and len(cell.rest) != len(sp):
        raise EnumjamError(f"cell data: {len(sp)} springs need {len(sp)} rest lengths, got {len(cell.rest)}")
    if len(np.unique(np.asarray(cell.pos), axis=0)) < n:
        raise EnumjamError("cell data: two disks sit at the same point")


def cell_from_dict(d: dict) -> Cell:
    check_cell_fields(d)
    try:
        bc = d["bc"]
        pos = _num(d["positions"]).reshape(-1, 2)
        verts = _num(d.get("vertices", [])).reshape(-1, 2)
        n = len(pos)
        kw = {"eps_pp": float(d.get("eps_pp", 1.0)), "eps_pb": float(d.get("eps_pb", 1.0)),
              "eps_bb": float(d.get("eps_bb", 1.0))}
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
        check_cell_topology(cell)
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


def jsonl_lines(path, what: str, repair: bool = True, hint: str = ": move it away to start over") -> list:
    """(line number, record) of every line of an append-only JSON-lines file (blank lines skipped; []
    when there is no file).  A last line cut by a kill (not valid JSON) is left out and, with ``repair``,
    removed from the file (`drop_cut_line`), so that the next append starts a line of its own; a bad
    line anywhere else, or a file that cannot be read as text, is corruption: one-line `EnumjamError`
    naming ``what``, the file and the line, ending in ``hint``.  A reader that checks the records
    before it accepts the file reads with ``repair=False`` and calls `drop_cut_line` after."""
    p = Path(path)
    if not p.exists():
        return []
    try:
        lines = p.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise EnumjamError(f"{what} {p} is unreadable ({exc})") from None
    out = []
    for k, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            out.append((k + 1, json.loads(line)))
        except json.JSONDecodeError:
            if k == len(lines) - 1:
                if repair:
                    drop_cut_line(p)
                break
            raise EnumjamError(f"{what} {p} is corrupt at line {k + 1}{hint}") from None
    return out


def drop_cut_line(path) -> bool:
    """Remove the last line of a JSON-lines file when it is not valid JSON (cut by a kill); True when
    one was removed."""
    p = Path(path)
    lines = p.read_text().splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        return False
    try:
        json.loads(lines[-1])
        return False
    except json.JSONDecodeError:
        p.write_text("".join(s + "\n" for s in lines[:-1]))
        return True


def jsonl_records(path, what: str) -> list:
    """The records of `jsonl_lines` (a cut last line repaired), without their line numbers."""
    return [rec for _, rec in jsonl_lines(path, what)]


def existing_document(path, fmt: str):
    """The JSON document at ``path`` when it is one of format ``fmt`` (a dict whose ``format`` is
    ``fmt``); None when there is no file; False for any other file (not JSON, another format).  What a
    command asks before it replaces its own output."""
    p = Path(path)
    if not p.exists():
        return None
    try:
        doc = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return doc if isinstance(doc, dict) and doc.get("format") == fmt else False


def load_cell(path) -> Cell:
    """Read the JSON that `enumjam jam --json` printed (or a cell dict) into a Cell."""
    return cell_from_dict(read_json(path))
