"""`enumjam survey`: sampled statistics of one (boundary, N) without a catalog (`enumjam.survey`)."""
from __future__ import annotations

import signal

from .common import add_sampling_arguments, int_at_least, log_range, nonempty_text, positive_float


def register(sub):
    p = sub.add_parser("survey", help="sampled P(iso/hyper/hypo), P(rattler), P_+ of S cells, with intervals",
                       description="Jam S seeded cells (paper protocol), count contacts and stability, fit "
                                   "lambda(theta) of every rattler-free cell by linear response, and write "
                                   "catalog/survey/<bc>/N<n>.json with 95 % Wilson intervals. Resumable: one "
                                   "record per cell in <out>.cells.jsonl.")
    add_sampling_arguments(p, "cells", n_type=int_at_least(2))
    p.add_argument("--out", type=nonempty_text, default=None, metavar="FILE",
                   help="summary file (default catalog/survey/<bc>/N<n>.json)")
    p.add_argument("--rest", default="fixed", choices=("fixed", "scaled"),
                   help="flw rest lengths above onset (docs/model.md protocol 2)")
    p.add_argument("--ratio", type=positive_float, default=1.4, help="diameter ratio (1: monodisperse)")
    p.add_argument("--eps-pb", type=positive_float, default=1.0, help="disk-wall stiffness")
    p.add_argument("--eps-bb", type=positive_float, default=1.0, help="wall-spring stiffness")
    p.add_argument("--protocol", default="paper", choices=("paper", "fast", "discover"),
                   help="jamming protocol (the paper's statistics use paper)")
    p.add_argument("--p-target", type=positive_float, default=1e-7, help="target pressure of the jamming onset")
    p.add_argument("--pressures", type=log_range, default="1e-7:1e-2:11", metavar="LO:HI:K",
                   help="protocol-2 pressures of the lambda fits (log-spaced)")
    p.add_argument("--theta-steps", type=int_at_least(5), default=16, metavar="K", help="angles j pi/(2K)")
    p.add_argument("--force", action="store_true", help="allow N beyond the size limit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines")
    return p


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def check_survey_out(out) -> None:
    """An existing ``--out`` is replaced only by the survey it holds (a resumed or longer run); any other
    file -- a catalog, notes, an empty file -- is refused in one line."""
    from ..errors import EnumjamError
    from ..io import existing_document
    from ..survey import FORMAT

    if existing_document(out, FORMAT) is False:
        raise EnumjamError(f"--out {out} exists and is not a survey summary: choose another --out (or remove "
                           "the file)")


def run(args):
    from ..cell import validate
    from ..mechanics.compression import parse_pressures
    from ..survey import PROBS, survey
    from ..validate import check_disks, check_output, check_workers

    validate(args.bc, args.n, args.ratio, args.eps_pb, args.eps_bb, args.p_target)
    check_disks(args.n, args.force)
    out = args.out if args.out is not None else f"catalog/survey/{args.bc}/N{args.n}.json"
    check_output(out, "--out")          # an empty --out included
    check_workers(args.workers)
    check_survey_out(out)
    pressures = parse_pressures(args.pressures)
    signal.signal(signal.SIGTERM, _sigterm)      # finish the summary, as on Ctrl-C
    doc = survey(args.bc, args.n, args.samples, out, seed=args.seed, ratio=args.ratio, eps_pb=args.eps_pb,
                 eps_bb=args.eps_bb, protocol=args.protocol, p_target=args.p_target, pressures=pressures,
                 theta_steps=args.theta_steps, rest=args.rest, workers=args.workers,
                 scheduler=args.scheduler, progress=not args.no_progress)
    print(f"# {doc['bc']} N={doc['n']}: {doc['samples']} cells ({doc['accepted']} accepted, {doc['rejected']} "
          f"rejected, {doc['failed']} failed), {doc['classes']} classes ({doc['singletons']} singletons), "
          f"rest {doc['rest_used']}")
    for name in PROBS:
        v, (lo, hi) = doc[name], doc[name + "_ci"]
        k, m = doc[name + "_counts"]
        print(f"{name:>10} = {'-' if v is None else f'{v:.4f}'}  [{lo:.4f}, {hi:.4f}]  ({k}/{m})")
    print(f"# written to {out}")
    return 0
