"""Shared fixtures: packings from the committed catalog, and central finite differences.

Tests that need "a packing of kind X" take it from `catalog/<bc>/N<n>.json` by id (the catalog lists
every distinct packing with its contact count, stability and rattlers, verified by
tests/test_catalog_data.py) instead of searching seeds for one.  The cells are the catalog's
canonical representatives at the catalog's target pressure (p_t = 1e-7), already refined.

    def test_x(catalog_cell):
        cell = catalog_cell("flw", 4, 2)                          # a fresh Cell each call
    def test_y(catalog_ids):
        ids = catalog_ids("flw", 4, stability="hypostatic", n_rattlers=0)
"""
from __future__ import annotations

import os
from types import SimpleNamespace

import pytest
from _catalog import entry_cell, entry_ids, load
from _fd import central_gradient, central_second


@pytest.fixture(scope="session", autouse=True)
def _own_user_cache(tmp_path_factory):
    """The suite never reads or writes the user's cache (`enumjam analyze`'s default companions, which the
    gallery reads): XDG_CACHE_HOME points into the session's temporary folder, for subprocesses too."""
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg-cache"))
    yield
    if old is None:
        os.environ.pop("XDG_CACHE_HOME", None)
    else:
        os.environ["XDG_CACHE_HOME"] = old


@pytest.fixture(scope="session")
def catalog():
    """catalog(bc, n) -> the parsed catalog file (shared, do not modify)."""
    return load


@pytest.fixture(scope="session")
def catalog_cell():
    """catalog_cell(bc, n, pid) -> a new float64 Cell of packing ``pid`` (`enumjam.catalog.entry_cell`)."""
    return entry_cell


@pytest.fixture(scope="session")
def catalog_ids():
    """catalog_ids(bc, n, **where) -> sorted ids of the entries whose fields equal ``where``
    (e.g. stability="hypostatic", n_rattlers=0); fails the test when none matches.  For a
    parametrisation over entries (collection time) import `entry_ids` from tests/_catalog.py."""
    return entry_ids


@pytest.fixture(scope="session")
def numdiff():
    """numdiff.gradient(f, x, h) and numdiff.second(f, x, h): the finite differences, written once."""
    return SimpleNamespace(gradient=central_gradient, second=central_second)


INCOMPLETE_AT = 10**6   # discovery samples of the committed pbc N = 10 pass kept by `incomplete_pass`


@pytest.fixture(scope="session")
def incomplete_pass(tmp_path_factory):
    """A catalog file whose discovery pass is not complete, for the forecasts (every committed pass is
    complete): the committed pbc N = 10 pass cut at its first `INCOMPLETE_AT` samples -- its resume log
    of class entries and that prefix of its discovery log -- and rebuilt from them by
    `enumerate_packings`, which samples nothing.  Returns the path of the rebuilt ``N10.json``."""
    import json
    import shutil
    from itertools import islice
    from pathlib import Path

    from enumjam import catalog as C
    from enumjam.sampling import enumerate_packings

    src = Path(__file__).resolve().parent.parent / "catalog" / "pbc" / "N10.json"
    d = tmp_path_factory.mktemp("incomplete")
    out = d / "N10.json"
    shutil.copy(C.log_path(src), C.log_path(out))
    with open(C.discover_log_path(src)) as fh, open(C.discover_log_path(out), "w") as dst:
        head = list(islice(fh, INCOMPLETE_AT + 1))          # the meta line and the samples
        dst.writelines(head)
    meta = json.loads(head[0])
    assert len(head) == INCOMPLETE_AT + 1, "the committed pbc N = 10 pass is shorter than the cut"
    cat = enumerate_packings("pbc", 10, INCOMPLETE_AT, out, seed=meta["seed"], protocol="discover",
                             progress=False, discover_version=meta["discover_version"])
    assert cat["discover_samples"] == INCOMPLETE_AT and not cat["completeness"]["complete"]
    return out
