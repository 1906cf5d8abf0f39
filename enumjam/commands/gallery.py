"""`enumjam gallery [--out DIR]`: a static HTML gallery of the committed catalogs (`enumjam.gallery`)."""
from __future__ import annotations

from .common import nonempty_text, nonneg_int

MAX_CARDS = 2000   # = enumjam.gallery.MAX_CARDS (tested), kept here so that --help imports no plotting


def register(sub):
    p = sub.add_parser("gallery", help="write a static HTML gallery of the catalogs",
                       description="Write a static site (index.html and one page per boundary and N) drawing "
                                   "every packing of the committed catalogs with phi_J, N_c, N_r, stability, "
                                   "count and, when the mechanics companion exists, G0 and lambda; sortable "
                                   "and filterable in the browser without a server.")
    p.add_argument("--out", type=nonempty_text, default="gallery", metavar="DIR",
                   help="output folder, relative to the current directory")
    p.add_argument("--catalog", type=nonempty_text, action="append", metavar="FILE",
                   help="only this catalog (file or committed name such as fxw/N4); repeatable "
                        "(default: every committed catalog)")
    p.add_argument("--mechanics", type=nonempty_text, metavar="DIR",
                   help="folder of mechanics companions <bc>/N<n>.fixed[.<key>].mechanics.json (default: "
                        "beside each catalog, then where `enumjam analyze` writes them, "
                        "<cache>/enumjam/mechanics/<bc>/N<n>.fixed.<key>.mechanics.json)")
    p.add_argument("--max-cards", type=nonneg_int, default=MAX_CARDS, metavar="K",
                   help="draw at most K packings a page, those seen in the most samples (0: every one)")
    return p


def run(args):
    import sys
    import time
    from pathlib import Path

    from ..gallery import build_gallery
    from ..library import catalog_files, resolve

    files = [resolve(c) for c in args.catalog] if args.catalog else catalog_files()
    t0 = time.perf_counter()
    pages = build_gallery(args.out, files, args.mechanics, log=lambda m: print(m, file=sys.stderr),
                          max_cards=args.max_cards)
    print(f"gallery: wrote {len(pages)} pages in {time.perf_counter() - t0:.1f} s; open "
          f"{(Path(args.out) / 'index.html').resolve().as_uri()}")
    return 0
