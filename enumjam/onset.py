"""The jamming point phi_J of a packing (p -> 0), in mpmath: contact equations or continuation in p.

Isostatic and hyperstatic packings: the contact equations |d_c| = rho sigma_c (every contact exactly
touching, plus the gauge rows) determine the jamming point directly (`jamming_point_contacts`).
Hypostatic packings: their quartic modes leave those equations underdetermined, so phi_J is the limit
p -> 0 of the force-balance solution of `enumjam.refine`: polynomial extrapolation of phi(p) from eight
pressures p_t 10^-k (`_extrapolated`, phi(p) = phi_J + a_1 p + ...), and where that is not accepted the
continuation from the cell's own pressure down to p_J = 10^-(dps - 10) (`jamming_point`).  All of them
solve by iterative refinement where the system is well conditioned (residual in mpmath, Jacobian in
float64, `refine._newton_mixed`) and with the mpmath Jacobian otherwise.
"""
from __future__ import annotations

import mpmath as mp
import numpy as np

from .cell import Cell
from .contacts import ContactNetwork, analyze
from .errors import EnumjamError
from .refine import _MP_SQRT, Topology, _complex_step, _phi, newton, topology


def jamming_point(cell: Cell, dps: int = 50, net: ContactNetwork | None = None,
                  p_start: float | None = None, factor: float = 1e-6):
    """phi_J in mpmath at working precision ``dps``.

    Isostatic and hyperstatic packings: the contact equations (`jamming_point_contacts`); a hyperstatic
    network whose contact equations have no common solution to ``dps`` digits (they stall at ~1e-15: a
    contact that closes only to float64 precision) is followed along its force-balance family as below.
    Hypostatic packings (quartic modes leave the contact equations underdetermined): continuation of
    the force-balance solution from p_start (default: the cell's own pressure) down to
    p_J = 10^-(dps - 10) by factors ``factor`` (a step that does not converge is retried with the square
    root of the factor), with 40 guard digits; phi(p) = phi_J + O(p), so phi(p_J) is phi_J to
    ~dps - 10 digits.
    """
    net = analyze(cell, with_hessian=False) if net is None else net
    if net.n_contacts >= net.n_dof:
        try:
            return jamming_point_contacts(cell, net, dps)
        except EnumjamError:
            # a hyperstatic network whose contact equations stall at ~1e-15 (no exact common solution
            # to dps digits): follow its force-balance family to p -> 0 instead, as for hypostatic ones
            if net.n_contacts == net.n_dof:
                raise
    # Along a quartic mode the force is ~ k u + c u^3 with k ~ p, so a force residual eps fixes u only to
    # eps / k: work with 40 guard digits so that eps / k stays far below 10^-dps at p_J.
    work = dps + 40
    if p_start is None:                     # continue from the cell's own pressure
        from .potentials import pressure
        p_start = pressure(cell)
    topo = topology(cell, net)
    phi = _extrapolated(topo, p_start, dps, work)
    if phi is not None:
        return phi
    with mp.workdps(work):
        p_final = mp.mpf(10) ** (-(dps - 10))
        p = mp.mpf(p_start)
        x, rho = None, 1.0
        x_good, rho_good, p_good = None, 1.0, None
        f_now = mp.mpf(factor)
        while True:
            xt, rt, _, ok = newton(topo, p, "mp", work, x_start=x_good, rho_start=rho_good, mixed=True)
            if not ok:          # too ill-conditioned for the float64 Jacobian (cond ~ 1/p): full mpmath
                xt, rt, _, ok = newton(topo, p, "mp", work, x_start=x_good, rho_start=rho_good)
            if not ok:
                # too long a step down in p along a quartic mode: halve it (in log p) from the last solution
                f_now = mp.sqrt(f_now)
                if p_good is None or f_now > mp.mpf("0.5"):
                    raise EnumjamError(f"jamming point: the force-balance continuation did not converge at "
                                       f"p = {mp.nstr(p, 3)} (a state far out along a quartic mode: refine it "
                                       f"from a higher pressure first)")
                p = max(p_good * f_now, p_final)
                continue
            x_good, rho_good, p_good = xt, rt, p
            if p <= p_final:
                break
            f_now = mp.mpf(factor)
            p = max(p * f_now, p_final)
        x, rho = x_good, rho_good
        phi = _phi(topo, x, rho, "mp")
    with mp.workdps(dps):
        return +phi


EXTRAP_POINTS = 8        # pressures p_start 10^-k, k = 0..7, for the extrapolation to p = 0


def _extrapolated(topo: Topology, p_start: float, dps: int, work: int):
    """phi_J of a hypostatic packing by polynomial extrapolation of phi(p) to p = 0, or None.

    phi(p) = phi_J + a_1 p + a_2 p^2 + ... along the force-balance family (checked: phi - phi_J is
    proportional to p to every digit over six decades), so the Neville polynomial through
    phi(p_start 10^-k), k = 0..7, evaluated at p = 0 has an error ~ a_8 prod p_k ~ 10^-70.  Each phi(p_k)
    is the mixed-precision Newton solution (`refine._newton_mixed`: residual in mpmath, Jacobian in
    float64) started from the previous one, usable while cond J ~ 1/p stays below 1/eps_64 (p >~ 1e-14).
    Accepted when at least 5 pressures converged and the last two orders agree to 1e-2 x 10^-(dps-10);
    otherwise the continuation to p -> 0 (`jamming_point`) is used."""
    with mp.workdps(work):
        ps, ys = [], []
        x, rho = None, 1.0
        for k in range(EXTRAP_POINTS):
            p = mp.mpf(p_start) * mp.mpf(10) ** (-k)
            xt, rt, _, ok = newton(topo, p, "mp", work, x_start=x, rho_start=rho, mixed=True)
            if not ok:
                break
            x, rho = xt, rt
            ps.append(p)
            ys.append(_phi(topo, x, rho, "mp"))
        if len(ps) < 5:
            return None
        col = list(ys)                       # Neville's table at p = 0, one order per pass
        prev = best = col[-1]
        for m in range(1, len(ps)):
            col = [(ps[i + m] * col[i] - ps[i] * col[i + 1]) / (ps[i + m] - ps[i]) for i in range(len(col) - 1)]
            prev, best = best, col[-1]
        if not abs(best - prev) < mp.mpf(10) ** (-(dps - 10)) / 100:
            return None
    with mp.workdps(dps):
        return +best


def _contact_residual(topo: Topology, X, rho, sqrt):
    """|d_c| / (rho sigma_c) - 1 for every contact, and r / L0 - 1 for every spring (batched)."""
    a = topo.arrays
    rho = rho[:, None]
    out = []
    dx = X[:, 2 * a.pp_j] - X[:, 2 * a.pp_k] + a.pp_sx
    dy = X[:, 2 * a.pp_j + 1] - X[:, 2 * a.pp_k + 1] + a.pp_sy
    out.append(sqrt(dx * dx + dy * dy) / (rho * a.pp_sig) - 1)
    dx = X[:, 2 * a.co_j] - X[:, 2 * a.co_v]
    dy = X[:, 2 * a.co_j + 1] - X[:, 2 * a.co_v + 1]
    out.append(sqrt(dx * dx + dy * dy) / (rho * a.co_R) - 1)
    wx = X[:, 2 * a.in_j] - X[:, 2 * a.in_a]
    wy = X[:, 2 * a.in_j + 1] - X[:, 2 * a.in_a + 1]
    ex = X[:, 2 * a.in_b] - X[:, 2 * a.in_a]
    ey = X[:, 2 * a.in_b + 1] - X[:, 2 * a.in_a + 1]
    out.append(a.in_s * (wx * ey - wy * ex) / sqrt(ex * ex + ey * ey) / (rho * a.in_R) - 1)
    dx = X[:, 2 * a.sp_i] - X[:, 2 * a.sp_k]         # free springs are at rest at p -> 0
    dy = X[:, 2 * a.sp_i + 1] - X[:, 2 * a.sp_k + 1]
    out.append(sqrt(dx * dx + dy * dy) / a.sp_L - 1)
    return np.concatenate(out, axis=1)


def jamming_point_contacts(cell: Cell, net: ContactNetwork | None = None, dps: int = 50):
    """phi_J from the contact equations |d_c| = rho sigma_c (plus gauge), Gauss-Newton in mpmath.

    Determined for isostatic and hyperstatic packings (N_c >= N_d); raises for hypostatic ones, whose
    contact equations leave the quartic directions free.
    """
    net = analyze(cell, with_hessian=False) if net is None else net
    if net.n_contacts < net.n_dof:
        raise EnumjamError("contact equations do not determine a hypostatic packing's jamming point")
    topo = topology(cell, net)
    with mp.workdps(dps):
        x0 = [mp.mpf(v) for v in cell.x]
        z0 = np.array([x0[i] for i in topo.unknown], dtype=object)
        g = topo.gauge.astype(object)
        u = list(z0) + [mp.mpf(1)]
        tol = mp.mpf(10) ** (-(dps - 8))
        xf = [float(v) for v in x0]
        gf = topo.gauge
        hist = []
        for _ in range(60):
            # iterative refinement: the residual in mpmath, the Jacobian in float64 (the contact equations
            # of an isostatic or hyperstatic packing are well conditioned), as `_newton_mixed`
            X = np.array(x0, dtype=object)[None, :].copy()
            X[0, topo.unknown] = np.array(u[:-1], dtype=object)
            r = _contact_residual(topo, X, np.array([u[-1]], dtype=object), _MP_SQRT)[0]
            if len(g):
                r = np.concatenate([r, g @ (np.array(u[:-1], dtype=object) - z0)])
            hist.append(max(abs(v) for v in r))
            if hist[-1] < tol or (len(hist) > 4 and not min(hist[-4:-1]) > hist[-1]):
                break
            _, J = _complex_step(topo, xf, [float(v) for v in u],
                                 lambda X, rho, sq: _contact_residual(topo, X, rho, sq), "float64")
            if len(gf):
                J = np.concatenate([J, np.concatenate([gf, np.zeros((len(gf), 1))], axis=1)])
            du = np.linalg.lstsq(J, -np.array([float(v) for v in r]), rcond=None)[0]
            u = [v + mp.mpf(float(du[k])) for k, v in enumerate(u)]
        if not hist[-1] < mp.mpf(10) ** (-(dps // 2)):
            raise EnumjamError(f"jamming point: the contact equations did not converge "
                               f"(residual {mp.nstr(hist[-1], 3)})")
        X = list(x0)
        for m, idx in enumerate(topo.unknown):
            X[idx] = u[m]
        return _phi(topo, X, u[-1], "mp")
