"""Catalog entries: the expensive per-class work and the checks of a stored representative.

`new_entry` turns the first sample of a new class into its catalog entry: mpmath refinement at the
target pressure with the sample's contact network held fixed (`enumjam.refine.refine`), rattlers
relaxed off residual-level overlaps (`refine.relax_rattlers`), phi_J by continuation to p -> 0
(`enumjam.onset.jamming_point`), the canonical orientation (`enumjam.classify.canonical_transform`),
the contact margins (`contact_margins`) and the verification of the stored representative (`verify`).
`with_margins` brings an entry logged by an earlier version up to date.  An entry that fails `verify`
gets a verdict from `reverify`: verified under the current rule, repaired into the class its sample is
(the network relaxed, or the seed sampled again: `resampled`), or rejected as not a packing
(`held_by_residual_touches`).  Sampling
(`enumjam.sampling`) only samples and classifies; the contact network of the sample is passed along
(``net``) instead of being recomputed.
"""
from __future__ import annotations

import numpy as np

from . import catalog as C
from .classify import (
    apply_transform,
    canonical_transform,
    graph_edges,
    graph_from_edges,
)


def new_entry(pid: int, res: dict, p_target: float, dps: int) -> dict:
    """The expensive per-class work: mpmath refinement, phi_J, canonical representative.

    All of it runs at ``dps`` digits inside ``mp.workdps`` (the canonical transform of the refined
    coordinates too); the global mpmath precision is left as it was."""
    import mpmath as mp

    with mp.workdps(dps):
        return _new_entry(pid, res, p_target, dps)


def _new_entry(pid: int, res: dict, p_target: float, dps: int) -> dict:
    from .catalog import decimal
    from .contacts import analyze
    from .io import cell_from_dict
    from .onset import jamming_point
    from .refine import refine

    cell = cell_from_dict(res["cell"])
    net = res.get("net")              # the sample's network, passed along by `sampling.process_sample`
    if net is None:
        net = analyze(cell, with_hessian=False)
    rm = refine(cell, p_target, precision="mp", dps=dps, net=net, mixed=True)   # rattlers relaxed there
    x_mp = list(rm.x)
    # the continuation to p -> 0 starts from the refined state (FIRE leaves quartic modes far out)
    phi_j = jamming_point(rm.cell, dps=dps, net=net)
    tr = canonical_transform(rm.cell)
    pos, verts, rest = apply_transform(rm.cell, x_mp, rm.lattice, rm.rest, tr)
    order = list(tr[2])
    inv = {int(old): new for new, old in enumerate(order)}
    G = graph_from_edges(cell.n, res["labels"], res["edges"], cell.nv > 0)
    relabel = {j: inv[j] for j in range(cell.n)}
    vperm = tr[3]
    if vperm is not None:            # new wall i joins old vertices vperm[i], vperm[i+1]
        for i in range(4):
            a, b = vperm[i], vperm[(i + 1) % 4]
            relabel[f"w{a if (a + 1) % 4 == b else b}"] = f"w{i}"
    G = nx_relabel(G, relabel)
    digits = dps - 10
    entry = {
        "id": pid, "phi_J": decimal(phi_j, digits), "phi_at_target": decimal(rm.phi, digits),
        "n_contacts": res["n_contacts"], "n_rattlers": res["n_rattlers"],
        "rattlers": sorted(inv[j] for j in res["rattlers"]), "n_dof": res["n_dof"],
        "stability": res["stability"], "count": 0, "graph": graph_edges(G),
        "labels": [G.nodes[j]["label"] for j in range(cell.n)],
        "radii": [repr(float(cell.radii[j])) for j in order],
        "positions": [[decimal(a, digits), decimal(b, digits)] for a, b in pos],
        "vertices": [[decimal(a, digits), decimal(b, digits)] for a, b in verts],
        "lattice": [decimal(v, digits) for v in rm.lattice],
        "rest": [decimal(v, digits) for v in rest],
        "seed": res["seed"], "seed_protocol": res.get("protocol", "paper"),
        **({"seed_version": res["discover_version"]} if "discover_version" in res else {}), "phi_J_float": res["phi_J"],
        "refine_residuals": [float(h) for h in rm.residuals], "rattlers_relaxed": True,
        **contact_margins(rm.cell),
    }
    stored = C.entry_cell({"bc": cell.bc, "eps_pb": cell.eps_pb, "eps_bb": cell.eps_bb, "packings": [entry]}, pid)
    entry["verified"], entry["verify_reason"] = verify(entry, stored, p_target)
    return entry


def contact_margins(cell) -> dict:
    """Why a contact is not a matter of threshold: the smallest overlap 1 - r/sigma among contacts,
    the smallest gap r/sigma - 1 among non-touching non-rattler pairs (within 5% of touching), and
    the largest residual force of the refined representative (float64)."""
    from .contacts import analyze
    from .potentials import energy_forces

    net = analyze(cell, margin=0.05, with_hessian=False)
    _, F = energy_forces(cell)
    keep = cell.free.copy()
    for j in net.rattlers:
        keep[2 * j: 2 * j + 2] = False
    gap = net.min_gap if np.isfinite(net.min_gap) else None      # None: no pair within 5% of touching
    return {"min_overlap": net.min_overlap, "min_gap": gap,
            "max_force": float(abs(F[keep]).max()) if keep.any() else 0.0}


FAMILY_RTOL = 1e-3   # falling flw family: phi_J within this fraction of phi(p_t) - phi_J of the linear one


def verify(entry: dict, cell, p_target: float | None = None, net=None) -> tuple:
    """Is the stored representative the packing the samples were classified as?  Its contact network
    (after rattler removal) must be the entry's, it must be stable, and phi_J < phi_at_target -- or,
    for flw (the ring is free, so the polygon area is not set by the compression), phi may fall with
    p along the packing's family: then phi_J must be where that family's line points (`falling_family`).
    Returns (ok, reason); an ok entry on a falling family says so in its reason.  ``net``: the
    representative's contact network, if the caller has it (`enumjam.contacts.analyze`)."""
    import mpmath as mp

    from .contacts import analyze
    net = analyze(cell) if net is None else net
    reasons, notes = [], []
    same_net = net.n_contacts == entry["n_contacts"] and sorted(net.rattlers) == sorted(entry["rattlers"])
    if not same_net:
        reasons.append(f"refined state has {net.n_contacts} contacts and rattlers {net.rattlers}, the samples "
                       f"{entry['n_contacts']} and {entry['rattlers']} (the refinement changed the network)")
    elif not net.stable:
        reasons.append("refined state is not mechanically stable")
    if not cell.encloses_disks():
        reasons.append("a disk lies outside the walls (the ring closed around part of the disks)")
    if not mp.mpf(entry["phi_J"]) < mp.mpf(entry["phi_at_target"]):
        fam = falling_family(entry, cell, p_target, net) if (cell.bc == "flw" and same_net and p_target) else None
        if fam is None:
            reasons.append("phi_J >= phi at the target pressure (the p -> 0 continuation left the family)")
        else:
            notes.append(fam)
    return (not reasons), "; ".join(reasons or notes)


def falling_family(entry: dict, cell, p_target: float, net=None) -> str | None:
    """flw: does phi fall with p along this packing's family, with phi_J where the family's line points?

    phi(p) = phi_J + (dphi/dp) p + O(p^2) along a fixed contact network.  Refined in float64 at p_t and
    2 p_t with the network held (`enumjam.refine.refine`), the slope s = (phi(2 p_t) - phi(p_t)) / p_t
    and phi(p_t) - s p_t must give phi_J to FAMILY_RTOL of phi(p_t) - phi_J, with s < 0.  A continuation
    that left the family would land elsewhere.  Returns a description, or None if the test fails."""
    import mpmath as mp

    from .refine import refine
    r1 = refine(cell, p_target, net=net)
    r2 = refine(cell, 2 * p_target, net=net)
    if not (r1.converged and r2.converged and r1.network_ok and r2.network_ok):
        return None
    slope = (float(r2.phi) - float(r1.phi)) / p_target
    gap = float(mp.mpf(entry["phi_J"]) - mp.mpf(entry["phi_at_target"]))
    predicted = -slope * p_target          # phi_J - phi(p_t) on the family's line
    if not (slope < 0 and abs(gap - predicted) <= FAMILY_RTOL * abs(gap) + 1e-13):
        return None
    return (f"phi falls with p along this flw family (dphi/dp = {slope:.4g}): phi_J lies {gap:.3e} above "
            f"phi(p_t), where the family's line points ({predicted:.3e})")


def reverify(entry: dict, meta: dict, verified_entries: list) -> dict | None:
    """A verdict on a logged entry that failed `verify` (`enumjam.logs.ResumeLog.add_verdict`), or None.

    * Verified under the current rule (e.g. a flw family along which phi falls with p).
    * Repaired: the stored representative is the refinement of the sample with its network held; when
      that network did not survive (the sample held a cluster of disks by contacts at the FIRE residual,
      ~1e-13, which open under refinement), the representative is analysed as it is, refined with its own
      network, and classified against the verified classes (`enumjam.sampling.Classifier`): a match J
      means the sample was a packing of class J all along, with those disks as rattlers.
    * Not stable with the sample's network kept: a discovery sample is sampled again under the current
      stability test (`resampled`).
    * No disk held once the touches that carry no force are open, some of them loaded: rejected, not a
      packing (`held_by_residual_touches`)."""
    from .contacts import analyze
    from .io import cell_to_dict
    from .sampling import Classifier, describe

    cell = stored_cell(entry, meta)
    net = analyze(cell)
    ok, reason = verify(entry, cell, meta["p_target"], net)
    if ok:
        return {"id": entry["id"], "verified": True,
                "reason": f"verified under the current rule{': ' + reason if reason else ''}"}
    if net.n_contacts == entry["n_contacts"] and sorted(net.rattlers) == sorted(entry["rattlers"]):
        return resampled(entry, meta, verified_entries, net) if not net.stable else None
    if not net.stable:
        return held_by_residual_touches(entry, cell, net)
    res = {"seed": entry["seed"], "status": "ok", "n_contacts": net.n_contacts, "n_rattlers": net.n_rattlers,
           "rattlers": net.rattlers, "n_dof": net.n_dof, "stability": net.stability,
           "cell": cell_to_dict(cell), "net": net}
    describe(res, meta["p_target"], cell)
    j = Classifier(verified_entries).match(res)
    if j is None:
        return None
    return {"id": entry["id"], "into": int(j),
            "reason": f"the sample held disks {net.rattlers} by contacts at the FIRE residual that open under "
                      f"refinement; with them rattlers ({net.n_contacts} contacts, {net.stability}) it is "
                      f"class {j}"}


def held_by_residual_touches(entry: dict, cell, net) -> dict | None:
    """A ``rejected`` verdict (not a packing) on a class whose representative, refined with the sample's
    network held, holds no disk at all: every disk is a rattler once the contacts that carried no force
    are taken for what they are.  The sample's network counted touches at the FIRE residual overlap
    (~1e-13, six orders below the load-bearing ~1e-7) as contacts; they braced chains of disks (a disk
    loaded by two contacts only) for the spanning test and, with their full stiffness, for the Hessian.
    None if some disk is still held (the class then stays unverified, or is repaired by `reverify`)."""
    from . import potentials as P
    from .potentials.law import overlap

    if net.n_rattlers < cell.n or not net.loaded_rattlers:
        return None
    it = P.interactions(cell, 0.0)
    ov = np.concatenate([overlap(np.hypot(g[:, 0], g[:, 1]), g[:, 2]) for g in (it.pp_geo, it.pb_geo)])
    loaded = ov[ov > 1e-6 * ov.max()]        # the touches: zero to the float64 rounding of the positions
    return {"id": entry["id"], "rejected": True,
            "reason": f"not a packing: refined with the sample's network held, {len(loaded)} of its "
                      f"{entry['n_contacts']} contacts carry load (overlaps {loaded.min():.2g} to "
                      f"{loaded.max():.2g}) and the other {entry['n_contacts'] - len(loaded)} are touches "
                      f"that carry none; without them every disk is a rattler and "
                      f"{len(net.loaded_rattlers)} of them carry load: the load runs along chains of disks, "
                      f"braced in the sample only by touches at the FIRE residual overlap"}


def resampled(entry: dict, meta: dict, verified_entries: list, net) -> dict | None:
    """A verdict on a discovery class whose representative keeps the sample's network but is not stable:
    the sample was accepted by an earlier stability test that kept a rattler's contacts in the Hessian
    (a rattler resting on a disk at the FIRE residual overlap adds a full contact stiffness to it and can
    hide a negative mode of the backbone; `enumjam.contacts.analyze` now leaves them out).  The seed is
    sampled again (`sampling.process_sample`, the class's protocol and sampler version), the sampler now
    restarting past the unstable state, and classified against the verified classes: a match J is the
    class that seed belongs to: what a fresh pass of that sampler version logs for the seed (`sample`,
    its fallback included).  None if the seed is not a discovery sample of a named version
    (``seed_version``; entries logged before the field have none) or lands on no verified class (the
    class then stays unverified)."""
    from .sampling import Classifier, describe, process_sample

    if entry.get("seed_protocol") != "discover" or not isinstance(entry.get("seed_version"), int):
        return None
    res = process_sample(meta["bc"], meta["n"], meta["ratio"], entry["seed"], meta["eps_pb"], meta["eps_bb"],
                         "discover", meta["p_target"], version=entry.get("seed_version"))
    if res["status"] != "ok":
        return None
    describe(res, meta["p_target"])
    j = Classifier(verified_entries).match(res)
    if j is None or j == entry["id"]:
        return None
    return {"id": entry["id"], "into": int(j),
            "reason": f"not a packing as sampled: with its rattlers' contacts left out of the Hessian the state "
                      f"is unstable (smallest eigenvalue {float(net.eigenvalues[0]):.3g} at the refined "
                      f"representative); an earlier stability test counted a rattler's contact at the FIRE "
                      f"residual overlap, which propped it.  Sampled again from seed {entry['seed']} (sampler "
                      f"version {entry.get('seed_version')}), the search restarts past that state and reaches "
                      f"class {j} ({res['n_contacts']} contacts, {res['stability']})"}


def stored_cell(entry: dict, meta: dict):
    """The stored representative of a logged ``entry`` as a float64 Cell (``meta``: the catalog's bc,
    eps_pb and eps_bb)."""
    return C.entry_cell({"bc": meta["bc"], "eps_pb": meta["eps_pb"], "eps_bb": meta["eps_bb"],
                         "packings": [entry]}, entry["id"])


def with_margins(entry: dict, meta: dict) -> dict:
    """Bring an entry logged by an earlier version up to date: relax its rattlers (`refine.relax_rattlers`)
    and fill in `contact_margins`.  Deterministic, so resumed and fresh runs agree.

    Rattlers are relaxed again when they still press on a neighbour (`rattlers_pressed`): entries
    made before the relaxation ran at the origin (`refine.relaxed_rattlers_centred`) could keep a
    rattler touching at a residual overlap in a cell far from it.  Relaxed once here, in the stored
    frame near the origin, they no longer press, so a second pass changes nothing."""
    current = entry.get("rattlers_relaxed") and "min_overlap" in entry and "verified" in entry
    if current and not entry["rattlers"]:
        return entry
    cell = stored_cell(entry, meta)
    pressed = bool(entry["rattlers"]) and rattlers_pressed(cell, entry["rattlers"])
    if current and not pressed:
        return entry
    from .refine import relax_rattlers

    entry = dict(entry)
    if entry["rattlers"] and (pressed or not entry.get("rattlers_relaxed")):
        c = relax_rattlers(cell, entry["rattlers"])
        pos = [list(p) for p in entry["positions"]]
        for j in entry["rattlers"]:
            pos[j] = [repr(float(c.pos[j, 0])), repr(float(c.pos[j, 1]))]
        entry["positions"] = pos
        cell = c
    entry["rattlers_relaxed"] = True
    if "verified" not in entry:
        entry["verified"], entry["verify_reason"] = verify(entry, cell, meta["p_target"])
    return {**entry, **contact_margins(cell)}


def rattlers_pressed(cell, rattlers) -> bool:
    """Does a rattler of ``cell`` carry a force above the float64 evaluation floor
    (`criterion.evaluation_floor`)?  A relaxed rattler touches nothing, so its force is zero to
    within the rounding of the stored coordinates."""
    from .criterion import evaluation_floor
    from .potentials import energy_forces

    _, F = energy_forces(cell)
    floor = evaluation_floor(cell)
    return any(abs(F[2 * j + a]) > floor[2 * j + a] for j in rattlers for a in (0, 1) if cell.free[2 * j + a])


def nx_relabel(G, mapping):
    import networkx as nx
    return nx.relabel_nodes(G, mapping, copy=True)
