"""`enumjam catalog [PATH]`: print a table of a catalog, one row per packing.

PATH is a catalog file or the short name of a committed one ("fxw/N4"); with no PATH, one summary line
per committed catalog (shipped with the package, so this works from any directory).
"""
from __future__ import annotations


def register(sub):
    p = sub.add_parser("catalog", help="print a catalog as a table",
                       description="Print a table of a catalog (one row per packing): PATH is a catalog file "
                                   "or a committed catalog's name such as fxw/N4; with no PATH, a summary of "
                                   "every committed catalog.")
    p.add_argument("path", nargs="?", default=None, metavar="PATH",
                   help="catalog file or committed name BC/N<n> (default: summary of all)")
    p.add_argument("--json", action="store_true", help="print the catalog file itself")
    return p


def run(args):
    from ..catalog import load, table
    from ..library import catalog_files, catalog_root, resolve

    if args.path is None:
        files = catalog_files()
        root = catalog_root()
        print(f"# committed catalogs in {root}")
        print(f"{'catalog':<10} {'samples':>8} {'packings':>9} {'iso':>5} {'hypo':>5} {'hyper':>6} {'singletons':>11}")
        for f in files:
            c = load(f)
            b = c["by_stability"]
            name = f"{f.parent.name}/{f.stem}"
            print(f"{name:<10} {c['samples']:>8} {len(c['packings']):>9} {b['isostatic']:>5} "
                  f"{b['hypostatic']:>5} {b['hyperstatic']:>6} {c['completeness']['singletons']:>11}")
        return 0
    cat = load(resolve(args.path))
    if args.json:
        import json
        print(json.dumps(cat, indent=1))
    else:
        print(table(cat))
    return 0
