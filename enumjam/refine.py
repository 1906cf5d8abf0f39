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

from contextlib import nullcontext
from dataclasses import dataclass, field

import mpmath as mp
import numpy as np

from .cell import Cell
from .contacts import ContactNetwork, analyze, rigid_modes
from .errors import EnumjamError
from .potentials.law import dudr, force_over_r, overlap


@dataclass
class Topology:
    """The fixed contact network of a cell, as plain Python lists."""
    cell: Cell
    unknown: np.ndarray            # indices into x of the unknowns (free DOFs of non-rattler bodies)
    pp: list                       # (j, k, n1, n2): d = x_j - x_k + n1 a1 + n2 a2
    pb_int: list                   # (j, va, vb, sign): interior wall contact, sign of w x e
    pb_corner: list                # (j, v): corner contact with vertex block v
    gauge: np.ndarray              # (n_rigid, n_unknown)
    arrays: object = field(default=None, repr=False)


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
    topo = Topology(cell, np.flatnonzero(keep), pp, pb_int, pb_corner, Q.T.copy())
    topo.arrays = _arrays(topo)
    return topo


# ------------------------------------------------------------------ residual, generic batched code
@dataclass
class _Arrays:
    """The contact network as index arrays, for the batched residual."""
    pp_j: np.ndarray
    pp_k: np.ndarray
    pp_sx: np.ndarray          # lattice image shift of each pp contact
    pp_sy: np.ndarray
    pp_sig: np.ndarray
    pp_moving: np.ndarray      # False for self-image contacts (no force)
    co_j: np.ndarray
    co_v: np.ndarray
    co_R: np.ndarray
    in_j: np.ndarray
    in_a: np.ndarray
    in_b: np.ndarray
    in_s: np.ndarray
    in_R: np.ndarray
    sp_i: np.ndarray
    sp_k: np.ndarray
    sp_L: np.ndarray
    poly_a: np.ndarray         # shoelace edges (vertex blocks) of every cell
    poly_b: np.ndarray


def _arrays(topo: Topology) -> _Arrays:
    c = topo.cell
    L = c.lattice
    int64 = np.int64
    pp = np.array(topo.pp, dtype=int64).reshape(-1, 4)
    co = np.array(topo.pb_corner, dtype=int64).reshape(-1, 2)
    it = np.array(topo.pb_int, dtype=float).reshape(-1, 4)
    n = c.n
    pa = np.array([n + int(cv[i]) for cv in c.cell_verts for i in range(4)], dtype=int64)
    pb = np.array([n + int(cv[(i + 1) % 4]) for cv in c.cell_verts for i in range(4)], dtype=int64)
    return _Arrays(
        pp[:, 0], pp[:, 1], pp[:, 2] * L[0, 0] + pp[:, 3] * L[0, 1], pp[:, 2] * L[1, 0] + pp[:, 3] * L[1, 1],
        c.radii[pp[:, 0]] + c.radii[pp[:, 1]], pp[:, 0] != pp[:, 1],
        co[:, 0], co[:, 1], c.radii[co[:, 0]],
        it[:, 0].astype(int64), it[:, 1].astype(int64), it[:, 2].astype(int64), it[:, 3],
        c.radii[it[:, 0].astype(int64)],
        n + c.springs[:, 0].astype(int64), n + c.springs[:, 1].astype(int64), c.rest.astype(float), pa, pb)


def _scatter(F, idx, vals):
    np.add.at(F, (slice(None), idx), vals)


def _residual(topo: Topology, X, rho, p_target, sqrt):
    """Forces on the unknown DOFs and rho^2 p - p_target for a batch of states.

    X: (m, ndof) array, rho: (m,) array, of complex128 or of mpmath numbers (object arrays);
    returns (m, n_unknown + 1).  Every formula is the one of `enumjam.potentials` for a fixed
    contact list, each contact acting as a two-sided spring: the pair law is the one of
    `enumjam.potentials.law` (plain-Python helpers, so the same code runs in every dtype).
    """
    cell = topo.cell
    a = topo.arrays
    eps_pp, eps_pb, eps_bb = cell.eps_pp, cell.eps_pb, cell.eps_bb
    F = X * 0
    rho = rho[:, None]
    # disk-disk (with image shifts)
    dx = X[:, 2 * a.pp_j] - X[:, 2 * a.pp_k] + a.pp_sx
    dy = X[:, 2 * a.pp_j + 1] - X[:, 2 * a.pp_k + 1] + a.pp_sy
    r = sqrt(dx * dx + dy * dy)
    sig = rho * a.pp_sig
    fm = force_over_r(eps_pp, overlap(r, sig), sig, r)
    vir = (fm * r * r).sum(axis=1)
    mv = a.pp_moving
    for blk, sign in ((a.pp_j[mv], 1), (a.pp_k[mv], -1)):
        _scatter(F, 2 * blk, sign * (fm * dx)[:, mv])
        _scatter(F, 2 * blk + 1, sign * (fm * dy)[:, mv])
    # disk-corner (a central pair with the vertex)
    if len(a.co_j):
        dx = X[:, 2 * a.co_j] - X[:, 2 * a.co_v]
        dy = X[:, 2 * a.co_j + 1] - X[:, 2 * a.co_v + 1]
        r = sqrt(dx * dx + dy * dy)
        R = rho * a.co_R
        fm = force_over_r(eps_pb, overlap(r, R), R, r)
        vir = vir + (fm * r * r).sum(axis=1)
        for blk, sign in ((a.co_j, 1), (a.co_v, -1)):
            _scatter(F, 2 * blk, sign * fm * dx)
            _scatter(F, 2 * blk + 1, sign * fm * dy)
    # disk-wall interior: h = s (w x e) / |e|, forces -U'(h) grad h (see potentials/walls.py)
    if len(a.in_j):
        wx = X[:, 2 * a.in_j] - X[:, 2 * a.in_a]
        wy = X[:, 2 * a.in_j + 1] - X[:, 2 * a.in_a + 1]
        ex = X[:, 2 * a.in_b] - X[:, 2 * a.in_a]
        ey = X[:, 2 * a.in_b + 1] - X[:, 2 * a.in_a + 1]
        s = a.in_s
        c = wx * ey - wy * ex
        l2 = ex * ex + ey * ey
        ln = sqrt(l2)
        h = s * c / ln
        R = rho * a.in_R
        du = dudr(eps_pb, overlap(h, R), R)
        gwx, gwy = s * ey / ln, -s * ex / ln
        gex = s * (-wy / ln - c * ex / (l2 * ln))
        gey = s * (wx / ln - c * ey / (l2 * ln))
        vir = vir - (du * h).sum(axis=1)
        for blk, vx, vy in ((a.in_j, -du * gwx, -du * gwy), (a.in_a, du * (gwx + gex), du * (gwy + gey)),
                            (a.in_b, -du * gex, -du * gey)):
            _scatter(F, 2 * blk, vx)
            _scatter(F, 2 * blk + 1, vy)
    # wall springs (two-sided, rest lengths fixed in the radius-scaling picture)
    if len(a.sp_i):
        dx = X[:, 2 * a.sp_i] - X[:, 2 * a.sp_k]
        dy = X[:, 2 * a.sp_i + 1] - X[:, 2 * a.sp_k + 1]
        r = sqrt(dx * dx + dy * dy)
        fm = force_over_r(eps_bb, overlap(r, a.sp_L), a.sp_L, r)
        for blk, sign in ((a.sp_i, 1), (a.sp_k, -1)):
            _scatter(F, 2 * blk, sign * fm * dx)
            _scatter(F, 2 * blk + 1, sign * fm * dy)
    if cell.periodic:
        A = abs(float(np.linalg.det(cell.lattice)))
    else:
        xa, ya = X[:, 2 * a.poly_a], X[:, 2 * a.poly_a + 1]
        xb, yb = X[:, 2 * a.poly_b], X[:, 2 * a.poly_b + 1]
        A = ((xa * yb - xb * ya) / 2).sum(axis=1)
    p = rho[:, 0] * rho[:, 0] * vir / (2 * A)
    return np.concatenate([F[:, topo.unknown], (p - p_target)[:, None]], axis=1)


_MP_SQRT = np.frompyfunc(mp.sqrt, 1, 1)
_MP_REAL = np.frompyfunc(lambda z: z.real, 1, 1)
_MP_IMAG = np.frompyfunc(lambda z: z.imag, 1, 1)


def _kit(precision):
    """(sqrt, element constructor, real part, imaginary part, complex step h) of a precision."""
    if precision == "float64":
        return np.sqrt, complex, np.real, np.imag, 1e-30
    return _MP_SQRT, mp.mpc, _MP_REAL, _MP_IMAG, mp.mpf(10) ** (-mp.mp.dps - 5)


def _complex_step(topo, x0, u, residual, precision):
    """Residual r(u) and Jacobian dr/du by the complex step, all columns in one batch.

    ``residual(X, rho)`` takes a batch of full states (m, ndof) and size factors (m,).
    """
    sqrt, ctype, re, im, h = _kit(precision)
    nu = len(u)
    dtype = complex if precision == "float64" else object
    U = np.empty((nu + 1, nu), dtype=dtype)
    U[:] = np.array([ctype(v) for v in u], dtype=dtype)
    for k in range(nu):
        U[k + 1, k] = U[k + 1, k] + ctype(0, 1) * h
    X = np.empty((nu + 1, len(x0)), dtype=dtype)
    X[:] = np.array([ctype(v) for v in x0], dtype=dtype)
    X[:, topo.unknown] = U[:, :-1]
    R = residual(X, U[:, -1], sqrt)
    return re(R[0]), im(R[1:]).T / h


def _system(topo, x0, u, p_target, precision):
    """Residual vector r(u) and Jacobian (with the gauge rows), u = (unknowns..., rho)."""
    r, J = _complex_step(topo, x0, u, lambda X, rho, sq: _residual(topo, X, rho, p_target, sq), precision)
    z0 = np.array([x0[i] for i in topo.unknown], dtype=r.dtype)
    ug = np.array(u[:-1], dtype=r.dtype)
    g = topo.gauge.astype(r.dtype) if precision != "float64" else topo.gauge
    rg = g @ (ug - z0) if len(g) else np.zeros(0, dtype=r.dtype)
    Jg = np.concatenate([g, np.zeros((len(g), 1), dtype=g.dtype)], axis=1) if len(g) else np.zeros((0, len(u)))
    return list(np.concatenate([r, rg])), np.concatenate([J, Jg.astype(J.dtype)], axis=0)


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
    converged: bool = True      # final residual below the precision's tolerance (see `newton`)
    network_ok: bool = True     # the refined state has exactly the contact network that was held fixed

    @property
    def max_force(self):
        return self.residuals[-1]


def _phi(topo, x, rho, precision):
    cell = topo.cell
    if precision == "float64":
        disks = float(np.pi * np.sum((rho * cell.radii) ** 2))
    else:
        disks = mp.pi * sum((rho * mp.mpf(r)) ** 2 for r in cell.radii)
    if cell.periodic and precision != "float64":      # exact area of the float64 lattice, not a rounded det
        (a, b), (c, d) = [[mp.mpf(float(v)) for v in row] for row in cell.lattice]
        A = abs(a * d - b * c)
    elif cell.periodic:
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


def _residual_norm(topo, x0, u, p_target, precision):
    """Euclidean norm of the force and pressure residuals at u (no Jacobian): what Gauss-Newton
    decreases, so the backtracking test."""
    if precision == "float64":
        X = np.array(x0, dtype=float)[None, :].copy()
        X[0, topo.unknown] = np.array(u[:-1], dtype=float)
        R = _residual(topo, X, np.array([float(u[-1])]), p_target, np.sqrt)
        return float(np.sqrt((R[0] ** 2).sum()))
    X = np.array(x0, dtype=object)[None, :].copy()
    X[0, topo.unknown] = np.array(u[:-1], dtype=object)
    R = _residual(topo, X, np.array([u[-1]], dtype=object), p_target, _MP_SQRT)
    return mp.sqrt(sum(v * v for v in R[0]))


def _mixed_residual(topo, x0, u, p_target):
    """The mpmath residual vector (force, pressure and gauge rows) at u, real arithmetic only."""
    X = np.array(x0, dtype=object)[None, :].copy()
    X[0, topo.unknown] = np.array(u[:-1], dtype=object)
    r = list(_residual(topo, X, np.array([u[-1]], dtype=object), p_target, _MP_SQRT)[0])
    if len(topo.gauge):
        z0 = np.array([x0[i] for i in topo.unknown], dtype=object)
        r += list(topo.gauge.astype(object) @ (np.array(u[:-1], dtype=object) - z0))
    return r


def _float_jacobian(topo, x0, u, p_target):
    """The Jacobian of `_system` in float64 (complex step) at float(u)."""
    return _system(topo, [float(v) for v in x0], [float(v) for v in u], float(p_target), "float64")[1]


def newton(topo: Topology, p_target, precision="float64", dps=50, x_start=None, rho_start=1.0,
           max_iter=200, tol=None, mixed=False):
    """Gauss-Newton with backtracking on the fixed-network equations.

    Returns (x, rho, residual history, converged).  A step is halved (up to 12 times) until the
    residual decreases: along a quartic mode the full step can overshoot, and where the cubic term
    dominates (a state far out along a quartic mode, e.g. from FIRE at low p) convergence is only
    linear, so the floor test applies only below the converged tolerance.  Iteration stops at ``tol``,
    at the floor of the working precision, or after three steps without progress.  ``converged`` means
    the final residual is below max(tol, 1e-6 p, `float64_floor`) in float64 and max(tol, 10^(-dps/2) p)
    in mpmath.  When the damped iteration ends without converging, undamped (full) Newton steps are
    tried from the same start and the better of the two kept: backtracking can crawl along a curved
    valley that full steps leave for one step before converging quadratically.
    mpmath work runs at ``dps`` digits inside ``mp.workdps``: the global precision is left as it was.
    """
    with mp.workdps(dps) if precision != "float64" else nullcontext():
        return _newton(topo, p_target, precision, dps, x_start, rho_start, max_iter, tol, mixed)


def float64_floor(cell: Cell) -> float:
    """The residual float64 can resolve for ``cell``: REFINE_FLOOR x U_ROUND k_max max|x|, the force
    noise of one interaction (`enumjam.criterion`: a coordinate of size |x| is known to U_ROUND |x|,
    through the stiffest interaction k_max) times a few terms summed per component.  It matters for
    stiff walls (eps_pb, eps_bb >> 1: 2e-12 at eps_pb = 100 in the paper protocol's frame, |x| ~ 50),
    where the old absolute acceptance max(5e-14, 1e-6 p_t) sat below the floor and refused every
    jam; at the defaults (k_max = 4) it is 2e-13, next to the 1e-13 of 1e-6 p_t."""
    from .criterion import floor_coefficient
    x = np.abs(cell.x)
    X = max(float(x.max()) if len(x) else 0.0, float(np.abs(cell.lattice).max()))
    return REFINE_FLOOR * floor_coefficient(cell) * X


REFINE_FLOOR = 10.0


def _newton(topo, p_target, precision, dps, x_start, rho_start, max_iter, tol, mixed=False):
    x0 = list(topo.cell.x) if x_start is None else list(x_start)
    if precision != "float64":
        x0 = [mp.mpf(v) for v in x0]
        p_target = mp.mpf(p_target)
        rho = mp.mpf(rho_start)
        tol = mp.mpf(10) ** (-(dps - 8)) if tol is None else tol
        ok_tol = max(tol, mp.mpf(10) ** (-(dps // 2)) * p_target)
    else:
        rho = float(rho_start)
        tol = 5e-14 if tol is None else tol
        ok_tol = max(tol, 1e-6 * p_target, float64_floor(topo.cell))
    u = [x0[i] for i in topo.unknown] + [rho]
    if mixed and precision != "float64":
        return _newton_mixed(topo, x0, u, p_target, tol, ok_tol, max_iter)
    out = _newton_loop(topo, x0, u, p_target, precision, max_iter, tol, ok_tol, True)
    if out[3]:
        return out
    # Backtracking that demands a smaller residual at every step can crawl along a curved valley
    # (hypostatic flw cells at stiff walls: 5e-10 -> 4e-10 in 200 steps) where full Newton steps
    # leave it for one step and then converge quadratically: retry undamped, keep the better
    undamped = _newton_loop(topo, x0, list(u), p_target, precision, max_iter, tol, ok_tol, False)
    return undamped if undamped[2][-1] < out[2][-1] else out


def _newton_loop(topo, x0, u, p_target, precision, max_iter, tol, ok_tol, damped):
    """The Gauss-Newton iteration of `newton`; ``damped``: halve a step (up to 12 times) until the
    residual norm decreases; undamped: full steps, and the best iterate is returned."""
    hist = []
    best = (float("inf"), u)
    for _ in range(max_iter):
        r, J = _system(topo, x0, u, p_target, precision)
        nres = len(r) - len(topo.gauge)
        hist.append(max(abs(v) for v in r[:nres]))
        if not damped and hist[-1] < best[0]:
            best = (hist[-1], u)
        norm = _residual_norm(topo, x0, u, p_target, precision) if damped else None
        if hist[-1] < tol:
            break
        if len(hist) > 2 and hist[-1] >= 0.5 * hist[-2] and hist[-1] < ok_tol:
            break          # no longer converging: at the floor of the working precision
        if len(hist) > 4 and not min(hist[-4:-1]) > hist[-1]:
            break          # three steps without progress: stalled
        if precision == "float64":
            du = list(np.linalg.lstsq(J.astype(float), -np.array(r, dtype=float), rcond=None)[0])
        else:
            Jm = mp.matrix(J.tolist())
            sol = mp.lu_solve(Jm.T * Jm, -(Jm.T * mp.matrix(r)))
            du = [sol[k] for k in range(len(u))]
        step = 1.0 if precision == "float64" else mp.mpf(1)
        for _ in range(12):
            trial = [a + step * b for a, b in zip(u, du)]
            if not damped or _residual_norm(topo, x0, trial, p_target, precision) < norm:
                break
            step = step / 2
        u = trial
    if not damped and best[0] < hist[-1]:
        u = best[1]
        hist.append(best[0])
    x = list(x0)
    for m, idx in enumerate(topo.unknown):
        x[idx] = u[m]
    return x, u[-1], hist, bool(hist[-1] < ok_tol)


def _newton_mixed(topo, x0, u, p_target, tol, ok_tol, max_iter):
    """Newton by iterative refinement: the residual in mpmath, the Jacobian and the solve in float64.
    Each step gains ~16 - log10(cond J) digits (quadratic convergence is not needed when the float64
    Jacobian is accurate to 1e-16 relative), at one real mpmath residual evaluation per step instead
    of one complex evaluation per unknown.  For well-conditioned systems only (the refinement at p_t,
    the contact equations); the continuation to p -> 0 of a hypostatic packing (cond ~ 1/p) keeps
    the mpmath Jacobian."""
    hist = []
    for _ in range(max_iter):
        r = _mixed_residual(topo, x0, u, p_target)
        nres = len(r) - len(topo.gauge)
        hist.append(max(abs(v) for v in r[:nres]))
        if hist[-1] < tol:
            break
        if len(hist) > 4 and not min(hist[-4:-1]) > hist[-1]:
            break          # stalled (too ill-conditioned for a float64 Jacobian)
        J = _float_jacobian(topo, x0, u, p_target)
        du = np.linalg.lstsq(J, -np.array([float(v) for v in r]), rcond=None)[0]
        u = [a + mp.mpf(float(b)) for a, b in zip(u, du)]
    x = list(x0)
    for m, idx in enumerate(topo.unknown):
        x[idx] = u[m]
    return x, u[-1], hist, bool(hist[-1] < ok_tol)


def _canonical_cell(topo: Topology, x, rho) -> Cell:
    """Divide every length by rho (radii back to canonical) and return a float64 Cell."""
    c = topo.cell.copy()
    xf = np.array([float(v / rho) for v in x])
    c.set_x(xf)
    c.lattice = c.lattice / float(rho)
    c.rest = c.rest / float(rho)
    return c


def refine(cell: Cell, p_target: float = 1e-7, precision: str = "float64", dps: int = 50,
           net: ContactNetwork | None = None, mixed: bool = False) -> Refined:
    """Refine a relaxed cell (e.g. from FIRE) to force balance at exactly ``p_target``; ``mixed``: an
    mpmath refinement with the float64 Jacobian (`_newton_mixed`)."""
    if not p_target > 0:
        raise EnumjamError(f"refinement needs a positive target pressure, got {p_target}")
    topo = topology(cell, net)
    with mp.workdps(dps) if precision != "float64" else nullcontext():
        x, rho, hist, ok = newton(topo, p_target, precision, dps, mixed=mixed)
        xc = [v / rho for v in x]
        lat = [v / rho for v in np.asarray(cell.lattice, dtype=object).ravel()] if cell.periodic else []
        rest = [v / rho for v in np.asarray(cell.rest, dtype=object)]
        out = Refined(_canonical_cell(topo, x, rho), rho, xc, hist, _phi(topo, x, rho, precision),
                      p_target, precision, lat, rest, ok)
    before = analyze(cell, with_hessian=False) if net is None else net
    # rattlers are not part of the refined network: let them move off any residual-level overlap
    # that the refinement (which moves and rescales their neighbours) made into load
    if before.rattlers:
        centred, shift = relaxed_rattlers_centred(out.cell, before.rattlers)
        out.x = list(out.x)
        for j in before.rattlers:       # exact: an integer shift of a float64 in mpmath (or float64 back)
            for a in (0, 1):
                v = centred.pos[j, a]
                out.x[2 * j + a] = mp.mpf(v) + int(shift[a]) if precision != "float64" else v + shift[a]
        out.cell = _with_rattlers_from(out.cell, centred, shift, before.rattlers)
    # every held contact must still overlap and no other pair may: otherwise the fixed-network
    # solution is not a state of the real (one-sided) potential
    after = analyze(out.cell, with_hessian=False)
    out.network_ok = sorted(map(str, after.edges())) == sorted(map(str, before.edges())) and \
        after.rattlers == before.rattlers
    return out


def relax_rattlers(cell: Cell, rattlers) -> Cell:
    """A copy of ``cell`` with every rattler relaxed by FIRE, all other bodies held, until its force
    vanishes exactly (it then overlaps nothing).  A rattler resting on a neighbour at the residual
    level (~1e-13 overlap) would otherwise carry load once the refinement has moved and resized the
    neighbours (`contacts.analyze` would call it a loaded rattler).  The relaxation runs in a frame
    translated to the origin (`relaxed_rattlers_centred`)."""
    centred, shift = relaxed_rattlers_centred(cell, rattlers)
    return _with_rattlers_from(cell, centred, shift, rattlers)


def relaxed_rattlers_centred(cell: Cell, rattlers) -> tuple:
    """(a copy of ``cell`` translated by -shift with its rattlers relaxed, shift): the integer shift
    that brings the bodies' mean to within 1/2 of the origin.

    Why a frame at the origin: a coordinate of magnitude |x| moves in steps of one ulp, 2.2e-16 |x|.
    The discovery sampler's cells sit at |x| ~ 80, where an ulp (1.4e-14) is as large as the
    residual-level overlaps (~1e-14 .. 1e-13) a rattler has to leave; there FIRE's steps round away
    and the rattler stays pressed on its neighbour (found on fxw N = 10 cells: a force ~4e-14 left
    on the neighbour, ~40 times the float64 noise of the stored cell).  Near the origin the ulp is
    ~4e-16.  The shift along an axis is the rounded mean of the bodies' coordinates, taken only when
    every coordinate x is at least as far from the origin as from it (|x - shift| <= |x|; else 0):
    x - shift is then a multiple of ulp(x) no larger than |x|, a float64, so the translation is exact
    and the way back is too in mpmath (in float64 it rounds to the original frame's ulp)."""
    from .fire import FireParams, minimize

    c = cell.copy()
    bodies = np.concatenate([c.pos, c.verts]) if c.nv else c.pos
    shift = np.zeros(2)
    if len(bodies):
        for a in (0, 1):
            t = float(np.round(bodies[:, a].mean()))
            if np.all(np.abs(bodies[:, a] - t) <= np.abs(bodies[:, a])):
                shift[a] = t
    c.translate(-shift)
    if len(rattlers):
        c.free[:] = False
        for j in rattlers:
            c.free[2 * j: 2 * j + 2] = True
        minimize(c, FireParams(ftol=1e-300))    # a rattler's force is exactly zero once it touches nothing
        c.free[:] = cell.free
    return c, shift


def _with_rattlers_from(cell: Cell, centred: Cell, shift, rattlers) -> Cell:
    """A copy of ``cell`` whose rattlers sit where they are in ``centred`` (the frame shifted by -shift)."""
    c = cell.copy()
    for j in rattlers:
        c.pos[j] = centred.pos[j] + shift
    return c


def phi_j_float(cell: Cell, p_target: float = 1e-7, net: ContactNetwork | None = None) -> float:
    """phi_J in float64 by Richardson extrapolation of phi(p) from p_t and p_t/2."""
    topo = topology(cell, net)
    x1, r1, _, _ = newton(topo, p_target)
    x2, r2, _, _ = newton(topo, p_target / 2, x_start=x1, rho_start=r1)
    return 2 * _phi(topo, x2, r2, "float64") - _phi(topo, x1, r1, "float64")


def __getattr__(name):
    """The jamming point (p -> 0) lives in `enumjam.onset`; its names resolve here for existing callers
    (lazily: onset imports this module)."""
    if name in ("jamming_point", "jamming_point_contacts"):
        from . import onset
        return getattr(onset, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
