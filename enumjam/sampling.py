"""Exhaustive sampling: seeded jamming tasks on one process, a local pool or a dask scheduler.

Sample i of a run with base seed K jams the cell of seed ``K * 1_000_000 + i`` (so
`enumjam jam --seed <seed>` reproduces any sample).  Workers compute `process_sample` (jam, contact
analysis, stability test, float64 refinement, contact graph): a pure function of the seed.  The main
process consumes the results strictly in sample order, so serial, local-parallel and dask runs give the
same catalog, and does the per-class work there: a sample whose graph and phi_J match a known class only
adds to its count; a new class is refined in mpmath (positions at the target pressure and phi_J to
``dps`` digits) and put in its canonical orientation.
"""
from __future__ import annotations

import collections
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from . import catalog as C
from .classify import (PHI_RTOL, apply_transform, canonical_transform, contact_graph, graph_edges,
                       graph_from_edges, graph_hash, same_graph, size_labels)
from .errors import EnumjamError

SEED_STRIDE = 1_000_000


def sample_seed(base: int, i: int) -> int:
    return base * SEED_STRIDE + i


def process_sample(bc, n, ratio, seed, eps_pb, eps_bb, protocol, p_target) -> dict:
    """Jam one seeded cell and describe it (cheap, per sample; runs on workers)."""
    from .contacts import analyze
    from .io import cell_to_dict
    from .protocols import jam
    from .refine import phi_j_float, refine

    res = jam(bc, n, ratio, seed, p_target, eps_pb, eps_bb, protocol)
    if not res.ok:
        return {"seed": seed, "status": "failed", "reason": res.status}
    net = analyze(res.cell)
    if not net.stable:
        return {"seed": seed, "status": "rejected"}
    rf = refine(res.cell, p_target, net=net)
    G = contact_graph(rf.cell, net)
    return {"seed": seed, "status": "ok", "phi_at_target": float(rf.phi),
            "phi_J": float(phi_j_float(rf.cell, p_target, net=net)),
            "n_contacts": net.n_contacts, "n_rattlers": net.n_rattlers, "rattlers": net.rattlers,
            "n_dof": net.n_dof, "stability": net.stability, "edges": graph_edges(G),
            "labels": [G.nodes[j]["label"] for j in range(n)], "cell": cell_to_dict(res.cell)}


def new_entry(pid: int, res: dict, p_target: float, dps: int) -> dict:
    """The expensive per-class work: mpmath refinement, phi_J, canonical representative."""
    from .catalog import decimal
    from .contacts import analyze
    from .io import cell_from_dict
    from .refine import jamming_point, refine

    cell = cell_from_dict(res["cell"])
    net = analyze(cell, with_hessian=False)
    rm = refine(cell, p_target, precision="mp", dps=dps, net=net)
    phi_j = jamming_point(cell, dps=dps, net=net)
    tr = canonical_transform(rm.cell)
    pos, verts, rest = apply_transform(rm.cell, rm.x, rm.lattice, rm.rest, tr)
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
    return {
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
        "seed": res["seed"], "phi_J_float": res["phi_J"],
        "refine_residuals": [float(h) for h in rm.residuals],
        **contact_margins(rm.cell),
    }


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


def with_margins(entry: dict, meta: dict) -> dict:
    """Fill in `contact_margins` for an entry logged before they were recorded."""
    if "min_overlap" in entry:
        return entry
    cell = C.entry_cell({"bc": meta["bc"], "eps_pb": meta["eps_pb"], "eps_bb": meta["eps_bb"],
                         "packings": [entry]}, entry["id"])
    return {**entry, **contact_margins(cell)}


def nx_relabel(G, mapping):
    import networkx as nx
    return nx.relabel_nodes(G, mapping, copy=True)


class Classifier:
    """Known classes, looked up by graph hash, then phi_J, then isomorphism."""

    def __init__(self, entries: list):
        self.by_hash = collections.defaultdict(list)
        self.next_id = 0
        for e in entries:
            self.add(e)

    def add(self, e: dict):
        G = graph_from_edges(len(e["labels"]), e["labels"], e["graph"], len(e["vertices"]) > 0)
        self.by_hash[graph_hash(G)].append((e["id"], float(e["phi_J_float"]), G))
        self.next_id = max(self.next_id, e["id"] + 1)

    def match(self, res: dict):
        G = graph_from_edges(len(res["labels"]), res["labels"], res["edges"], len(res["cell"]["vertices"]) > 0)
        h = graph_hash(G)
        for pid, phi, H in self.by_hash.get(h, []):
            if abs(phi - res["phi_J"]) <= PHI_RTOL * phi and same_graph(G, H):
                return pid
        return None


def _ordered(results_iter):
    """Yield (i, result) strictly in increasing i from an iterator of (i, result) in any order."""
    pending = {}
    nxt = None
    for i, r in results_iter:
        pending[i] = r
        if nxt is None:
            nxt = min(pending)
        while nxt in pending:
            yield nxt, pending.pop(nxt)
            nxt += 1


def _serial(todo, args):
    for i, seed in todo:
        yield i, process_sample(*args[:3], seed, *args[3:])


def _windowed(submit, todo, window):
    """Keep ``window`` tasks in flight; yield (i, result) in submission order."""
    it = iter(todo)
    futs = collections.deque()
    for i, seed in it:
        futs.append((i, submit(seed)))
        if len(futs) >= window:
            break
    while futs:
        i, f = futs.popleft()
        yield i, f.result()
        nxt = next(it, None)
        if nxt is not None:
            futs.append((nxt[0], submit(nxt[1])))


def _pool(todo, args, workers):
    ctx = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        yield from _windowed(lambda seed: ex.submit(process_sample, *args[:3], seed, *args[3:]), todo,
                             8 * workers)


def _dask(todo, args, address):
    try:
        from distributed import Client
    except ImportError:
        raise EnumjamError("--scheduler needs dask.distributed: pip install 'enumjam[dask]'") from None
    try:
        client = Client(address, timeout=10)
    except Exception as exc:  # noqa: BLE001 - any connection failure is a user error here
        raise EnumjamError(f"cannot reach the dask scheduler at {address}: {exc}") from None
    try:
        window = 8 * max(1, sum(client.nthreads().values()))
        yield from _windowed(lambda seed: client.submit(process_sample, *args[:3], seed, *args[3:], pure=False),
                             todo, window)
    finally:
        client.close()


def enumerate_packings(bc: str, n: int, samples: int, out, seed: int = 0, ratio: float = 1.4,
                       eps_pb: float = 1.0, eps_bb: float = 1.0, protocol: str = "paper",
                       p_target: float = 1e-7, workers: int = 1, scheduler: str | None = None,
                       dps: int = 50, progress: bool = True, write_every: float = 30.0) -> dict:
    """Sample, classify and write the catalog ``out`` (resumable through ``<out>.log.jsonl``)."""
    from .cell import validate
    from .protocols import PROTOCOLS

    validate(bc, n, ratio, eps_pb, eps_bb, p_target)
    if protocol not in PROTOCOLS:
        raise EnumjamError(f"unknown protocol {protocol!r}: choose one of {', '.join(PROTOCOLS)}")
    if samples < 1:
        raise EnumjamError(f"--samples must be >= 1, got {samples}")
    if workers < 1:
        raise EnumjamError(f"--workers must be >= 1, got {workers}")
    out = Path(out)
    meta = {"bc": bc, "n": n, "ratio": ratio, "eps_pp": 1.0, "eps_pb": eps_pb, "eps_bb": eps_bb,
            "protocol": protocol, "p_target": p_target, "seed": seed, "dps": dps,
            "seed_rule": f"sample i uses seed {seed} * {SEED_STRIDE} + i"}
    log = C.ResumeLog(C.log_path(out), meta)
    log.classes[:] = [with_margins(e, meta) for e in log.classes]
    clf = Classifier(log.classes)
    todo = [(i, sample_seed(seed, i)) for i in range(samples) if i not in log.samples]
    args = (bc, n, ratio, eps_pb, eps_bb, protocol, p_target)
    if scheduler:
        source = _dask(todo, args, scheduler)
    elif workers > 1:
        source = _pool(todo, args, workers)
    else:
        source = _serial(todo, args)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=samples, initial=samples - len(todo), desc=f"{bc} N={n}", unit="sample",
                   dynamic_ncols=True)
    last = time.monotonic()
    try:
        for i, res in _ordered(source):
            if res["status"] == "failed":
                cls = -2
            elif res["status"] == "rejected":
                cls = -1
            else:
                cls = clf.match(res)
                if cls is None:
                    e = new_entry(clf.next_id, res, p_target, dps)
                    log.add_class(e)
                    clf.add(e)
                    cls = e["id"]
            log.add_sample(i, res["seed"], cls)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(classes=len(log.classes))
            if time.monotonic() - last > write_every:
                log.sync()
                C.atomic_write_json(out, C.build(meta, log.classes, log.samples, samples))
                last = time.monotonic()
    finally:
        if bar is not None:
            bar.close()
        log.sync()
        cat = C.build(meta, log.classes, log.samples, samples)
        C.atomic_write_json(out, cat)
        log.close()
    return cat
