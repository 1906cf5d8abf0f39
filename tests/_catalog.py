"""The committed catalog as test data, written once: `catalog/<bc>/N<n>.json` parsed once per run, the
ids of the entries with given fields, and a fresh Cell of an entry.  The fixtures of tests/conftest.py
serve these; a module that parametrises over catalog entries (collection time, before any fixture)
imports `entry_ids` from here."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from enumjam import catalog as CAT

CATALOG = Path(__file__).resolve().parents[1] / "catalog"


@lru_cache(maxsize=None)
def load(bc: str, n: int) -> dict:
    """The parsed catalog of ``bc``, N = ``n`` (shared: do not modify)."""
    return CAT.load(CATALOG / bc / f"N{n}.json")


def entry_ids(bc: str, n: int, **where) -> list[int]:
    """Sorted ids of the entries whose fields equal ``where`` (e.g. stability="hypostatic",
    n_rattlers=0); an AssertionError when none matches."""
    out = sorted(e["id"] for e in load(bc, n)["packings"] if all(e[k] == v for k, v in where.items()))
    assert out, f"no {bc} N={n} catalog entry with {where}"
    return out


def entry_cell(bc: str, n: int, pid: int):
    """A new float64 Cell of packing ``pid`` (`enumjam.catalog.entry_cell`: the canonical
    representative at the catalog's p_t, refined; flw vertices free, fxw vertices clamped)."""
    return CAT.entry_cell(load(bc, n), pid)
