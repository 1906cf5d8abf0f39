"""Isotropic compression along the geometrical family and G(theta, p) (paper Methods, Results;
docs/model.md protocol 2).

From the packing at jamming onset, every vertex is clamped and the cell is compressed affinely
(disks and vertices) with disk-only FIRE to granular pressures log-spaced from 1e-7 to 1e-2
(`enumjam.protocols.compress_to`), each state Newton-polished.  The flw rest lengths L0 above onset
follow the reading ``rest`` (docs/model.md, protocol 2):

* ``fixed`` (default): L0 keeps its onset value; the clamped springs are compressed with the cell and
  carry stress.  G(p) and lambda are fitted against the total pressure p_tot = tr(Sigma_pp + Sigma_pb
  + Sigma_bb) / 2 (``pressure_kind`` = ``total``), the granular one is reported beside it.
* ``scaled``: L0 shrinks with the compression, L0 -> s L0, as in protocol 1; the fit uses the granular
  pressure (``pressure_kind`` = ``granular``).

With every vertex clamped no spring acts on a free degree of freedom, so both readings put the disks
at exactly the same places (the FIRE parameters are fixed once from the onset cell); they differ only
in the spring stress and the spring terms of G.  Cells without springs (pbc, fxw) fit against the
granular pressure, which is then the total one.  The contact network (pp image pairs,
pb pairs and the rattlers) at each pressure is compared with the one at onset: a change is a
rearrangement, reported and left out of every fit.  A state that is not a minimum (the Hessian with
rattlers and rigid modes removed has an eigenvalue <= 1e-12: FIRE stopped on a saddle) is reported
under ``unstable`` and left out as well.  Then, per angle,

    G_c(theta, p) = G_c0(theta) + lambda_c(theta) p                     (paper, Sec. III B)
    lambda_c(theta) = lambda_a sin(4 (theta - theta_0)) + lambda_dc      (fitted in sin 4t, cos 4t, 1)
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .. import potentials as P
from ..cell import Cell
from ..contacts import analyze
from ..errors import EnumjamError
from ..fire import FireParams, params_for
from ..validate import range_values
from .elastic import elastic, mechanics_cell, newton_polish, relax
from .shear import linear_fit, shear_modulus
from .solve import SPARSE_DOFS


def theta_grid(steps: int) -> np.ndarray:
    """theta_j = j pi / (2 K), j = 0..K-1 (the ``--theta-steps K`` of the CLI)."""
    if int(steps) != steps or steps < 1:
        raise EnumjamError(f"--theta-steps must be a positive integer, got {steps}")
    return np.arange(int(steps)) * np.pi / (2 * int(steps))


def pressure_grid(lo: float = 1e-7, hi: float = 1e-2, k: int = 11) -> np.ndarray:
    """k pressures log-spaced from lo to hi (docs/model.md protocol 2)."""
    if not (0 < lo <= hi < 1) or int(k) != k or k < 1:
        raise EnumjamError(f"pressures must satisfy 0 < lo <= hi < 1 with k >= 1, got {lo}:{hi}:{k}")
    return np.geomspace(lo, hi, int(k)) if k > 1 else np.array([lo])


def parse_pressures(text: str) -> np.ndarray:
    """'1e-7:1e-2:11' -> 11 log-spaced pressures; a single number -> that pressure
    (`enumjam.validate.range_values`, then `pressure_grid`'s bound p < 1)."""
    try:
        lo, hi, k = range_values(text)
    except EnumjamError as e:
        raise EnumjamError(f"--pressures {e}") from None
    return pressure_grid(lo, hi, k)


RESTS = ("fixed", "scaled")


def check_rest(rest: str) -> str:
    """The reading of the flw rest lengths above onset: ``fixed`` or ``scaled`` (docs/model.md)."""
    if rest not in RESTS:
        raise EnumjamError(f"--rest must be one of {', '.join(RESTS)}, got {rest!r}")
    return rest


def pressure_kind(cell: Cell, rest: str) -> str:
    """``total`` for a cell with springs under ``fixed`` rest lengths, else ``granular``."""
    return "total" if (len(cell.springs) and check_rest(rest) == "fixed") else "granular"


def network_key(cell: Cell, net=None) -> tuple:
    """The contact network as a comparable key: pp (j, k, image), pb (j, wall), rattlers.

    ``net`` (`contacts.analyze` of the same state) is reused when given."""
    net = analyze(cell, with_hessian=False) if net is None else net
    rat = set(net.rattlers)
    pp = sorted((int(j), int(k), int(a), int(b)) for j, k, a, b, _ in net.pp
                if j not in rat and k not in rat)
    pb = sorted((j, w) for j, w, *_ in net.pb)
    return tuple(pp), tuple(pb), tuple(net.rattlers)


@dataclass
class State:
    """One state of the geometrical family."""
    target: float
    pressure: float          # granular (pp + pb) pressure
    pressure_total: float    # with the springs (flw)
    phi: float
    cell: Cell
    key: tuple
    rearranged: bool         # network differs from the one at onset
    changed: bool            # network differs from the previous pressure
    max_force: float
    n_rattlers: int = 0
    stress_total: np.ndarray = None
    lost: list = field(default_factory=list)
    gained: list = field(default_factory=list)
    stable: bool = True      # Hessian (rigid modes out) positive definite: a minimum, not a saddle
    min_eig: float = float("nan")
    error: str = ""          # why no modulus could be computed at this state (then not stable)
    loaded: list = field(default_factory=list)   # rattlers that carry load (contacts.analyze)
    shear_changed: list = field(default_factory=list)   # angles whose shear steps changed the network

    def mechanics_cell(self) -> Cell:
        """`elastic.mechanics_cell` of this state from the rattlers already found (no new contact
        analysis); a state with loaded rattlers is refused as `strip_rattlers` refuses it."""
        if self.loaded:
            raise EnumjamError(f"rattler disk(s) {self.loaded} carry load (a force chain, not a packing)")
        return mechanics_cell(self.cell, rattlers=list(self.key[2]))

    def hessian_test(self, mc: Cell, el=None) -> None:
        """The Hessian test `compress_series` leaves undone above ``SPARSE_DOFS`` free DOFs (min_eig
        NaN): the smallest eigenvalue of ``el``, the linear response of this state's mechanics cell
        ``mc``, or of a fresh `elastic` (with ``shear``, which has none of its own; a singular Hessian
        raises there: a floppy state, no modulus, as for linear).  A state already tested is kept."""
        if np.isfinite(self.min_eig):
            return
        el = elastic(mc, prepared=True) if el is None else el
        self.min_eig, self.stable = el.min_eig, self.stable and el.stable

    @property
    def usable(self) -> bool:
        """On the onset geometrical family, mechanically stable, and (``shear``) not rearranged by the
        shear steps that measured its G: enters the fits."""
        return self.stable and not self.rearranged and not self.shear_changed


class Series(list):
    """The states of a compression; ``failed`` says at which pressure protocol 2 stopped, if it did."""
    failed = None


def compress_fixed_rest(cell: Cell, p_target: float, p_tol: float = 1e-4, fire: FireParams | None = None,
                        dphi: float = 1e-3, max_compressions: int = 100_000) -> int:
    """Protocol 1's compress-minimize-bisect loop with the spring rest lengths held (``fixed``).

    For cells whose springs act on free DOFs (assemblies: inner vertices free).  phi -> phi (1 + dphi)
    by the affine scale (1 + dphi)^(-1/2) of disks and vertices about the vertex centroid, FIRE of the
    free DOFs; an overshoot restores the previous state and halves dphi.  The granular pressure is the
    target, as in `enumjam.protocols.jam_loop`.  Returns 0 at the target, 1 dphi underflow, 2 too many
    compressions, 3 FIRE did not converge (the codes of jam_loop).
    """
    from ..fire import minimize
    for _ in range(max_compressions):
        x0 = cell.x
        cell.affine(np.eye(2) / np.sqrt(1.0 + dphi), scale_rest=False)
        _, _, _, ok = minimize(cell, fire)
        if not ok:
            return 3
        p = P.pressure(cell)
        if abs(p - p_target) < p_tol * p_target:
            return 0
        if p > p_target:
            cell.set_x(x0)
            dphi *= 0.5
            if dphi < 1e-15:
                return 1
    return 2


def compress_series(cell: Cell, pressures, p_tol: float = 1e-4, fire: FireParams | None = None,
                    rest: str = "fixed") -> list:
    """Protocol 2 (single cells) or 4 (assemblies) from the onset state ``cell`` (not modified) to each
    pressure, in increasing order.

    The targets are granular pressures; ``rest`` (``fixed`` or ``scaled``) is the reading of the flw
    rest lengths (module docstring).  A single cell has every vertex clamped; an assembly keeps its
    vertex mask (outer vertices clamped unless released).  If the compression fails at some pressure
    after two or more states were reached, the series stops there (``Series.failed``) instead of
    discarding the packing.  One contact analysis per state serves the network key, the rattlers and
    the stability test (above ``SPARSE_DOFS`` free DOFs the Hessian test is left to `G_map`: the
    linear response's smallest eigenvalue, or with ``shear`` that of an `elastic` call).
    """
    from ..protocols import compress_to, jam_cell

    check_rest(rest)
    pressures = np.sort(np.asarray(pressures, dtype=float))
    c = cell.copy()
    if not c.periodic and c.nv:
        ctr = c.center()
        c.pos = np.ascontiguousarray(c.pos - ctr)
        c.verts = np.ascontiguousarray(c.verts - ctr)
    if c.n_cells == 1:
        c.clamp_vertices()
    springs_move = bool(len(c.springs)) and bool(c.free[2 * c.n:].any())
    fire = params_for(c, fire)          # one set of FIRE parameters for the whole family
    rest0 = c.rest.copy()
    newton_polish(c)
    small = c.n_free() <= SPARSE_DOFS
    key0 = network_key(c)
    prev = key0
    out = Series()
    for pt in pressures:
        p = P.pressure(c)
        if pt < p * (1 - 10 * p_tol):
            raise EnumjamError(f"pressure {pt:g} lies below the pressure {p:.4g} already reached")
        if pt > p and abs(p - pt) >= p_tol * pt:     # (a state just above pt already counts as pt)
            if c.n_cells == 1:
                status = compress_to(c, pt, p_tol=p_tol, fire=fire).status
            elif rest == "scaled" or not springs_move:
                status = jam_cell(c, p_target=pt, p_tol=p_tol, dphi=1e-3, fire=fire).status
            else:
                status = compress_fixed_rest(c, pt, p_tol=p_tol, fire=fire)
            if rest == "fixed":         # jam_cell scales L0 with the cell (protocol 1)
                c.rest = rest0.copy()
            if status != 0:
                if len(out) >= 2:          # keep the family up to here and say where it stopped
                    out.failed = {"pressure": float(pt), "status": int(status)}
                    break
                raise EnumjamError(f"compression to p = {pt:g} failed (status {status})")
        fmax = newton_polish(c)
        net = analyze(c, with_hessian=small)
        key = network_key(c, net)
        pairs0 = set(key0[0]) | set(key0[1])
        pairs = set(key[0]) | set(key[1])
        S = P.stresses(c)                            # one interaction list for both pressures
        ev = net.eigenvalues if small else None
        stable = net.stable if small else not net.loaded_rattlers
        out.append(State(float(pt), S["pressure"], S["pressure_total"], c.phi(), c.copy(),
                         key, key != key0, key != prev, fmax, len(key[2]), S["total"],
                         sorted(pairs0 - pairs), sorted(pairs - pairs0), stable,
                         float(ev[0]) if ev is not None and len(ev) else float("nan"),
                         loaded=list(net.loaded_rattlers)))
        prev = key
    return out


def unstable_states(states) -> list:
    """Report of each pressure whose relaxed state is not a minimum (a saddle: negative eigenvalue)."""
    return [{"index": i, "pressure": s.target, "min_eigenvalue": s.min_eig, "error": s.error}
            for i, s in enumerate(states) if not s.stable]


def rearrangements(states) -> list:
    """Report of each pressure whose contact network differs from the onset network (``during``
    compression), and of each one whose network the shear steps changed (``during`` shear, with the
    angles)."""
    out = [{"index": i, "pressure": s.target, "changed_from_previous": s.changed,
            "lost": [list(e) for e in s.lost], "gained": [list(e) for e in s.gained],
            "n_rattlers": s.n_rattlers, "during": "compression"} for i, s in enumerate(states) if s.rearranged]
    return out + [shear_rearrangement(i, s) for i, s in enumerate(states) if s.shear_changed]


def shear_rearrangement(index: int, s: State) -> dict:
    """The ``rearrangements`` entry of a state whose shear steps changed its network: one per state,
    with the angles."""
    return {"index": index, "pressure": s.target, "theta": list(s.shear_changed), "during": "shear"}


def G_map(states, thetas, method: str = "linear", shear_kw: dict | None = None):
    """G[p, theta] by ``linear`` (Eq. 2 of elastic.py) or ``shear`` (quasistatic protocol 3).

    Returns (G, C) with C the (P, 3, 3) Voigt stiffness C(0) of each state (linear only, else None).
    """
    thetas = np.asarray(thetas, dtype=float)
    G = np.zeros((len(states), len(thetas)))
    Cs = np.zeros((len(states), 3, 3)) if method == "linear" else None
    if method not in ("linear", "shear"):
        raise EnumjamError(f"unknown method {method!r}: choose linear or shear")
    for i, s in enumerate(states):
        s.shear_changed = []          # this map's verdict only (a series may be mapped again)
        try:
            mc = s.mechanics_cell()
            if method == "linear":
                el = elastic(mc, prepared=True)
                G[i] = el.G(thetas)
                Cs[i] = el.C
                s.hessian_test(mc, el)
            else:
                relax(mc)
                s.hessian_test(mc)
                for j, t in enumerate(thetas):
                    r = shear_modulus(mc, t, prepared=True, **(shear_kw or {}))
                    G[i, j] = r.G
                    if r.network_changed:
                        s.shear_changed.append(float(t))
        except EnumjamError as exc:          # loaded rattlers, a singular Hessian: no modulus here
            G[i] = np.nan
            if Cs is not None:
                Cs[i] = np.nan
            s.stable, s.error = False, str(exc)
    return G, Cs


def fit_lambda(pressures, G, use=None):
    """Per angle, G = G0 + lambda p by least squares over the pressures in ``use``.

    Returns (G0, lambda, 1 - R^2) arrays over theta; needs two or more usable pressures.
    """
    p = np.asarray(pressures, dtype=float)
    use = np.ones(len(p), dtype=bool) if use is None else np.asarray(use, dtype=bool)
    if use.sum() < 2:
        raise EnumjamError("fitting G = G0 + lambda p needs two pressures without rearrangement")
    G0, lam, q = [], [], []
    for col in np.asarray(G).T:
        a, b, r = linear_fit(p[use], col[use])
        G0.append(a)
        lam.append(b)
        q.append(r)
    return np.array(G0), np.array(lam), np.array(q)


def fit_sinusoid(theta, lam):
    """lambda(theta) = lambda_a sin(4 (theta - theta_0)) + lambda_dc, linear least squares in
    (sin 4t, cos 4t, 1): a sin 4t + b cos 4t = lambda_a sin(4t - 4 theta_0) with
    lambda_a = hypot(a, b) and 4 theta_0 = atan2(-b, a); theta_0 in [0, pi/2).  Returns
    (lambda_a, theta_0, lambda_dc, R^2)."""
    t = np.asarray(theta, dtype=float)
    y = np.asarray(lam, dtype=float)
    A = np.c_[np.sin(4 * t), np.cos(4 * t), np.ones_like(t)]
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    a, b, dc = coef
    res = y - A @ coef
    tot = np.sum((y - y.mean()) ** 2)
    r2 = 1.0 - np.sum(res ** 2) / tot if tot > 0 else 1.0
    th0 = (np.arctan2(-b, a) / 4.0) % (np.pi / 2)
    return float(np.hypot(a, b)), float(th0), float(dc), float(r2)


def usable_pressures(record) -> np.ndarray:
    """Mask of the pressures a modulus record fitted lambda over (a `modulus_study` or `modulus_sweep`
    result, or a packing of an `enumjam analyze` companion): its ``usable`` (`State.usable` of each
    state, the mask the fit used); for a record written before it held one, every state of its G
    listed neither under ``rearrangements`` (the contact network changed) nor under ``unstable``."""
    if record.get("usable") is not None:
        return np.asarray(record["usable"], dtype=bool)
    ok = np.ones(len(record["G"]), dtype=bool)
    for x in list(record.get("rearrangements") or []) + list(record.get("unstable") or []):
        ok[x["index"]] = False
    return ok


def lambda_fits(thetas, pfit, G, use) -> dict:
    """G0, lambda (per angle, G = G0 + lambda p over the usable pressures ``pfit``), 1 - R^2 of each
    line, and the sinusoid fit of lambda(theta); None for every field with fewer than two usable
    pressures.  The fields of `enumjam modulus` and `enumjam tessellate`."""
    use = np.asarray(use, dtype=bool)
    if use.sum() < 2:
        return dict.fromkeys(("G0", "lambda", "lambda_fit_1mR2", "lambda_a", "theta_0", "lambda_dc",
                              "fit_r2"))
    G0, lam, q = fit_lambda(pfit, G, use)
    la, th0, ldc, r2 = fit_sinusoid(thetas, lam) if len(thetas) >= 3 else (np.nan,) * 4
    return {"G0": G0.tolist(), "lambda": lam.tolist(), "lambda_fit_1mR2": q.tolist(),
            "lambda_a": la, "theta_0": th0, "lambda_dc": ldc, "fit_r2": r2}


def with_stiffness(cell: Cell, eps_pb: float | None = None, eps_bb: float | None = None,
                   p_target: float = 1e-7) -> Cell:
    """The packing re-balanced at new eps_pb / eps_bb (paper Fig. of boundary stiffness).

    The walls and L0 are kept, the cell is expanded in steps of 1e-5 in length (d phi/phi ~ 2e-5)
    until its minimized pressure is below ``p_target`` (at most 60 steps), and re-jammed to
    ``p_target`` by protocol 1 with the boundary as loaded (flw vertices free).  Whether the contact
    network survived is for the caller to check.
    """
    from ..protocols import jam_cell
    c = cell.copy()
    if eps_pb is not None:
        c.eps_pb = float(eps_pb)
    if eps_bb is not None:
        c.eps_bb = float(eps_bb)
    if (c.eps_pb, c.eps_bb) == (cell.eps_pb, cell.eps_bb):
        return c
    for _ in range(60):
        from ..fire import minimize
        minimize(c)
        if P.pressure(c) < p_target:
            break
        c.affine(np.eye(2) * (1.0 + 1e-5), scale_rest=True)
    res = jam_cell(c, p_target=p_target, dphi=1e-5)
    if not res.ok:
        raise EnumjamError(f"re-jamming at eps_pb={c.eps_pb:g}, eps_bb={c.eps_bb:g} failed")
    return c


def modulus_study(cell: Cell, thetas, pressures, method: str = "linear", shear_kw: dict | None = None,
                  fire: FireParams | None = None, rest: str = "fixed", states=None) -> dict:
    """Compression series, G(theta, p), lambda(theta) and the sinusoid fit: the JSON of `enumjam modulus`.

    ``pressure_kind`` names the pressure the fits use (``total`` for flw under ``fixed`` rest lengths,
    else ``granular``), ``pressure_fit`` holds its values; both pressures are reported
    (``pressure_measured`` granular, ``pressure_total``).  ``states`` reuses a compression series
    (`compress_series` with the same ``rest``) instead of compressing again.
    """
    t0 = time.perf_counter()
    kind = pressure_kind(cell, rest)
    states = compress_series(cell, pressures, fire=fire, rest=rest) if states is None else states
    t1 = time.perf_counter()
    G, Cs = G_map(states, thetas, method, shear_kw)
    t2 = time.perf_counter()
    use = np.array([s.usable for s in states])
    pfit = [s.pressure_total if kind == "total" else s.pressure for s in states]
    out = {"method": method, "bc": cell.bc, "n": cell.n, "eps_pb": cell.eps_pb, "eps_bb": cell.eps_bb,
           "rest": rest, "pressure_kind": kind,
           "theta": np.asarray(thetas).tolist(), "pressures": [s.target for s in states],
           "pressure_measured": [s.pressure for s in states],
           "pressure_granular": [s.pressure for s in states],
           "pressure_total": [s.pressure_total for s in states],
           "pressure_fit": pfit,
           "phi": [s.phi for s in states], "G": G.tolist(),
           "rearrangements": rearrangements(states), "unstable": unstable_states(states),
           "compression_failed": states.failed,
           "n_used": int(use.sum()), "usable": use.tolist()}
    out.update(lambda_fits(thetas, pfit, G, use))
    if use.sum() >= 2:
        lam = np.asarray(out["lambda"])
        # exact content of lambda(theta): G(theta) = [R^T C R]_33 - Sigma'_yy(theta) holds only
        # 1, cos 4t, sin 4t (from C) and 1, cos 2t, sin 2t (from the prestress), so fit all five
        t = np.asarray(thetas, dtype=float)
        if len(t) >= 5:
            A5 = np.c_[np.ones_like(t), np.cos(2 * t), np.sin(2 * t), np.cos(4 * t), np.sin(4 * t)]
            c5, *_ = np.linalg.lstsq(A5, lam, rcond=None)
            out["lambda_fourier"] = dict(zip(("dc", "cos2", "sin2", "cos4", "sin4"), c5.tolist()))
            # the period-pi part predicted by the prestress: d/dp [(Sxx - Syy)/2 cos 2t + Sxy sin 2t]
            S = np.array([s.stress_total for s in states])
            pf = np.asarray(pfit)[use]
            _, d1, _ = linear_fit(pf, 0.5 * (S[use, 0, 0] - S[use, 1, 1]))
            _, d2, _ = linear_fit(pf, S[use, 0, 1])
            out["lambda_period_pi_from_stress"] = {"cos2": float(d1), "sin2": float(d2)}
        # the slope near onset: usable pressures within a factor 100 of the lowest one
        pr = np.asarray(out["pressures"])
        low = use & (pr <= 100.0 * pr[use].min() * (1 + 1e-9))
        if low.sum() >= 2:
            _, lam_low, q_low = fit_lambda(pfit, G, low)
            out["lambda_onset"] = lam_low.tolist()
            out["lambda_onset_1mR2"] = q_low.tolist()
        if len(cell.springs):
            # the same moduli under the paper's unsigned spring stress (mechanics/conventions.py)
            from .conventions import paper_G
            Gp = np.array([paper_G(s.cell, thetas, G[i]) for i, s in enumerate(states)])
            _, lam_p, _ = fit_lambda(pfit, Gp, use)
            out["G_paper_springs"] = Gp.tolist()
            out["lambda_paper_springs"] = lam_p.tolist()
            out["lambda_paper_springs_fit"] = dict(zip(("lambda_a", "theta_0", "lambda_dc", "fit_r2"),
                                                       fit_sinusoid(thetas, lam_p))) if len(thetas) >= 3 else None
    if Cs is not None:
        out["C"] = Cs.tolist()
    out["seconds"] = {"compression": t1 - t0, "G": t2 - t1}
    return out
