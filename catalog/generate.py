"""Regenerate the committed catalog: every distinct packing for N = 2, 4, 6, 8 and pbc, fxw, flw.

    python catalog/generate.py [--samples 10000] [--max-samples 50000] [--workers 1] [--only flw:8 ...]

Each (boundary, N) runs `enumjam enumerate` to --samples, then keeps extending by --samples until the
list is complete by its own estimate (no class seen only once, or Good-Turing unseen probability
< 1e-4) or --max-samples is reached.  Runs resume from catalog/<bc>/N<n>.log.jsonl, so an interrupted
generation loses nothing: rerun the same command.  Finally catalog/README.md's table is rewritten.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from enumjam import catalog as C  # noqa: E402
from enumjam.sampling import enumerate_packings  # noqa: E402

ORDER = [(bc, n) for n in (2, 4, 6, 8) for bc in ("pbc", "fxw", "flw")]


def summary_table() -> str:
    rows = ["| boundary | N | samples | rejected | packings | isostatic | hypostatic | hyperstatic | seen once | "
            "Good-Turing unseen | Chao1 | complete |", "|" + "---|" * 12]
    for bc, n in sorted(ORDER, key=lambda t: (("pbc", "fxw", "flw").index(t[0]), t[1])):
        f = HERE / bc / f"N{n}.json"
        if not f.exists():
            rows.append(f"| {bc} | {n} | - | - | not yet generated | | | | | | | |")
            continue
        c = C.load(f)
        b, k = c["by_stability"], c["completeness"]
        rows.append(f"| {bc} | {n} | {c['samples']} | {c['rejected']} | {len(c['packings'])} | {b['isostatic']} | "
                    f"{b['hypostatic']} | {b['hyperstatic']} | {k['singletons']} | {k['good_turing_unseen']:.1e} | "
                    f"{k['chao1']:.1f} | {'yes' if k['complete'] else 'no'} |")
    return "\n".join(rows)


def write_readme():
    readme = HERE / "README.md"
    text = readme.read_text() if readme.exists() else "# Catalog\n"
    start, end = "<!-- table -->", "<!-- /table -->"
    block = f"{start}\n{summary_table()}\n{end}"
    if start in text:
        text = text[:text.index(start)] + block + text[text.index(end) + len(end):]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    readme.write_text(text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--max-samples", type=int, default=50_000)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--only", nargs="*", default=None, help="e.g. flw:8 pbc:6")
    ap.add_argument("--table-only", action="store_true")
    args = ap.parse_args(argv)
    if args.table_only:
        write_readme()
        return 0
    todo = ORDER if not args.only else [(s.split(":")[0], int(s.split(":")[1])) for s in args.only]
    for bc, n in todo:
        out = HERE / bc / f"N{n}.json"
        target = args.samples
        while True:
            cat = enumerate_packings(bc, n, target, out, workers=args.workers)
            write_readme()
            if cat["completeness"]["complete"] or target >= args.max_samples:
                break
            target = min(target + args.samples, args.max_samples)
    return 0


if __name__ == "__main__":
    sys.exit(main())
