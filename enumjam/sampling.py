"""Exhaustive sampling: seeded jamming tasks on one process, a local pool or a dask scheduler.

Sample i of a run with base seed K jams the cell of seed ``K * 1_000_000 + i`` (so
`enumjam jam --seed <seed>` reproduces any sample).  Workers compute `process_sample` (jam, contact
analysis, stability test, float64 refinement, contact graph): a pure function of the seed.  The main
process consumes the results strictly in sample order, so serial, local-parallel and dask runs give the
same catalog: a sample whose graph and phi_J match a known class only adds to its count; a new class gets
its id at once and its expensive entry (mpmath refinement at the target pressure, phi_J to ``dps``
digits, canonical orientation: `new_entry`) is computed as a task of its own on the same workers.  An
interrupt can leave a class without its entry; a resumed run recomputes it from its first sample.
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
from .guard import guarded

SEED_STRIDE = 1_000_000


def _rattler_fire():
    from .fire import FireParams
    return FireParams(ftol=1e-300)     # a rattler's force is exactly zero once it touches nothing


RATTLER_FIRE = _rattler_fire()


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
    # rattlers are not part of the refined network: let them move off any residual-level overlap
    x_mp = relax_rattlers(rm, net.rattlers)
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
        "seed": res["seed"], "phi_J_float": res["phi_J"],
        "refine_residuals": [float(h) for h in rm.residuals], "rattlers_relaxed": True,
        **contact_margins(rm.cell),
    }
    stored = C.entry_cell({"bc": cell.bc, "eps_pb": cell.eps_pb, "eps_bb": cell.eps_bb, "packings": [entry]}, pid)
    entry["verified"], entry["verify_reason"] = verify(entry, stored)
    return entry


def relax_rattlers(rm, rattlers) -> list:
    """The refined DOFs with every rattler relaxed by FIRE, all other bodies held: a rattler resting on
    a neighbour at the residual level (~1e-13 overlap) would otherwise push it once the disks have been
    resized by the refinement.  Rattler coordinates are then float64, the rest keep their precision."""
    if not rattlers:
        return list(rm.x)
    from .fire import minimize

    c = rm.cell.copy()
    c.free[:] = False
    for j in rattlers:
        c.free[2 * j: 2 * j + 2] = True
    minimize(c, RATTLER_FIRE)           # until the rattlers' forces vanish exactly (no overlap left)
    x = list(rm.x)
    xr = c.x
    for j in rattlers:
        x[2 * j], x[2 * j + 1] = float(xr[2 * j]), float(xr[2 * j + 1])
    rm.cell.set_x(np.array([float(v) for v in x]))
    return x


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


def verify(entry: dict, cell) -> tuple:
    """Is the stored representative the packing the samples were classified as?  Its contact network
    (after rattler removal) must be the entry's, it must be stable, and phi_J < phi_at_target."""
    import mpmath as mp

    from .contacts import analyze
    net = analyze(cell)
    reasons = []
    if net.n_contacts != entry["n_contacts"] or sorted(net.rattlers) != sorted(entry["rattlers"]):
        reasons.append(f"refined state has {net.n_contacts} contacts and rattlers {net.rattlers}, the samples "
                       f"{entry['n_contacts']} and {entry['rattlers']} (the refinement changed the network)")
    elif not net.stable:
        reasons.append("refined state is not mechanically stable")
    if not mp.mpf(entry["phi_J"]) < mp.mpf(entry["phi_at_target"]):
        reasons.append("phi_J >= phi at the target pressure (the p -> 0 continuation left the family)")
    return (not reasons), "; ".join(reasons)


def with_margins(entry: dict, meta: dict) -> dict:
    """Bring an entry logged by an earlier version up to date: relax its rattlers (`relax_rattlers`)
    and fill in `contact_margins`.  Deterministic, so resumed and fresh runs agree."""
    if entry.get("rattlers_relaxed") and "min_overlap" in entry and "verified" in entry:
        return entry
    from .fire import minimize

    cell = C.entry_cell({"bc": meta["bc"], "eps_pb": meta["eps_pb"], "eps_bb": meta["eps_bb"],
                         "packings": [entry]}, entry["id"])
    entry = dict(entry)
    if entry["rattlers"] and not entry.get("rattlers_relaxed"):
        c = cell.copy()
        c.free[:] = False
        for j in entry["rattlers"]:
            c.free[2 * j: 2 * j + 2] = True
        minimize(c, RATTLER_FIRE)
        pos = [list(p) for p in entry["positions"]]
        for j in entry["rattlers"]:
            pos[j] = [repr(float(c.pos[j, 0])), repr(float(c.pos[j, 1]))]
        entry["positions"] = pos
        cell = c
    entry["rattlers_relaxed"] = True
    if "verified" not in entry:
        entry["verified"], entry["verify_reason"] = verify(entry, cell)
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
        self._add(e["id"], e["labels"], e["graph"], len(e["vertices"]) > 0, float(e["phi_J_float"]))

    def add_result(self, res: dict) -> int:
        """Register a sample of a new class (before its entry is computed); returns its id."""
        pid = self.next_id
        self._add(pid, res["labels"], res["edges"], len(res["cell"]["vertices"]) > 0, res["phi_J"])
        return pid

    def _add(self, pid, labels, edges, walled, phi):
        G = graph_from_edges(len(labels), labels, edges, walled)
        self.by_hash[graph_hash(G)].append((pid, phi, G))
        self.next_id = max(self.next_id, pid + 1)

    def match(self, res: dict):
        G = graph_from_edges(len(res["labels"]), res["labels"], res["edges"], len(res["cell"]["vertices"]) > 0)
        h = graph_hash(G)
        for pid, phi, H in self.by_hash.get(h, []):
            if abs(phi - res["phi_J"]) <= PHI_RTOL * phi and same_graph(G, H):
                return pid
        return None


class _Done:
    """A finished future (serial runs compute at submission)."""

    def __init__(self, fn, *args):
        self._r = fn(*args)

    def result(self):
        return self._r

    def done(self):
        return True


class Runner:
    """Where tasks run: this process, a local process pool, or a dask.distributed scheduler."""

    def __init__(self, workers: int = 1, scheduler: str | None = None):
        self.workers, self.scheduler = workers, scheduler
        self._ex = self._client = None

    def __enter__(self):
        if self.scheduler:
            try:
                from distributed import Client
            except ImportError:
                raise EnumjamError("--scheduler needs dask.distributed: pip install 'enumjam[dask]'") from None
            try:
                self._client = Client(self.scheduler, timeout=10)
            except Exception as exc:  # noqa: BLE001 - any connection failure is a user error here
                raise EnumjamError(f"cannot reach the dask scheduler at {self.scheduler}: {exc}") from None
            self.window = 8 * max(1, sum(self._client.nthreads().values()))
        elif self.workers > 1:
            self._ex = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("fork"))
            self.window = 8 * self.workers
        else:
            self.window = 1
        return self

    def submit(self, fn, *args):
        if self._client is not None:
            return self._client.submit(fn, *args, pure=False)
        if self._ex is not None:
            return self._ex.submit(fn, *args)
        return _Done(fn, *args)

    def __exit__(self, *exc):
        if self._client is not None:
            self._client.close()
        if self._ex is not None:
            self._ex.shutdown(wait=True, cancel_futures=True)
        return False


def _windowed(runner: Runner, todo, args):
    """Keep ``runner.window`` samples in flight; yield (i, result) in sample order."""
    it = iter(todo)
    futs = collections.deque()

    def submit(i, seed):
        futs.append((i, runner.submit(process_sample, *args[:3], seed, *args[3:])))

    for i, seed in it:
        submit(i, seed)
        if len(futs) >= runner.window:
            break
    while futs:
        i, f = futs.popleft()
        yield i, f.result()
        nxt = next(it, None)
        if nxt is not None:
            submit(*nxt)


@guarded     # lock, validated arguments, no file replaced by accident (enumjam.guard)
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
    args = (bc, n, ratio, eps_pb, eps_bb, protocol, p_target)
    # classes whose per-class work an interrupt cut short: redo them from their first sample's seed
    known = {e["id"] for e in log.classes}
    first_seed = {}
    for i in sorted(log.samples):
        c = log.samples[i]["class"]
        if c >= 0 and c not in known:
            first_seed.setdefault(c, log.samples[i]["seed"])
    for pid, sd in sorted(first_seed.items()):
        log.add_class(new_entry(pid, process_sample(*args[:3], sd, *args[3:]), p_target, dps))
    clf = Classifier(log.classes)
    todo = [(i, sample_seed(seed, i)) for i in range(samples) if i not in log.samples]
    bar = None
    if progress:
        from .progress import progress_bar
        bar = progress_bar(total=samples, initial=samples - len(todo), desc=f"{bc} N={n}", unit="sample")
    pending = {}            # class id -> future of its catalog entry (the expensive per-class work)

    def harvest(block):
        for pid in sorted(pending):
            if block or pending[pid].done():
                log.add_class(pending.pop(pid).result())

    last = time.monotonic()
    finished = False
    try:
        with Runner(workers, scheduler) as runner:
            for i, res in _windowed(runner, todo, args):
                if res["status"] == "failed":
                    cls = -2
                elif res["status"] == "rejected":
                    cls = -1
                else:
                    cls = clf.match(res)
                    if cls is None:
                        cls = clf.add_result(res)
                        pending[cls] = runner.submit(new_entry, cls, res, p_target, dps)
                log.add_sample(i, res["seed"], cls)
                harvest(block=False)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(classes=clf.next_id)
                if time.monotonic() - last > write_every:
                    log.sync()
                    C.atomic_write_json(out, C.build(meta, log.classes, log.samples, samples))
                    last = time.monotonic()
            harvest(block=True)
            finished = True
    finally:
        if bar is not None:
            bar.close()
        if not finished:
            try:
                harvest(block=False)
            except Exception:  # noqa: BLE001 - an interrupted worker: its class is redone on resume
                pass
        log.sync()
        cat = C.build(meta, log.classes, log.samples, samples)
        C.atomic_write_json(out, cat)
        log.close()
    return cat
