"""Write the analytic/ notebooks with nbformat and execute them with nbclient (outputs stored).

    python notebooks/build_notebooks.py            # all
    python notebooks/build_notebooks.py quartic    # one
"""
from __future__ import annotations

import os
import sys

import nbformat
from nbclient import NotebookClient

HERE = os.path.dirname(os.path.abspath(__file__))
SETUP = """import numpy as np, sympy as sp, matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
%matplotlib inline
sp.init_printing(use_latex=False)"""

NOTEBOOKS = {
    "two_disk": [
        ("md", """# N = 2 monodisperse disks in a fixed-wall cell: phi_J(theta, gamma) (paper Appendix C)

Derived with sympy from the geometry (`analytic/two_disk.py`): the unit square rotated clockwise by
theta and sheared by gamma, disks in the corners V0 and V2, contact |c2 - c1| = 2r.
Two misprints of Appendix C are exposed below: the disk centre y_2 and the rotated vertex (1, 0)."""),
        ("code", SETUP + "\nfrom enumjam.analytic import two_disk as T"),
        ("md", "## Side lengths, corner angle and area (Eqs. length_a, length_b, alpha)"),
        ("code", """g = T.geometry(); pr = T.printed_equations()
print('a^2 =', g['a2']); print('b^2 =', g['b2']); print('a.b =', g['dot']); print('area =', g['area'])
print('matches printed a, b, alpha:', sp.simplify(g['a2'] - pr['a']**2) == 0,
      sp.simplify(g['b2'] - pr['b']**2) == 0, sp.simplify(g['dot'] - pr['cos2alpha_numerator']) == 0)
print('rotated vertex (1,0):', T.vertices(T.theta, 0)[1].T, ' printed:', pr['V1_rotated'].T, ' <- misprint')"""),
        ("md", "## The quadratic A r^2 + B r + C = 0 and the misprinted y_2"),
        ("code", """q = T.quadratic()
print('c1 =', q['c1'].T, '  c2 =', q['c2'].T)
for k in 'ABC':
    print(k, '=', q[k], '   equals printed:', sp.simplify(q[k] - pr[k]) == 0)
print('derived y2 - printed y2 =', sp.simplify(q['c2'][1] - pr['y2']), ' (printed y2 = b sin2a - r cot a is a misprint)')"""),
        ("md", "## Closed-form gamma-derivatives at gamma = 0"),
        ("code", """c0, c1, c2 = T.gamma_derivatives_at_zero()
print('phi_J(theta,0)   =', c0, '=', float(c0)); print("phi_J'(theta,0)  =", c1); print("phi_J''(theta,0) =", c2)
print("phi_J''(0) =", T.d2phi_dgamma2_0(0.0), " phi_J''(pi/4) =", T.d2phi_dgamma2_0(np.pi/4))"""),
        ("md", "## Numeric check: enumjam's jammed N = 2 fxw cell, refined to p -> 0 (`enumjam.refine`)"),
        ("code", """pairs = [(0.0, 0.05), (0.3, 0.02), (np.pi/4, 0.04), (1.0, -0.05), (2.2, 0.03)]
for th, gm in pairs:
    num = T.enumjam_phi_J(th, gm, method='refine')
    print(f'theta={th:.4f} gamma={gm:+.3f}  symbolic={float(T.phi_J(th, gm)):.15f}  enumjam={num:.15f}  diff={num - T.phi_J(th, gm):+.1e}')"""),
        ("md", "## Figure: phi_J(gamma) at several theta (paper Fig. twoparticle (b)); symbols: enumjam"),
        ("code", """gam = np.linspace(-0.05, 0.05, 201)
fig, ax = plt.subplots(figsize=(5, 3.6))
for th, col in zip([0, np.pi/16, np.pi/8, 3*np.pi/16, np.pi/4], plt.cm.viridis(np.linspace(0, 1, 5))):
    ax.plot(gam, T.phi_J(th, gam), color=col, label=f'theta = {th/np.pi:.4g} pi')
    gs = np.linspace(-0.05, 0.05, 5)
    ax.plot(gs, [T.enumjam_phi_J(th, x, method='refine') for x in gs], 'o', color=col, ms=4)
ax.set_xlabel('gamma'); ax.set_ylabel('phi_J'); ax.legend(fontsize=7); fig.tight_layout()"""),
    ],
    "stiffness": [
        ("md", """# Rotation of the stiffness matrix, C(theta) = R^T C(0) R (paper Appendix B)

R is derived from the body-frame Green strain E_body = Q^T E_lab Q (`analytic/stiffness.py`); the six
elements are compared with the printed equations, with a numerical tensor rotation, and with enumjam's
linear response of a rotated N = 4 fxw cell."""),
        ("code", SETUP + "\nfrom enumjam.analytic import stiffness as S"),
        ("code", """print('R(theta) =', S.R_derived())
print('derived == printed:', S.check_printed())
for k, v in S.rotated_elements().items():
    print(k, '(theta) =', v)
print('invariants rotate into themselves:', S.check_invariants())"""),
        ("md", "## Numeric checks: random symmetric C, and enumjam (`enumjam.mechanics.elastic`)"),
        ("code", """rng = np.random.default_rng(1); A = rng.normal(size=(3, 3)); C = A + A.T
th8 = np.linspace(0, np.pi, 8, endpoint=False) + 0.05
print('max |R^T C R - tensor rotation| =', max(np.abs(S.rotate_C(C, t) - S.rotate_tensor(C, t)).max() for t in th8))
from enumjam.protocols import jam
from enumjam.mechanics import elastic as el
cell = jam('fxw', 4, seed=3, p_target=1e-4, protocol='fast').cell
e0 = el.elastic(cell)
print('C(0) =', e0.C)
for t in th8:
    c = cell.copy(); c.rotate(t); et = el.elastic(c)
    print(f'theta={t:.3f}  max|C_enumjam(theta) - R^T C(0) R| = {np.abs(et.C - S.rotate_C(e0.C, t)).max():.1e}'
          f'   G: {S.shear_modulus(e0.C, e0.stress, t)[0]:.10f} vs {et.G(0.0)[0]:.10f}')"""),
        ("md", "## Figure: the six elements vs theta (lines: closed form; symbols: enumjam on the rotated cell)"),
        ("code", """tt = np.linspace(0, np.pi, 181)
Ct = np.array([S.rotate_C(e0.C, t) for t in tt])
fig, ax = plt.subplots(figsize=(5.5, 3.6))
idx = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
for (i, j), col in zip(idx, plt.cm.tab10(range(6))):
    ax.plot(tt/np.pi, Ct[:, i, j], color=col, label=f'C{i+1}{j+1}')
    ax.plot(th8/np.pi, [el.elastic((lambda c: (c.rotate(t), c)[1])(cell.copy())).C[i, j] for t in th8], 'o', color=col, ms=3)
ax.set_xlabel('theta / pi'); ax.set_ylabel('C(theta)'); ax.legend(fontsize=7, ncol=3); fig.tight_layout()"""),
    ],
    "mixed_derivatives": [
        ("md", """# G from mixed strain derivatives of U, phi and p (paper Appendix C, Eq. G_phi_gamma)

Variables: U(gamma, phi) after relaxing the disks at clamped walls; p = (phi/A) dU/dphi (scale
invariance); Sigma = U_gamma / A; G = (dSigma/dgamma)_phi.  The derivation is checked by sympy; the
three terms are then evaluated for the N = 2 fxw cell from enumjam finite differences (3x3 stencils in
(gamma, phi), Richardson) and compared with the direct G."""),
        ("code", SETUP + "\nfrom enumjam.analytic import mixed_derivatives as MD, two_disk as T"),
        ("code", """d = MD.derive()
print('term1 =', d['term1']); print('term2 =', d['term2']); print('term3 =', d['term3'])
print('G - (term1 + term2 + term3) =', d['residual'])"""),
        ("md", "## Formula vs direct G at theta = 0 and pi/4, three pressures"),
        ("code", """rows = {}
for th in (0.0, np.pi/4):
    for p in (3e-4, 1e-3, 1e-2):
        r = MD.evaluate(MD.two_disk_state(th, p), th)
        rows[th, p] = r
        print(f'theta={th:.3f} p={r.p:.2e}  terms=({r.terms["term1"]:+.3e}, {r.terms["term2"]:+.3e}, {r.terms["term3"]:+.3e})'
              f'  G_formula={r.G_formula:+.10e}  G_dSigma={r.G_stress:+.10e}  G_linear={r.G_linear:+.10e}'
              f'  rel={r.G_formula/r.G_linear - 1:+.1e}')"""),
        ("md", "## Figure: G(p) at theta = 0 and pi/4 (paper Fig. twoparticle (a)); symbols: direct, lines: formula"),
        ("code", """from enumjam.mechanics.elastic import elastic
ps = np.geomspace(3e-4, 1e-2, 6)
fig, axs = plt.subplots(1, 2, figsize=(8, 3.2))
for ax, th, col in zip(axs, (0.0, np.pi/4), ('r', 'b')):
    res = [MD.evaluate(MD.two_disk_state(th, p), th) for p in ps]
    ax.plot([r.p for r in res], [r.G_formula for r in res], '-', color=col, label='Eq. G_phi_gamma')
    ax.plot([r.p for r in res], [r.G_stress for r in res], 'o', color=col, mfc='none', label='dSigma/dgamma')
    ax.set_xscale('log'); ax.set_xlabel('p'); ax.set_ylabel('G'); ax.set_title(f'theta = {th/np.pi:g} pi'); ax.legend(fontsize=7)
fig.tight_layout()"""),
        ("md", "## Sign of lambda = dG/dp against the concavity of phi_J(gamma)"),
        ("code", """th = np.linspace(0, np.pi, 181); G = []; pm = []
for p in (1e-6, 1e-5):
    c = MD.two_disk_state(0.0, p); pm.append(MD.measure(c)['p']); G.append(elastic(c).G(th))
lam = (G[1] - G[0]) / (pm[1] - pm[0])
d2 = T.d2phi_dgamma2_0(th); phiJ = float(T.phi_J(0, 0))
zc = lambda y: th[np.flatnonzero(np.diff(np.sign(y)))] / np.pi
print('sign changes of lambda / pi:    ', zc(lam)); print("sign changes of -phi_J'' / pi:", zc(-d2))
fig, ax = plt.subplots(figsize=(5, 3.2))
ax.plot(th/np.pi, lam, label='lambda = dG/dp (enumjam)'); ax.plot(th/np.pi, -d2/phiJ, '--', label="-phi_J''/phi_J")
ax.axhline(0, color='k', lw=0.5); ax.set_xlabel('theta / pi'); ax.legend(fontsize=7); fig.tight_layout()"""),
    ],
    "quartic": [
        ("md", """# Quartic modes: Taylor expansion of Delta U and the crossover delta_c(p) (paper Appendix A)

Minimal model (`analytic/quartic.py`): two disks in a rigid, freely jointed rhombus of side 1, the
soft direction being the corner angle.  The largest disks fit at sin(alpha*) = 1/golden ratio, where
r_max is stationary, so Delta U ~ delta^4 at p = 0 and k2 ~ p at p > 0."""),
        ("code", SETUP + "\nfrom enumjam.analytic import quartic as Q"),
        ("code", """rel = Q.relaxed_energy(); j = Q.jamming_angle()
print('s*(alpha) =', rel['s_star']); print('U_rel =', rel['U_rel'])
print('d r_max/d alpha = 0  <=>', j['polynomial'], '= 0  ->  sin(alpha*) =', j['u'])
print('r* =', j['r'], '=', float(j['r']), '  phi_J = pi u^(7/2) =', float(j['phi_J']))"""),
        ("md", "## Taylor coefficients, delta_c(p), and enumjam's Delta U (clamped rhombus, disks relaxed)"),
        ("code", """r0 = float(j['r']); models = []
for xi in (1e-6, 1e-5, 1e-4):
    m = Q.Model(r0 * (1 + xi)); k = m.coefficients(); models.append(m)
    print(f'p={m.pressure():.3e}  k2={k[1]:.4e}  k3={k[2]:+.3e}  k4={k[3]:.4e}  delta_c={m.delta_c():.5e}  leading={float(Q.leading_delta_c(m.pressure())):.5e}')
d = np.geomspace(1e-3, 1e-1, 5); m = models[1]
print('max rel |enumjam - exact| =', np.abs(Q.enumjam_dU(m, d) / m.dU(d) - 1).max())"""),
        ("md", "## Figure: Delta U(delta) with slopes 2 and 4 (paper Fig. quarticmodes (b))"),
        ("code", """dd = np.geomspace(1e-5, 1e-1, 60); ds = np.geomspace(1e-4, 1e-1, 10)
fig, ax = plt.subplots(figsize=(5, 3.6))
for m, col in zip(models, ('C0', 'C1', 'C2')):
    ax.loglog(dd, m.dU(dd), color=col, label=f'p = {m.pressure():.1e}')
    ax.loglog(ds, Q.enumjam_dU(m, ds), 'o', color=col, mfc='none', ms=4)
    ax.axvline(m.delta_c(), color=col, ls=':', lw=0.8)
ax.loglog(dd, 1e-4 * dd**2, 'k--', lw=0.8, label='slope 2'); ax.loglog(dd, 10 * dd**4, 'k-.', lw=0.8, label='slope 4')
ax.set_xlabel('delta (corner half-angle)'); ax.set_ylabel('Delta U'); ax.legend(fontsize=7); fig.tight_layout()"""),
        ("md", "## The real N = 2 flw packing: hypostatic, one soft mode, phi_J = pi u^(7/2)"),
        ("code", """from enumjam.protocols import jam
from enumjam.contacts import analyze, complement, rigid_modes
from enumjam import potentials as P, refine
from enumjam.mechanics.elastic import newton_polish
c = jam('flw', 2, ratio=1.0, seed=0, p_target=1e-6).cell; net = analyze(c)
print('N_c =', net.n_contacts, ' N_d =', net.n_dof, net.stability, '  phi_J(enumjam) - pi u^3.5 =', refine.phi_j_float(c, 1e-6) - float(j['phi_J']))
newton_polish(c, 8); H = P.hessian(c); B = complement(rigid_modes(c, c.free.copy()), len(H))
w, v = np.linalg.eigh(B.T @ H @ B); u = B @ v[:, 0]; print('lowest eigenvalues:', w[:3])
x0 = c.x.copy(); U0 = P.energy(c, x0); dd = np.geomspace(1e-4, 3e-1, 40)
dU = np.array([P.energy(c, x0 + t * u) - U0 for t in dd])
fig, ax = plt.subplots(figsize=(5, 3.4)); ax.loglog(dd, dU, 'o', ms=3, label='enumjam flw N=2, soft mode')
ax.loglog(dd, 0.5 * w[0] * dd**2, 'k--', lw=0.8, label='lambda delta^2 / 2'); ax.set_xlabel('delta'); ax.set_ylabel('Delta U'); ax.legend(fontsize=7); fig.tight_layout()"""),
    ],
}


def build(name: str, execute: bool = True) -> str:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    for kind, src in NOTEBOOKS[name]:
        nb.cells.append(nbformat.v4.new_markdown_cell(src) if kind == "md" else nbformat.v4.new_code_cell(src))
    if execute:
        NotebookClient(nb, timeout=300, kernel_name="python3",
                       resources={"metadata": {"path": os.path.dirname(HERE)}}).execute()
    path = os.path.join(HERE, f"{name}.ipynb")
    nbformat.write(nb, path)
    return path


if __name__ == "__main__":
    for n in (sys.argv[1:] or list(NOTEBOOKS)):
        print(build(n))
