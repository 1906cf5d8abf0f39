"""`enumjam modulus`: G_c(theta, p) of one packing along the geometrical family, lambda_c(theta)."""
from __future__ import annotations

from ..errors import EnumjamError
from .common import check_plot, log_range, nonempty_text, positive_float, positive_int, shear_steps_int
from .modes import add_source_args, load_source, publish


def register(sub):
    p = sub.add_parser("modulus", help="shear modulus G(theta, p), lambda(theta) and the stiffness C(0)",
                       description="Compress one packing (docs/model.md protocol 2), measure G_c(theta) at each "
                                   "pressure by linear response or quasistatic shear, fit G = G0 + lambda p "
                                   "and lambda = lambda_a sin(4(theta - theta_0)) + lambda_dc.")
    add_source_args(p)
    p.add_argument("--theta-steps", type=positive_int, default=32, metavar="K",
                   help="theta = j pi/(2K), j = 0..K-1")
    p.add_argument("--pressures", type=log_range, default="1e-7:1e-2:11", metavar="LO:HI:K",
                   help="log-spaced pressures")
    p.add_argument("--method", default="linear", choices=("linear", "shear"),
                   help="linear response or the quasistatic shear protocol")
    p.add_argument("--dgamma", type=positive_float, default=5e-9, help="shear step (shear method)")
    p.add_argument("--shear-steps", type=shear_steps_int, default=10, help="number of shear steps (shear method)")
    p.add_argument("--one-sided", action="store_true",
                   help="shear method: the paper's one-sided steps (default: steps both ways from gamma = 0)")
    p.add_argument("--eps-pb", type=positive_float, default=None,
                   help="particle-wall stiffness (default: the packing's; another value re-jams it)")
    p.add_argument("--eps-bb", type=positive_float, default=None,
                   help="wall spring stiffness (default: the packing's; another value re-jams it)")
    p.add_argument("--rest", default="fixed", choices=("fixed", "scaled"),
                   help="flw rest lengths above onset: keep the onset L0 (fixed, default; G and lambda "
                        "against the total pressure) or shrink L0 with the compression (scaled; granular "
                        "pressure); docs/model.md protocol 2")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", type=nonempty_text, metavar="FILE.png",
                   help="G vs p coloured by theta and lambda vs theta/pi")
    return p


def run(args):
    from ..mechanics.compression import (
        modulus_study,
        network_key,
        parse_pressures,
        theta_grid,
        with_stiffness,
    )

    if args.plot:
        check_plot(args.plot)
    cell, label = load_source(args)
    thetas = theta_grid(args.theta_steps)
    pressures = parse_pressures(args.pressures)
    for name, v in (("eps-pb", args.eps_pb), ("eps-bb", args.eps_bb)):
        if v is not None and not v > 0:
            raise EnumjamError(f"--{name} must be > 0, got {v}")
    if args.shear_steps < 2:
        raise EnumjamError(f"--shear-steps must be >= 2, got {args.shear_steps}")
    preserved = True
    if args.eps_pb is not None or args.eps_bb is not None:
        key0 = network_key(cell)
        cell = with_stiffness(cell, args.eps_pb, args.eps_bb)
        preserved = network_key(cell)[:2] == key0[:2]
    kw = None
    if args.method == "shear":
        kw = {"dgamma": args.dgamma, "n_steps": args.shear_steps, "centered": not args.one_sided}
    rec = modulus_study(cell, thetas, pressures, args.method, shear_kw=kw, rest=args.rest)
    if publish(args, rec, {"source": label, "network_preserved_by_eps": preserved}, save_modulus_plot,
               f"{cell.bc} N={cell.n} ({label}), {args.method}"):
        return 0
    print(f"{label}: {cell.bc} N={cell.n}, eps_pb = {cell.eps_pb:g}, eps_bb = {cell.eps_bb:g}, method {args.method}, "
          f"rest {args.rest}, lambda against the {rec['pressure_kind']} pressure")
    print(f"  {len(rec['pressures'])} pressures {rec['pressures'][0]:.1e}..{rec['pressures'][-1]:.1e}, "
          f"{len(thetas)} angles; rearranged states: {len({r['index'] for r in rec['rearrangements']})}; "
          f"{rec['seconds']['compression']:.2f} s compression, {rec['seconds']['G']:.2f} s G")
    if rec["lambda"] is not None:
        import numpy as np
        lam = np.array(rec["lambda"])
        print(f"  lambda(theta) in [{lam.min():.4g}, {lam.max():.4g}]; lambda_a = {rec['lambda_a']:.4g}, "
              f"theta_0/pi = {rec['theta_0'] / np.pi:.4f}, lambda_dc = {rec['lambda_dc']:.4g}, "
              f"sinusoid R^2 = {rec['fit_r2']:.6f}")
        print(f"  G0(theta) in [{min(rec['G0']):.4g}, {max(rec['G0']):.4g}]; worst 1 - R^2 of G(p) = "
              f"{max(rec['lambda_fit_1mR2']):.2e}")
    else:
        print("  fewer than two pressures without rearrangement: no lambda fit")
    return 0


def save_modulus_plot(rec: dict, path, title=None) -> None:
    """(a) G_c against the granular pressure p on a log axis, one curve per angle coloured by theta
    (colour bar), with the fitted lines G0 + lambda p_fit drawn through them (p_fit the pressure the
    record names: total for flw under fixed rest lengths); (b) lambda_c(theta) with the reported
    fits: the sinusoid and the five-term Fourier series."""
    import numpy as np
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from ..plot import plt, save_figure  # the Agg backend

    th = np.asarray(rec["theta"])
    p = np.asarray(rec.get("pressure_granular", rec["pressures"]))
    pfit = np.asarray(rec.get("pressure_fit", p))
    kind = rec.get("pressure_kind", "granular")
    G = np.asarray(rec["G"], dtype=float)
    from ..mechanics.compression import usable_pressures
    bad = np.flatnonzero(~usable_pressures(rec))      # left out of the fit: marked
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.8))
    cmap = plt.cm.coolwarm
    norm = Normalize(0.0, 0.5)
    for j in range(len(th)):
        col = cmap(norm(th[j] / np.pi))
        a.plot(p, G[:, j], "o", color=col, ms=3)
        if rec.get("lambda") is not None:
            a.plot(p, rec["G0"][j] + rec["lambda"][j] * pfit, "-", color=col, lw=0.8)
    if len(bad):
        a.plot(p[bad], G[bad, 0], "x", color="k", ms=6,
               label="rearranged / unstable (not fitted)")
        a.legend(fontsize=7)
    a.set_xscale("log")
    a.set_xlabel(r"granular pressure $p$ [$\epsilon_{pp}/\sigma_s^2$]")
    a.set_ylabel(r"$G_c(\theta)$ [$\epsilon_{pp}/\sigma_s^2$]")
    a.set_title(f"(a) points: G_c; lines: G0 + lambda p_{kind} (fit)", fontsize=8)
    cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=a, pad=0.02)
    cb.set_label(r"$\theta/\pi$")
    if rec.get("lambda") is not None:
        lam = np.asarray(rec["lambda"])
        b.plot(th / np.pi, lam, "o", ms=4, color="k", label=r"$\lambda_c(\theta)$ (fitted slopes)")
        tt = np.linspace(0, 0.5, 300) * np.pi
        if rec.get("lambda_a") is not None and np.isfinite(rec["lambda_a"]):
            fit = rec["lambda_a"] * np.sin(4 * (tt - rec["theta_0"])) + rec["lambda_dc"]
            b.plot(tt / np.pi, fit, "-", lw=1.2, color="tab:blue",
                   label=r"$\lambda_a \sin 4(\theta-\theta_0) + \lambda_{dc}$")
        f = rec.get("lambda_fourier")
        if f:
            four = (f["dc"] + f["cos2"] * np.cos(2 * tt) + f["sin2"] * np.sin(2 * tt)
                    + f["cos4"] * np.cos(4 * tt) + f["sin4"] * np.sin(4 * tt))
            b.plot(tt / np.pi, four, "--", lw=1.2, color="tab:orange", label="Fourier fit (1, 2t, 4t)")
        b.axhline(0.0, ls=":", color="k", lw=0.8)
        b.legend(fontsize=7)
    else:
        b.text(0.5, 0.5, "fewer than two usable pressures:\nno lambda fit", ha="center", va="center",
               transform=b.transAxes)
    b.set_xlabel(r"$\theta/\pi$")
    b.set_ylabel(rf"$\lambda_c = dG_c/dp_{{{kind}}}$ (dimensionless)")
    b.set_title(f"(b) slope of G against the {kind} pressure (rest {rec.get('rest', 'fixed')})", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=150)
