"""`enumjam catalog [PATH]`: print a table of a catalog, one row per packing."""
from __future__ import annotations

from pathlib import Path


def register(sub):
    p = sub.add_parser("catalog", help="print a catalog as a table",
                       description="Print a table of a catalog file (one row per packing); with a folder, or "
                                   "no PATH (./catalog), a summary of every catalog under it.")
    p.add_argument("path", nargs="?", default=None, help="catalog file or folder (default: ./catalog)")
    p.add_argument("--json", action="store_true", help="print the catalog file itself")
    return p


def catalog_files(folder: Path) -> list:
    """Catalog files under ``folder`` (N<n>.json, companions and backups left out)."""
    return sorted(f for f in folder.rglob("N*.json") if not f.name.endswith(".mechanics.json"))


def run(args):
    from ..catalog import load, table
    from ..errors import EnumjamError

    folder = Path("catalog") if args.path is None else Path(args.path)
    if args.path is None or folder.is_dir():
        files = catalog_files(folder) if folder.is_dir() else []
        if not files:
            raise EnumjamError(f"no catalog files (N<n>.json) under {folder}/ (give a catalog file or folder)")
        if args.json:
            raise EnumjamError("--json prints one catalog: give a catalog file, not a folder")
        width = max(24, max(len(str(f)) for f in files))
        print(f"{'file':<{width}} {'samples':>8} {'packings':>9} {'iso':>5} {'hypo':>5} {'hyper':>6} {'singletons':>11}")
        bad = 0
        for f in files:
            try:
                c = load(f)
            except EnumjamError as exc:
                bad += 1
                print(f"{f!s:<{width}} unreadable: {exc}")
                continue
            b = c["by_stability"]
            print(f"{f!s:<{width}} {c['samples']:>8} {len(c['packings']):>9} {b['isostatic']:>5} "
                  f"{b['hypostatic']:>5} {b['hyperstatic']:>6} {c['completeness']['singletons']:>11}")
        if bad:
            raise EnumjamError(f"{bad} of {len(files)} catalog files under {folder}/ are corrupt (listed above)")
        return 0
    cat = load(args.path)
    if args.json:
        import json
        print(json.dumps(cat, indent=1))
    else:
        print(table(cat))
    return 0
