"""`enumjam catalog [PATH]`: print a table of a catalog, one row per packing.

PATH is a catalog file or the short name of a committed one ("fxw/N4"); a folder gives one summary line
per catalog file under it (a corrupt file is listed and the exit status is 2); with no PATH, one summary
line per committed catalog (shipped with the package, so this works from any directory).
"""
from __future__ import annotations

from pathlib import Path

from ..errors import EnumjamError


def register(sub):
    p = sub.add_parser("catalog", help="print a catalog as a table",
                       description="Print a table of a catalog (one row per packing): PATH is a catalog file "
                                   "or a committed catalog's name such as fxw/N4; a folder gives a summary of "
                                   "every catalog under it; with no PATH, a summary of every committed catalog.")
    p.add_argument("path", nargs="?", default=None, metavar="PATH",
                   help="catalog file, committed name BC/N<n>, or folder (default: summary of the committed ones)")
    p.add_argument("--json", action="store_true", help="print the catalog file itself")
    return p


def folder_files(folder: Path) -> list:
    """Catalog files under ``folder`` (N<n>.json; companions, backups and logs left out)."""
    return sorted(f for f in folder.rglob("N*.json") if f.name.count(".") == 1)


def summary(files: list, names: list, title: str) -> None:
    """One line per catalog file: paper-pass and discovery-pass samples, packings by stability, and the
    completeness estimates (on the discovery samples when there are any)."""
    from ..catalog import load

    width = max(10, max(len(s) for s in names))
    print(title)
    print(f"{'catalog':<{width}} {'paper':>7} {'discovery':>10} {'packings':>9} {'iso':>5} {'hypo':>5} {'hyper':>6} "
          f"{'singletons':>11} {'Good-Turing':>12} {'complete':>9}")
    bad = 0
    for f, name in zip(files, names):
        try:
            c = load(f)
        except EnumjamError as exc:
            bad += 1
            print(f"{name:<{width}} unreadable: {exc}")
            continue
        b, k = c["by_stability"], c["completeness"]
        print(f"{name:<{width}} {c['samples']:>7} {c.get('discover_samples', 0):>10} {len(c['packings']):>9} "
              f"{b['isostatic']:>5} {b['hypostatic']:>5} {b['hyperstatic']:>6} {k['singletons']:>11} "
              f"{k['good_turing_unseen']:>12.1e} {'yes' if k['complete'] else 'no':>9}")
    if bad:
        raise EnumjamError(f"{bad} of {len(files)} catalog files are corrupt (listed above)")


def forecast_classes(path, cat: dict):
    """The accepted classes of the catalog's current discovery pass, in sampling order, for the power-law
    forecast of `enumjam.catalog.table`: only when the catalog needs a forecast (Good-Turing not below
    the bound) and its discovery log beside it is its own and holds exactly its accepted samples; None
    otherwise (the table then shows the coverage forecast alone)."""
    from ..catalog import COMPLETE_P0, accepted_classes, pass_classes

    if "discover_samples" not in cat or cat["completeness"]["good_turing_unseen"] < COMPLETE_P0:
        return None
    try:
        classes = pass_classes(path, cat)[0]
    except EnumjamError:                # another catalog's log beside a copied file
        return None
    acc = accepted_classes(cat, classes or [])
    return acc if acc and len(acc) == sum(e.get("discover_count", 0) for e in cat["packings"]) else None


def run(args):
    from ..catalog import load, table
    from ..library import catalog_files, catalog_root, resolve

    if args.path is None or Path(args.path).is_dir():
        if args.json:
            raise EnumjamError("--json prints one catalog: give a catalog file or name, not a folder")
        if args.path is None:
            files = catalog_files()
            summary(files, [f"{f.parent.name}/{f.stem}" for f in files], f"# committed catalogs in {catalog_root()}")
            return 0
        folder = Path(args.path)
        files = folder_files(folder)
        if not files:
            raise EnumjamError(f"no catalog files (N<n>.json) under {folder}/ (give a catalog file or folder)")
        summary(files, [str(f) for f in files], f"# catalogs under {folder}")
        return 0
    path = resolve(args.path)
    cat = load(path)
    if args.json:
        import json
        print(json.dumps(cat, indent=1))
    else:
        print(table(cat, forecast_classes(path, cat)))
    return 0
