"""Newton refinement of a jammed cell with its contact network held fixed, in float64 and mpmath.

Unknowns: the free DOFs of the non-rattler bodies and a disk-size factor rho (every radius R -> rho R;
box, clamped vertices and spring rest lengths stay, so the potentials' scale invariance makes this the
paper's compression variable).  Equations, for the fixed contact list (each contact treated as the
two-sided spring it is while it exists):

    F_i(x, rho) = -dU/dx_i = 0              (force balance of every free DOF)
    rho^2 p_rho(x, rho) = p_target           (p_rho: granular virial pressure at radii rho R; rho^2
                                              converts it to units of the canonical small diameter)
    t_k . (x - x_0) = 0                      (one gauge condition per rigid-body zero mode t_k)

The system is overdetermined by the rigid modes but consistent, so Gauss-Newton (least squares) converges
quadratically.  The Jacobian is taken by the complex step, J_ik = Im r_i(u + i h e_k) / h, which is exact
to working precision (no subtractive cancellation), with the same scalar code evaluated in complex128 and
in mpmath's mpc.  After convergence every length is divided by rho, so that the radii are canonical again.

The jamming point (p -> 0, every contact exactly touching) is reached by continuation in p down to
p_J = 10^-(dps - 10) in mpmath: phi(p) = phi_J + O(p), so phi(p_J) is phi_J to ~dps - 10 digits.  In
float64 phi_J = 2 phi(p_t/2) - phi(p_t) (Richardson, error O(p_t^2)).  For isostatic and hyperstatic
packings the contact equations |d_c| = sigma_c determine the jamming point directly
(`jamming_point_contacts`), an independent cross-check.
"""
from __future__ import annotations

import cmath
from dataclasses import dataclass, field

import mpmath as mp
import numpy as np

from .cell import Cell
from .contacts import ContactNetwork, analyze, rigid_modes
from .errors import EnumjamError


@dataclass
class Topology:
    """The fixed contact network of a cell, as plain Python lists."""
    cell: Cell
    unknown: np.ndarray            # indices into x of the unknowns (free DOFs of non-rattler bodies)
    pp: list                       # (j, k, n1, n2): d = x_j - x_k + n1 a1 + n2 a2
    pb_int: list                   # (j, va, vb, sign): interior wall contact, sign of w x e
    pb_corner: list                # (j, v): corner contact with vertex block v
    gauge: np.ndarray              # (n_rigid, n_unknown)
    forces_on: np.ndarray = field(default=None)  # which DOFs' forces are equations (== unknown)


def topology(cell: Cell, net: ContactNetwork | None = None) -> Topology:
    net = analyze(cell, with_hessian=False) if net is None else net
    n = cell.n
    keep = cell.free.copy()
    for j in net.rattlers:
        keep[2 * j: 2 * j + 2] = False
    pp = [(j, k, n1, n2) for j, k, n1, n2, _ in net.pp]
    pb_int, pb_corner = [], []
    x = cell.x
    for j, wall, kind, _ in net.pb:
        c, i = divmod(wall, 4)
        va = n + int(cell.cell_verts[c, i])
        vb = n + int(cell.cell_verts[c, (i + 1) % 4])
        if kind == 0:
            w = x[2 * j: 2 * j + 2] - x[2 * va: 2 * va + 2]
            e = x[2 * vb: 2 * vb + 2] - x[2 * va: 2 * va + 2]
            pb_int.append((j, va, vb, 1.0 if w[0] * e[1] - w[1] * e[0] >= 0 else -1.0))
        else:
            pb_corner.append((j, va if kind == 1 else vb))
    Q = rigid_modes(cell, keep)
    return Topology(cell, np.flatnonzero(keep), pp, pb_int, pb_corner, Q.T.copy(), np.flatnonzero(keep))


# ------------------------------------------------------------------ residual, generic scalar code
def _residual(topo: Topology, X: list, rho, p_target, sqrt):
    """Forces on the unknown DOFs and rho^2 p - p_target, for scalars of any numeric type."""
    cell = topo.cell
    zero = X[0] * 0
    F = [zero] * len(X)
    eps_pp, eps_pb, eps_bb = cell.eps_pp, cell.eps_pb, cell.eps_bb
    L = cell.lattice
    vir = zero
    for j, k, n1, n2 in topo.pp:
        dx = X[2 * j] - X[2 * k] + (n1 * L[0, 0] + n2 * L[0, 1])
        dy = X[2 * j + 1] - X[2 * k + 1] + (n1 * L[1, 0] + n2 * L[1, 1])
        sig = rho * (cell.radii[j] + cell.radii[k])
        r = sqrt(dx * dx + dy * dy)
        fm = eps_pp * (1 - r / sig) / (sig * r)
        vir = vir + fm * r * r
        if j != k:
            F[2 * j] += fm * dx
            F[2 * j + 1] += fm * dy
            F[2 * k] -= fm * dx
            F[2 * k + 1] -= fm * dy
    for j, v in topo.pb_corner:
        dx = X[2 * j] - X[2 * v]
        dy = X[2 * j + 1] - X[2 * v + 1]
        R = rho * cell.radii[j]
        r = sqrt(dx * dx + dy * dy)
        fm = eps_pb * (1 - r / R) / (R * r)
        vir = vir + fm * r * r
        F[2 * j] += fm * dx
        F[2 * j + 1] += fm * dy
        F[2 * v] -= fm * dx
        F[2 * v + 1] -= fm * dy
    for j, va, vb, s in topo.pb_int:
        wx, wy = X[2 * j] - X[2 * va], X[2 * j + 1] - X[2 * va + 1]
        ex, ey = X[2 * vb] - X[2 * va], X[2 * vb + 1] - X[2 * va + 1]
        c = wx * ey - wy * ex
        l2 = ex * ex + ey * ey
        l = sqrt(l2)
        h = s * c / l
        R = rho * cell.radii[j]
        du = -eps_pb / R * (1 - h / R)            # dU/dh
        gwx, gwy = s * ey / l, -s * ex / l          # dh/dw
        gex = s * (-wy / l - c * ex / (l2 * l))     # dh/de
        gey = s * (wx / l - c * ey / (l2 * l))
        vir = vir - du * h                          # f.(p - q) = -U'(h) h
        F[2 * j] -= du * gwx
        F[2 * j + 1] -= du * gwy
        F[2 * va] += du * (gwx + gex)
        F[2 * va + 1] += du * (gwy + gey)
        F[2 * vb] -= du * gex
        F[2 * vb + 1] -= du * gey
    n = cell.n
    for s_idx in range(len(cell.springs)):
        i = n + int(cell.springs[s_idx, 0])
        k = n + int(cell.springs[s_idx, 1])
        dx = X[2 * i] - X[2 * k]
        dy = X[2 * i + 1] - X[2 * k + 1]
        r = sqrt(dx * dx + dy * dy)
        L0 = cell.rest[s_idx]
        fm = eps_bb * (1 - r / L0) / (L0 * r)
        F[2 * i] += fm * dx
        F[2 * i + 1] += fm * dy
        F[2 * k] -= fm * dx
        F[2 * k + 1] -= fm * dy
    if cell.periodic:
        A = abs(float(np.linalg.det(L)))
    else:
        A = zero
        for cv in cell.cell_verts:
            for i in range(4):
                a, b = n + int(cv[i]), n + int(cv[(i + 1) % 4])
                A = A + (X[2 * a] * X[2 * b + 1] - X[2 * b] * X[2 * a + 1]) / 2
    p = rho * rho * vir / (2 * A)
    return [F[i] for i in topo.forces_on] + [p - p_target]


def _full_state(topo, x0, u, ctype):
    X = [ctype(v) for v in x0]
    for m, idx in enumerate(topo.unknown):
        X[idx] = u[m]
    return X


def _system(topo, x0, u, p_target, precision):
    """Residual vector r(u) and its complex-step Jacobian, u = (unknowns..., rho)."""
    nu = len(u)
    if precision == "float64":
        sqrt, ctype, h = cmath.sqrt, complex, 1e-30
    else:
        sqrt, ctype, h = mp.sqrt, mp.mpc, mp.mpf(10) ** (-mp.mp.dps - 5)
    uc = [ctype(v) for v in u]

    def res(vec):
        X = _full_state(topo, x0, vec[:-1], ctype)
        return _residual(topo, X, vec[-1], p_target, sqrt)

    r0 = res(uc)
    cols = []
    for k in range(nu):
        v = list(uc)
        v[k] = v[k] + ctype(0, 1) * h
        cols.append([ri.imag / h for ri in res(v)])
    r = [ri.real for ri in r0]
    # gauge rows: t_k . (z - z0) = 0
    z0 = [x0[i] for i in topo.unknown]
    for t in topo.gauge:
        r.append(sum(tk * (u[m] - z0[m]) for m, tk in enumerate(t)))
        for k in range(nu):
            cols[k].append(t[k] if k < len(t) else 0.0)
    return r, cols


@dataclass
class Refined:
    cell: Cell                  # float64 cell at the target pressure, canonical radii
    rho: object                 # size factor found (float or mpf)
    x: list                     # refined DOFs (float or mpf), canonical units
    residuals: list             # max |r| per Newton iteration (force + pressure equations)
    phi: object                 # packing fraction at the target pressure
    p_target: float
    precision: str
    lattice: list = None        # canonical lattice entries (row-major; pbc), same precision as x
    rest: list = None           # canonical spring rest lengths (flw)

    @property
    def max_force(self):
        return self.residuals[-1]


def _phi(topo, x, rho, precision):
    cell = topo.cell
    if precision == "float64":
        disks = float(np.pi * np.sum((rho * cell.radii) ** 2))
    else:
        disks = mp.pi * sum((rho * mp.mpf(r)) ** 2 for r in cell.radii)
    if cell.periodic:
        A = abs(float(np.linalg.det(cell.lattice)))
    else:
        n = cell.n
        A = 0
        for cv in cell.cell_verts:
            s = 0
            for i in range(4):
                a, b = n + int(cv[i]), n + int(cv[(i + 1) % 4])
                s = s + x[2 * a] * x[2 * b + 1] - x[2 * b] * x[2 * a + 1]
            A = A + abs(s) / 2
    return disks / A


def newton(topo: Topology, p_target, precision="float64", dps=50, x_start=None, rho_start=1.0,
           max_iter=60, tol=None):
    """Gauss-Newton on the fixed-network equations; returns (x, rho, residual history)."""
    x0 = list(topo.cell.x) if x_start is None else list(x_start)
    if precision != "float64":
        mp.mp.dps = dps
        x0 = [mp.mpf(v) for v in x0]
        p_target = mp.mpf(p_target)
        rho = mp.mpf(rho_start)
        tol = mp.mpf(10) ** (-(dps - 8)) if tol is None else tol
    else:
        rho = float(rho_start)
        tol = 5e-14 if tol is None else tol
    u = [x0[i] for i in topo.unknown] + [rho]
    hist = []
    for _ in range(max_iter):
        r, cols = _system(topo, x0, u, p_target, precision)
        nres = len(r) - len(topo.gauge)
        hist.append(max(abs(v) for v in r[:nres]))
        if hist[-1] < tol:
            break
        if len(hist) > 2 and hist[-1] >= 0.5 * hist[-2]:
            break          # no longer converging: at the floor of the working precision
        if precision == "float64":
            J = np.array(cols).T
            du = np.linalg.lstsq(J, -np.array(r), rcond=None)[0]
            u = [a + b for a, b in zip(u, du)]
        else:
            J = mp.matrix(cols).T
            rv = mp.matrix(r)
            JT = J.T
            du = mp.lu_solve(JT * J, -(JT * rv))
            u = [a + du[k] for k, a in enumerate(u)]
    x = list(x0)
    for m, idx in enumerate(topo.unknown):
        x[idx] = u[m]
    return x, u[-1], hist


def _canonical_cell(topo: Topology, x, rho) -> Cell:
    """Divide every length by rho (radii back to canonical) and return a float64 Cell."""
    c = topo.cell.copy()
    xf = np.array([float(v / rho) for v in x])
    c.set_x(xf)
    c.lattice = c.lattice / float(rho)
    c.rest = c.rest / float(rho)
    return c


def refine(cell: Cell, p_target: float = 1e-7, precision: str = "float64", dps: int = 50,
           net: ContactNetwork | None = None) -> Refined:
    """Refine a relaxed cell (e.g. from FIRE) to force balance at exactly ``p_target``."""
    if not p_target > 0:
        raise EnumjamError(f"refinement needs a positive target pressure, got {p_target}")
    topo = topology(cell, net)
    x, rho, hist = newton(topo, p_target, precision, dps)
    xc = [v / rho for v in x]
    lat = [v / rho for v in np.asarray(cell.lattice, dtype=object).ravel()] if cell.periodic else []
    rest = [v / rho for v in np.asarray(cell.rest, dtype=object)]
    return Refined(_canonical_cell(topo, x, rho), rho, xc, hist, _phi(topo, x, rho, precision),
                   p_target, precision, lat, rest)


def jamming_point(cell: Cell, dps: int = 50, net: ContactNetwork | None = None,
                  p_start: float = 1e-7, factor: float = 1e-6):
    """phi_J in mpmath at working precision ``dps``.

    Isostatic and hyperstatic packings: the contact equations (`jamming_point_contacts`).
    Hypostatic packings (quartic modes leave the contact equations underdetermined): continuation of
    the force-balance solution from p_start down to p_J = 10^-(dps - 10) by factors ``factor``, with
    40 guard digits; phi(p) = phi_J + O(p), so phi(p_J) is phi_J to ~dps - 10 digits.
    """
    net = analyze(cell, with_hessian=False) if net is None else net
    if net.n_contacts >= net.n_dof:
        return jamming_point_contacts(cell, net, dps)
    # Along a quartic mode the force is ~ k u + c u^3 with k ~ p, so a force residual eps fixes u only to
    # eps / k: work with 40 guard digits so that eps / k stays far below 10^-dps at p_J.
    work = dps + 40
    topo = topology(cell, net)
    mp.mp.dps = work
    p_final = mp.mpf(10) ** (-(dps - 10))
    p = mp.mpf(p_start)
    x, rho = None, 1.0
    while True:
        x, rho, hist = newton(topo, p, "mp", work, x_start=x, rho_start=rho)
        if p <= p_final:
            break
        p = max(p * factor, p_final)
    phi = _phi(topo, x, rho, "mp")
    mp.mp.dps = dps
    return +phi


def phi_j_float(cell: Cell, p_target: float = 1e-7, net: ContactNetwork | None = None) -> float:
    """phi_J in float64 by Richardson extrapolation of phi(p) from p_t and p_t/2."""
    topo = topology(cell, net)
    x1, r1, _ = newton(topo, p_target)
    x2, r2, _ = newton(topo, p_target / 2, x_start=x1, rho_start=r1)
    return 2 * _phi(topo, x2, r2, "float64") - _phi(topo, x1, r1, "float64")


def jamming_point_contacts(cell: Cell, net: ContactNetwork | None = None, dps: int = 50):
    """phi_J from the contact equations |d_c| = rho sigma_c (plus gauge), Gauss-Newton in mpmath.

    Determined for isostatic and hyperstatic packings (N_c >= N_d); raises for hypostatic ones, whose
    contact equations leave the quartic directions free.
    """
    net = analyze(cell, with_hessian=False) if net is None else net
    if net.n_contacts < net.n_dof:
        raise EnumjamError("contact equations do not determine a hypostatic packing's jamming point")
    topo = topology(cell, net)
    mp.mp.dps = dps
    x0 = [mp.mpf(v) for v in cell.x]
    c = topo.cell
    n = c.n
    L = c.lattice

    def res(u, ctype, sqrt):
        X = _full_state(topo, x0, u[:-1], ctype)
        rho = u[-1]
        out = []
        for j, k, n1, n2 in topo.pp:
            dx = X[2 * j] - X[2 * k] + (n1 * L[0, 0] + n2 * L[0, 1])
            dy = X[2 * j + 1] - X[2 * k + 1] + (n1 * L[1, 0] + n2 * L[1, 1])
            out.append(sqrt(dx * dx + dy * dy) / (rho * (c.radii[j] + c.radii[k])) - 1)
        for j, v in topo.pb_corner:
            dx, dy = X[2 * j] - X[2 * v], X[2 * j + 1] - X[2 * v + 1]
            out.append(sqrt(dx * dx + dy * dy) / (rho * c.radii[j]) - 1)
        for j, va, vb, s in topo.pb_int:
            wx, wy = X[2 * j] - X[2 * va], X[2 * j + 1] - X[2 * va + 1]
            ex, ey = X[2 * vb] - X[2 * va], X[2 * vb + 1] - X[2 * va + 1]
            out.append(s * (wx * ey - wy * ex) / sqrt(ex * ex + ey * ey) / (rho * c.radii[j]) - 1)
        for s_idx in range(len(c.springs)):       # free springs stay at rest at p -> 0
            i, k = n + int(c.springs[s_idx, 0]), n + int(c.springs[s_idx, 1])
            dx, dy = X[2 * i] - X[2 * k], X[2 * i + 1] - X[2 * k + 1]
            out.append(sqrt(dx * dx + dy * dy) / c.rest[s_idx] - 1)
        return out

    u = [x0[i] for i in topo.unknown] + [mp.mpf(1)]
    z0 = [x0[i] for i in topo.unknown]
    h = mp.mpf(10) ** (-dps - 5)
    for _ in range(60):
        r = res([mp.mpc(v) for v in u], mp.mpc, mp.sqrt)
        cols = []
        for k in range(len(u)):
            v = [mp.mpc(a) for a in u]
            v[k] += mp.mpc(0, 1) * h
            cols.append([ri.imag / h for ri in res(v, mp.mpc, mp.sqrt)])
        r = [ri.real for ri in r]
        for t in topo.gauge:
            r.append(sum(tk * (u[m] - z0[m]) for m, tk in enumerate(t)))
            for k in range(len(u)):
                cols[k].append(t[k] if k < len(t) else 0)
        if max(abs(v) for v in r) < mp.mpf(10) ** (-(dps - 8)):
            break
        J = mp.matrix(cols).T
        du = mp.lu_solve(J.T * J, -(J.T * mp.matrix(r)))
        u = [a + du[k] for k, a in enumerate(u)]
    X = _full_state(topo, x0, u[:-1], mp.mpf)
    return _phi(topo, X, u[-1], "mp")
