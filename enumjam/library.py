"""The committed catalogs: where they are, and float views of their entries.

The catalogs ship with the package (``enumjam/_catalogs/<bc>/N<n>.json`` in a wheel, the folder
``catalog/`` of a source checkout or an editable install), so ``load_catalog("fxw", 4)`` works from any
directory.  A catalog file stores phi_J, positions, ... as 40-digit decimal strings (mpmath, 50-digit
working precision); the strings are kept (``Packing.raw``) and float64 views are added beside them.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import EnumjamError

_HERE = Path(__file__).resolve().parent
# decimal-string fields of an entry and their float views
_DECIMAL_SCALARS = ("phi_J", "phi_at_target")
_ARRAYS = ("radii", "positions", "vertices", "lattice", "rest")
_SCALARS = ("id", "phi_J", "phi_at_target", "n_contacts", "n_rattlers", "n_dof", "stability", "count", "seed",
            "min_overlap", "min_gap", "max_force")


def catalog_root() -> Path:
    """The folder holding ``<bc>/N<n>.json``: the package data of an installed wheel, else the
    ``catalog/`` folder of the source tree this package was imported from."""
    for d in (_HERE / "_catalogs", _HERE.parent / "catalog"):
        if d.is_dir() and any(d.glob("*/N*.json")):
            return d
    raise EnumjamError("no committed catalogs found in this installation (give a catalog file path)")


def catalog_files() -> list:
    """Every committed catalog file (mechanics companions excluded), sorted by boundary then N."""
    files = [f for f in catalog_root().glob("*/N*.json") if f.name.count(".") == 1]
    return sorted(files, key=lambda f: (f.parent.name, int(f.stem[1:]) if f.stem[1:].isdigit() else 0))


def resolve(spec, n: int | None = None) -> Path:
    """A catalog file from (bc, n), a short name "fxw/N4", or a path (tried first: anything that
    exists there, a folder included, is returned for `catalog.load` to accept or refuse)."""
    if n is not None:
        name = f"{spec}/N{int(n)}.json"
    else:
        p = Path(spec)
        if p.exists():
            return p
        name = str(spec)
        name = name.removeprefix("catalog/")
        if not name.endswith(".json"):
            name += ".json"
    f = catalog_root() / name
    if not f.is_file():
        have = ", ".join(f"{g.parent.name}/{g.stem}" for g in catalog_files())
        raise EnumjamError(f"catalog {spec if n is None else f'{spec} N={n}'} not found (committed: {have})")
    return f


def _floats(v):
    if v is None:
        return None
    return np.array(v, dtype=float)


class Packing:
    """One catalog entry.  ``raw`` is the stored dict (decimal strings kept); attributes are float views:
    ``phi_J``, ``phi_at_target`` (float), ``radii``, ``positions``, ``vertices``, ``lattice``, ``rest``
    (float64 arrays); ``phi_J_str`` is the 40-digit string; other fields as stored."""

    def __init__(self, raw: dict, catalog: Catalog):
        self.raw = raw
        self.catalog = catalog

    def __getattr__(self, name):
        raw = self.__dict__.get("raw", {})
        if name.endswith("_str") and name[:-4] in _DECIMAL_SCALARS:
            return raw[name[:-4]]
        if name in _DECIMAL_SCALARS:
            return float(raw[name])
        if name in _ARRAYS:
            return _floats(raw.get(name))
        if name in raw:
            return raw[name]
        raise AttributeError(name)

    def __getitem__(self, key):
        return self.raw[key]

    def __repr__(self):
        return (f"Packing(id={self.raw['id']}, phi_J={float(self.raw['phi_J']):.10f}, N_c={self.raw['n_contacts']}, "
                f"N_r={self.raw['n_rattlers']}, {self.raw['stability']}, count={self.raw['count']})")

    def record(self) -> dict:
        """The scalar fields, decimal strings as floats (one row of `Catalog.to_dataframe`)."""
        row = {k: self.raw.get(k) for k in _SCALARS}
        for k in _DECIMAL_SCALARS:
            row[k] = float(self.raw[k])
        tot = sum(p.raw["count"] for p in self.catalog)
        row["frequency"] = self.raw["count"] / tot if tot else float("nan")
        return row

    def cell(self):
        """The canonical representative as a float64 `Cell` at the target pressure."""
        from .catalog import entry_cell

        return entry_cell(self.catalog.doc, self.raw["id"])


class Catalog(Sequence):
    """A loaded catalog: a sequence of `Packing` with the file's fields as attributes (``bc``, ``n``,
    ``samples``, ``completeness``, ...) and ``doc`` (the whole stored document)."""

    def __init__(self, doc: dict, path: Path):
        self.doc = doc
        self.path = Path(path)
        self.packings = [Packing(e, self) for e in doc["packings"]]

    def __len__(self):
        return len(self.packings)

    def __getitem__(self, i):
        return self.packings[i]

    def __getattr__(self, name):
        doc = self.__dict__.get("doc", {})
        if name in doc and name != "packings":
            return doc[name]
        raise AttributeError(name)

    def __repr__(self):
        from .catalog import provenance

        return f"Catalog({self.doc['bc']} N={self.doc['n']}: {len(self)} packings from {provenance(self.doc)})"

    def by_id(self, pid: int) -> Packing:
        for p in self.packings:
            if p.raw["id"] == pid:
                return p
        raise EnumjamError(f"no packing with id {pid} in {self.path}")

    def records(self) -> list:
        return [p.record() for p in self.packings]

    def to_dataframe(self):
        """A pandas DataFrame, one row per packing (floats; needs the optional extra ``enumjam[pandas]``)."""
        try:
            import pandas as pd
        except ImportError:
            raise EnumjamError("to_dataframe needs pandas: pip install pandas (or, in the checkout, "
                               "pip install -e '.[pandas]')") from None
        return pd.DataFrame.from_records(self.records(), columns=[*_SCALARS, "frequency"]).set_index("id")


def load_catalog(spec, n: int | None = None) -> Catalog:
    """``load_catalog("fxw", 4)``, ``load_catalog("fxw/N4")`` or ``load_catalog(path)``."""
    from .catalog import load

    path = resolve(spec, n)
    return Catalog(load(path), path)
