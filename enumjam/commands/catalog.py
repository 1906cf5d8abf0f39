"""`enumjam catalog [PATH]`: print a table of a catalog, one row per packing."""
from __future__ import annotations

from pathlib import Path


def register(sub):
    p = sub.add_parser("catalog", help="print a catalog as a table",
                       description="Print a table of a catalog file (one row per packing); with no PATH, "
                                   "a summary of every catalog under ./catalog.")
    p.add_argument("path", nargs="?", default=None)
    p.add_argument("--json", action="store_true", help="print the catalog file itself")
    return p


def run(args):
    from ..catalog import load, table
    from ..errors import EnumjamError

    if args.path is None:
        files = sorted(Path("catalog").glob("*/N*.json"))
        files = [f for f in files if not f.name.endswith((".mechanics.json",))]
        if not files:
            raise EnumjamError("no catalog files under ./catalog (give a PATH)")
        print(f"{'file':<24} {'samples':>8} {'packings':>9} {'iso':>5} {'hypo':>5} {'hyper':>6} {'singletons':>11}")
        for f in files:
            c = load(f)
            b = c["by_stability"]
            print(f"{str(f):<24} {c['samples']:>8} {len(c['packings']):>9} {b['isostatic']:>5} "
                  f"{b['hypostatic']:>5} {b['hyperstatic']:>6} {c['completeness']['singletons']:>11}")
        return 0
    cat = load(args.path)
    if args.json:
        import json
        print(json.dumps(cat, indent=1))
    else:
        print(table(cat))
    return 0
