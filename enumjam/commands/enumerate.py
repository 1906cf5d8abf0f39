"""`enumjam enumerate`: sample seeded cells, classify the distinct packings, write the catalog."""
from __future__ import annotations

from .common import add_sampling_arguments, dps_int, nonempty_text, positive_float, positive_int


def register(sub):
    from ..protocols import PROTOCOLS

    p = sub.add_parser("enumerate", help="sample, classify and write a catalog of distinct packings",
                       description="Sample S seeded cells, classify distinct packings, write the catalog. "
                                   "Resumable: finished samples are logged in <out>.log.jsonl; one run at a "
                                   "time per catalog (<out>.lock); SIGINT/SIGTERM save every finished sample.")
    add_sampling_arguments(p, "samples")
    p.add_argument("--out", type=nonempty_text, default=None, metavar="FILE",
                   help="catalog file (default catalog/<bc>/N<n>.json)")
    p.add_argument("--force", action="store_true",
                   help="replace an --out that is not this run's catalog (the old file and log are kept as "
                        "<name>.bak-<time>), and allow N beyond the size limit")
    p.add_argument("--ratio", type=positive_float, default=1.4, help="diameter ratio (1: monodisperse)")
    p.add_argument("--eps-pb", type=positive_float, default=1.0, help="disk-wall stiffness")
    p.add_argument("--eps-bb", type=positive_float, default=1.0, help="wall-spring stiffness")
    p.add_argument("--protocol", default="paper", choices=tuple(PROTOCOLS),
                   help="jamming protocol: paper (start at phi = 5e-4), fast (phi = 0.3) or discover "
                        "(phi = 0.05, growing steps and a secant to p_t; docs/discovery.md)")
    p.add_argument("--discover-version", type=positive_int, default=None, metavar="K",
                   help="with --protocol discover: version K of its sampler (default: the current one, which "
                        "upgrades a log of the version it extends: docs/discovery.md)")
    p.add_argument("--p-target", type=positive_float, default=1e-7, help="target pressure")
    p.add_argument("--dps", type=dps_int, default=50, help="mpmath working precision of the refinement (>= 20)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def run(args):
    from ..catalog import table
    from ..errors import EnumjamError
    from ..sampling import enumerate_packings

    if args.discover_version is not None:
        if args.protocol != "discover":
            raise EnumjamError("--discover-version is a choice of --protocol discover only")
        from ..discover import sampler
        sampler(args.bc, args.discover_version)       # an unknown version: one line, before any work

    out = args.out if args.out is not None else f"catalog/{args.bc}/N{args.n}.json"
    if args.scheduler:      # a lost scheduler is reported in one line (exit 75), not by dask's log
        import logging
        try:
            import distributed  # noqa: F401  (configures its loggers on import: silence them after)
        except ImportError:
            pass                # Runner reports the missing package
        for name in [*logging.root.manager.loggerDict, "asyncio", "tornado"]:
            if name.split(".")[0] in ("distributed", "asyncio", "tornado"):
                logging.getLogger(name).setLevel(logging.CRITICAL)
    cat = enumerate_packings(args.bc, args.n, args.samples, out, seed=args.seed, ratio=args.ratio,
                             eps_pb=args.eps_pb, eps_bb=args.eps_bb, protocol=args.protocol,
                             p_target=args.p_target, workers=args.workers, scheduler=args.scheduler,
                             dps=args.dps, progress=not args.no_progress, force=args.force,
                             discover_version=args.discover_version)
    print(table(cat))
    print(f"# written to {out}")
    return 0
