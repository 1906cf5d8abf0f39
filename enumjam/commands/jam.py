"""`enumjam jam`: jam one seeded cell to the target pressure (docs/model.md, protocol 1)."""
from __future__ import annotations

import numpy as np

from ..cell import BOUNDARIES
from ..errors import EnumjamError
from .common import check_plot, emit_json, float_in, nonempty_text, nonneg_int, positive_float, positive_int


def register(sub):
    from ..protocols import PROTOCOLS

    p = sub.add_parser("jam", help="jam one cell to the target pressure",
                       description="Jam one seeded cell of N bidisperse disks (docs/model.md, protocol 1).")
    p.add_argument("--bc", required=True, choices=BOUNDARIES, help="boundary")
    p.add_argument("--n", type=int, required=True, help="number of disks (N <= 256 without --force)")
    p.add_argument("--ratio", type=positive_float, default=1.4, help="diameter ratio (1: monodisperse)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="random seed of the initial disk centres (>= 0)")
    p.add_argument("--p-target", type=positive_float, default=1e-7, help="target pressure")
    p.add_argument("--p-tol", type=float_in(0.0, 0.1), default=1e-4, help="relative tolerance on p")
    p.add_argument("--eps-pb", type=positive_float, default=1.0, help="disk-wall stiffness")
    p.add_argument("--eps-bb", type=positive_float, default=1.0, help="wall-spring stiffness")
    p.add_argument("--protocol", default="paper", choices=tuple(PROTOCOLS),
                   help="paper (start at phi=5e-4), fast (phi=0.3) or discover (phi=0.05, growing steps "
                        "and a secant to p_t; docs/discovery.md)")
    p.add_argument("--discover-version", type=positive_int, default=None, metavar="K",
                   help="with --protocol discover: version K of its sampler (default: the current one; a "
                        "catalog entry's seed_version names the one that found it)")
    p.add_argument("--ftol", type=float_in(0.0, 1e-3), default=None,
                   help="FIRE force tolerance, units eps_pp / sigma_s (default: FIRE's own)")
    p.add_argument("--escape", type=nonneg_int, default=0, metavar="K",
                   help="leave an unstable end state (a saddle) along its softest mode and jam again, at most "
                        "K times (0: the paper protocol, which rejects such states)")
    p.add_argument("--force", action="store_true", help="allow N beyond the size limit")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", type=nonempty_text, metavar="FILE.png",
                   help="draw the jammed cell (any format matplotlib writes)")
    return p


def jam_report(res, ratio, seed) -> dict:
    """The JSON record of a jammed cell (the fields `enumjam jam --json` prints)."""
    from ..contacts import analyze
    from ..io import cell_to_dict
    from ..potentials import energy_forces, stress

    cell = res.cell
    net = analyze(cell)
    S = stress(cell, granular_only=True)
    St = stress(cell)
    _, F = energy_forces(cell)
    rec = {
        "bc": cell.bc, "n": cell.n, "ratio": ratio, "seed": seed,
        "phi": cell.phi(), "pressure": res.pressure,
        "stress": [S[0, 0], S[1, 1], S[0, 1]],
        "stress_total": [St[0, 0], St[1, 1], St[0, 1]],
        "n_contacts": net.n_contacts, "n_rattlers": net.n_rattlers, "rattlers": net.rattlers,
        "n_dof": net.n_dof, "stability": net.stability, "stable": net.stable,
        "max_force": float(abs(F[cell.free]).max()) if cell.free.any() else 0.0,
        "min_overlap": net.min_overlap, "min_gap": net.min_gap if np.isfinite(net.min_gap) else None,
        "ambiguous": net.ambiguous,
        "contacts": net.edges(), "status": res.status, "n_compressions": res.n_compressions,
        "n_fire_steps": res.n_fire_steps, "seconds": res.seconds, "escapes": res.escapes,
    }
    rec.update(cell_to_dict(cell))
    return rec, net


def run(args):
    from ..cell import validate
    from ..fire import FireParams
    from ..protocols import STATUS, degenerate, jam
    from ..validate import check_disks

    validate(args.bc, args.n, args.ratio, args.eps_pb, args.eps_bb, args.p_target)
    check_disks(args.n, args.force)
    if args.plot:
        check_plot(args.plot)
    # no --ftol: the library's defaults for this cell (time steps and tolerance scaled for stiff
    # walls, the step budget of low target pressures), as `enumjam.protocols.jam` chooses them
    fire = None if args.ftol is None else FireParams(ftol=args.ftol)
    res = jam(args.bc, args.n, args.ratio, args.seed, args.p_target, args.eps_pb, args.eps_bb,
              args.protocol, p_tol=args.p_tol, fire=fire, escape=args.escape, version=args.discover_version)
    if res.status != 0 and degenerate(res.cell):
        raise EnumjamError(f"jamming failed: {STATUS[res.status]} (the cell collapsed: no state to report)")
    rec, net = jam_report(res, args.ratio, args.seed)
    if args.plot:
        from ..plot import save_cell_plot
        save_cell_plot(res.cell, net, args.plot, title=f"{args.bc} N={args.n} seed={args.seed}")
    if args.json:
        emit_json(rec)
    else:
        print(f"{args.bc} N={args.n} seed={args.seed}: {STATUS[res.status]} in {res.seconds * 1e3:.1f} ms "
              f"({res.n_compressions} compressions, {res.n_fire_steps} FIRE steps)")
        print(f"  phi = {rec['phi']:.10f}   p = {rec['pressure']:.6e}   max |F| = {rec['max_force']:.2e}")
        print(f"  N_c = {net.n_contacts}  N_d = {net.n_dof}  rattlers = {net.n_rattlers}  "
              f"{net.stability}, {'mechanically stable' if net.stable else 'NOT mechanically stable'}"
              + (f"  ({res.escapes} saddle(s) left)" if res.escapes else ""))
    if res.status != 0:
        raise EnumjamError(f"jamming failed: {STATUS[res.status]}")
    return 0
