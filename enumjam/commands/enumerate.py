"""`enumjam enumerate`: sample seeded cells, classify the distinct packings, write the catalog."""
from __future__ import annotations

from ..cell import BOUNDARIES
from .common import positive_float


def register(sub):
    p = sub.add_parser("enumerate", help="sample, classify and write a catalog of distinct packings",
                       description="Sample S seeded cells, classify distinct packings, write the catalog. "
                                   "Resumable: finished samples are logged in <out>.log.jsonl.")
    p.add_argument("--bc", required=True, help=f"boundary: {', '.join(BOUNDARIES)}")
    p.add_argument("--n", type=int, required=True)
    p.add_argument("--samples", type=int, required=True)
    p.add_argument("--seed", type=int, default=0, help="base seed K: sample i uses seed K*1000000 + i")
    p.add_argument("--workers", type=int, default=1, help="local worker processes")
    p.add_argument("--scheduler", default=None, help="address of a running dask.distributed scheduler")
    p.add_argument("--out", default=None, help="catalog file (default catalog/<bc>/N<n>.json)")
    p.add_argument("--ratio", type=positive_float, default=1.4)
    p.add_argument("--eps-pb", type=positive_float, default=1.0)
    p.add_argument("--eps-bb", type=positive_float, default=1.0)
    p.add_argument("--protocol", default="paper", choices=("paper", "fast", "discover"))
    p.add_argument("--p-target", type=positive_float, default=1e-7)
    p.add_argument("--dps", type=int, default=50, help="mpmath working precision of the refinement")
    p.add_argument("--no-progress", action="store_true")
    return p


def run(args):
    from ..catalog import table
    from ..sampling import enumerate_packings

    out = args.out or f"catalog/{args.bc}/N{args.n}.json"
    cat = enumerate_packings(args.bc, args.n, args.samples, out, seed=args.seed, ratio=args.ratio,
                             eps_pb=args.eps_pb, eps_bb=args.eps_bb, protocol=args.protocol,
                             p_target=args.p_target, workers=args.workers, scheduler=args.scheduler,
                             dps=args.dps, progress=not args.no_progress)
    print(table(cat))
    print(f"# written to {out}")
    return 0
